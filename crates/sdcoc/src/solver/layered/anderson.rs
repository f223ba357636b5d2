//! Anderson mixing (type II) of the evaluations of policy iteration, split like the passes:
//! a controller for what is global (the Gram matrix and the decisions) and each part's share
//! of the vectors.

use std::collections::VecDeque;

/// Depth of the Anderson acceleration of an evaluation: the number of earlier differences
/// the least-squares mixing uses.
pub const ANDERSON_DEPTH: usize = 5;

/// Anderson acceleration (type II) of the fixed-point iteration `x -> G(x)` of one policy
/// evaluation on one layer, `G` being a forward and a backward evaluation pass. For an affine
/// `G` (a fixed policy) it is a Krylov method (equivalent to GMRES with full memory):
/// `x+ = G(x) - dG gamma`, `gamma = argmin |f - dF gamma|_2`, `f = G(x) - x`, `dF`, `dG` the
/// differences of the last [`ANDERSON_DEPTH`] residuals and images. The stopping rule does not
/// depend on it (it is a pass's change, and the bounds are certified afterwards).
///
/// The vectors are split like the passes: each part of the layer holds its share in an
/// [`AndersonPart`] (so both threads do the vector work), and this controller holds what is
/// global (the Gram matrix `dF_p . dF_q` and the decisions). A step is
/// [`AndersonPart::measure`] on every part, [`Anderson::decide`] on the sums of their partial
/// products (added in the order of the parts, which does not depend on the thread count),
/// then [`AndersonPart::apply`] on every part.
#[derive(Debug, Default)]
pub(crate) struct Anderson {
    /// `dF_p . dF_q` for the differences held (row `p`, column `q`), kept up to date as
    /// differences come and go (each product is computed once).
    gram: VecDeque<Vec<f64>>,
    /// Whether the parts hold a last residual and image.
    has_last: bool,
    /// `|f|_2` of the last step (a growth restarts the memory).
    last_norm: f64,
}

/// What every part does with the step it measured last (decided by [`Anderson::decide`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Mix {
    /// Forget the history before the step (the residual grew): the step adds no difference.
    restart: bool,
    /// Add the step's difference (dropping the oldest first if `drop_oldest`).
    push: bool,
    drop_oldest: bool,
    /// The coefficients of the differences held after the step (`m` of them; 0: the plain
    /// iterate).
    gamma: [f64; ANDERSON_DEPTH],
    m: usize,
    /// Forget the history after the step (the fit was singular).
    forget: bool,
}

impl Anderson {
    /// Forgets the history (a new policy or layer); the parts are reset by
    /// [`AndersonPart::start`].
    pub(crate) fn reset(&mut self) {
        self.has_last = false;
        self.gram.clear();
    }

    /// Differences held.
    fn held(&self) -> usize {
        self.gram.len()
    }

    /// Given the sums over the parts of their partial products (the layout of
    /// [`AndersonPart::measure`]), updates the Gram matrix and decides the step.
    pub(crate) fn decide(&mut self, sums: &[f64]) -> Mix {
        let h = self.held();
        let mut mix = Mix {
            restart: false,
            push: false,
            drop_oldest: false,
            gamma: [0.0; ANDERSON_DEPTH],
            m: 0,
            forget: false,
        };
        let norm = sums.first().copied().unwrap_or(0.0).sqrt();
        // The parts and this controller start and drop history together, so the parts'
        // sums always have this length once a step was taken.
        debug_assert!(
            !self.has_last || sums.len() == 2 * h + 3,
            "Anderson parts out of step with the controller"
        );
        let had_last = self.has_last && sums.len() == 2 * h + 3;
        if had_last && norm > 2.0 * self.last_norm {
            // Diverging mixing: restart from the plain iterate.
            mix.restart = true;
            self.reset();
        }
        self.last_norm = norm;
        let mut b = Vec::with_capacity(ANDERSON_DEPTH);
        if had_last && !mix.restart {
            mix.push = true;
            let (dots, rest) = sums[1..].split_at(h + 1);
            let first = usize::from(h == ANDERSON_DEPTH);
            if first == 1 {
                mix.drop_oldest = true;
                self.gram.pop_front();
                for row in &mut self.gram {
                    row.remove(0);
                }
            }
            let row: Vec<f64> = dots[first..].to_vec();
            for (r, &x) in self.gram.iter_mut().zip(&row) {
                r.push(x);
            }
            self.gram.push_back(row);
            b.extend_from_slice(&rest[first..]);
        }
        self.has_last = true;
        let m = self.held();
        if m > 0 {
            match self.fit(&mut b) {
                true => {
                    mix.m = m;
                    mix.gamma[..m].copy_from_slice(&b);
                }
                false => {
                    mix.forget = true;
                    self.reset();
                }
            }
        }
        mix
    }

    /// Overwrites `b` (`dF_p . f`) with `gamma`, the least-squares fit of `f` by the
    /// differences `dF`: false if the fit is singular.
    fn fit(&self, b: &mut [f64]) -> bool {
        // Normal equations of the least-squares fit, scaled to unit diagonal, with a small
        // ridge; a singular fit falls back to the plain iterate.
        let m = b.len();
        let mut a = vec![0.0; m * m];
        for p in 0..m {
            for q in 0..m {
                a[p * m + q] = self.gram[p][q];
            }
        }
        let scale: Vec<f64> = (0..m).map(|p| a[p * m + p].sqrt()).collect();
        if scale.iter().any(|&s| !(s > 0.0 && s.is_finite())) {
            return false;
        }
        for p in 0..m {
            b[p] /= scale[p];
            for q in 0..m {
                a[p * m + q] /= scale[p] * scale[q];
            }
            a[p * m + p] += 1e-10;
        }
        if !cholesky_solve(&mut a, b, m) {
            return false;
        }
        for (g, s) in b.iter_mut().zip(&scale) {
            *g /= s;
        }
        true
    }
}

/// One part's share of the vectors of [`Anderson`]: the part's values on the layer, in a
/// fixed order of its nodes.
#[derive(Debug, Default)]
pub(crate) struct AndersonPart {
    /// The current iterate, the image `G(x)` and the residual `f = G(x) - x`.
    x: Vec<f64>,
    g: Vec<f64>,
    f: Vec<f64>,
    /// Residual and image of the last step (valid when `has_last`).
    last_f: Vec<f64>,
    last_g: Vec<f64>,
    has_last: bool,
    /// Differences `(dF, dG)` held, oldest first, and the step's new one.
    diffs: VecDeque<(Vec<f64>, Vec<f64>)>,
    new: (Vec<f64>, Vec<f64>),
    /// Buffers of dropped differences, for reuse.
    spare: Vec<(Vec<f64>, Vec<f64>)>,
    /// The partial products of the last [`Self::measure`].
    pub(crate) dots: Vec<f64>,
}

impl AndersonPart {
    /// Forgets the history and takes `x` as the current iterate.
    pub(crate) fn start(&mut self, x: impl Iterator<Item = f64>) {
        self.has_last = false;
        self.spare.extend(self.diffs.drain(..));
        self.x.clear();
        self.x.extend(x);
    }

    /// Takes the image `g = G(x)` of the current iterate and writes the partial products
    /// into `dots`: `|f|^2`, then (with a last step, `h` differences held) `dF_new . dF_p`
    /// for `p < h`, `dF_new . dF_new`, `dF_p . f` for `p < h`, and `dF_new . f`.
    pub(crate) fn measure(&mut self, g: impl Iterator<Item = f64>) {
        self.g.clear();
        self.g.extend(g);
        self.dots.clear();
        if !self.has_last {
            self.f.clear();
            self.f
                .extend(self.g.iter().zip(&self.x).map(|(a, b)| a - b));
            self.dots.push(dot(&self.f, &self.f));
            return;
        }
        let n = self.g.len();
        let h = self.diffs.len();
        self.f.resize(n, 0.0);
        let (df, dg) = &mut self.new;
        df.resize(n, 0.0);
        dg.resize(n, 0.0);
        let mut ds: [&[f64]; ANDERSON_DEPTH] = [&[]; ANDERSON_DEPTH];
        for (slot, (d, _)) in ds.iter_mut().zip(&self.diffs) {
            *slot = d;
        }
        let v = Vectors {
            g: &self.g,
            x: &self.x,
            last_f: &self.last_f,
            last_g: &self.last_g,
        };
        let (f, dots) = (&mut self.f, &mut self.dots);
        match h {
            0 => measure_fused::<0>(v, f, df, dg, [], dots),
            1 => measure_fused::<1>(v, f, df, dg, [ds[0]], dots),
            2 => measure_fused::<2>(v, f, df, dg, [ds[0], ds[1]], dots),
            3 => measure_fused::<3>(v, f, df, dg, [ds[0], ds[1], ds[2]], dots),
            4 => measure_fused::<4>(v, f, df, dg, [ds[0], ds[1], ds[2], ds[3]], dots),
            _ => measure_fused::<5>(v, f, df, dg, ds, dots),
        }
    }

    /// Carries out `mix` on the step measured last; returns the next iterate (also the new
    /// current one), in the order of the measured image.
    pub(crate) fn apply(&mut self, mix: &Mix) -> &[f64] {
        if mix.restart {
            self.spare.extend(self.diffs.drain(..));
        } else if mix.push && self.has_last {
            if mix.drop_oldest
                && let Some(old) = self.diffs.pop_front()
            {
                self.spare.push(old);
            }
            let fresh = self.spare.pop().unwrap_or_default();
            self.diffs
                .push_back(std::mem::replace(&mut self.new, fresh));
        }
        std::mem::swap(&mut self.last_f, &mut self.f);
        self.has_last = true;
        // The next iterate `x = g - sum_p gamma_p dG_p` (the terms subtracted in the order of
        // the differences), written over the current iterate, which is no longer needed; the
        // unmixed image becomes the last one.
        let m = mix.m.min(self.diffs.len());
        self.x.resize(self.g.len(), 0.0);
        let mut ds: [&[f64]; ANDERSON_DEPTH] = [&[]; ANDERSON_DEPTH];
        for (slot, (_, d)) in ds.iter_mut().zip(&self.diffs) {
            *slot = d;
        }
        let (x, g, gm) = (&mut self.x, &self.g, &mix.gamma);
        match m {
            0 => x.copy_from_slice(g),
            1 => mix_fused::<1>(x, g, [gm[0]], [ds[0]]),
            2 => mix_fused::<2>(x, g, [gm[0], gm[1]], [ds[0], ds[1]]),
            3 => mix_fused::<3>(x, g, [gm[0], gm[1], gm[2]], [ds[0], ds[1], ds[2]]),
            4 => mix_fused::<4>(
                x,
                g,
                [gm[0], gm[1], gm[2], gm[3]],
                [ds[0], ds[1], ds[2], ds[3]],
            ),
            _ => mix_fused::<5>(x, g, *gm, ds),
        }
        std::mem::swap(&mut self.last_g, &mut self.g);
        if mix.forget {
            self.has_last = false;
            self.spare.extend(self.diffs.drain(..));
        }
        &self.x
    }
}

/// The vectors [`AndersonPart::measure`] reads: the image, the iterate, and the last step's
/// residual and image.
#[derive(Clone, Copy)]
struct Vectors<'a> {
    g: &'a [f64],
    x: &'a [f64],
    last_f: &'a [f64],
    last_g: &'a [f64],
}

/// The vector work of a measure with `H` differences held, in one pass over the elements:
/// `f = g - x`, `dF = f - last_f`, `dG = g - last_g`, and into `dots` the products in the
/// layout of [`AndersonPart::measure`]. Each product adds its terms in the order of the
/// elements, as a separate dot product would (the same bits); the independent sums hide the
/// latency of the additions.
fn measure_fused<const H: usize>(
    v: Vectors<'_>,
    f: &mut [f64],
    df: &mut [f64],
    dg: &mut [f64],
    ds: [&[f64]; H],
    dots: &mut Vec<f64>,
) {
    let n = v.g.len();
    let (x, lf, lg) = (&v.x[..n], &v.last_f[..n], &v.last_g[..n]);
    let (f, df, dg) = (&mut f[..n], &mut df[..n], &mut dg[..n]);
    let ds: [&[f64]; H] = ds.map(|d| &d[..n]);
    let (mut ff, mut nn, mut nf) = (0.0, 0.0, 0.0);
    let mut np = [0.0; H];
    let mut pf = [0.0; H];
    for e in 0..n {
        let fe = v.g[e] - x[e];
        let de = fe - lf[e];
        f[e] = fe;
        df[e] = de;
        dg[e] = v.g[e] - lg[e];
        ff += fe * fe;
        nn += de * de;
        nf += de * fe;
        for p in 0..H {
            let dp = ds[p][e];
            np[p] += de * dp;
            pf[p] += dp * fe;
        }
    }
    dots.push(ff);
    dots.extend_from_slice(&np);
    dots.push(nn);
    dots.extend_from_slice(&pf);
    dots.push(nf);
}

/// `x = g - sum_p gamma_p dG_p` with `H` differences, the terms subtracted in the order of
/// the differences (as one pass per difference would: the same bits).
fn mix_fused<const H: usize>(x: &mut [f64], g: &[f64], gamma: [f64; H], ds: [&[f64]; H]) {
    let n = g.len();
    let x = &mut x[..n];
    let ds: [&[f64]; H] = ds.map(|d| &d[..n]);
    for e in 0..n {
        let mut v = g[e];
        for p in 0..H {
            v -= gamma[p] * ds[p][e];
        }
        x[e] = v;
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Solves `a x = b` for symmetric positive definite `a` (`m x m`, overwritten) in place;
/// false if a pivot is not positive.
fn cholesky_solve(a: &mut [f64], b: &mut [f64], m: usize) -> bool {
    for j in 0..m {
        let mut d = a[j * m + j];
        for k in 0..j {
            d -= a[j * m + k] * a[j * m + k];
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        a[j * m + j] = d;
        for i in j + 1..m {
            let mut s = a[i * m + j];
            for k in 0..j {
                s -= a[i * m + k] * a[j * m + k];
            }
            a[i * m + j] = s / d;
        }
    }
    for i in 0..m {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * m + k] * b[k];
        }
        b[i] = s / a[i * m + i];
    }
    for i in (0..m).rev() {
        let mut s = b[i];
        for k in i + 1..m {
            s -= a[k * m + i] * b[k];
        }
        b[i] = s / a[i * m + i];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `G(x) = M x + c` for a fixed contraction `M` (a slow one: spectral radius near 0.97,
    /// the other modes faster).
    fn image(x: &[f64]) -> Vec<f64> {
        let n = x.len();
        (0..n)
            .map(|r| {
                let mut s = 1.0 + r as f64;
                for (q, &xq) in x.iter().enumerate() {
                    let m = if q == r {
                        0.5 + 0.4 * r as f64 / n as f64
                    } else {
                        0.07 / (n as f64) * (1.0 + ((r * 7 + q * 3) % 5) as f64 / 4.0)
                    };
                    s += m * xq;
                }
                s
            })
            .collect()
    }

    /// Anderson steps on `G` with the vector cut into parts at `cuts`; returns the iterates.
    fn run(n: usize, cuts: &[usize], steps: usize) -> Vec<Vec<f64>> {
        let mut bounds = vec![0];
        bounds.extend_from_slice(cuts);
        bounds.push(n);
        let ranges: Vec<(usize, usize)> = bounds.windows(2).map(|w| (w[0], w[1])).collect();
        let mut ctl = Anderson::default();
        let mut parts: Vec<AndersonPart> = ranges.iter().map(|_| AndersonPart::default()).collect();
        let mut x = vec![0.0; n];
        for (p, &(a, b)) in parts.iter_mut().zip(&ranges) {
            p.start(x[a..b].iter().copied());
        }
        let mut out = Vec::new();
        for _ in 0..steps {
            let g = image(&x);
            for (p, &(a, b)) in parts.iter_mut().zip(&ranges) {
                p.measure(g[a..b].iter().copied());
            }
            let mut sums = parts[0].dots.clone();
            for p in &parts[1..] {
                for (s, &d) in sums.iter_mut().zip(&p.dots) {
                    *s += d;
                }
            }
            let mix = ctl.decide(&sums);
            for (p, &(a, b)) in parts.iter_mut().zip(&ranges) {
                x[a..b].copy_from_slice(p.apply(&mix));
            }
            out.push(x.clone());
        }
        out
    }

    #[test]
    fn anderson_in_parts_is_anderson_of_the_whole() {
        // The same iterates up to rounding (which the least-squares fit amplifies as the
        // differences become nearly dependent close to the fixed point).
        let whole = run(12, &[], 30);
        let split = run(12, &[5], 30);
        let three = run(12, &[3, 8], 30);
        for (step, ((a, b), c)) in whole.iter().zip(&split).zip(&three).enumerate() {
            let tol = if step < 6 { 1e-9 } else { 1e-5 };
            for ((&x, &y), &z) in a.iter().zip(b).zip(c) {
                assert!((x - y).abs() <= tol * x.abs().max(1.0), "{step}: {x} {y}");
                assert!((x - z).abs() <= tol * x.abs().max(1.0), "{step}: {x} {z}");
            }
        }
    }

    #[test]
    fn anderson_accelerates_a_slow_affine_iteration() {
        let n = 12;
        let last = run(n, &[5], 40).pop().unwrap_or_default();
        let residual = |x: &[f64]| {
            image(x)
                .iter()
                .zip(x)
                .map(|(g, x)| (g - x).abs())
                .fold(0.0, f64::max)
        };
        // Plain iteration contracts by about 0.95 per step: 40 steps leave about 0.1 of the
        // start's residual; the mixing (depth 5) is far below.
        let mut plain = vec![0.0; n];
        for _ in 0..40 {
            plain = image(&plain);
        }
        assert!(
            residual(&last) < 1e-6 * residual(&plain),
            "{}",
            residual(&last)
        );
    }

    #[test]
    fn anderson_at_a_fixed_point_keeps_it() {
        // A zero residual makes the fit singular: the plain iterate, no NaN.
        let mut ctl = Anderson::default();
        let mut part = AndersonPart::default();
        part.start([1.0, 2.0].into_iter());
        for _ in 0..3 {
            part.measure([1.0, 2.0].into_iter());
            let sums = part.dots.clone();
            let mix = ctl.decide(&sums);
            assert_eq!(part.apply(&mix), &[1.0, 2.0]);
        }
    }
}

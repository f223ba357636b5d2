//! The error indicators of [`super::refine`]: the surplus of linear interpolation and the
//! Bellman residual at cell midpoints, per axis and cell, and one backup at an arbitrary point.

use crate::grid::{Grid, Interpolation, Stencil};
use crate::problem::{Problem, Transition};
use crate::solver::check::validate;
use crate::{Error, Result, TransitionMatrix};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Which a-posteriori error indicator drives the refinement (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Indicator {
    /// Hierarchical surplus of linear interpolation, from second divided differences of the
    /// node values (cheap: `O(nodes)` per axis). Default.
    #[default]
    Surplus,
    /// Bellman residual `|T F - F|` at cell midpoints (one backup per midpoint and
    /// disturbance: about as costly as one sweep per axis).
    Residual,
}

/// Scratch buffers of one thread.
struct Scratch {
    x: Vec<f64>,
    next: Vec<f64>,
    stencil: Stencil,
    admissible: Vec<bool>,
}

impl Scratch {
    fn new(d: usize) -> Self {
        Self {
            x: vec![0.0; d],
            next: vec![0.0; d],
            stencil: Stencil::new(),
            admissible: Vec::new(),
        }
    }
}

/// What a backup needs besides the point.
struct Backup<'a, P> {
    problem: &'a P,
    grid: &'a Grid,
    chain: &'a TransitionMatrix,
    value: &'a [f64],
    kind: Interpolation,
    delta: f64,
}

impl<P: Problem> Backup<'_, P> {
    /// `T F(x, w)` exactly as the reference operator computes it at a node.
    fn at(&self, x: &[f64], w: usize, next: &mut [f64], stencil: &mut Stencil) -> f64 {
        if !self.problem.admissible(x, w) {
            return 0.0;
        }
        let n = self.grid.n_nodes();
        let mut best = f64::NEG_INFINITY;
        for u in 0..self.problem.n_controls() {
            let mut sum = 0.0;
            if let Transition::Next = self.problem.step(x, u, w, next) {
                for &(j, p) in self.chain.row(w) {
                    if self.problem.admissible(next, j) {
                        self.grid.stencil_into(next, self.kind, stencil);
                        sum += p * stencil.apply(&self.value[j * n..(j + 1) * n]);
                    }
                }
            }
            best = best.max(self.problem.reward(x, u, w) + self.delta * sum);
        }
        best
    }
}

/// One Bellman backup of the interpolated value at an arbitrary point `x` and disturbance `w`,
/// exactly as [`crate::solver::reference::bellman`] computes it at a node:
/// `max_u [r(x, u, w) + delta * sum_j p_wj F(x', w_j)]` over the admissible successors
/// `(x', w_j)` (a [`Transition::Exit`] earns the reward only), `F` interpolating `value`
/// (laid out `[w][node]` on `grid`) with `kind`. 0 where `(x, w)` is not admissible.
///
/// Returns NaN instead of panicking when the arguments do not fit together (`x.len()`, `w`,
/// `value.len()`, the chain's size or the problem's dimension; no controls).
#[allow(clippy::too_many_arguments)]
pub fn backup_at<P: Problem>(
    problem: &P,
    grid: &Grid,
    chain: &TransitionMatrix,
    value: &[f64],
    kind: Interpolation,
    delta: f64,
    x: &[f64],
    w: usize,
) -> f64 {
    let n_w = chain.n_states();
    if validate(problem, grid, chain).is_err()
        || x.len() != grid.dim()
        || w >= n_w
        || grid.n_nodes().checked_mul(n_w) != Some(value.len())
    {
        return f64::NAN;
    }
    let op = Backup {
        problem,
        grid,
        chain,
        value,
        kind,
        delta,
    };
    op.at(x, w, &mut vec![0.0; grid.dim()], &mut Stencil::new())
}

/// The error indicators of `value` (laid out `[w][node]` on `grid`, e.g. a solution's
/// value): for each axis `a`, one number per cell (`n_a - 1` of them), the largest over the
/// lines of nodes along `a` and over the disturbances.
///
/// * [`Indicator::Surplus`]: for each triple of consecutive nodes `p_i, p_{i+1}, p_{i+2}` on a
///   line that are admissible for `w` (a triple with an inadmissible node is skipped, so that
///   the solver's 0 outside `G` does not count), `|f[p_i, p_{i+1}, p_{i+2}]| h_c^2 / 4` for
///   its two cells `c`, `h_c` the cell's width: the distance at the midpoint between the
///   quadratic through the triple and the linear interpolant of the cell. An axis with fewer
///   than 3 points has no triple: its indicators are 0 (not estimated). This measures the
///   error of **linear** interpolation whatever `kind`; it does not see a cell that straddles
///   the boundary of `G` (use [`Indicator::Residual`] for that).
/// * [`Indicator::Residual`]: at the midpoint `m` of each cell (the other coordinates at
///   nodes), for every `w` with `(m, w)` admissible, `|T F(m, w) - F(m, w)|` with `T` one
///   backup ([`backup_at`], using `kind` and `delta`).
///
/// Errors: the problem, grid and chain do not fit together, `value` has the wrong length or a
/// non-finite entry, or (for the residual) `delta` is not in `(0, 1]`.
pub fn indicators<P: Problem>(
    problem: &P,
    grid: &Grid,
    chain: &TransitionMatrix,
    value: &[f64],
    kind: Interpolation,
    delta: f64,
    indicator: Indicator,
) -> Result<Vec<Vec<f64>>> {
    validate(problem, grid, chain)?;
    let n_w = problem.n_disturbances();
    if grid.n_nodes().checked_mul(n_w) != Some(value.len()) {
        return Err(Error::Mismatch(format!(
            "value has {} entries, expected {n_w} disturbances x {} nodes ([w][node])",
            value.len(),
            grid.n_nodes()
        )));
    }
    if let Some(k) = value.iter().position(|v| !v.is_finite()) {
        return Err(Error::InvalidInput(format!(
            "value entry {k} is {}, not finite",
            value[k]
        )));
    }
    if indicator == Indicator::Residual && !(delta > 0.0 && delta <= 1.0) {
        return Err(Error::InvalidParameter {
            name: "delta".into(),
            value: delta.to_string(),
            reason: "must be in (0, 1]".into(),
        });
    }
    let op = Backup {
        problem,
        grid,
        chain,
        value,
        kind,
        delta,
    };
    Ok((0..grid.dim())
        .map(|a| op.axis_indicators(a, indicator))
        .collect())
}

impl<P: Problem> Backup<'_, P> {
    /// The indicators of the cells of axis `a`, in parallel over the lines along it.
    fn axis_indicators(&self, a: usize, indicator: Indicator) -> Vec<f64> {
        let n_a = self.grid.axes()[a].len();
        let cells = n_a - 1;
        if indicator == Indicator::Surplus && n_a < 3 {
            return vec![0.0; cells];
        }
        let stride = self.grid.strides()[a];
        let n_lines = self.grid.n_nodes() / n_a;
        let d = self.grid.dim();
        (0..n_lines)
            .into_par_iter()
            .fold(
                || (vec![0.0; cells], Scratch::new(d)),
                |(mut acc, mut s), l| {
                    // The line's first node: axis a at index 0, the others from `l`.
                    let base = (l / stride) * stride * n_a + l % stride;
                    self.grid.node_into(base, &mut s.x);
                    match indicator {
                        Indicator::Surplus => self.surplus_line(a, base, &mut acc, &mut s),
                        Indicator::Residual => self.residual_line(a, &mut acc, &mut s),
                    }
                    (acc, s)
                },
            )
            .map(|(acc, _)| acc)
            .reduce(
                || vec![0.0; cells],
                |mut x, y| {
                    x.iter_mut().zip(y).for_each(|(p, q)| *p = p.max(q));
                    x
                },
            )
    }

    /// Surplus along the line of axis `a` starting at node `base` (`s.x` holds its point).
    fn surplus_line(&self, a: usize, base: usize, acc: &mut [f64], s: &mut Scratch) {
        let p = self.grid.axes()[a].points();
        let stride = self.grid.strides()[a];
        let n = self.grid.n_nodes();
        for w in 0..self.problem.n_disturbances() {
            let v = &self.value[w * n..(w + 1) * n];
            s.admissible.clear();
            for &pi in p {
                s.x[a] = pi;
                s.admissible.push(self.problem.admissible(&s.x, w));
            }
            for t in 0..p.len() - 2 {
                if !(s.admissible[t] && s.admissible[t + 1] && s.admissible[t + 2]) {
                    continue;
                }
                let f = |i: usize| v[base + i * stride];
                let d1 = (f(t + 1) - f(t)) / (p[t + 1] - p[t]);
                let d2 = (f(t + 2) - f(t + 1)) / (p[t + 2] - p[t + 1]);
                let dd = ((d2 - d1) / (p[t + 2] - p[t])).abs();
                for c in [t, t + 1] {
                    let h = p[c + 1] - p[c];
                    acc[c] = acc[c].max(dd * h * h / 4.0);
                }
            }
        }
    }

    /// Residual at the cell midpoints of the line of axis `a` through the point `s.x`.
    fn residual_line(&self, a: usize, acc: &mut [f64], s: &mut Scratch) {
        let p = self.grid.axes()[a].points();
        let n = self.grid.n_nodes();
        for (c, acc_c) in acc.iter_mut().enumerate() {
            s.x[a] = p[c] + 0.5 * (p[c + 1] - p[c]);
            for w in 0..self.problem.n_disturbances() {
                if !self.problem.admissible(&s.x, w) {
                    continue;
                }
                self.grid.stencil_into(&s.x, self.kind, &mut s.stencil);
                let f = s.stencil.apply(&self.value[w * n..(w + 1) * n]);
                let t = self.at(&s.x, w, &mut s.next, &mut s.stencil);
                *acc_c = acc_c.max((t - f).abs());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Everything admissible where `x[0] >= lo`; one disturbance, one control, no motion.
    struct Half {
        dim: usize,
        lo: f64,
    }

    impl Problem for Half {
        fn dim(&self) -> usize {
            self.dim
        }
        fn n_controls(&self) -> usize {
            1
        }
        fn neutral_control(&self) -> usize {
            0
        }
        fn n_disturbances(&self) -> usize {
            1
        }
        fn step(&self, x: &[f64], _u: usize, _w: usize, next: &mut [f64]) -> Transition {
            next.copy_from_slice(x);
            Transition::Next
        }
        fn admissible(&self, x: &[f64], _w: usize) -> bool {
            x[0] >= self.lo
        }
    }

    /// Dyadic points, so that divided differences of small polynomials are exact.
    fn dyadic() -> Grid {
        Grid::from_points(vec![
            vec![0.0, 0.5, 0.75, 1.0, 2.0, 4.0],
            vec![-1.0, 0.0, 0.25, 1.0],
        ])
        .unwrap()
    }

    fn surplus(p: &Half, grid: &Grid, f: impl Fn(&[f64]) -> f64) -> Vec<Vec<f64>> {
        let v: Vec<f64> = (0..grid.n_nodes()).map(|k| f(&grid.node(k))).collect();
        let chain = TransitionMatrix::identity(1).unwrap();
        let lin = Interpolation::Linear;
        indicators(p, grid, &chain, &v, lin, 1.0, Indicator::Surplus).unwrap()
    }

    #[test]
    fn surplus_of_affine_is_zero_and_of_quadratic_is_h2_over_4() {
        let g = dyadic();
        let p = Half { dim: 2, lo: -10.0 };
        let ind = surplus(&p, &g, |x| 3.0 + 2.0 * x[0] - 0.5 * x[1]);
        assert!(ind.iter().flatten().all(|&e| e == 0.0), "{ind:?}");
        // f = x0^2 + 3 x1: f[..] = 1 along axis 0 (0 along axis 1), so each cell of axis 0
        // gets h^2 / 4.
        let ind = surplus(&p, &g, |x| x[0] * x[0] + 3.0 * x[1]);
        let p0 = g.axes()[0].points();
        for (c, &e) in ind[0].iter().enumerate() {
            let h = p0[c + 1] - p0[c];
            assert_eq!(e, h * h / 4.0);
        }
        assert!(ind[1].iter().all(|&e| e == 0.0));
        // A 2-point axis cannot be estimated: 0.
        let g2 = Grid::from_points(vec![vec![0.0, 1.0], vec![0.0, 0.5, 2.0]]).unwrap();
        let ind = surplus(&p, &g2, |x| x[0] * x[0] * 7.0 + x[1] * x[1]);
        assert_eq!(ind[0], vec![0.0]);
        assert_eq!(ind[1], vec![0.5 * 0.5 / 4.0, 1.5 * 1.5 / 4.0]);
    }

    #[test]
    fn surplus_skips_inadmissible_nodes() {
        // Affine where admissible (x0 >= 0.75), 0 (as the solver stores) below.
        let g = dyadic();
        let p = Half { dim: 2, lo: 0.75 };
        let ind = surplus(&p, &g, |x| if x[0] >= 0.75 { 5.0 + x[0] } else { 0.0 });
        assert!(ind.iter().flatten().all(|&e| e == 0.0), "{ind:?}");
        let everywhere = Half { dim: 2, lo: -1.0 };
        let ind = surplus(
            &everywhere,
            &g,
            |x| if x[0] >= 0.75 { 5.0 + x[0] } else { 0.0 },
        );
        assert!(ind[0][1] > 0.5, "{ind:?}");
    }
}

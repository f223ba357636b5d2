//! Finite-horizon dynamic programming along one known disturbance sequence: what the best
//! control could earn if it knew `w_0, w_1, ..., w_{T-1}` in advance, on the state grid.
//!
//! Backward over time from `V_T = 0`:
//! `V_t(x) = 0` if `(x, w_t)` is not admissible, else
//! `V_t(x) = max_u [ r(x, u, w_t) + V_{t+1}(f(x, u, w_t)) ]`, where a step that returns
//! [`Transition::Exit`] earns its reward and nothing after, and the successor counts only if
//! `(x', w_{t+1})` is admissible. Values between grid nodes are interpolated multilinearly,
//! as in the value iteration of Section 4 of the paper.
//!
//! This is the clairvoyant analogue of the solver's value, with the same discretization, and
//! it inherits the same error: on grids much coarser than one step's motion, interpolation
//! can under- or over-state the continuous model's best exit time, so it is an estimate, not
//! a bound (a problem with a sound bound of its own should use that; the sUAV crate does).
//! On a grid on which every successor is a node the recursion is exact (tested).
//!
//! Successor positions are computed once per `(w, node, u)` ([`ClairvoyantDp::new`]), so one
//! sequence costs `T` passes of `n_nodes * n_controls` interpolations, run in parallel over
//! nodes (results do not depend on the number of threads).
//!
//! [`ClairvoyantDp::plan`] keeps every `V_t` of the recursion and [`ClairvoyantDp::control`]
//! reads the greedy control off it, so the clairvoyant control can be flown on the
//! continuous model: its exit time is achievable by a controller that knows the sequence,
//! hence a lower estimate of the clairvoyant optimum (with an upper bound of the problem's
//! own, the two bracket the value of knowing the future).

use crate::grid::Grid;
use crate::problem::{Problem, Transition};
use crate::{Error, Result};
use rayon::prelude::*;

/// The precomputed successors of every `(w, node, u)` for the finite-horizon recursion.
pub struct ClairvoyantDp<'a, P: Problem> {
    problem: &'a P,
    grid: &'a Grid,
    /// Per `(w, node, u)`: `2^d` corner indices (valid where `next[e]`).
    corners: Vec<u32>,
    /// Per `(w, node, u)`: `2^d` corner weights.
    weights: Vec<f64>,
    /// Per `(w, node, u)`: whether the step continues (not an exit).
    next: Vec<bool>,
    /// Per `(w, node, u)`, `words` 64-bit words: bit `b` set if the successor is admissible
    /// under the disturbances whose admissibility key has number `b`.
    admits: Vec<u64>,
    /// Words per entry of `admits`.
    words: usize,
    /// Per `(w, node, u)`: the step's reward.
    reward: Vec<f64>,
    /// Per `(w, node)`: whether `(node, w)` is admissible.
    node_ok: Vec<bool>,
    /// Bit number of each disturbance's admissibility key.
    key_bit: Vec<u32>,
}

/// Every `V_t` of one sequence's recursion ([`ClairvoyantDp::plan`]): what the clairvoyant
/// control needs to be flown.
pub struct ClairvoyantPlan {
    /// The sequence `w_0, ..., w_{T-1}`.
    sequence: Vec<usize>,
    /// `V_t` for `t = 0..T`, `T * n_nodes` values, step-major.
    values: Vec<f32>,
    /// `V_0` in full precision.
    v0: Vec<f64>,
}

impl ClairvoyantPlan {
    /// `V_0` at every node, equal to [`ClairvoyantDp::values`] of the same sequence.
    pub fn v0(&self) -> &[f64] {
        &self.v0
    }

    /// The horizon `T`.
    pub fn horizon(&self) -> usize {
        self.sequence.len()
    }
}

impl<'a, P: Problem> ClairvoyantDp<'a, P> {
    /// Computes every successor: `n_disturbances * n_nodes * n_controls` calls of `step`,
    /// and one admissibility check per successor and key. Fails if the grid's dimension is
    /// not the problem's.
    ///
    /// Memory: about `12 * 2^d + 9 + 8 ceil(keys / 64)` bytes per `(w, node, u)`.
    pub fn new(problem: &'a P, grid: &'a Grid) -> Result<Self> {
        let d = grid.dim();
        if d != problem.dim() {
            return Err(Error::Mismatch(format!(
                "grid has {d} axes, the problem {} coordinates",
                problem.dim()
            )));
        }
        let nw = problem.n_disturbances();
        let mut keys: Vec<usize> = Vec::new();
        let mut key_bit = Vec::with_capacity(nw);
        let mut key_rep = Vec::new(); // one disturbance per key
        for w in 0..nw {
            let k = problem.admissibility_key(w);
            let b = match keys.iter().position(|&x| x == k) {
                Some(b) => b,
                None => {
                    keys.push(k);
                    key_rep.push(w);
                    keys.len() - 1
                }
            };
            key_bit.push(b as u32);
        }
        let words = keys.len().div_ceil(64);
        let (nn, nu, nc) = (grid.n_nodes(), problem.n_controls(), 1usize << d);
        let per_w: Vec<_> = (0..nw)
            .into_par_iter()
            .map(|w| {
                let mut corners = vec![0u32; nn * nu * nc];
                let mut weights = vec![0.0f64; nn * nu * nc];
                let mut next = vec![false; nn * nu];
                let mut admits = vec![0u64; nn * nu * words];
                let mut reward = vec![0.0f64; nn * nu];
                let mut node_ok = vec![false; nn];
                let mut x = vec![0.0; d];
                let mut y = vec![0.0; d];
                let mut st = crate::grid::Stencil::new();
                for (k, ok) in node_ok.iter_mut().enumerate() {
                    grid.node_into(k, &mut x);
                    *ok = problem.admissible(&x, w);
                    for u in 0..nu {
                        let e = k * nu + u;
                        reward[e] = problem.reward(&x, u, w);
                        if let Transition::Next = problem.step(&x, u, w, &mut y) {
                            next[e] = true;
                            for (b, &r) in key_rep.iter().enumerate() {
                                if problem.admissible(&y, r) {
                                    admits[e * words + b / 64] |= 1 << (b % 64);
                                }
                            }
                            grid.stencil_into(&y, crate::Interpolation::Linear, &mut st);
                            for (c, &(i, wt)) in st.corners.iter().enumerate() {
                                corners[e * nc + c] = i as u32;
                                weights[e * nc + c] = wt;
                            }
                        }
                    }
                }
                (corners, weights, next, admits, reward, node_ok)
            })
            .collect();
        let mut s = Self {
            problem,
            grid,
            corners: Vec::with_capacity(nw * nn * nu * nc),
            weights: Vec::with_capacity(nw * nn * nu * nc),
            next: Vec::with_capacity(nw * nn * nu),
            admits: Vec::with_capacity(nw * nn * nu * words),
            words,
            reward: Vec::with_capacity(nw * nn * nu),
            node_ok: Vec::with_capacity(nw * nn),
            key_bit,
        };
        for (c, wt, n, a, r, ok) in per_w {
            s.corners.extend(c);
            s.weights.extend(wt);
            s.next.extend(n);
            s.admits.extend(a);
            s.reward.extend(r);
            s.node_ok.extend(ok);
        }
        Ok(s)
    }

    /// `V_0` at every grid node for the sequence `sequence` (horizon `T = sequence.len()`,
    /// `V_T = 0`), laid out as the grid's flat index. Fails on a disturbance index out of
    /// range.
    pub fn values(&self, sequence: &[usize]) -> Result<Vec<f64>> {
        self.backward(sequence, |_, _| {})
    }

    /// The whole recursion along `sequence`: every `V_t`, `t = 0..T`, kept (as `f32`, 4 bytes
    /// per node and step), so that [`ClairvoyantDp::control`] can fly the clairvoyant control
    /// on the continuous model. `V_0` is kept in full precision, equal to
    /// [`ClairvoyantDp::values`]. Fails on a disturbance index out of range.
    pub fn plan(&self, sequence: &[usize]) -> Result<ClairvoyantPlan> {
        let nn = self.grid.n_nodes();
        let mut later = vec![0.0f32; sequence.len() * nn];
        let v0 = self.backward(sequence, |t, v| {
            for (o, &x) in later[t * nn..(t + 1) * nn].iter_mut().zip(v) {
                *o = x as f32;
            }
        })?;
        Ok(ClairvoyantPlan {
            sequence: sequence.to_vec(),
            values: later,
            v0,
        })
    }

    /// The control of the clairvoyant flight at step `t` in state `x` (`x` need not be a
    /// node): the `u` that maximizes `r(x, u, w_t) + V_{t+1}(f(x, u, w_t))`, with `V_{t+1}`
    /// interpolated from `plan` and counted only where the successor is admissible under
    /// `w_{t+1}`, as in the recursion; ties go to the lowest `u`. At or past the horizon, or
    /// outside the grid's dimension, it is the problem's neutral control.
    pub fn control(&self, plan: &ClairvoyantPlan, t: usize, x: &[f64]) -> usize {
        let nu = self.problem.n_controls();
        let (Some(&w), true) = (plan.sequence.get(t), x.len() == self.grid.dim()) else {
            return self.problem.neutral_control();
        };
        let nn = self.grid.n_nodes();
        let later = plan
            .sequence
            .get(t + 1)
            .map(|&v| (v, &plan.values[(t + 1) * nn..(t + 2) * nn]));
        let mut y = vec![0.0; x.len()];
        let mut st = crate::grid::Stencil::new();
        let mut best = (f64::NEG_INFINITY, self.problem.neutral_control());
        for u in 0..nu {
            let mut q = self.problem.reward(x, u, w);
            if let Transition::Next = self.problem.step(x, u, w, &mut y)
                && let Some((v, values)) = later
                && self.problem.admissible(&y, v)
            {
                self.grid
                    .stencil_into(&y, crate::Interpolation::Linear, &mut st);
                q += st
                    .corners
                    .iter()
                    .map(|&(i, a)| a * f64::from(values[i]))
                    .sum::<f64>();
            }
            if q > best.0 {
                best = (q, u);
            }
        }
        best.1
    }

    /// The backward recursion along `sequence`, calling `keep(t, V_t)` for every `t` from
    /// `T - 1` down to 0; returns `V_0`.
    fn backward(
        &self,
        sequence: &[usize],
        mut keep: impl FnMut(usize, &[f64]),
    ) -> Result<Vec<f64>> {
        let nw = self.problem.n_disturbances();
        if let Some(&w) = sequence.iter().find(|&&w| w >= nw) {
            return Err(Error::InvalidParameter {
                name: "disturbance sequence".into(),
                value: w.to_string(),
                reason: format!("indices must be below {nw}"),
            });
        }
        let (nn, nu) = (self.grid.n_nodes(), self.problem.n_controls());
        let nc = 1usize << self.grid.dim();
        let mut later = vec![0.0; nn]; // V_{t+1}
        let mut now = vec![0.0; nn];
        for t in (0..sequence.len()).rev() {
            let w = sequence[t];
            // Successors count under w_{t+1}; at the horizon nothing follows.
            let bit = sequence.get(t + 1).map(|&v| {
                let b = self.key_bit[v] as usize;
                (b / 64, 1u64 << (b % 64))
            });
            let base = w * nn * nu;
            now.par_iter_mut().enumerate().for_each(|(k, out)| {
                if !self.node_ok[w * nn + k] {
                    *out = 0.0;
                    return;
                }
                let mut best = f64::NEG_INFINITY;
                for u in 0..nu {
                    let e = base + k * nu + u;
                    let mut q = self.reward[e];
                    if let Some((word, bit)) = bit
                        && self.next[e]
                        && self.admits[e * self.words + word] & bit != 0
                    {
                        let c = &self.corners[e * nc..(e + 1) * nc];
                        let wt = &self.weights[e * nc..(e + 1) * nc];
                        q += c
                            .iter()
                            .zip(wt)
                            .map(|(&i, &a)| a * later[i as usize])
                            .sum::<f64>();
                    }
                    best = best.max(q);
                }
                *out = best;
            });
            keep(t, &now);
            std::mem::swap(&mut later, &mut now);
        }
        Ok(later)
    }

    /// The interpolated value of `V_0` at `x` under `w_0`: 0 if `(x, w_0)` is not admissible.
    pub fn value_at(&self, v0: &[f64], x: &[f64], w0: usize) -> f64 {
        if !self.problem.admissible(x, w0) {
            return 0.0;
        }
        self.grid.interpolate(v0, x, crate::Interpolation::Linear)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Axis;
    use crate::problem::ExitReason;

    /// A walk on the integers 0..=n: each step the disturbance pushes by `w - 1` (left, none,
    /// right) and the control by `u - 1`; admissible on `[1, n - 1]`. Successors are nodes, so
    /// the recursion is exact.
    struct Walk {
        n: usize,
    }

    impl Problem for Walk {
        fn dim(&self) -> usize {
            1
        }
        fn n_controls(&self) -> usize {
            3
        }
        fn neutral_control(&self) -> usize {
            1
        }
        fn n_disturbances(&self) -> usize {
            3
        }
        fn step(&self, x: &[f64], u: usize, w: usize, next: &mut [f64]) -> Transition {
            let y = x[0] + u as f64 - 1.0 + 2.0 * (w as f64 - 1.0);
            if y < 0.0 || y > self.n as f64 {
                return Transition::Exit(ExitReason::new(1, "off"));
            }
            next[0] = y;
            Transition::Next
        }
        fn admissible(&self, x: &[f64], _w: usize) -> bool {
            x[0] >= 1.0 && x[0] <= self.n as f64 - 1.0
        }
    }

    /// The best exit time by trying every control sequence.
    fn brute(p: &Walk, x: f64, seq: &[usize]) -> f64 {
        fn go(p: &Walk, x: f64, seq: &[usize], t: usize) -> f64 {
            if t == seq.len() || !p.admissible(&[x], seq[t]) {
                return 0.0;
            }
            (0..3)
                .map(|u| {
                    let mut y = [0.0];
                    match p.step(&[x], u, seq[t], &mut y) {
                        Transition::Exit(_) => 1.0,
                        Transition::Next => 1.0 + go(p, y[0], seq, t + 1),
                    }
                })
                .fold(0.0, f64::max)
        }
        go(p, x, seq, 0)
    }

    #[test]
    fn recursion_equals_the_best_control_sequence() {
        let p = Walk { n: 8 };
        let grid = Grid::new(vec![Axis::uniform(0.0, 8.0, 9).unwrap()]).unwrap();
        let dp = ClairvoyantDp::new(&p, &grid).unwrap();
        let seqs: [&[usize]; 4] = [
            &[2, 2, 2, 0, 0, 2, 2, 2],
            &[1, 1, 1, 1],
            &[0, 0, 0, 0, 0, 0, 0, 0, 0],
            &[2, 0, 2, 0, 2, 2, 2, 0, 0, 0],
        ];
        let mut nontrivial = false;
        for seq in seqs {
            let v = dp.values(seq).unwrap();
            for k in 0..9 {
                let want = brute(&p, k as f64, seq);
                let got = dp.value_at(&v, &[k as f64], seq[0]);
                assert_eq!(got, want, "x {k}, sequence {seq:?}");
                nontrivial |= want > 1.0 && want < seq.len() as f64;
            }
        }
        assert!(nontrivial);
        assert!(dp.values(&[3]).is_err());
    }

    #[test]
    fn flying_the_plan_earns_its_value_where_the_recursion_is_exact() {
        let p = Walk { n: 8 };
        let grid = Grid::new(vec![Axis::uniform(0.0, 8.0, 9).unwrap()]).unwrap();
        let dp = ClairvoyantDp::new(&p, &grid).unwrap();
        let seqs: [&[usize]; 3] = [
            &[2, 2, 2, 0, 0, 2, 2, 2],
            &[0, 0, 0, 0, 0, 0, 0, 0, 0],
            &[2, 0, 2, 0, 2, 2, 2, 0, 0, 0],
        ];
        let mut flew_some = false;
        for seq in seqs {
            let plan = dp.plan(seq).unwrap();
            let v = dp.values(seq).unwrap();
            assert_eq!(plan.horizon(), seq.len());
            assert!(
                plan.v0()
                    .iter()
                    .zip(&v)
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            );
            for k in 1..8 {
                let ctl = |x: &[f64], _w: usize, t: usize| dp.control(&plan, t, x);
                let (out, _) =
                    crate::montecarlo::run_sequence(&p, ctl, seq, &[k as f64], seq.len(), false);
                let want = brute(&p, k as f64, seq);
                assert_eq!(out.exit_time as f64, want, "x {k}, sequence {seq:?}");
                flew_some |= want > 1.0;
            }
        }
        assert!(flew_some);
        // Past the horizon, and on a state of the wrong dimension: the neutral control.
        let plan = dp.plan(&[1, 1]).unwrap();
        assert_eq!(dp.control(&plan, 5, &[3.0]), p.neutral_control());
        assert_eq!(dp.control(&plan, 0, &[3.0, 1.0]), p.neutral_control());
        assert!(dp.plan(&[3]).is_err());
    }
}

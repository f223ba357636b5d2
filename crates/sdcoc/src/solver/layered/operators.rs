//! The plain (Jacobi) Bellman operator on the plan, in parallel over nodes, for the residual,
//! the greedy policy table and the certified bounds ([`PlanOperator`]).

use super::plan::GaussSeidelPlan;
use super::view::View;
use crate::policy::choice::{NO_CONTROL, choose};
use crate::solver::fast::nan_max;
use crate::{Error, Result};
use rayon::prelude::*;

/// The plain Bellman operator of a plan at a given `delta`, on node-major values (for the
/// certified bounds).
pub(crate) struct PlanOperator<'a> {
    /// The plan.
    pub plan: &'a GaussSeidelPlan,
    /// The discount factor.
    pub delta: f64,
}

impl crate::solver::bounds::Operator for PlanOperator<'_> {
    fn delta(&self) -> f64 {
        self.delta
    }
    fn apply(&self, v: &[f64], out: &mut [f64]) -> Result<f64> {
        let size = self.plan.n * self.plan.n_w;
        if v.len() != size || out.len() != size {
            return Err(Error::Mismatch(format!(
                "value arrays have {} and {} entries, expected {size}",
                v.len(),
                out.len()
            )));
        }
        Ok(self.plan.jacobi(self.delta, v, out, None))
    }
}

impl GaussSeidelPlan {
    /// One application of the plain Bellman operator, in parallel over nodes: `out = T v`,
    /// both node-major; with `policy`, also the greedy policy table (node-major, tie-break of
    /// [`crate::policy::choose`] with the given tolerance; [`crate::policy::NO_CONTROL`] at
    /// inadmissible states). Returns `max |out - v|` (NaN if a value is not finite).
    pub(crate) fn jacobi(
        &self,
        delta: f64,
        v: &[f64],
        out: &mut [f64],
        policy: Option<(&mut [u32], f64)>,
    ) -> f64 {
        let (nw, m) = (self.n_w, self.m);
        let mut ev = vec![0.0; v.len()];
        ev.par_chunks_mut(nw).enumerate().for_each(|(k, evk)| {
            let vk = &v[k * nw..(k + 1) * nw];
            for (e, row) in evk.iter_mut().zip(&self.rows) {
                *e = row.iter().map(|&(j, p)| p * vk[j as usize]).sum();
            }
        });
        let node = |k: usize, out: &mut [f64], mut pol: Option<(&mut [u32], f64)>| -> f64 {
            let mut q = [0.0; 16];
            let mut qv = vec![];
            let q: &mut [f64] = if m <= q.len() {
                &mut q[..m]
            } else {
                qv.resize(m, 0.0);
                &mut qv
            };
            let mut residual: f64 = 0.0;
            for i in 0..nw {
                let s = k * nw + i;
                if !self.state_ok[s] {
                    out[i] = 0.0;
                    if let Some((p, _)) = pol.as_mut() {
                        p[i] = NO_CONTROL;
                    }
                    residual = nan_max(residual, v[s].abs());
                    continue;
                }
                let view = View::whole(nw, v, &ev);
                for (u, qu) in q.iter_mut().enumerate() {
                    *qu = self.q_plain(k, i, u, delta, &view);
                }
                let best = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                if let Some((p, eps)) = pol.as_mut() {
                    p[i] = choose(q, self.neutral, *eps) as u32;
                }
                out[i] = best;
                let d = if best.is_finite() {
                    (best - v[s]).abs()
                } else {
                    f64::NAN
                };
                residual = nan_max(residual, d);
            }
            residual
        };
        match policy {
            None => out
                .par_chunks_mut(nw)
                .enumerate()
                .map(|(k, o)| node(k, o, None))
                .reduce(|| 0.0, nan_max),
            Some((pol, eps)) => out
                .par_chunks_mut(nw)
                .zip(pol.par_chunks_mut(nw))
                .enumerate()
                .map(|(k, (o, p))| node(k, o, Some((p, eps))))
                .reduce(|| 0.0, nan_max),
        }
    }
}

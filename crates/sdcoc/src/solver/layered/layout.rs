//! Conversions between the public `[w][node]` layout and the plan's node-major `[node][w]`
//! layout of values and policies, with the checks of a warm start and a policy table.

use super::driver::LayerState;
use super::plan::GaussSeidelPlan;
use crate::{Error, Result};

impl GaussSeidelPlan {
    /// Node-major start value from `v0` (`[w][node]`, zero at inadmissible states) or zero.
    pub(crate) fn start_node_major(&self, v0: Option<&[f64]>) -> Result<Vec<f64>> {
        let (n, nw) = (self.n, self.n_w);
        let mut v = vec![0.0; n * nw];
        if let Some(v0) = v0 {
            if v0.len() != n * nw {
                return Err(Error::Mismatch(format!(
                    "warm-start value has {} entries, expected {}",
                    v0.len(),
                    n * nw
                )));
            }
            if let Some(at) = v0.iter().position(|x| !x.is_finite()) {
                return Err(Error::InvalidInput(format!(
                    "warm-start value [{at}] = {}: expected a finite number",
                    v0[at]
                )));
            }
            for i in 0..nw {
                for k in 0..n {
                    v[k * nw + i] = if self.state_ok[k * nw + i] {
                        v0[i * n + k]
                    } else {
                        0.0
                    };
                }
            }
        }
        Ok(v)
    }

    /// A policy table `[w][node]` as node-major controls, checked: every admissible state's
    /// control must be one of the problem's (entries at inadmissible states are ignored).
    pub(crate) fn policy_node_major(&self, policy: &[u32]) -> Result<Vec<u32>> {
        let (n, nw) = (self.n, self.n_w);
        if policy.len() != n * nw {
            return Err(Error::Mismatch(format!(
                "policy has {} entries, expected {} ([w][node])",
                policy.len(),
                n * nw
            )));
        }
        let mut out = vec![0u32; n * nw];
        for i in 0..nw {
            for k in 0..n {
                let u = policy[i * n + k];
                if self.state_ok[k * nw + i] {
                    if u as usize >= self.m {
                        return Err(Error::InvalidInput(format!(
                            "policy gives control {u} at (w = {i}, node {k}); the problem has {} \
                             controls",
                            self.m
                        )));
                    }
                    out[k * nw + i] = u;
                }
            }
        }
        Ok(out)
    }

    /// Checks a checkpoint's layered state and node-major policy against this plan: a block
    /// of the plan, passes that add up, controls of the problem.
    pub(crate) fn check_resume(&self, state: &LayerState, policy: Option<&[u32]>) -> Result<()> {
        if state.block >= self.blocks.len() {
            return Err(Error::Mismatch(format!(
                "the checkpoint resumes in block {}, the problem has {} blocks",
                state.block,
                self.blocks.len()
            )));
        }
        if let Some(u) = policy.and_then(|p| p.iter().find(|&&u| u as usize >= self.m)) {
            return Err(Error::Mismatch(format!(
                "the checkpoint's policy holds control {u}; the problem has {} controls",
                self.m
            )));
        }
        Ok(())
    }

    /// `[node][w]` to `[w][node]`.
    pub(crate) fn to_w_major<T: Copy + Default>(&self, v: &[T]) -> Vec<T> {
        let (n, nw) = (self.n, self.n_w);
        let mut value = vec![T::default(); n * nw];
        for k in 0..n {
            for i in 0..nw {
                value[i * n + k] = v[k * nw + i];
            }
        }
        value
    }
}

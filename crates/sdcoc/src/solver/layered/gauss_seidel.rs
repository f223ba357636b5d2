//! Gauss-Seidel value iteration ordered along the drift, with the self-loop removed
//! analytically in each backup: every pass of the layer driver is a max backup (see
//! [`super`] for the method).

pub use super::driver::GaussSeidelOutcome;
use super::driver::{Checkpoints, LayerSettings};
pub use super::plan::GaussSeidelPlan;
use crate::Result;

impl GaussSeidelPlan {
    /// Solves to `max change of a pass <= epsilon` per block, starting from `v0`
    /// (`[w][node]`, or zero). Returns the value (`[w][node]`), the residual of every pass,
    /// and the work in full-grid sweep equivalents. `on_pass(pass, residual)` is called after
    /// each pass; stops after `max_passes` passes in total.
    pub fn solve(
        &self,
        delta: f64,
        epsilon: f64,
        max_passes: usize,
        v0: Option<&[f64]>,
        on_pass: impl FnMut(usize, f64),
    ) -> Result<GaussSeidelOutcome> {
        let mut v = self.start_node_major(v0)?;
        let settings = LayerSettings::new(delta, epsilon, max_passes, v0.is_none());
        let out = self.solve_layers(settings, &mut v, None, on_pass, Checkpoints::none())?;
        Ok(GaussSeidelOutcome {
            value: self.to_w_major(&v),
            ..out
        })
    }
}

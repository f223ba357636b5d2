//! The consistency check of a problem, its grid and its chain (dimensions, number of
//! disturbances, controls), shared by every solver and by the policy; a leaf module so that its
//! users need not depend on the solvers.

use crate::grid::Grid;
use crate::problem::Problem;
use crate::{Error, Result, TransitionMatrix};

/// Checks that `problem`, `grid` and `chain` fit together: the same dimension, as many
/// disturbances as chain states, between 1 and `u32::MAX - 1` controls and a neutral control
/// among them.
pub(crate) fn validate<P: Problem>(
    problem: &P,
    grid: &Grid,
    chain: &TransitionMatrix,
) -> Result<()> {
    if problem.dim() != grid.dim() {
        return Err(Error::Mismatch(format!(
            "problem has dimension {}, grid has {}",
            problem.dim(),
            grid.dim()
        )));
    }
    if problem.n_disturbances() != chain.n_states() {
        return Err(Error::Mismatch(format!(
            "problem has {} disturbances, chain has {} states",
            problem.n_disturbances(),
            chain.n_states()
        )));
    }
    if problem.n_controls() == 0 || problem.n_controls() > u32::MAX as usize - 1 {
        return Err(Error::Mismatch(format!(
            "problem has {} controls",
            problem.n_controls()
        )));
    }
    if problem.neutral_control() >= problem.n_controls() {
        return Err(Error::Mismatch(format!(
            "neutral control {} is not among the {} controls",
            problem.neutral_control(),
            problem.n_controls()
        )));
    }
    Ok(())
}

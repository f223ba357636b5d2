//! Finite Markov chains for the operating variables (paper Section 3.3, eqs. 34-35).
//!
//! - [`Axis`], [`CellGrid`]: the cells `W_i` partitioning the range of the operating variables,
//!   a product of named axes (names are data; nothing here knows what they measure);
//! - [`ChainEstimator`], [`EstimatedChain`]: `p_ij = M_ij / M_i` counted from consecutive
//!   samples (eq. 35), each cell's representative value and centre, self-loops for rows with no
//!   outgoing transition (reported);
//! - [`TransitionMatrix`]: sparse row-stochastic rows (eq. 34);
//! - [`stationary_distribution`], [`simulate_path`]: the stationary distribution and seeded,
//!   portable sampling.

mod axis;
mod estimate;
mod prior;
mod simulate;
mod stationary;
mod transition;

pub use axis::{Axis, Binning, CellGrid};
pub use estimate::{AxisFile, Cell, ChainEstimator, ChainFile, EstimatedChain, SequenceEnd};
pub use prior::Prior;
pub use simulate::simulate_path;
pub use stationary::{Stationary, left_multiply, stationary_distribution};
pub use transition::{ROW_SUM_TOLERANCE, TransitionMatrix};

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod props;

//! # sdcoc: stochastic drift counteraction optimal control
//!
//! A generic solver for problems of the form studied by Kolmanovsky and co-authors and applied
//! to a fuel-cell hybrid sUAV by Zhang, Kolmanovsky and Amini (2021), Section 4: a continuous
//! state on a rectilinear grid, a finite control set, and a disturbance `w` that evolves as a
//! finite Markov chain; the objective is to keep `(x, w)` inside an admissible set `G` for as
//! long as possible in expectation (optionally discounted).
//!
//! This crate knows nothing about aircraft.

pub mod error;
pub mod markov;

pub use error::{Error, Result};
pub use markov::TransitionMatrix;

//! # sdcoc: stochastic drift counteraction optimal control
//!
//! A generic solver for problems of the form studied by Kolmanovsky and co-authors and applied
//! to a fuel-cell hybrid sUAV by Zhang, Kolmanovsky and Amini (2021), Section 4: a continuous
//! state on a rectilinear grid, a finite control set, and a disturbance `w` that evolves as a
//! finite Markov chain; the objective is to keep `(x, w)` inside an admissible set `G` for as
//! long as possible in expectation (optionally discounted).
//!
//! This crate knows nothing about aircraft.
//!
//! ```
//! use sdcoc::solver::{Config, NoObserver, ValueIteration};
//! use sdcoc::test_problems::RandomWalk;
//! use sdcoc::policy::Policy;
//! use sdcoc::montecarlo::{simulate, Disturbance, InitialDisturbance, MonteCarloConfig};
//!
//! let walk = RandomWalk::new(10)?;
//! let (grid, chain) = (walk.grid(), walk.chain());
//! let solution = ValueIteration::new(Config::default().check()?)
//!     .run(&walk, &grid, &chain, &mut NoObserver)?;
//! let policy = Policy::from_solution(&walk, &solution)?;
//! let init = InitialDisturbance::Distribution(vec![0.5, 0.5]);
//! let mc = simulate(
//!     &walk,
//!     &policy,
//!     Disturbance::Chain { chain: &chain, initial: &init },
//!     &[3.0],
//!     &MonteCarloConfig { runs: 2000, seed: 1, ..Default::default() },
//! )?;
//! assert!((mc.mean - 21.0).abs() < 1.5); // E[tau] = 3 * (10 - 3)
//! # Ok::<(), sdcoc::Error>(())
//! ```

pub mod clairvoyant;
pub mod error;
pub mod grid;
pub mod io;
pub mod markov;
pub mod montecarlo;
pub mod policy;
pub mod problem;
pub mod refine;
pub mod robust;
pub mod solution;
pub mod solver;
pub mod test_problems;

/// The types a solve needs, for `use sdcoc::prelude::*`: the problem's side (the trait, its
/// transition and exit reasons, the grid and the chain), the solve's ([`Instance`], [`Executor`],
/// their settings and start, observers) and its results ([`solver::Report`], [`Solution`]).
///
/// [`Instance`]: solver::Instance
/// [`Executor`]: solver::Executor
pub mod prelude {
    pub use crate::error::Error;
    pub use crate::grid::{Axis, Grid, Interpolation};
    pub use crate::markov::TransitionMatrix;
    pub use crate::problem::{ExitReason, Problem, Transition};
    pub use crate::solution::Solution;
    pub use crate::solver::{
        Config, Executor, Instance, IterationRecord, Method, Observer, Report, Start, Termination,
    };
}

pub use error::{Error, Result};
pub use grid::{Axis, Grid, Interpolation, Stencil};
pub use markov::TransitionMatrix;
pub use montecarlo::sample_next;
pub use problem::{Dependence, ExitReason, Problem, StepDependencies, Transition};
pub use solution::Solution;
pub use solver::{Config, Termination, ValueIteration};

/// How to build a problem of your own on this crate, end to end (`docs/build-your-own-problem.md`:
/// a storage tank under a Markov weather; its code blocks run as this crate's doc tests).
#[doc = include_str!("../../../docs/build-your-own-problem.md")]
pub mod guide {}

/// The crate's README, whose example runs as a doc test.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

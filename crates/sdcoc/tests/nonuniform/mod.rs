//! Non-uniform axes (graded, explicit, refined): interpolation and stencils; solves whose
//! successors land on nodes are unchanged by nodes nobody reads; an explicit axis equal to a
//! uniform one changes nothing, to the bit; every method (fast, reference, Gauss-Seidel,
//! policy iteration) agrees on graded grids; separable tables are exact there; policies,
//! Monte Carlo runs, solution files, checkpoints and warm starts on non-uniform grids; and the
//! regression tests of two bugs these tests found (a checkpoint did not record its axes; the
//! layered methods stalled at `delta = 1` on some graded grids). One test binary, one module
//! per topic, the shared set-up in `helpers.rs`.

#![allow(clippy::unwrap_used)]

mod helpers;
mod interpolation;
mod methods;
mod nodes;
mod simulation;
mod stalls;

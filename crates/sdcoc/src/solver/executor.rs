//! The recommended entry point: an [`Instance`] binds a problem to its grid and chain and
//! checks once that they fit; an [`Executor`] runs one solve on it, configured by chained
//! calls (the start, an observer, certified bounds), and returns the [`Report`]: the solution
//! with its iteration history and, when asked, the certified bounds. It runs the same code
//! as [`ValueIteration::solve`] (the same result to the bit), which stays for callers that
//! pass problem, grid and chain each time.
//!
//! ```
//! use sdcoc::prelude::*;
//! use sdcoc::test_problems::RandomWalk;
//!
//! let walk = RandomWalk::new(6)?;
//! let (grid, chain) = (walk.grid(), walk.chain());
//! let instance = Instance::new(walk, grid, chain)?;
//! let mut passes = 0;
//! let report = Executor::new(&instance, Config { method: Method::PolicyIteration, ..Config::default() })
//!     .observe(&mut |_: &IterationRecord| passes += 1)
//!     .certified_bounds()
//!     .run()?;
//! assert_eq!(report.solution.termination, Termination::Converged);
//! assert_eq!(passes, report.solution.iterations);
//! assert!(report.bounds.is_some_and(|b| b.verified));
//! # Ok::<(), sdcoc::Error>(())
//! ```

use super::check::validate;
use super::{Config, IterationRecord, NoObserver, Observer, Report, Start, ValueIteration};
use crate::grid::Grid;
use crate::problem::Problem;
use crate::{Result, TransitionMatrix};

/// A problem bound to its grid and chain, checked once ([`Instance::new`]) for every solve
/// run on it.
#[derive(Debug, Clone)]
pub struct Instance<P> {
    problem: P,
    grid: Grid,
    chain: TransitionMatrix,
}

impl<P: Problem> Instance<P> {
    /// Binds `problem` to `grid` and `chain`; refuses them with [`crate::Error::Mismatch`]
    /// if they do not fit (dimensions, disturbances, controls).
    pub fn new(problem: P, grid: Grid, chain: TransitionMatrix) -> Result<Self> {
        validate(&problem, &grid, &chain)?;
        Ok(Self {
            problem,
            grid,
            chain,
        })
    }

    /// The problem.
    pub fn problem(&self) -> &P {
        &self.problem
    }

    /// The state grid.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The disturbance's transition matrix.
    pub fn chain(&self) -> &TransitionMatrix {
        &self.chain
    }
}

/// One solve of an [`Instance`]: [`Executor::new`] with the settings, then optionally
/// [`Executor::start`], [`Executor::observe`] and [`Executor::certified_bounds`], then
/// [`Executor::run`].
pub struct Executor<'a, P> {
    instance: &'a Instance<P>,
    config: Config,
    start: Start<'a>,
    observer: Option<&'a mut dyn Observer>,
    bounds: bool,
}

impl<'a, P: Problem> Executor<'a, P> {
    /// A solve of `instance` with `config` (checked when the solve runs), from `V_0 = 0`,
    /// without an observer and without certified bounds.
    pub fn new(instance: &'a Instance<P>, config: Config) -> Self {
        Self {
            instance,
            config,
            start: Start::Zero,
            observer: None,
            bounds: false,
        }
    }

    /// Starts from `start` instead of `V_0 = 0` (a warm-start value, or a checkpoint of an
    /// interrupted run of the same settings).
    pub fn start(mut self, start: Start<'a>) -> Self {
        self.start = start;
        self
    }

    /// Reports every iteration (or pass) to `observer`, e.g. `&mut |r: &IterationRecord| ..`.
    pub fn observe(mut self, observer: &'a mut dyn Observer) -> Self {
        self.observer = Some(observer);
        self
    }

    /// Also certifies bounds on the value ([`Report::bounds`]; one or two more sweeps, see
    /// [`super::bounds`]).
    pub fn certified_bounds(mut self) -> Self {
        self.bounds = true;
        self
    }

    /// Runs the solve: the solution with its report (and the bounds, if asked for).
    pub fn run(self) -> Result<Report> {
        let Instance {
            problem,
            grid,
            chain,
        } = self.instance;
        let vi = ValueIteration::new(self.config.check()?);
        match self.observer {
            Some(o) => vi.run_inner(
                problem,
                grid,
                chain,
                self.start,
                &mut Forward(o),
                self.bounds,
                false,
            ),
            None => vi.run_inner(
                problem,
                grid,
                chain,
                self.start,
                &mut NoObserver,
                self.bounds,
                false,
            ),
        }
    }
}

/// A borrowed observer, passed on.
struct Forward<'o>(&'o mut dyn Observer);

impl Observer for Forward<'_> {
    fn observe(&mut self, record: &IterationRecord) {
        self.0.observe(record);
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;
    use crate::solver::Method;
    use crate::test_problems::{RandomWalk, Synthetic};

    #[test]
    fn the_executor_gives_the_solve_of_value_iteration_to_the_bit() {
        let p = Synthetic::new([4, 5, 6], 3, 2, 3, 11).unwrap();
        let (g, c) = (p.grid().unwrap(), p.chain().unwrap());
        let instance = Instance::new(p.clone(), g.clone(), c.clone()).unwrap();
        for method in [Method::Fast, Method::GaussSeidel, Method::PolicyIteration] {
            let cfg = Config {
                method,
                ..Config::default()
            };
            let direct = ValueIteration::new(cfg.clone().check().unwrap())
                .solve(&p, &g, &c, Start::Zero, &mut NoObserver)
                .unwrap();
            let mut seen = 0;
            let mut count = |_: &IterationRecord| seen += 1;
            let bound = Executor::new(&instance, cfg.clone())
                .observe(&mut count)
                .certified_bounds()
                .run()
                .unwrap();
            assert_eq!(seen, bound.solution.iterations);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&direct.solution.value), bits(&bound.solution.value));
            assert_eq!(direct.solution.policy, bound.solution.policy);
            assert_eq!(direct.bounds, bound.bounds);
            assert!(bound.bounds.is_some());
            // without being asked, no bounds
            let plain = Executor::new(&instance, cfg).run().unwrap();
            assert!(plain.bounds.is_none());
            assert_eq!(bits(&plain.solution.value), bits(&bound.solution.value));
        }
    }

    #[test]
    fn an_instance_refuses_a_chain_or_grid_that_does_not_fit() {
        let walk = RandomWalk::new(5).unwrap();
        let other = Synthetic::new([3, 3, 3], 2, 2, 2, 1).unwrap();
        let e = Instance::new(walk, walk.grid(), other.chain().unwrap()).unwrap_err();
        assert!(matches!(e, crate::Error::Mismatch(_)), "{e}");
        let e = Instance::new(walk, other.grid().unwrap(), walk.chain()).unwrap_err();
        assert!(matches!(e, crate::Error::Mismatch(_)), "{e}");
        // an invalid configuration is refused when the solve runs
        let instance = Instance::new(walk, walk.grid(), walk.chain()).unwrap();
        let bad = Config {
            delta: 2.0,
            ..Config::default()
        };
        assert!(Executor::new(&instance, bad).run().is_err());
    }
}

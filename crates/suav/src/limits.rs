//! The time a solve needs, estimated before it starts, and its limit (issue 16: "estimate the
//! memory and time a request needs before allocating, and refuse with the estimate and the
//! limit when it is beyond reason"). The memory side is `grid.max_nodes`
//! ([`crate::grid::GridConfig::axis_nodes`]); this is the time side, `solver.max_estimated_hours`.
//!
//! The estimate is an upper bound on the work (a count of sweeps or passes) times a cost per
//! state taken from the measurements of docs/performance.md; nothing is timed here.
//!
//! **The work** (Section 4's value iteration; `r_max = 1`, the sUAV's reward per step):
//!
//! - plain value iteration (`fast`, `reference`) at `delta < 1` starts from `V_0 = 0`, so
//!   `|V_1 - V_0| <= r_max` and, `T` being a `delta`-contraction in the sup norm,
//!   `|V_n - V_(n-1)| <= delta^(n-1) r_max`: it stops (`<= epsilon`) after at most
//!   `1 + ceil(ln(epsilon / r_max) / ln delta)` sweeps (450 at 0.95 and 2 293 at 0.99 with
//!   `epsilon = 1e-10`: exactly the counts measured);
//! - the layered methods (`gauss_seidel`, `policy_iteration`) at `delta < 1` converge one fuel
//!   layer after the other; a layer's values start within `r_max / (1 - delta)` of their
//!   limit and a Gauss-Seidel pass contracts by `delta`, so a layer ends after at most
//!   `1 + ceil(ln(epsilon (1 - delta) / (2 r_max)) / ln delta)` passes (522 at 0.95). This is
//!   a rule, not a proof, for the accelerated passes (extrapolation, Anderson mixing, policy
//!   evaluation); every measured solve met it by far (Gauss-Seidel 965 passes at 0.95 on the
//!   paper grid's 15 layers, against the rule's 7 830; policy iteration 900);
//! - at `delta = 1` there is no contraction and no count known before solving: the bound is
//!   the cap, `solver.max_iterations` sweeps (plain value iteration) or passes over one layer
//!   (the layered methods' cap counts passes in total), which is what a solve that does not
//!   converge runs to. Measured solves at `delta = 1` take about 300 sweep equivalents
//!   (docs/performance.md): the estimate there is what the cap allows, not what is expected.
//!
//! Every method adds [`OVERHEAD_SWEEPS`] fast sweeps for its plan, the policy table and the
//! certified bounds.
//!
//! **The cost per state** (docs/performance.md, 2 threads on the 2-core development machine,
//! default mission: 3 controls, 69 occupied cells, 316 chain entries, 4.6 successors per
//! row): [`FAST_NS_PER_STATE`], [`REFERENCE_NS_PER_STATE`], [`LAYER_PASS_NS_PER_STATE`], each
//! the slowest of its measurements. A state's work is counted as in docs/performance.md's
//! "floor of one sweep": 21 flops per control (its trilinear interpolation) and 2 per chain
//! successor of its row (the grouped expectation); the costs are scaled by that count against
//! the measured problem's.

use crate::Result;
use crate::experiment::Setup;
use crate::settings::{SolverConfig, bad};
use sdcoc::solver::Method;
use std::fmt;

/// The default of `solver.max_estimated_hours`: 24 hours. Generous: the default solve
/// (policy iteration at `delta = 1` on the default grid) is estimated at most 0.23 h (it
/// takes seconds), and on the default mission's chain no grid within `grid.max_nodes` with 10
/// or more fuel nodes reaches it at the default cap (21.9 h at 1 000 000 nodes in 10 layers).
pub const DEFAULT_MAX_ESTIMATED_HOURS: f64 = 24.0;

/// The largest reward per step of the sUAV problem (1: the objective is the time in `G`).
pub const R_MAX: f64 = 1.0;

/// Seconds per state of one fast (plain value iteration) sweep: 18.5 ns, the paper grid's
/// 12.7 ms over its 686 205 states (docs/performance.md, "Where that leaves the sweep"; 18.3
/// ns at `--refine 2`, 187 ms over 10.2 M states; 10.7 to 15.6 ns in quieter runs).
pub const FAST_NS_PER_STATE: f64 = 18.5;

/// Seconds per state of one reference sweep (the paper's nested loops): 1.3 us, 13.3 s over
/// the 10.2 M states of `--refine 2` (docs/performance.md, "How the time grows with the
/// grid"; 1.15 us on the paper grid; 0.37 us since issue 15's build, the older figure kept).
pub const REFERENCE_NS_PER_STATE: f64 = 1300.0;

/// Seconds per state of one pass of the layered methods over one fuel layer: 57 ns, an
/// improvement pass (the max over the controls, the dearest kind) of policy iteration, 2.6 ms
/// over a paper-grid layer's 45 747 states on one thread (docs/performance.md, "Compiled
/// evaluation records"; a Gauss-Seidel pass about 2 ms, an evaluation pass 0.63 ms).
pub const LAYER_PASS_NS_PER_STATE: f64 = 57.0;

/// Fast sweeps added to every solve for its plan, policy table and certified bounds (on the
/// paper grid about 0.2 s of plan and 0.07 s of table and bounds, 27 sweeps of 10 ms).
pub const OVERHEAD_SWEEPS: f64 = 30.0;

/// Flops of one state's backup on the measured problem: 21 per control, 2 per successor of
/// its row, at 3 controls and 316 / 69 successors per row.
const MEASURED_FLOPS_PER_STATE: f64 = 21.0 * 3.0 + 2.0 * 316.0 / 69.0;

/// What the estimate of a solve is made from, all known before it starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolveShape {
    /// Nodes of the grid's axes `[SOC, M_FR, P_FC]`; the layered methods' layers are the
    /// `M_FR` nodes.
    pub nodes: [usize; 3],
    /// Disturbance states (the chain's occupied cells).
    pub cells: usize,
    /// Entries of the transition matrix (successors summed over the rows).
    pub successors: usize,
    /// Controls.
    pub controls: usize,
}

impl SolveShape {
    /// The shape of a set-up's solve.
    pub fn of(setup: &Setup) -> Self {
        let s = setup.grid.shape();
        Self {
            nodes: [
                s.first().copied().unwrap_or(1),
                s.get(1).copied().unwrap_or(1),
                s.get(2).copied().unwrap_or(1),
            ],
            cells: setup.transitions.n_states(),
            successors: setup.transitions.nnz(),
            controls: sdcoc::Problem::n_controls(&setup.problem),
        }
    }

    /// States `(x_k, w_i)`: nodes times cells.
    pub fn states(&self) -> f64 {
        self.nodes.iter().map(|&n| n as f64).product::<f64>() * self.cells as f64
    }

    /// The cost of a state relative to the measured problem's (its flops over theirs).
    fn cost_factor(&self) -> f64 {
        let per_row = self.successors as f64 / self.cells.max(1) as f64;
        (21.0 * self.controls as f64 + 2.0 * per_row) / MEASURED_FLOPS_PER_STATE
    }
}

/// An upper bound on a solve's time, from its shape and settings (see the module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct SolveEstimate {
    /// The method solved with.
    pub method: Method,
    /// States `(x_k, w_i)`.
    pub states: f64,
    /// The bound on the work in full-grid sweep equivalents (for the layered methods, passes
    /// over one layer divided by the layers), without the overhead.
    pub sweeps: f64,
    /// The bound on the passes over one layer (layered methods), else `None`.
    pub passes: Option<f64>,
    /// Whether the cap `solver.max_iterations` gave the bound (always at `delta = 1`).
    pub capped: bool,
    /// The estimated seconds, at most.
    pub seconds: f64,
}

impl SolveEstimate {
    /// The estimate in hours.
    pub fn hours(&self) -> f64 {
        self.seconds / 3600.0
    }
}

/// `s` seconds as `12 s`, `3.4 min` or `5.6 h`.
fn duration(s: f64) -> String {
    if s < 60.0 {
        format!("{s:.2} s")
    } else if s < 3600.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

impl fmt::Display for SolveEstimate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let why = if self.capped {
            "the cap solver.max_iterations"
        } else {
            "the contraction rule"
        };
        write!(f, "at most {} (", duration(self.seconds))?;
        match self.passes {
            Some(p) => write!(
                f,
                "{p:.0} passes over one fuel layer, {:.0} sweep equivalents",
                self.sweeps
            )?,
            None => write!(f, "{:.0} sweeps", self.sweeps)?,
        }
        write!(f, " of {:.0} states, by {why})", self.states)
    }
}

/// The contraction count: the least `n >= 0` with `delta^n <= x` (`x` in `(0, 1)`), 0 for
/// `x >= 1`.
fn contraction_count(delta: f64, x: f64) -> f64 {
    if x >= 1.0 {
        0.0
    } else {
        (x.ln() / delta.ln()).ceil()
    }
}

/// The estimate of a solve of `shape` with `solver`'s settings (the method for its delta).
pub fn estimate_solve(shape: &SolveShape, solver: &SolverConfig) -> SolveEstimate {
    let scfg = solver.to_sdcoc();
    let (delta, eps, cap) = (scfg.delta, scfg.epsilon, scfg.max_iterations as f64);
    let states = shape.states();
    let factor = shape.cost_factor();
    let fast_sweep = states * FAST_NS_PER_STATE * 1e-9 * factor;
    let overhead = OVERHEAD_SWEEPS * fast_sweep;
    let discounted = delta < 1.0;
    match scfg.method {
        Method::GaussSeidel | Method::PolicyIteration => {
            let layers = shape.nodes[1].max(1) as f64;
            let per_layer = if discounted {
                1.0 + contraction_count(delta, eps * (1.0 - delta) / (2.0 * R_MAX))
            } else {
                f64::INFINITY
            };
            let passes = (layers * per_layer).min(cap);
            let layer_states = states / layers;
            SolveEstimate {
                method: scfg.method,
                states,
                sweeps: passes / layers,
                passes: Some(passes),
                capped: passes == cap,
                seconds: passes * layer_states * LAYER_PASS_NS_PER_STATE * 1e-9 * factor + overhead,
            }
        }
        _ => {
            let sweeps = if discounted {
                (1.0 + contraction_count(delta, eps / R_MAX)).min(cap)
            } else {
                cap
            };
            let per_state = if scfg.method == Method::Reference {
                REFERENCE_NS_PER_STATE
            } else {
                FAST_NS_PER_STATE
            };
            SolveEstimate {
                method: scfg.method,
                states,
                sweeps,
                passes: None,
                capped: sweeps == cap,
                seconds: sweeps * states * per_state * 1e-9 * factor + overhead,
            }
        }
    }
}

/// The estimate of a solve of `shape`, refused (naming `solver.max_estimated_hours`, the
/// estimate and what to change) when it is longer than the limit.
pub fn check_solve_shape(shape: &SolveShape, solver: &SolverConfig) -> Result<SolveEstimate> {
    let est = estimate_solve(shape, solver);
    let limit = solver
        .max_estimated_hours
        .unwrap_or(DEFAULT_MAX_ESTIMATED_HOURS);
    if est.hours() > limit {
        return Err(bad(
            "solver.max_estimated_hours",
            limit,
            &format!(
                "at least this solve's estimate, {est}; a coarser grid, a smaller solver.max_iterations{}, \
                 or a larger solver.max_estimated_hours to run it anyway",
                if est.capped {
                    ""
                } else {
                    ", a larger solver.epsilon or a smaller solver.delta"
                }
            ),
        ));
    }
    Ok(est)
}

/// [`check_solve_shape`] for a set-up: what every front end calls before it solves.
pub fn check_solve(setup: &Setup, solver: &SolverConfig) -> Result<SolveEstimate> {
    check_solve_shape(&SolveShape::of(setup), solver)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper grid with the default mission's chain.
    fn paper() -> SolveShape {
        SolveShape {
            nodes: [13, 15, 51],
            cells: 69,
            successors: 316,
            controls: 3,
        }
    }

    fn solver(method: Method, delta: f64) -> SolverConfig {
        SolverConfig {
            delta,
            method,
            undiscounted_method: method,
            ..SolverConfig::default()
        }
    }

    #[test]
    fn the_value_iteration_rule_gives_the_measured_sweep_counts() {
        // docs/performance.md: 450 sweeps at 0.95 and 2 293 at 0.99, epsilon 1e-10
        for (delta, sweeps) in [(0.95, 450.0), (0.99, 2293.0)] {
            let e = estimate_solve(&paper(), &solver(Method::Fast, delta));
            assert_eq!(e.sweeps, sweeps, "delta {delta}");
            assert!(!e.capped);
            // 686 205 states at 18.5 ns, plus the overhead
            let expect = (sweeps + OVERHEAD_SWEEPS) * 686_205.0 * 18.5e-9;
            assert!((e.seconds - expect).abs() < 1e-9 * expect, "{e:?}");
        }
        // the cap bounds it too
        let c = SolverConfig {
            max_iterations: 100,
            ..solver(Method::Fast, 0.99)
        };
        let e = estimate_solve(&paper(), &c);
        assert_eq!(e.sweeps, 100.0);
        assert!(e.capped);
    }

    #[test]
    fn the_layered_rule_bounds_the_measured_passes() {
        // measured on the paper grid (docs/performance.md): Gauss-Seidel 965 passes at 0.95,
        // 2 944 at 0.99; policy iteration 900 and 2 323
        for (delta, measured) in [(0.95, 965.0), (0.99, 2944.0)] {
            for m in [Method::GaussSeidel, Method::PolicyIteration] {
                let e = estimate_solve(&paper(), &solver(m, delta));
                let p = e.passes.unwrap();
                assert!(p > measured, "{m:?} {delta}: {p}");
                assert_eq!(e.sweeps, p / 15.0);
            }
        }
        let e = estimate_solve(&paper(), &solver(Method::PolicyIteration, 0.95));
        assert_eq!(e.passes, Some(15.0 * 522.0));
        // at delta = 1 the cap: 200 000 passes of a 45 747-state layer at 57 ns
        let e = estimate_solve(&paper(), &solver(Method::PolicyIteration, 1.0));
        assert!(e.capped);
        assert_eq!(e.passes, Some(200_000.0));
        let expect = 200_000.0 * 45_747.0 * 57e-9 + OVERHEAD_SWEEPS * 686_205.0 * 18.5e-9;
        assert!((e.seconds - expect).abs() < 1e-9 * expect, "{e:?}");
    }

    #[test]
    fn the_estimate_grows_with_the_nodes_and_delta() {
        for m in [
            Method::Fast,
            Method::Reference,
            Method::GaussSeidel,
            Method::PolicyIteration,
        ] {
            let mut last = 0.0;
            for delta in [0.1, 0.5, 0.9, 0.95, 0.99, 0.999, 0.99999, 1.0] {
                let e = estimate_solve(&paper(), &solver(m, delta)).seconds;
                assert!(e >= last, "{m:?}: {e} after {last} at delta {delta}");
                last = e;
            }
            for delta in [0.95, 1.0] {
                let mut last = 0.0;
                for k in 1..12 {
                    for axis in 0..3 {
                        let mut s = paper();
                        s.nodes[axis] = 5 * k;
                        let e = estimate_solve(&s, &solver(m, delta)).seconds;
                        let mut bigger = s;
                        bigger.nodes[axis] += 1;
                        let f = estimate_solve(&bigger, &solver(m, delta)).seconds;
                        assert!(f >= e, "{m:?} {delta}: {f} < {e} at {:?}", bigger.nodes);
                    }
                    let mut s = paper();
                    s.nodes = [5 * k, 5 * k, 5 * k];
                    let e = estimate_solve(&s, &solver(m, delta)).seconds;
                    assert!(e > last, "{m:?} {delta}: {e} after {last}");
                    last = e;
                }
            }
        }
        // more controls or successors per row cost more
        let base = estimate_solve(&paper(), &SolverConfig::default()).seconds;
        let more = SolveShape {
            controls: 5,
            ..paper()
        };
        assert!(estimate_solve(&more, &SolverConfig::default()).seconds > base);
        let denser = SolveShape {
            successors: 69 * 20,
            ..paper()
        };
        assert!(estimate_solve(&denser, &SolverConfig::default()).seconds > base);
    }

    #[test]
    fn a_solve_beyond_the_limit_is_refused_with_the_estimate_and_the_key() {
        // the default solve is far under the default limit
        let d = SolveShape {
            nodes: [24, 16, 46],
            ..paper()
        };
        let e = check_solve_shape(
            &d,
            &SolverConfig {
                delta: 1.0,
                ..SolverConfig::default()
            },
        )
        .unwrap();
        assert!(e.hours() < 0.5, "{e}");
        // a cap of 1e8 passes at delta = 1: about 120 h
        let c = SolverConfig {
            delta: 1.0,
            max_iterations: 100_000_000,
            ..SolverConfig::default()
        };
        let msg = check_solve_shape(&d, &c).unwrap_err().to_string();
        for needle in [
            "`solver.max_estimated_hours`: 24",
            "estimate, at most",
            " h (",
            "solver.max_iterations",
        ] {
            assert!(msg.contains(needle), "`{needle}` missing: {msg}");
        }
        // raised, the same request is accepted
        let raised = SolverConfig {
            max_estimated_hours: Some(1000.0),
            ..c
        };
        assert!(check_solve_shape(&d, &raised).unwrap().hours() > 24.0);
        // below 1, an epsilon too small for f64 work is named with epsilon and delta
        let c = SolverConfig {
            max_estimated_hours: Some(1e-4),
            ..SolverConfig::default()
        };
        let msg = check_solve_shape(&d, &c).unwrap_err().to_string();
        assert!(msg.contains("solver.epsilon"), "{msg}");
    }

    #[test]
    fn the_limit_must_be_a_positive_number() {
        for h in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let c = SolverConfig {
                max_estimated_hours: Some(h),
                ..SolverConfig::default()
            };
            let e = c.check().unwrap_err().to_string();
            assert!(e.contains("solver.max_estimated_hours"), "{h}: {e}");
        }
    }
}

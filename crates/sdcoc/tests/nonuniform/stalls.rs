//! The layered methods at `delta = 1` on graded grids: the regression test of the stalls a
//! random search found, and its control on the uniform twins.

use super::helpers::*;
use sdcoc::Termination;
use sdcoc::grid::{Axis, Grid, Interpolation};
use sdcoc::solver::{Config, Method, NoObserver, Start, ValueIteration, find_infinite_value};
use sdcoc::test_problems::Synthetic;

/// A delta = 1 case found by a random search over graded axes for Synthetic (`[2, 2, 2]` is
/// only its own grid's shape; the grids here are given): the problem, the axes and the
/// `epsilon` of the run.
struct StallCase {
    name: &'static str,
    problem: Synthetic,
    axes: [&'static [f64]; 3],
    epsilon: f64,
}

fn stall_cases() -> Vec<StallCase> {
    vec![
        // Gauss-Seidel and policy iteration both stall (default settings).
        StallCase {
            name: "A",
            problem: Synthetic::new([2, 2, 2], 2, 2, 1, 5802519240357966898).unwrap(),
            axes: [
                &[
                    0.15,
                    0.2185386490452304,
                    0.3404657527020881,
                    0.5195411475882634,
                    0.7892267437878749,
                    0.85,
                ],
                &[
                    1.8,
                    2.4029317284270073,
                    5.21013669984614,
                    7.08743164685037,
                    9.0,
                ],
                &[
                    0.0,
                    33.82806108167342,
                    206.27770758545938,
                    546.2819482864988,
                    850.0,
                ],
            ],
            epsilon: 1e-10,
        },
        // Policy iteration stalls with a wrong value; Gauss-Seidel converges.
        StallCase {
            name: "B",
            problem: Synthetic::new([2, 2, 2], 2, 2, 1, 1339699116124584209).unwrap(),
            axes: [
                &[0.15, 0.4679868621240332, 0.85],
                &[1.8, 6.056224721204196, 9.0],
                &[
                    0.0,
                    63.82062094251259,
                    188.61662791653416,
                    703.5371457807391,
                    850.0,
                ],
            ],
            epsilon: 1e-10,
        },
        // Policy iteration stalls at the right value (only its stopping rule fails).
        StallCase {
            name: "C",
            problem: Synthetic::new([2, 2, 2], 1, 1, 3, 5367306477597513879).unwrap(),
            axes: [
                &[0.15, 0.566363724484214, 0.85],
                &[1.8, 5.179858689559105, 9.0],
                &[0.0, 59.105289586579325, 850.0],
            ],
            epsilon: 1e-10,
        },
        // Policy iteration stalls at the right value with an epsilon 100 times below the
        // default (the uniform axis [0.15, 0.5, 0.85] shows it too).
        StallCase {
            name: "D",
            problem: Synthetic::new([2, 2, 2], 1, 1, 1, 0).unwrap(),
            axes: [
                &[0.15, 0.7318722290553425, 0.85],
                &[1.8, 9.0],
                &[0.0, 850.0],
            ],
            epsilon: 1e-12,
        },
    ]
}

/// The case's grid, or (`uniform`) the uniform grid of the same shape and box.
fn stall_grid(case: &StallCase, uniform: bool) -> Grid {
    Grid::new(
        case.axes
            .iter()
            .map(|a| {
                if uniform {
                    Axis::uniform(a[0], a[a.len() - 1], a.len()).unwrap()
                } else {
                    Axis::new(a.to_vec()).unwrap()
                }
            })
            .collect(),
    )
    .unwrap()
}

/// Gauss-Seidel and policy iteration, with the default cap of 100 000 passes, against plain
/// value iteration (certified bounds): `(method, termination, passes, max |V - V_vi|, max V,
/// bounds verified, last changes)` for each method that fails to converge, to agree within
/// 1e-7 or to certify its bounds.
fn layered_failures(case: &StallCase, g: &Grid) -> Vec<String> {
    let (p, c) = (&case.problem, case.problem.chain().unwrap());
    assert!(
        find_infinite_value(p, g, &c, Interpolation::Linear)
            .unwrap()
            .is_none()
    );
    let vi = solve(p, g, &c, cfg(Method::Fast, 1.0));
    assert!(vi.bounds.unwrap().verified);
    let scale = vmax(&vi.solution.value).max(1.0);
    let mut out = Vec::new();
    for method in [Method::GaussSeidel, Method::PolicyIteration] {
        let r = ValueIteration::new(
            Config {
                method,
                epsilon: case.epsilon,
                ..Config::default()
            }
            .check()
            .unwrap(),
        )
        .solve(p, g, &c, Start::Zero, &mut NoObserver)
        .unwrap();
        let s = &r.solution;
        let d = s
            .value
            .iter()
            .zip(&vi.solution.value)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        let verified = r.bounds.as_ref().is_some_and(|b| b.verified);
        if s.termination != Termination::Converged || d > 1e-7 * scale || !verified {
            out.push(format!(
                "case {} {method:?}: {:?} after {} passes, max |V - V_vi| = {d:.3e} (max V_vi \
                 {scale:.2}), bounds verified {verified}, last changes {:?}",
                case.name,
                s.termination,
                s.iterations,
                &s.residuals[s.residuals.len().saturating_sub(4)..]
            ));
        }
    }
    out
}

/// Regression test. At `delta = 1` on graded grids the layered methods used to stall: in an
/// early layer the change of a pass settled into a cycle above `epsilon` (Gauss-Seidel: the
/// same 1.6189e-10 on every pass from about pass 107, case A; policy iteration: a cycle of 4
/// passes), so they ran to the cap, `MaxIterations`, with the later layers never solved (in A
/// a value off by the whole value, 7885; in B policy iteration off by 3128). The cause: the
/// backup with the self-loop removed, `(r + delta (sum - s V)) / (1 - delta s)`, is right to
/// about one ulp of `V` amplified by `1 / (1 - delta s)`, and a state whose step moves it by a
/// small part of a large cell (`s` near 1) flips between two roundings (forward passes re-sum
/// the expectations, backward passes update them), by more than a small `epsilon`. The fix
/// (`GaussSeidelPlan::rounding_floor`): a layer that makes no new smallest change for 256
/// passes stops at `max(epsilon, its rounding floor)`. Each case must converge, agree with
/// value iteration and have verified bounds. Found by a 300-case random search (GS failed on
/// 6, PI on 9 graded grids; 0 stalls on their uniform twins).
#[test]
fn layered_methods_converge_at_delta_one_on_graded_grids() {
    let failures: Vec<String> = stall_cases()
        .iter()
        .flat_map(|case| layered_failures(case, &stall_grid(case, false)))
        .collect();
    assert!(failures.is_empty(), "{failures:#?}");
}

/// The control of the reproducer above: the same problems on uniform axes of the same shapes
/// and boxes, where Gauss-Seidel and policy iteration converge to value iteration's value (so
/// what the graded axes change is what makes them stall).
#[test]
fn layered_methods_converge_on_the_uniform_twins() {
    // Case D stalls on its uniform twin too, at its epsilon of 1e-12.
    for case in stall_cases().iter().filter(|c| c.epsilon >= 1e-10) {
        let failures = layered_failures(case, &stall_grid(case, true));
        assert!(failures.is_empty(), "{failures:#?}");
    }
}

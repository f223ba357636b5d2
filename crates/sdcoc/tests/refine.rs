//! Automatic grid refinement (`sdcoc::refine`) on problems with a closed-form value: a 1-D
//! boundary layer (convergence, grading, node count against uniform grids, error by round),
//! a 2-D problem where one axis needs no refinement, the stop reasons, and invariants of the
//! refined grid (property test); the residual indicator, the backup, the value transfer and
//! the settings' checks.

#![allow(clippy::unwrap_used)]

use proptest::prelude::*;
use sdcoc::grid::{Axis, Grid, Interpolation};
use sdcoc::problem::{Problem, Transition};
use sdcoc::refine::{
    Goal, Indicator, RefineConfig, RefineStop, Refinement, Split, backup_at, indicators, refine,
    transfer_value,
};
use sdcoc::solver::{Config, NoObserver, ValueIteration, reference};
use sdcoc::test_problems::{BoundaryLayer, RandomWalk, Synthetic};
use sdcoc::{Error, Solution, TransitionMatrix};

const DELTA: f64 = 0.99;
const DRAIN: f64 = 1e-4;

fn vi(delta: f64) -> ValueIteration {
    ValueIteration::new(
        Config {
            delta,
            ..Config::default()
        }
        .check()
        .unwrap(),
    )
}

/// The largest distance, over 20 000 points of `[0, 1]`, from the solution's interpolated
/// value to the exact staircase allowing one step's jump: to the interval
/// `[V(x), V(x + v)]` (which holds the continuous envelope; its width `delta^n(x)` is at
/// most 1).
fn staircase_error(bl: &BoundaryLayer, sol: &Solution, delta: f64) -> f64 {
    (0..20_000)
        .map(|i| {
            let x = (i as f64 + 0.37) / 20_000.0;
            let f = sol.interpolate(&[x], 0);
            let (lo, hi) = (bl.value(x, delta), bl.value(x + bl.drain(), delta));
            (lo - f).max(f - hi).max(0.0)
        })
        .fold(0.0, f64::max)
}

fn refine_layer(bl: &BoundaryLayer, cfg: &RefineConfig) -> Refinement {
    let grid = bl.grid(11).unwrap();
    refine(&vi(DELTA), bl, &grid, &bl.chain(), cfg, &mut NoObserver).unwrap()
}

fn layer_config() -> RefineConfig {
    RefineConfig {
        tolerance: 0.1,
        max_rounds: 20,
        ..RefineConfig::default()
    }
}

/// The graded split reaches the same accuracy as the midpoint split in fewer rounds, its
/// nodes crowded toward the bound at 0 (the steep end of the layer's cell).
#[test]
fn graded_split_needs_fewer_rounds() {
    let bl = BoundaryLayer::new(DRAIN).unwrap();
    let split_by = |split| {
        let r = refine_layer(
            &bl,
            &RefineConfig {
                split,
                ..layer_config()
            },
        );
        assert_eq!(r.stop, RefineStop::Tolerance, "{split:?}");
        let err = staircase_error(&bl, &r.report.solution, DELTA);
        assert!(err < 1.5, "{split:?} split error {err}");
        r
    };
    let mid = refine_layer(&bl, &layer_config());
    let graded = split_by(Split::Graded);
    assert!(
        graded.rounds.len() < mid.rounds.len(),
        "graded {} rounds, midpoint {}",
        graded.rounds.len(),
        mid.rounds.len()
    );
    let pts = graded.report.solution.grid.axes()[0].points();
    assert!(pts[1] - pts[0] <= 1e-3, "first cell {}", pts[1] - pts[0]);
    // Every initial node is kept.
    for k in 0..=10 {
        let x = k as f64 / 10.0;
        assert!(pts.iter().any(|p| (p - x).abs() < 1e-12), "{x} lost");
    }
    // Three nodes per cell (1/8, 1/4, 1/2 from the steep end): the same accuracy in no more
    // rounds than with two, the cell at the bound shrinking eightfold per round.
    let graded3 = split_by(Split::Graded3);
    assert!(
        graded3.rounds.len() <= graded.rounds.len(),
        "graded3 {} rounds, graded {}",
        graded3.rounds.len(),
        graded.rounds.len()
    );
    let p3 = graded3.report.solution.grid.axes()[0].points();
    assert!(p3[1] - p3[0] <= 1e-3, "first cell {}", p3[1] - p3[0]);
}

/// Goal-oriented weighting: runs from x0 = 0.005 (inside the layer) drain through the first
/// cells only, so the refinement stays there: it reaches the layer's accuracy at the start
/// while the plateau above 0.1 keeps its initial nodes, and bad goals are refused.
#[test]
fn goal_weighting_refines_where_the_runs_go() {
    let bl = BoundaryLayer::new(DRAIN).unwrap();
    let goal = Goal {
        starts: vec![vec![0.005]],
        initial: vec![1.0],
        runs: 4,
        max_steps: 100_000,
        seed: 1,
        floor: 0.0,
    };
    let cfg = RefineConfig {
        goal: Some(goal.clone()),
        split: Split::Graded,
        ..layer_config()
    };
    let r = refine_layer(&bl, &cfg);
    let sol = &r.report.solution;
    let pts = sol.grid.axes()[0].points();
    assert!(
        pts.iter().filter(|&&p| p > 0.1 + 1e-12).count() == 9,
        "{pts:?}"
    );
    let x0 = 0.005;
    let exact = bl.value(x0, DELTA);
    let f = sol.interpolate(&[x0], 0);
    assert!((f - exact).abs() < 2.0, "V({x0}) = {f}, exact {exact}");
    let bad = RefineConfig {
        goal: Some(Goal {
            starts: Vec::new(),
            ..goal.clone()
        }),
        ..layer_config()
    };
    assert!(bad.check().unwrap_err().to_string().contains("goal"));
    let bad = RefineConfig {
        goal: Some(Goal {
            floor: -1.0,
            ..goal
        }),
        ..layer_config()
    };
    assert!(bad.check().unwrap_err().to_string().contains("goal.floor"));
}

/// `V(x) = (1 - 0.99^(floor(x / 1e-4) + 1)) / 0.01` climbs from 1 at `x = 0` to 100 within
/// about 0.01. From 11 uniform nodes (error 68 steps) the refinement converges (11 rounds,
/// 48 nodes, error 1.24 steps against the staircase), graded toward 0 (smallest cells 1/1280
/// at the bound, the initial 0.1 on the plateau); a uniform grid of 801 nodes is still worse
/// (2.0 steps; 1601 nodes: 0.89) and one of 97 nodes (twice the refined count) far worse
/// (15.8 steps).
#[test]
fn boundary_layer_converges_graded_with_few_nodes() {
    let bl = BoundaryLayer::new(DRAIN).unwrap();
    let cfg = layer_config();
    let r = refine_layer(&bl, &cfg);
    assert_eq!(r.stop, RefineStop::Tolerance);
    let last = r.rounds.last().unwrap();
    assert!(last.max_indicator[0] < cfg.tolerance);
    assert_eq!(last.inserted, vec![0]);
    let pts = r.report.solution.grid.axes()[0].points().to_vec();
    let n = pts.len();
    assert_eq!(n, last.n_nodes);
    let err = staircase_error(&bl, &r.report.solution, DELTA);
    assert!(err < 1.5, "refined error {err}");
    // Graded: the smallest cell is at the bound, cell widths grow away from it (up to
    // rounding), and the plateau keeps the initial cells.
    let widths: Vec<f64> = pts.windows(2).map(|w| w[1] - w[0]).collect();
    let smallest = widths.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(widths[0] <= smallest * (1.0 + 1e-9));
    assert!(smallest < 1e-3, "smallest cell {smallest}");
    assert!(widths.windows(2).all(|w| w[1] >= w[0] * (1.0 - 1e-9)));
    assert!(*widths.last().unwrap() > 0.099);
    // Far fewer nodes than a uniform grid of the same accuracy.
    for (nodes, min_error) in [(2 * n + 1, 10.0), (801, err)] {
        let uniform = vi(DELTA)
            .run(&bl, &bl.grid(nodes).unwrap(), &bl.chain(), &mut NoObserver)
            .unwrap();
        let e = staircase_error(&bl, &uniform, DELTA);
        assert!(e > min_error, "uniform {nodes} nodes: error {e}");
    }
    assert!(n * 16 < 801, "{n} nodes");
}

/// The error falls from round to round (each prefix of the refinement is the refinement
/// with a smaller round cap: the loop is deterministic): 68, 53, 35, 19, 10, 5.2, 2.9, 2.2,
/// 1.7, 1.5, 1.3, 1.2 steps.
#[test]
fn boundary_layer_error_decreases_by_round() {
    let bl = BoundaryLayer::new(DRAIN).unwrap();
    let full = refine_layer(&bl, &layer_config());
    let rounds = full.rounds.len() - 1;
    let initial = vi(DELTA)
        .run(&bl, &bl.grid(11).unwrap(), &bl.chain(), &mut NoObserver)
        .unwrap();
    let mut errors = vec![staircase_error(&bl, &initial, DELTA)];
    for cap in 1..=rounds {
        let cfg = RefineConfig {
            max_rounds: cap,
            ..layer_config()
        };
        let r = refine_layer(&bl, &cfg);
        for (k, (a, b)) in r.rounds.iter().zip(&full.rounds).enumerate() {
            assert_eq!((&a.shape, &a.max_indicator), (&b.shape, &b.max_indicator));
            if k < cap {
                assert_eq!(a.inserted, b.inserted);
            }
        }
        assert_eq!(r.report.solution.grid.n_nodes(), full.rounds[cap].n_nodes);
        errors.push(staircase_error(&bl, &r.report.solution, DELTA));
    }
    assert!(errors[0] > 50.0, "{errors:?}");
    assert!(
        errors.windows(2).all(|w| w[1] < w[0]),
        "errors by round: {errors:?}"
    );
    assert!(*errors.last().unwrap() < errors[0] / 40.0);
}

/// `x = (s, y)`: `s` drains by `v` per step as in [`BoundaryLayer`], `y` never moves and
/// scales the reward, `r = 1 + y`; admissible for `s >= 0`. So
/// `V(s, y) = (1 + y) V_layer(s)`: the layer needs refinement along `s`, while the value is
/// affine along `y` and needs none.
struct ScaledLayer(BoundaryLayer);

impl Problem for ScaledLayer {
    fn dim(&self) -> usize {
        2
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn neutral_control(&self) -> usize {
        0
    }
    fn n_disturbances(&self) -> usize {
        1
    }
    fn step(&self, x: &[f64], _u: usize, _w: usize, next: &mut [f64]) -> Transition {
        next[0] = x[0] - self.0.drain();
        next[1] = x[1];
        Transition::Next
    }
    fn admissible(&self, x: &[f64], _w: usize) -> bool {
        x[0] >= 0.0
    }
    fn reward(&self, x: &[f64], _u: usize, _w: usize) -> f64 {
        1.0 + x[1]
    }
}

fn scaled_grid(y: Vec<f64>) -> Grid {
    Grid::new(vec![
        Axis::uniform(0.0, 1.0, 11).unwrap(),
        Axis::new(y).unwrap(),
    ])
    .unwrap()
}

#[test]
fn only_the_axis_that_needs_it_is_refined() {
    let p = ScaledLayer(BoundaryLayer::new(DRAIN).unwrap());
    let grid = scaled_grid(vec![0.0, 0.3, 0.5, 1.0]);
    let chain = TransitionMatrix::identity(1).unwrap();
    let r = refine(
        &vi(DELTA),
        &p,
        &grid,
        &chain,
        &layer_config(),
        &mut NoObserver,
    )
    .unwrap();
    assert_eq!(r.stop, RefineStop::Tolerance);
    let shape = r.report.solution.grid.shape();
    assert_eq!(shape[1], 4, "the y axis got nodes: {shape:?}");
    assert!(shape[0] > 30);
    assert!(r.rounds.iter().all(|x| x.inserted[1] == 0));
    assert!(r.rounds.iter().all(|x| x.max_indicator[1] < 1e-9));
    // The value is (1 + y) times the layer's: within 1.5 (1 + y) steps of the staircase
    // (the reward doubles at y = 1, so does the surplus: the s axis is finer than in 1-D).
    let bl = BoundaryLayer::new(DRAIN).unwrap();
    for y in [0.0, 0.4, 1.0] {
        for i in 0..5000 {
            let s = (i as f64 + 0.37) / 5000.0;
            let f = r.report.solution.interpolate(&[s, y], 0) / (1.0 + y);
            let (lo, hi) = (bl.value(s, DELTA), bl.value(s + DRAIN, DELTA));
            assert!(f > lo - 1.5 && f < hi + 1.5, "V({s}, {y}) / (1 + y) = {f}");
        }
    }
    // An axis that may not be refined does not keep the loop going.
    let cfg = RefineConfig {
        refine_axes: vec![false, true],
        ..layer_config()
    };
    let r = refine(&vi(DELTA), &p, &grid, &chain, &cfg, &mut NoObserver).unwrap();
    assert_eq!(r.stop, RefineStop::Tolerance);
    assert_eq!(r.rounds.len(), 1);
    assert!(r.rounds[0].max_indicator[0] > 1.0);
}

#[test]
fn stop_reasons() {
    let bl = BoundaryLayer::new(DRAIN).unwrap();
    let run = |cfg: RefineConfig| refine_layer(&bl, &cfg);
    let r = run(RefineConfig {
        max_rounds: 2,
        ..layer_config()
    });
    assert_eq!(r.stop, RefineStop::MaxRounds);
    assert_eq!(r.rounds.len(), 3);
    let r = run(RefineConfig {
        max_nodes: 16,
        ..layer_config()
    });
    assert_eq!(r.stop, RefineStop::NodeBudget);
    assert!(r.report.solution.grid.n_nodes() <= 16);
    let r = run(RefineConfig {
        min_width: vec![0.004],
        ..layer_config()
    });
    assert_eq!(r.stop, RefineStop::MinWidth);
    let p = r.report.solution.grid.axes()[0].points().to_vec();
    assert!(p.windows(2).all(|w| w[1] - w[0] >= 0.004));
    // Bad settings are refused with the field named, before any solve.
    let bad = RefineConfig {
        min_width: vec![0.1, 0.1],
        ..layer_config()
    };
    let grid = bl.grid(11).unwrap();
    let e = refine(&vi(DELTA), &bl, &grid, &bl.chain(), &bad, &mut NoObserver).unwrap_err();
    assert!(e.to_string().contains("min_width"), "{e}");
    let bad = RefineConfig {
        max_rounds: 0,
        ..layer_config()
    };
    let e = refine(&vi(DELTA), &bl, &grid, &bl.chain(), &bad, &mut NoObserver).unwrap_err();
    assert!(e.to_string().contains("max_rounds"), "{e}");
}

/// The residual indicator also grades the grid toward the bound (in units of the value times
/// `1 - delta`: a residual `r` bounds the error by `r / (1 - delta)`).
#[test]
fn residual_indicator_refines_the_layer() {
    let bl = BoundaryLayer::new(DRAIN).unwrap();
    let cfg = RefineConfig {
        tolerance: 0.02,
        indicator: Indicator::Residual,
        ..layer_config()
    };
    let r = refine_layer(&bl, &cfg);
    assert_eq!(r.stop, RefineStop::Tolerance);
    let p = r.report.solution.grid.axes()[0].points();
    assert!(p[1] - p[0] < 1e-3);
    let err = staircase_error(&bl, &r.report.solution, DELTA);
    assert!(err < 2.0, "error {err} with {} nodes", p.len());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Whatever the initial grid and settings: the refined grid holds every initial node, its
    /// axes stay strictly increasing, it has at most `max_nodes` nodes, and the rounds'
    /// shapes add up.
    #[test]
    fn refined_grid_contains_initial_and_respects_budget(
        inner in proptest::collection::vec(0.01f64..0.99, 1..6),
        y in proptest::collection::vec(0.0f64..1.0, 0..3),
        max_nodes in 12usize..120,
        max_rounds in 1usize..5,
        fraction in 0.1f64..=1.0,
        residual in any::<bool>(),
    ) {
        let mut s = inner;
        s.extend([0.0, 1.0]);
        s.sort_by(f64::total_cmp);
        s.dedup_by(|a, b| *a - *b < 1e-3);
        let mut y = y;
        y.extend([0.0, 1.0]);
        y.sort_by(f64::total_cmp);
        y.dedup_by(|a, b| *a - *b < 1e-3);
        let grid = Grid::from_points(vec![s, y]).unwrap();
        let p = ScaledLayer(BoundaryLayer::new(1e-3).unwrap());
        let cfg = RefineConfig {
            tolerance: 0.05,
            max_nodes: max_nodes.max(grid.n_nodes()),
            max_rounds,
            fraction,
            indicator: if residual { Indicator::Residual } else { Indicator::Surplus },
            ..RefineConfig::default()
        };
        let chain = TransitionMatrix::identity(1).unwrap();
        let r = refine(&vi(0.9), &p, &grid, &chain, &cfg, &mut NoObserver).unwrap();
        let fine = &r.report.solution.grid;
        prop_assert!(fine.n_nodes() <= cfg.max_nodes);
        prop_assert!(r.rounds.len() <= max_rounds + 1);
        for (a, b) in grid.axes().iter().zip(fine.axes()) {
            prop_assert!(a.points().iter().all(|x| b.points().contains(x)));
            prop_assert!(b.points().windows(2).all(|w| w[0] < w[1]));
        }
        for w in r.rounds.windows(2) {
            let next: Vec<usize> = w[0].shape.iter().zip(&w[0].inserted).map(|(n, i)| n + i).collect();
            prop_assert_eq!(&next, &w[1].shape);
        }
        let last = r.rounds.last().unwrap();
        prop_assert_eq!(&last.shape, &fine.shape());
        prop_assert!(last.inserted.iter().all(|&i| i == 0));
        if r.stop == RefineStop::Tolerance {
            prop_assert!(last.max_indicator.iter().all(|&m| m < cfg.tolerance));
        }
    }
}

#[test]
fn residual_vanishes_where_successors_interpolate_exactly() {
    // On the random walk the successors of a midpoint k + 1/2 are midpoints, where linear
    // interpolation averages the node equations exactly, except next to the exits: there the
    // midpoint's successor 1/2 (or N - 1/2) is inadmissible while the nodes' are not.
    let rw = RandomWalk::new(10).unwrap();
    let (grid, chain) = (rw.grid(), rw.chain());
    let sol = vi(0.95).run(&rw, &grid, &chain, &mut NoObserver).unwrap();
    let lin = Interpolation::Linear;
    let residual = Indicator::Residual;
    let ind = indicators(&rw, &grid, &chain, &sol.value, lin, 0.95, residual).unwrap();
    let r = &ind[0];
    assert_eq!(r.len(), 10);
    assert_eq!((r[0], r[9]), (0.0, 0.0)); // midpoints 0.5 and 9.5 are not admissible
    assert!(r[2..8].iter().all(|&e| e < 1e-9), "{r:?}");
    assert!(r[1] > 1.0 && r[8] > 1.0, "{r:?}");
}

#[test]
fn backup_at_nodes_is_the_reference_operator() {
    let p = Synthetic::new([3, 4, 5], 3, 2, 3, 7).unwrap();
    let (grid, chain) = (p.grid().unwrap(), p.chain().unwrap());
    let n = grid.n_nodes() * p.n_disturbances();
    let v: Vec<f64> = (0..n)
        .map(|k| (k as f64 * 0.37).sin().abs() * 10.0)
        .collect();
    for kind in [Interpolation::Linear, Interpolation::Cubic] {
        let mut tv = vec![0.0; n];
        reference::bellman(&p, &grid, &chain, kind, 0.9, &v, &mut tv).unwrap();
        for w in 0..p.n_disturbances() {
            for k in 0..grid.n_nodes() {
                let b = backup_at(&p, &grid, &chain, &v, kind, 0.9, &grid.node(k), w);
                assert_eq!(b, tv[w * grid.n_nodes() + k]);
            }
        }
    }
    let lin = Interpolation::Linear;
    let x = [0.5, 3.0, 1.0];
    assert!(backup_at(&p, &grid, &chain, &v, lin, 0.9, &[0.5], 0).is_nan());
    assert!(backup_at(&p, &grid, &chain, &v[1..], lin, 0.9, &x, 0).is_nan());
    assert!(backup_at(&p, &grid, &chain, &v, lin, 0.9, &x, 99).is_nan());
    let e = indicators(&p, &grid, &chain, &v[1..], lin, 0.9, Indicator::Surplus);
    assert!(matches!(e, Err(Error::Mismatch(_))));
    let e = indicators(&p, &grid, &chain, &v, lin, 1.5, Indicator::Residual);
    assert!(matches!(e, Err(Error::InvalidParameter { ref name, .. }) if name == "delta"));
}

#[test]
fn transfer_is_identity_on_the_same_grid_and_exact_for_affine() {
    let from = Grid::from_points(vec![
        vec![0.0, 0.5, 0.75, 1.0, 2.0, 4.0],
        vec![-1.0, 0.0, 0.25, 1.0],
    ])
    .unwrap();
    let to = Grid::from_points(vec![
        vec![0.0, 0.1, 0.5, 0.6, 0.75, 3.0, 4.0],
        vec![-1.0, -0.5, 0.0, 0.25, 0.8, 1.0],
    ])
    .unwrap();
    let f = |x: &[f64], w: usize| 1.0 + w as f64 - 2.0 * x[0] + 0.3 * x[1];
    let value: Vec<f64> = (0..2)
        .flat_map(|w| (0..from.n_nodes()).map(move |k| (w, k)))
        .map(|(w, k)| f(&from.node(k), w))
        .collect();
    let lin = Interpolation::Linear;
    assert_eq!(transfer_value(&from, &value, &from, 2, lin).unwrap(), value);
    for kind in [Interpolation::Linear, Interpolation::Cubic] {
        let out = transfer_value(&from, &value, &to, 2, kind).unwrap();
        for w in 0..2 {
            for k in 0..to.n_nodes() {
                let want = f(&to.node(k), w);
                assert!((out[w * to.n_nodes() + k] - want).abs() < 1e-12);
            }
        }
    }
    let e = transfer_value(&from, &value[1..], &to, 2, lin).unwrap_err();
    assert!(matches!(e, Error::Mismatch(_)), "{e}");
    assert!(
        e.to_string()
            .contains("47 entries, expected 2 disturbances x 24 nodes"),
        "{e}"
    );
    let line = Grid::from_points(vec![vec![0.0, 1.0]]).unwrap();
    let e = transfer_value(&from, &value, &line, 2, lin).unwrap_err();
    assert!(matches!(e, Error::Mismatch(_)), "{e}");
}

#[test]
fn bad_settings_are_refused_with_the_field_named() {
    type Edit = fn(&mut RefineConfig);
    let edits: [(&str, Edit); 7] = [
        ("tolerance", |c| c.tolerance = 0.0),
        ("tolerance", |c| c.tolerance = f64::NAN),
        ("max_nodes", |c| c.max_nodes = 1),
        ("max_rounds", |c| c.max_rounds = 0),
        ("min_width", |c| c.min_width = vec![1.0, -1.0]),
        ("fraction", |c| c.fraction = 1.5),
        ("refine_axes", |c| c.refine_axes = vec![false]),
    ];
    for (field, edit) in edits {
        let mut cfg = RefineConfig::default();
        edit(&mut cfg);
        match cfg.check() {
            Err(Error::InvalidParameter { name, .. }) => assert_eq!(name, field),
            other => panic!("{field}: {other:?}"),
        }
    }
    assert!(RefineConfig::default().check().is_ok());
    let c: RefineConfig = serde_json::from_str(r#"{"indicator": "residual"}"#).unwrap();
    assert_eq!((c.indicator, c.max_rounds), (Indicator::Residual, 8));
    assert!(serde_json::from_str::<RefineConfig>(r#"{"tolerence": 1}"#).is_err());
}

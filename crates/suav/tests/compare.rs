//! The comparison of strategies: the clairvoyant bound is at least the exit time of every
//! strategy and of arbitrary control sequences on every sequence; the SDCOC rows are the runs
//! of `experiment::closed_loop` with the same seed; the table's shares add up.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use proptest::prelude::*;
use sdcoc::ValueIteration;
use sdcoc::montecarlo::run_sequence;
use suav::clairvoyant::ClairvoyantBound;
use suav::compare::{Contender, Driver, Scenario, compare};
use suav::experiment::{Setup, closed_loop};
use suav::hybrid::{HybridModel, Operating};
use suav::params::SuavParams;
use suav::problem::SuavProblem;
use suav::strategies::Baseline;

/// The default mission on a coarse grid (that of `suav reproduce --quick`), 12 runs.
fn small_config() -> suav::Config {
    let mut cfg = suav::Config::paper();
    cfg.grid.soc.points = Some(7);
    cfg.grid.fuel_g.points = Some(8);
    cfg.grid.p_fc.points = Some(21);
    cfg.simulation.runs = 12;
    cfg.solver.delta = 1.0;
    cfg
}

#[test]
fn bound_dominates_every_strategy_and_sdcoc_rows_are_the_closed_loop_runs() {
    let cfg = small_config();
    let setup = Setup::build(&cfg).unwrap();
    let vi = ValueIteration::new(cfg.solver.to_sdcoc().check().unwrap());
    let sol = vi
        .run(
            &setup.problem,
            &setup.grid,
            &setup.transitions,
            &mut |_: &sdcoc::solver::IterationRecord| {},
        )
        .unwrap();
    let policy = sdcoc::policy::Policy::from_solution(&setup.problem, &sol).unwrap();
    let mean_pm = setup.mission.summary().mean_motor_power_w;
    let mut contenders = vec![Contender {
        name: "sdcoc_delta_1".into(),
        driver: Driver::Policy(policy),
    }];
    for b in Baseline::all(mean_pm, &cfg.compare.thermostat, &cfg.compare.soc_tracking) {
        contenders.push(Contender {
            name: b.name().into(),
            driver: Driver::Baseline(b),
        });
    }
    let scenarios: Vec<Scenario> = [("I", 0.8), ("II+", 0.21), ("III", 0.6), ("II", 0.2)]
        .iter()
        .map(|&(n, s)| Scenario {
            name: n.into(),
            x0: [s, 6.0, 0.0],
        })
        .collect();
    let init = setup.initial_distribution();
    let result = compare(
        &setup.problem,
        &setup.transitions,
        &init,
        &contenders,
        &scenarios,
        &cfg.simulation,
        Some(suav::compare::GridDp {
            grid: &setup.grid,
            runs: 2,
        }),
    )
    .unwrap();
    assert_eq!(result.len(), 4);
    for (sc, spec) in result.iter().zip(&scenarios) {
        assert_eq!(sc.runs.len(), 12);
        for run in &sc.runs {
            assert_eq!(run.exit_s.len(), 5);
            for (name, &e) in &run.exit_s {
                assert!(
                    e <= run.clairvoyant_s,
                    "scenario {}, stream {}: {name} flew {e} s, bound {} s",
                    sc.name,
                    run.stream,
                    run.clairvoyant_s
                );
            }
        }
        let wins: f64 = sc.strategies.iter().map(|s| s.win_share).sum();
        assert!((wins - 1.0).abs() < 1e-9, "{wins}");
        for s in &sc.strategies {
            assert!(s.mean_gap_to_clairvoyant_s >= 0.0 && s.chatter_per_h >= 0.0);
            assert!(s.ci95_s[0] <= s.mean_exit_s && s.mean_exit_s <= s.ci95_s[1]);
        }
        // The SDCOC row is the closed-loop study of the same seed, run for run.
        let cl = closed_loop(&setup.problem, &sol, spec.x0, &init, &cfg.simulation, false).unwrap();
        let got: Vec<f64> = sc.runs.iter().map(|r| r.exit_s["sdcoc_delta_1"]).collect();
        assert_eq!(got, cl.exit_s, "scenario {}", sc.name);
    }
    // The grid estimate is there for the first two runs only, and summarized.
    for sc in &result {
        let n = sc
            .runs
            .iter()
            .filter(|r| r.clairvoyant_grid_dp_s.is_some())
            .count();
        assert_eq!(n, 2);
        assert!(sc.runs[0].clairvoyant_grid_dp_s.is_some());
        assert_eq!(sc.grid_dp.as_ref().unwrap().runs, 2);
        // The flown clairvoyant control is a flight on the model: the sound bound holds it.
        for r in sc.runs.iter().filter(|r| r.clairvoyant_flown_s.is_some()) {
            let flown = r.clairvoyant_flown_s.unwrap();
            assert!(
                flown <= r.clairvoyant_s,
                "{flown} above the bound {}",
                r.clairvoyant_s
            );
        }
        let g = sc.grid_dp.as_ref().unwrap();
        assert!(g.clairvoyant_lower_mean_s <= g.bound_mean_s);
        assert_eq!(g.strategy_mean_s.len(), sc.strategies.len());
        assert!(
            g.strategy_mean_s
                .iter()
                .all(|&m| m <= g.clairvoyant_lower_mean_s)
        );
    }
    // Scenario II as printed: everyone leaves G in the first second, and so does the bound.
    let ii = &result[3];
    assert!(ii.runs.iter().all(|r| r.clairvoyant_s == 1.0));
    // The bound is not vacuous: within 15% of the best strategy on scenario I.
    let i = &result[0];
    let best = i
        .strategies
        .iter()
        .map(|s| s.mean_exit_s)
        .fold(0.0, f64::max);
    assert!(
        i.mean_clairvoyant_s < 1.15 * best,
        "{} vs {best}",
        i.mean_clairvoyant_s
    );
}

fn operating_points() -> Vec<Operating> {
    [
        (60.0, 0.0),
        (120.0, 0.0),
        (250.0, 8.0),
        (380.0, 19.0),
        (20.0, -12.0),
        (150.0, 4.0),
    ]
    .iter()
    .map(|&(p, g)| Operating {
        p_m_w: p,
        gamma_deg: g,
    })
    .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// No control sequence, however chosen, outlives the bound: random controls (with a
    /// bias toward raising or lowering the load) and the baselines, on random sequences from
    /// random admissible starts.
    #[test]
    fn no_control_sequence_beats_the_bound(
        seq in prop::collection::vec(0usize..6, 1..6000),
        controls in prop::collection::vec(0usize..3, 64),
        soc in 0.2f64..0.8,
        fuel in 2.0f64..9.0,
        p_steps in 0usize..8,
        bias in 0usize..3,
    ) {
        let model = HybridModel::new(SuavParams::default()).unwrap();
        let ops = operating_points();
        let problem = SuavProblem::new(model.clone(), ops.clone());
        let bound = ClairvoyantBound::new(&model, &ops).unwrap();
        let x0 = [soc, fuel, p_steps as f64 * model.fc_step_w(0.0)];
        let b = bound
            .exit_bound_steps(&SuavProblem::state(&x0), &seq, seq.len())
            .unwrap();
        // Random controls: the pattern repeated, every third step replaced by `bias`.
        let random = |_: &[f64], _: usize, t: usize| {
            if t.is_multiple_of(3) { bias } else { controls[t % controls.len()] }
        };
        let (o, _) = run_sequence(&problem, random, &seq, &x0, seq.len(), false);
        prop_assert!(o.exit_time <= b, "random controls flew {} > bound {}", o.exit_time, b);
        let ceiling = suav::strategies::ceiling_w(&model, &ops);
        let cfg = suav::Config::default();
        for base in Baseline::all(120.0, &cfg.compare.thermostat, &cfg.compare.soc_tracking) {
            let ctl = base.controller(&model, &ops, ceiling);
            let (o, _) = run_sequence(&problem, ctl, &seq, &x0, seq.len(), false);
            prop_assert!(o.exit_time <= b, "{} flew {} > bound {}", base.name(), o.exit_time, b);
        }
    }
}

/// The same seed gives the same comparison on one thread and on several.
#[test]
fn comparison_does_not_depend_on_the_number_of_threads() {
    let mut cfg = small_config();
    cfg.simulation.runs = 4;
    let setup = Setup::build(&cfg).unwrap();
    let mean_pm = setup.mission.summary().mean_motor_power_w;
    let contenders: Vec<Contender> =
        Baseline::all(mean_pm, &cfg.compare.thermostat, &cfg.compare.soc_tracking)
            .into_iter()
            .map(|b| Contender {
                name: b.name().into(),
                driver: Driver::Baseline(b),
            })
            .collect();
    let scenarios = [Scenario {
        name: "III".into(),
        x0: [0.6, 6.0, 0.0],
    }];
    let init = setup.initial_distribution();
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                compare(
                    &setup.problem,
                    &setup.transitions,
                    &init,
                    &contenders,
                    &scenarios,
                    &cfg.simulation,
                    None,
                )
                .unwrap()
            })
    };
    assert_eq!(run(1), run(3));
}

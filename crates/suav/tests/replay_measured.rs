//! A replay's lookahead steps with the measured operating point (`experiment::replay`,
//! `experiment::measured_lookahead`; docs/robustness.md, "The lookahead with the measured
//! operating point").
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::path::PathBuf;
use suav::config::Config;
use suav::experiment::{self, Setup};

fn small_nine_cycles() -> Config {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../configs/small.toml");
    let mut cfg = Config::from_file(&path).unwrap();
    cfg.mission.repetitions = 9;
    cfg.solver.delta = 1.0;
    cfg
}

/// The setup of `cfg` and its solve.
fn solved(cfg: &Config) -> (Setup, sdcoc::Solution) {
    let setup = Setup::build(cfg).unwrap();
    let report = sdcoc::solver::Executor::new(&setup.instance().unwrap(), cfg.solver.to_sdcoc())
        .run()
        .unwrap();
    (setup, report.solution)
}

/// The small grid's policy, replayed from SOC 0.8 on the mission from the start of each of
/// its 9 cycles. With the lookahead stepped by the chain cell's representative, 5 of the 9
/// flights left G by `fc_power_negative` (a ramp-down from a few watts that the
/// representative's smaller `Delta P_FC` kept above zero) after 567 to 1 584 s; stepped by
/// the measured sample, none does, and every flight lasts until the hydrogen runs out.
#[test]
fn replays_do_not_ramp_the_fuel_cell_below_zero() {
    let cfg = small_nine_cycles();
    let (setup, solution) = solved(&cfg);
    let ops = setup.mission_samples();
    let block = (ops.len() - 1) / 9;
    let x0 = [0.8, cfg.simulation.m_fr0_g, cfg.simulation.p_fc0_w];
    for b in 0..9 {
        let (head, tail) = ops.split_at(b * block);
        let from_b = [tail, head].concat();
        let r = experiment::replay_mission(
            &setup.problem,
            &solution,
            &setup.chain,
            &setup.cells,
            x0,
            &from_b,
            cfg.simulation.max_steps,
        )
        .unwrap();
        assert_eq!(
            r.exit_cause[0], "fuel_low",
            "from cycle {b}: {:.0} s",
            r.mean_exit_s
        );
        assert!(
            r.mean_exit_s > 3000.0,
            "from cycle {b}: {:.0} s",
            r.mean_exit_s
        );
    }
}

//! Replays a solution folder's policy on its own mission from the start of each repetition
//! (cycle) of the mission: the sequence from that cycle's first sample on, wrapped around to
//! the mission's start and repeated to `simulation.max_steps`, one deterministic flight each
//! (`suav::experiment::replay`). Prints each flight's length, how it ended and the final
//! state. Used in docs/robustness.md, "The lookahead with the measured operating point":
//!
//! `cargo run --release -p suav --example replay_blocks -- SOLUTION_DIR SOC0`

use std::error::Error;

fn main() -> Result<(), Box<dyn Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (Some(dir), Some(soc)) = (args.get(1), args.get(2)) else {
        return Err("usage: replay_blocks SOLUTION_DIR SOC0".into());
    };
    let soc: f64 = soc.parse().map_err(|e| format!("SOC0 {soc:?}: {e}"))?;
    let l = suav::solution_dir::load(std::path::Path::new(dir))?;
    let setup = suav::experiment::Setup::build(&l.cfg)?;
    let ops = setup.mission_samples();
    let reps = l.cfg.mission.repetitions.max(1);
    let block = ops.len().saturating_sub(1) / reps;
    println!("{} samples, {reps} cycles of {block} samples", ops.len());
    let x0 = [soc, l.cfg.simulation.m_fr0_g, l.cfg.simulation.p_fc0_w];
    for b in 0..reps {
        let (head, tail) = ops.split_at(b * block);
        let from_b = [tail, head].concat();
        let r = suav::experiment::replay_mission(
            &l.problem,
            &l.solution,
            &l.chain,
            &l.cells,
            x0,
            &from_b,
            l.cfg.simulation.max_steps,
        )?;
        let end = r
            .first_run
            .last()
            .map(|e| {
                format!(
                    "SOC {:.3}, M_FR {:.3} g, P_FC {:.0} W",
                    e.soc, e.m_fr_g, e.p_fc_w
                )
            })
            .unwrap_or_default();
        println!(
            "from cycle {b}: {:.0} s, {}, at the end {end}",
            r.mean_exit_s, r.exit_cause[0]
        );
    }
    Ok(())
}

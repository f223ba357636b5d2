//! `suav policy`: one decision of a solution's policy (the cell of a measured motor power and
//! climb angle, the Q-values of the lookahead, the control), to check a controller by hand.

use crate::folder::load_solution_dir;
use anyhow::{Result, bail};
use clap::Args;
use std::io::Write;
use suav::hybrid::Operating;

/// Arguments of `suav policy`.
#[derive(Debug, Args)]
#[command(mut_arg("json", |a| a.help("Print one JSON object instead of text")))]
pub struct PolicyArgs {
    /// `--solution`.
    #[command(flatten)]
    pub solution: crate::args::SolutionArg,
    /// State of charge SOC [-].
    #[arg(long, allow_negative_numbers = true)]
    pub soc: f64,
    /// Hydrogen remaining M_FR [g].
    #[arg(long, allow_negative_numbers = true)]
    pub mfr: f64,
    /// Fuel cell power P_FC [W].
    #[arg(long, allow_negative_numbers = true)]
    pub pfc: f64,
    /// Measured motor power P_M [W].
    #[arg(long, allow_negative_numbers = true)]
    pub pm: f64,
    /// Measured climb angle [deg].
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub climb_deg: f64,
    /// `--json` (instead of text).
    #[command(flatten)]
    pub json: crate::args::JsonArg,
}

/// Runs `suav policy`.
pub fn run(a: PolicyArgs) -> Result<()> {
    for (name, v) in [
        ("--soc", a.soc),
        ("--mfr", a.mfr),
        ("--pfc", a.pfc),
        ("--pm", a.pm),
        ("--climb-deg", a.climb_deg),
    ] {
        if !v.is_finite() {
            bail!("{name} {v}: expected a finite number");
        }
    }
    let l = load_solution_dir(&a.solution.solution)?;
    let d = suav::export::decision::decide(
        &l.problem,
        &l.solution,
        &l.chain,
        &l.cells,
        [a.soc, a.mfr, a.pfc],
        Operating {
            p_m_w: a.pm,
            gamma_deg: a.climb_deg,
        },
    )?;
    let mut out = std::io::stdout().lock();
    if a.json.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&d)?)?;
        return Ok(());
    }
    writeln!(
        out,
        "state SOC {}, M_FR {} g, P_FC {} W; measured P_M {} W, climb {} deg",
        d.x[0], d.x[1], d.x[2], d.measured.p_m_w, d.measured.gamma_deg
    )?;
    writeln!(
        out,
        "  chain cell {}{} -> disturbance state {} (P_M {:.2} W, climb {:.3} deg)",
        d.cell,
        if d.w_cell != d.cell {
            format!(" (no sample: nearest occupied cell {})", d.w_cell)
        } else {
            String::new()
        },
        d.w,
        d.representative.p_m_w,
        d.representative.gamma_deg
    )?;
    if !d.admissible {
        writeln!(
            out,
            "  the state is outside the admissible set G of this cell: the policy has no control \
             there (the Q-values below are the lookahead's all the same)"
        )?;
    }
    for (u, q) in d.controls.iter().zip(&d.q) {
        writeln!(out, "  Q(u = {u:+}) = {q:.6}")?;
    }
    writeln!(out, "  control u = {:+}", d.control)?;
    Ok(())
}

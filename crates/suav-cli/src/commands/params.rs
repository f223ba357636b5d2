//! `suav params`: the derived figures of a parameter set, or the polarization curve.

use crate::io::load_config;
use anyhow::Result;
use clap::Args;
use std::io::Write;
use suav::components::fuel_cell;
use suav::derived::DerivedFigures;

/// Arguments of `suav params`.
#[derive(Debug, Args)]
#[command(mut_arg("config", |a| a.help("Configuration file (default: the paper's parameters)")))]
pub struct ParamsArgs {
    /// `--config`.
    #[command(flatten)]
    config: crate::args::ConfigArg,
    /// `--json`.
    #[command(flatten)]
    json: crate::args::JsonArg,
    /// Print the polarization curve as CSV instead.
    #[arg(long)]
    polarization: bool,
}

/// Runs `suav params`.
pub fn run(args: ParamsArgs) -> Result<()> {
    let cfg = load_config(args.config.path())?;
    let p = &cfg.params;
    let mut out = std::io::stdout().lock();
    if args.polarization {
        let mut w = csv::Writer::from_writer(out);
        for row in fuel_cell::polarization_curve(&p.fuel_cell, 1.0, 101) {
            w.serialize(row)?;
        }
        w.flush()?;
        return Ok(());
    }
    let d = DerivedFigures::of(p);
    if args.json.json {
        writeln!(out, "{}", serde_json::to_string_pretty(&d)?)?;
        return Ok(());
    }
    writeln!(out, "Derived figures (Section 3.1)")?;
    writeln!(
        out,
        "  U_rev (reversible cell potential)     {:10.4} V",
        d.u_rev_v
    )?;
    writeln!(
        out,
        "  U_OC (linearized intercept, used)     {:10.4} V",
        d.u_oc_v
    )?;
    writeln!(
        out,
        "  U_OC fitted to eq. (13), 0.1-0.6 A/cm2 {:9.4} V",
        d.u_oc_fit_v
    )?;
    for (g, w) in &d.fc_max_power_w {
        writeln!(
            out,
            "  P_FC,max at |gamma| = {g:>2} deg          {w:10.2} W"
        )?;
    }
    writeln!(
        out,
        "  battery max power (theoretical)       {:10.1} W",
        d.battery_max_power_w
    )?;
    writeln!(
        out,
        "  battery power at I_B,max (paper)      {:10.1} W",
        d.battery_current_limited_power_w
    )?;
    writeln!(
        out,
        "  battery energy, SOC_min..SOC_max      {:10.2} Wh",
        d.battery_usable_energy_wh
    )?;
    writeln!(
        out,
        "  hydrogen energy, M_FR,min..M_FR,max   {:10.2} Wh (stack output at {:.3} V/cell, {} W load)",
        d.hydrogen_usable_energy_wh, d.hydrogen_energy_cell_voltage_v, d.hydrogen_energy_load_w
    )?;
    writeln!(
        out,
        "    of which delivered to the load      {:10.2} Wh",
        d.hydrogen_usable_load_energy_wh
    )?;
    Ok(())
}

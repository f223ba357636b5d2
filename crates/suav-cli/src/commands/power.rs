//! `suav power`: the motor power of one flight condition (eqs. 4-9).

use crate::io::load_config;
use anyhow::{Context, Result};
use clap::Args;
use std::io::Write;
use suav::components::powertrain::{FlightCondition, motor_operating_point};

/// Arguments of `suav power`.
#[derive(Debug, Args)]
#[command(mut_arg("config", |a| a.help("Configuration file (default: the paper's parameters)")))]
pub struct PowerArgs {
    /// Airspeed v [m/s] (a negative one is read as a number, and refused by the model).
    #[arg(long, allow_negative_numbers = true)]
    speed_mps: f64,
    /// Climb angle gamma [deg].
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    climb_deg: f64,
    /// Acceleration dv/dt [m/s^2].
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    accel_mps2: f64,
    /// Climb-angle rate dgamma/dt [deg/s].
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    climb_rate_degps: f64,
    /// Altitude above sea level [m] (ISA air density).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    altitude_m: f64,
    /// `--config`.
    #[command(flatten)]
    config: crate::args::ConfigArg,
    /// `--json`.
    #[command(flatten)]
    json: crate::args::JsonArg,
}

/// Runs `suav power`.
pub fn run(a: PowerArgs) -> Result<()> {
    let cfg = load_config(a.config.path())?;
    let c = FlightCondition {
        speed_mps: a.speed_mps,
        accel_mps2: a.accel_mps2,
        gamma_deg: a.climb_deg,
        gamma_rate_degps: a.climb_rate_degps,
        altitude_m: a.altitude_m,
    };
    let pt = motor_operating_point(&cfg.params, &c).with_context(|| {
        format!(
            "the flight condition (speed {} m/s, climb {} deg, acceleration {} m/s^2, climb \
                 rate {} deg/s, altitude {} m) cannot be flown",
            c.speed_mps, c.gamma_deg, c.accel_mps2, c.gamma_rate_degps, c.altitude_m
        )
    })?;
    let mut out = std::io::stdout().lock();
    if a.json.json {
        let mut v = serde_json::to_value(pt)?;
        v["condition"] = serde_json::to_value(c)?;
        writeln!(out, "{}", serde_json::to_string_pretty(&v)?)?;
        return Ok(());
    }
    writeln!(
        out,
        "v = {} m/s, gamma = {} deg, dv/dt = {} m/s^2, dgamma/dt = {} deg/s, h = {} m",
        c.speed_mps, c.gamma_deg, c.accel_mps2, c.gamma_rate_degps, c.altitude_m
    )?;
    writeln!(
        out,
        "  air density             {:10.4} kg/m^3",
        pt.rho_kgpm3
    )?;
    writeln!(out, "  thrust T (4)            {:10.4} N", pt.thrust_n)?;
    writeln!(
        out,
        "  flight power T v (5)    {:10.3} W",
        pt.flight_power_w
    )?;
    writeln!(
        out,
        "  propeller power (6-7)   {:10.3} W",
        pt.propeller_power_w
    )?;
    writeln!(
        out,
        "  propeller efficiency    {:10.4}",
        pt.propeller_efficiency
    )?;
    writeln!(out, "  shaft speed N           {:10.1} RPM", pt.rpm)?;
    writeln!(
        out,
        "  motor current I_M       {:10.3} A",
        pt.motor_current_a
    )?;
    writeln!(
        out,
        "  motor voltage U_M       {:10.3} V",
        pt.motor_voltage_v
    )?;
    writeln!(
        out,
        "  motor efficiency        {:10.4}",
        pt.motor_efficiency
    )?;
    writeln!(out, "  motor power P_M         {:10.3} W", pt.motor_power_w)?;
    Ok(())
}

//! A mission from a flight log (PX4 ULog, [`super::ulog`]): the forward-flight part of the
//! log, its speed, climb angle and altitude through the component models to the motor power
//! (paper Sections 2.1-2.3, as for the built-in mission), and the model against the log's
//! measured electrical power.
//!
//! What is assumed, in order:
//! - the forward flight is the log's longest segment, or each of its segments
//!   ([`LogSegments`]), by the rule of [`super::ulog::forward_flight_segments`] with the
//!   mission's stall floor ([`super::MissionConfig::stall_floor_mps`]) and segments of at least
//!   [`MIN_SEGMENT_S`];
//! - the logged speed is the airspeed; where the log has no airspeed sensor it is the ground
//!   speed (no wind), and a note says so;
//! - speed and climb angle are smoothed by the mission's centred moving average
//!   ([`super::MissionConfig::speed_smoothing_window_s`]: sensor noise would otherwise count as
//!   transitions of the chain), then `dv/dt` and `dgamma/dt` by central differences;
//! - the altitude is the log's (above sea level from the global position, otherwise above the
//!   local origin: only the air density depends on it);
//! - the motor power is the model's ([`crate::components::powertrain::motor_operating_point`]),
//!   not the measured battery power, so that the chain describes the aircraft of the
//!   parameters; [`power_check`] sets the two side by side so a user sees whether the
//!   parameters fit their aircraft (the measured power also feeds the avionics and the ESC
//!   losses, so it is expected somewhat above the motor's).

use super::ulog::{FlightLog, read_ulog_with_step};
use super::{Mission, MissionConfig, Segment, SequenceEnd, derivative, distance_flown};
use crate::params::SuavParams;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The shortest forward-flight segment a log contributes \[s\].
pub const MIN_SEGMENT_S: f64 = 30.0;

/// Which forward-flight segments of a log make the mission.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LogSegments {
    /// The longest one (default).
    #[default]
    Longest,
    /// Every one, each a mission of its own in the pooled chain.
    All,
}

/// The forward-flight segments of the log at `path` that the mission uses, resampled to the
/// mission's time step.
pub fn log_segments(
    path: &Path,
    cfg: &MissionConfig,
    which: LogSegments,
) -> Result<Vec<FlightLog>> {
    let log = read_ulog_with_step(path, cfg.time_step_s)?;
    Ok(match which {
        LogSegments::Longest => vec![log.longest_segment(cfg.stall_floor_mps, MIN_SEGMENT_S)?],
        LogSegments::All => log.segments(cfg.stall_floor_mps, MIN_SEGMENT_S)?,
    })
}

impl Mission {
    /// The mission of one forward-flight segment (see the module docs). The log's step must
    /// be the mission's time step.
    pub fn from_flight_log(
        params: &SuavParams,
        cfg: &MissionConfig,
        log: &FlightLog,
    ) -> Result<Self> {
        cfg.check()?;
        let dt = cfg.time_step_s;
        if (log.step_s - dt).abs() > 1e-9 * dt || log.len() < 2 {
            return Err(Error::InvalidParameter {
                name: "flight log".into(),
                value: format!("{} points every {} s", log.len(), log.step_s),
                expected: format!("at least 2 points every mission.time_step_s = {dt} s"),
            });
        }
        let half = ((cfg.speed_smoothing_window_s / dt) / 2.0).round() as usize;
        let speed_mps = super::profile::centred_mean(&log.speed_mps, half);
        let gamma_deg = super::profile::centred_mean(&log.gamma_deg, half);
        let accel_mps2 = derivative(&speed_mps, dt);
        let gamma_rate_degps = derivative(&gamma_deg, dt);
        let n = log.len();
        let [rho_kgpm3, thrust_n, motor_power_w] = super::powertrain_series(
            params,
            &log.t_s,
            [
                &speed_mps,
                &accel_mps2,
                &gamma_deg,
                &gamma_rate_degps,
                &log.altitude_m,
            ],
        )?;
        let t_s: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        let ground = if log.speed_is_ground_speed {
            ", ground speed taken for airspeed"
        } else {
            ""
        };
        Ok(Self {
            distance_m: distance_flown(&speed_mps, dt),
            vehicle_speed_mps: log.speed_mps.clone(),
            altitude_m: log.altitude_m.clone(),
            t_s,
            speed_mps,
            accel_mps2,
            gamma_deg,
            gamma_rate_degps,
            rho_kgpm3,
            thrust_n,
            motor_power_w,
            gamma_zero: false,
            time_step_s: dt,
            profile_length_m: 0.0,
            speed_source: log.source.clone(),
            elevation_source: log.source.clone(),
            segments: vec![Segment {
                start: 0,
                len: n,
                source: format!(
                    "px4_ulog: {} ({:.0} s of forward flight from log time {:.0} s{ground})",
                    log.source.display(),
                    log.duration_s(),
                    log.log_start_s
                ),
                end: SequenceEnd::Stop,
            }],
        })
    }
}

/// The modelled motor power beside the log's measured electrical power `V * I`, over one
/// forward-flight segment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PowerCheck {
    /// The segment's source line.
    pub source: String,
    /// Time \[s\].
    pub t_s: Vec<f64>,
    /// Modelled motor power `P_M` \[W\].
    pub modelled_w: Vec<f64>,
    /// Measured battery power `V I` \[W\].
    pub measured_w: Vec<f64>,
    /// Mean of the modelled power \[W\].
    pub mean_modelled_w: f64,
    /// Mean of the measured power \[W\].
    pub mean_measured_w: f64,
    /// Mean of `modelled - measured` \[W\].
    pub bias_w: f64,
    /// Root mean square of `modelled - measured` \[W\].
    pub rmse_w: f64,
    /// Pearson correlation of the two (NaN when either is constant).
    pub correlation: f64,
}

/// The model against the log for a mission built from `log` ([`Mission::from_flight_log`]);
/// `None` when the log has no battery voltage and current.
pub fn power_check(mission: &Mission, log: &FlightLog) -> Option<PowerCheck> {
    let measured = log.electrical_power_w()?;
    let n = measured.len().min(mission.len());
    if n == 0 {
        return None;
    }
    let (m, p) = (&mission.motor_power_w[..n], &measured[..n]);
    let mean = |x: &[f64]| x.iter().sum::<f64>() / x.len() as f64;
    let (mm, mp) = (mean(m), mean(p));
    let diff: Vec<f64> = m.iter().zip(p).map(|(a, b)| a - b).collect();
    let rmse = (diff.iter().map(|d| d * d).sum::<f64>() / n as f64).sqrt();
    let cov: f64 = m.iter().zip(p).map(|(a, b)| (a - mm) * (b - mp)).sum();
    let (vm, vp): (f64, f64) = (
        m.iter().map(|a| (a - mm).powi(2)).sum(),
        p.iter().map(|b| (b - mp).powi(2)).sum(),
    );
    Some(PowerCheck {
        source: mission.sources().join("; "),
        t_s: mission.t_s[..n].to_vec(),
        modelled_w: m.to_vec(),
        measured_w: p.to_vec(),
        mean_modelled_w: mm,
        mean_measured_w: mp,
        bias_w: mean(&diff),
        rmse_w: rmse,
        correlation: cov / (vm * vp).sqrt(),
    })
}

/// The power checks of every segment the mission of the log at `path` uses (empty when the
/// log has no battery data).
pub fn log_power_checks(
    params: &SuavParams,
    cfg: &MissionConfig,
    path: &Path,
    which: LogSegments,
) -> Result<Vec<PowerCheck>> {
    let mut out = Vec::new();
    for log in log_segments(path, cfg, which)? {
        let m = Mission::from_flight_log(params, cfg, &log)?;
        out.extend(power_check(&m, &log));
    }
    Ok(out)
}

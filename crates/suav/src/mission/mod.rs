//! The Section 5.1 mission: the sUAV follows a ground vehicle driving a speed trace (the EPA
//! Highway cycle, nine times), its climb angle follows the terrain, and the Markov chain of the
//! operating variables (motor power, climb angle) is counted from the resulting histories
//! (paper Section 3.3, eqs. 34-35; Section 5.1).
//!
//! The steps, in order ([`Mission::build`]):
//! 1. the speed trace is repeated [`MissionConfig::repetitions`] times and resampled every
//!    [`MissionConfig::time_step_s`];
//! 2. vehicle speed to airspeed (the paper only says the speed "is modified to remain above the
//!    stall speed while avoiding extreme acceleration values"; the steps and numbers are the
//!    project's choice): scale, raise to the stall floor, centred moving average, then a forward
//!    rate limiter at the acceleration limit;
//! 3. distance flown: trapezoidal integral of the airspeed (horizontal and along-path distance
//!    are not told apart: project's choice, `cos 14 deg = 0.97`);
//! 4. terrain at the distance flown: the profile resampled, smoothed by a moving average, flown
//!    back and forth if the mission is longer than it; the climb angle is the angle of the
//!    smoothed profile and the altitude is the terrain plus a constant height above ground;
//! 5. `dv/dt` and `dgamma/dt` by central finite differences (one-sided at the ends);
//! 6. air density (ISA) and the motor power from the component models (Sections 2.1-2.3).
//!
//! ```
//! use suav::mission::{Mission, MissionConfig};
//! let params = suav::params::SuavParams::default();
//! let cfg = MissionConfig::default();
//! let mission = Mission::build_default(&params, &cfg)?; // HWFET x 9 over the Appalachians
//! assert_eq!(mission.summary().duration_s, 6885.0);
//! let chain = mission.chain(&cfg.chain)?; // 20 power x 9 climb-angle cells, eq. (35)
//! assert_eq!(chain.cells().len(), 180);
//! # Ok::<(), suav::Error>(())
//! ```

mod config;
pub mod flight;
mod gpxfile;
mod profile;
mod record;
mod sniff;
mod source;
mod table;
mod trace;
pub mod ulog;

pub use config::{ChainConfig, MissionConfig};
pub use profile::{
    APPALACHIAN_CSV, EARTH_RADIUS_M, ElevationProfile, FOLD_TOLERANCE, SmoothedProfile, haversine_m,
};
pub use record::{
    ChainGenerator, MISSION_CSV_COLUMNS, THIN_CELL_SAMPLES, THIN_ROW_TRANSITIONS,
    thin_chain_warnings, unflyable_warning,
};
pub use sdcoc::markov::SequenceEnd;
pub use source::{OperatingTrace, SourceSpec, read_gpx_track, read_gpx_track_from};
pub use table::MAX_DATA_FILE_BYTES;
pub(crate) use table::{Stop, read_limited_text};
pub use trace::{HWFET_CSV, MPS_PER_MPH, SpeedTrace};

use crate::components::atmosphere::air_density_kgpm3;
use crate::components::powertrain::{FlightCondition, motor_operating_point};
use crate::params::SuavParams;
use crate::{Error, Result};
use profile::centred_mean;
use sdcoc::markov::{Binning, EstimatedChain};
use std::path::PathBuf;

/// Name of the motor-power axis of the chain (and column of the mission table).
pub const POWER_AXIS: &str = "motor_power_w";
/// Name of the climb-angle axis of the chain.
pub const GAMMA_AXIS: &str = "gamma_deg";

/// A built mission: one value per sample in each vector, at a constant time step.
#[derive(Debug, Clone, PartialEq)]
pub struct Mission {
    /// Time \[s\], from 0.
    pub t_s: Vec<f64>,
    /// Speed of the ground vehicle (the repeated trace, resampled) \[m/s\].
    pub vehicle_speed_mps: Vec<f64>,
    /// Airspeed of the sUAV `v` \[m/s\].
    pub speed_mps: Vec<f64>,
    /// `dv/dt` \[m/s^2\].
    pub accel_mps2: Vec<f64>,
    /// Distance flown \[m\].
    pub distance_m: Vec<f64>,
    /// Climb angle `gamma` \[deg\].
    pub gamma_deg: Vec<f64>,
    /// `dgamma/dt` \[deg/s\].
    pub gamma_rate_degps: Vec<f64>,
    /// Altitude above sea level \[m\].
    pub altitude_m: Vec<f64>,
    /// Air density (ISA) \[kg/m^3\].
    pub rho_kgpm3: Vec<f64>,
    /// Thrust required, eq. (4) \[N\].
    pub thrust_n: Vec<f64>,
    /// Motor power `P_M` \[W\].
    pub motor_power_w: Vec<f64>,
    /// Level-flight variant (gamma = 0, constant altitude).
    pub gamma_zero: bool,
    /// Time step \[s\].
    pub time_step_s: f64,
    /// Length of the (resampled) elevation profile \[m\].
    pub profile_length_m: f64,
    /// The speed trace's source.
    pub speed_source: PathBuf,
    /// The elevation profile's source.
    pub elevation_source: PathBuf,
    /// The missions pooled in this one, in order (one for a single source): each one's
    /// samples, source and [`SequenceEnd`]; the chain counts transitions within each only.
    pub segments: Vec<Segment>,
}

/// One mission of a pooled [`Mission`]: samples `start..start + len`.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Segment {
    /// First sample.
    pub start: usize,
    /// Number of samples.
    pub len: usize,
    /// What it was built from ([`SourceSpec::describe`]).
    pub source: String,
    /// What follows its last sample.
    pub end: SequenceEnd,
}

/// Figures of a built mission (what `suav mission` prints).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MissionSummary {
    /// Number of samples.
    pub n_samples: usize,
    /// Duration \[s\].
    pub duration_s: f64,
    /// Distance flown \[m\].
    pub distance_m: f64,
    /// Mean airspeed \[m/s\].
    pub mean_speed_mps: f64,
    /// Lowest and highest airspeed \[m/s\].
    pub speed_range_mps: (f64, f64),
    /// Mean motor power \[W\].
    pub mean_motor_power_w: f64,
    /// Lowest motor power \[W\].
    pub min_motor_power_w: f64,
    /// Highest motor power \[W\].
    pub max_motor_power_w: f64,
    /// Lowest and highest climb angle \[deg\].
    pub gamma_range_deg: (f64, f64),
    /// Lowest and highest altitude \[m\].
    pub altitude_range_m: (f64, f64),
    /// Length of the elevation profile \[m\].
    pub profile_length_m: f64,
    /// Passes over the profile: 1 if the mission fits in it, more if it was flown back and
    /// forth.
    pub profile_passes: usize,
    /// Whether the profile was flown back and forth.
    pub back_and_forth: bool,
    /// Level-flight variant.
    pub gamma_zero: bool,
}

fn range(x: &[f64]) -> (f64, f64) {
    x.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        })
}

/// Central differences of `y` at step `dt`, one-sided at the ends.
fn derivative(y: &[f64], dt: f64) -> Vec<f64> {
    let n = y.len();
    if n < 2 {
        return vec![0.0; n];
    }
    (0..n)
        .map(|k| {
            if k == 0 {
                (y[1] - y[0]) / dt
            } else if k == n - 1 {
                (y[n - 1] - y[n - 2]) / dt
            } else {
                (y[k + 1] - y[k - 1]) / (2.0 * dt)
            }
        })
        .collect()
}

/// Distance flown \[m\] at each sample: the trapezoidal integral of `speed` at step `dt` (NaN
/// from the first unknown speed on).
pub(crate) fn distance_flown(speed: &[f64], dt: f64) -> Vec<f64> {
    let mut s = 0.0;
    (0..speed.len())
        .map(|k| {
            if k > 0 {
                s += 0.5 * (speed[k - 1] + speed[k]) * dt;
            }
            s
        })
        .collect()
}

/// Air density, thrust and motor power of each sample through the component models
/// (Sections 2.1-2.3), from `[speed, accel, gamma, gamma_rate, altitude]`; a sample the
/// powertrain cannot fly is [`Error::MissionLimit`], naming it and its time.
pub(crate) fn powertrain_series(
    params: &SuavParams,
    t_s: &[f64],
    [speed, accel, gamma, gamma_rate, altitude]: [&[f64]; 5],
) -> Result<[Vec<f64>; 3]> {
    let n = t_s.len();
    let mut out = [
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    ];
    for k in 0..n {
        let c = FlightCondition {
            speed_mps: speed[k],
            accel_mps2: accel[k],
            gamma_deg: gamma[k],
            gamma_rate_degps: gamma_rate[k],
            altitude_m: altitude[k],
        };
        let pt = motor_operating_point(params, &c).map_err(|limit| Error::MissionLimit {
            sample: k,
            t_s: t_s[k],
            limit,
        })?;
        out[0].push(pt.rho_kgpm3);
        out[1].push(pt.thrust_n);
        out[2].push(pt.motor_power_w);
    }
    Ok(out)
}

/// An axis's cells: explicit edges, else `bins` equal bins over the envelope, else over the
/// data's range.
fn binning(edges: &Option<Vec<f64>>, envelope: Option<[f64; 2]>, bins: usize) -> Binning {
    match (edges, envelope) {
        (Some(e), _) => Binning::Edges(e.clone()),
        (None, Some([lo, hi])) => Binning::Edges(
            (0..=bins)
                .map(|k| lo + (hi - lo) * k as f64 / bins as f64)
                .collect(),
        ),
        (None, None) => Binning::Count(bins),
    }
}

/// The airspeed from the vehicle speed (step 2 of the module docs).
fn airspeed(cfg: &MissionConfig, vehicle: &[f64]) -> Vec<f64> {
    let dt = cfg.time_step_s;
    let floor = cfg.stall_floor_mps;
    let floored: Vec<f64> = vehicle
        .iter()
        .map(|v| (v * cfg.speed_scale).max(floor))
        .collect();
    let half = ((cfg.speed_smoothing_window_s / dt) / 2.0).round() as usize;
    let smooth = centred_mean(&floored, half);
    let dv = cfg.accel_limit_mps2 * dt;
    let mut out = Vec::with_capacity(smooth.len());
    for (k, &target) in smooth.iter().enumerate() {
        let v = if k == 0 {
            target
        } else {
            let prev: f64 = out[k - 1];
            target.clamp(prev - dv, prev + dv)
        };
        out.push(v.max(floor));
    }
    out
}

impl Mission {
    /// Builds the mission of `cfg` from a speed trace and an elevation profile (see the module
    /// docs for the steps). `cfg` is checked first.
    ///
    /// # Errors
    /// An invalid `cfg` ([`Error::InvalidParameter`]); a sample whose demand the powertrain
    /// cannot meet ([`Error::MissionLimit`], naming the sample and its time).
    pub fn build(
        params: &SuavParams,
        cfg: &MissionConfig,
        trace: &SpeedTrace,
        profile: &ElevationProfile,
    ) -> Result<Self> {
        cfg.check()?;
        let dt = cfg.time_step_s;
        cfg.check_size(
            &format!(
                "the speed trace of {} ({} x {:.3e} s at {dt} s)",
                trace.source().display(),
                cfg.repetitions,
                trace.duration_s()
            ),
            trace.duration_s() * cfg.repetitions as f64 / dt,
        )?;
        cfg.check_size(
            &format!(
                "the elevation profile of {} ({:.3e} m at {} m)",
                profile.source().display(),
                profile.length_m(),
                cfg.terrain_resample_step_m
            ),
            profile.length_m() / cfg.terrain_resample_step_m,
        )?;
        let rep = trace.repeat(cfg.repetitions);
        let t_start = rep.time_s()[0];
        let n = (rep.duration_s() / dt + 1e-9).floor() as usize + 1;
        let t_s: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        let vehicle_speed_mps: Vec<f64> = t_s.iter().map(|&t| rep.speed_at(t_start + t)).collect();
        let speed_mps = airspeed(cfg, &vehicle_speed_mps);
        let accel_mps2 = derivative(&speed_mps, dt);
        let distance_m = distance_flown(&speed_mps, dt);
        let terrain = profile.smoothed(cfg.terrain_resample_step_m, cfg.terrain_smoothing_window_m);
        let (gamma_deg, altitude_m) = if cfg.gamma_zero {
            let h0 = terrain.elevation_at(0.0) + cfg.height_above_ground_m;
            (vec![0.0; n], vec![h0; n])
        } else {
            (
                distance_m
                    .iter()
                    .map(|&s| terrain.gamma_deg_at(s))
                    .collect(),
                distance_m
                    .iter()
                    .map(|&s| terrain.elevation_at(s) + cfg.height_above_ground_m)
                    .collect(),
            )
        };
        let gamma_rate_degps = derivative(&gamma_deg, dt);
        let [rho_kgpm3, thrust_n, motor_power_w] = powertrain_series(
            params,
            &t_s,
            [
                &speed_mps,
                &accel_mps2,
                &gamma_deg,
                &gamma_rate_degps,
                &altitude_m,
            ],
        )?;
        Ok(Self {
            t_s,
            vehicle_speed_mps,
            speed_mps,
            accel_mps2,
            distance_m,
            gamma_deg,
            gamma_rate_degps,
            altitude_m,
            rho_kgpm3,
            thrust_n,
            motor_power_w,
            gamma_zero: cfg.gamma_zero,
            time_step_s: dt,
            profile_length_m: terrain.length_m(),
            speed_source: trace.source().to_path_buf(),
            elevation_source: profile.source().to_path_buf(),
            segments: vec![Segment {
                start: 0,
                len: n,
                source: format!(
                    "speed {}, elevation {}",
                    trace.source().display(),
                    profile.source().display()
                ),
                end: SequenceEnd::Stop,
            }],
        })
    }

    /// The mission of `cfg`'s sources ([`MissionConfig::sources`]; none: the built-in one),
    /// pooled in order when there are several.
    pub fn from_config(params: &SuavParams, cfg: &MissionConfig) -> Result<Self> {
        cfg.check()?;
        if cfg.sources.is_empty() {
            return Self::from_source(params, cfg, &SourceSpec::default());
        }
        let parts = cfg
            .sources
            .iter()
            .map(|s| Self::from_source(params, cfg, s))
            .collect::<Result<Vec<_>>>()?;
        Self::pooled(parts)
    }

    /// The mission of one source (see [`SourceSpec`]).
    pub fn from_source(
        params: &SuavParams,
        cfg: &MissionConfig,
        spec: &SourceSpec,
    ) -> Result<Self> {
        let mut m = match spec {
            SourceSpec::Builtin { .. } => Self::build_default(params, cfg)?,
            SourceSpec::SpeedElevation {
                speed, elevation, ..
            } => {
                let trace = match speed {
                    Some(p) => SpeedTrace::from_csv_path(p)?,
                    None => SpeedTrace::hwfet()?,
                };
                let profile = match elevation {
                    Some(p) => ElevationProfile::from_path(p)?,
                    None => ElevationProfile::appalachian()?,
                };
                Self::build(params, cfg, &trace, &profile)?
            }
            SourceSpec::GpxTrack { path, .. } => {
                let (trace, profile) = read_gpx_track(path)?;
                let once = MissionConfig {
                    repetitions: 1,
                    ..cfg.clone()
                };
                Self::build(params, &once, &trace, &profile)?
            }
            SourceSpec::PowerTrace { path, .. } => {
                Self::from_operating_trace(cfg, &OperatingTrace::from_csv_path(path)?)?
            }
            SourceSpec::Px4Ulog { path, segments, .. } => {
                let parts = flight::log_segments(path, cfg, *segments)?
                    .iter()
                    .map(|log| Self::from_flight_log(params, cfg, log))
                    .collect::<Result<Vec<_>>>()?;
                let mut m = Self::pooled(parts)?;
                for seg in &mut m.segments {
                    seg.end = spec.end();
                }
                return Ok(m);
            }
        };
        for seg in &mut m.segments {
            seg.source = spec.describe();
            seg.end = spec.end();
        }
        Ok(m)
    }

    /// A mission from measured operating variables, resampled linearly every
    /// [`MissionConfig::time_step_s`] over the trace's duration. The quantities a trace does
    /// not give (thrust, acceleration, density; speed and altitude unless given) are `NaN`.
    pub fn from_operating_trace(cfg: &MissionConfig, trace: &OperatingTrace) -> Result<Self> {
        cfg.check()?;
        let dt = cfg.time_step_s;
        cfg.check_size(
            &format!("the power trace of {}", trace.source.display()),
            trace.duration_s() / dt,
        )?;
        let n = (trace.duration_s() / dt + 1e-9).floor() as usize + 1;
        let t_s: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        let t0 = trace.time_s[0];
        let at = |y: &[f64]| -> Vec<f64> { t_s.iter().map(|&t| trace.at(y, t0 + t)).collect() };
        let nan = vec![f64::NAN; n];
        let speed_mps = trace.speed_mps.as_deref().map_or(nan.clone(), at);
        let altitude_m = trace.altitude_m.as_deref().map_or(nan.clone(), at);
        let gamma_deg = at(&trace.gamma_deg);
        let distance_m = distance_flown(&speed_mps, dt);
        Ok(Self {
            gamma_rate_degps: derivative(&gamma_deg, dt),
            accel_mps2: if trace.speed_mps.is_some() {
                derivative(&speed_mps, dt)
            } else {
                nan.clone()
            },
            vehicle_speed_mps: nan.clone(),
            rho_kgpm3: altitude_m.iter().map(|&h| air_density_kgpm3(h)).collect(),
            thrust_n: nan,
            motor_power_w: at(&trace.motor_power_w),
            t_s,
            speed_mps,
            distance_m,
            gamma_deg,
            altitude_m,
            gamma_zero: false,
            time_step_s: dt,
            profile_length_m: 0.0,
            speed_source: trace.source.clone(),
            elevation_source: trace.source.clone(),
            segments: vec![Segment {
                start: 0,
                len: n,
                source: format!("power_trace: {}", trace.source.display()),
                end: SequenceEnd::Stop,
            }],
        })
    }

    /// Several missions pooled into one, in order: samples concatenated (times continued one
    /// step after the previous mission's last), segments kept. The missions must share the
    /// time step and the level-flight flag.
    pub fn pooled(parts: Vec<Mission>) -> Result<Self> {
        let mut it = parts.into_iter();
        let Some(mut out) = it.next() else {
            return Err(Error::InvalidParameter {
                name: "mission.sources".into(),
                value: "[]".into(),
                expected: "at least one source".into(),
            });
        };
        for m in it {
            if m.time_step_s != out.time_step_s || m.gamma_zero != out.gamma_zero {
                return Err(Error::InvalidParameter {
                    name: "mission.sources".into(),
                    value: m.speed_source.display().to_string(),
                    expected: "missions with the same time step and level-flight setting".into(),
                });
            }
            let offset = out.len();
            let t_next = out.t_s.last().copied().unwrap_or(0.0) + out.time_step_s;
            let d_next = out.distance_m.last().copied().unwrap_or(0.0);
            out.t_s.extend(m.t_s.iter().map(|t| t + t_next));
            out.distance_m
                .extend(m.distance_m.iter().map(|d| d + d_next));
            for (a, b) in [
                (&mut out.vehicle_speed_mps, &m.vehicle_speed_mps),
                (&mut out.speed_mps, &m.speed_mps),
                (&mut out.accel_mps2, &m.accel_mps2),
                (&mut out.gamma_deg, &m.gamma_deg),
                (&mut out.gamma_rate_degps, &m.gamma_rate_degps),
                (&mut out.altitude_m, &m.altitude_m),
                (&mut out.rho_kgpm3, &m.rho_kgpm3),
                (&mut out.thrust_n, &m.thrust_n),
                (&mut out.motor_power_w, &m.motor_power_w),
            ] {
                a.extend_from_slice(b);
            }
            out.profile_length_m = out.profile_length_m.max(m.profile_length_m);
            out.segments.extend(m.segments.into_iter().map(|s| Segment {
                start: s.start + offset,
                ..s
            }));
        }
        if out.segments.len() > 1 {
            let several = PathBuf::from(format!("{} missions pooled", out.segments.len()));
            out.speed_source = several.clone();
            out.elevation_source = several;
        }
        Ok(out)
    }

    /// What the missions were built from, one line each ([`Segment::source`]).
    pub fn sources(&self) -> Vec<String> {
        self.segments.iter().map(|s| s.source.clone()).collect()
    }

    /// The default mission: the embedded HWFET trace and terrain profile.
    pub fn build_default(params: &SuavParams, cfg: &MissionConfig) -> Result<Self> {
        Self::build(
            params,
            cfg,
            &SpeedTrace::hwfet()?,
            &ElevationProfile::appalachian()?,
        )
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Whether the mission has no samples (never, for a built mission).
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The mission's figures.
    pub fn summary(&self) -> MissionSummary {
        let n = self.len();
        let duration_s = self.t_s.last().copied().unwrap_or(0.0);
        let distance_m = self.distance_m.last().copied().unwrap_or(0.0);
        let (pmin, pmax) = range(&self.motor_power_w);
        let passes = if self.gamma_zero || self.profile_length_m <= 0.0 {
            1
        } else {
            (distance_m / self.profile_length_m - profile::FOLD_TOLERANCE)
                .ceil()
                .max(1.0) as usize
        };
        MissionSummary {
            n_samples: n,
            duration_s,
            distance_m,
            mean_speed_mps: if duration_s > 0.0 {
                distance_m / duration_s
            } else {
                0.0
            },
            speed_range_mps: range(&self.speed_mps),
            mean_motor_power_w: self.motor_power_w.iter().sum::<f64>() / n.max(1) as f64,
            min_motor_power_w: pmin,
            max_motor_power_w: pmax,
            gamma_range_deg: range(&self.gamma_deg),
            altitude_range_m: range(&self.altitude_m),
            profile_length_m: self.profile_length_m,
            profile_passes: passes,
            back_and_forth: passes > 1,
            gamma_zero: self.gamma_zero,
        }
    }

    /// The chain of the operating variables counted from consecutive samples (eq. 35): axes
    /// [`POWER_AXIS`] and [`GAMMA_AXIS`], or only [`POWER_AXIS`] in the level-flight variant.
    ///
    /// Each of the [`Mission::segments`] is counted on its own, followed by what its
    /// [`SequenceEnd`] says: no transition across the joint of two pooled missions.
    pub fn chain(&self, cfg: &ChainConfig) -> Result<EstimatedChain> {
        let samples: Vec<Vec<f64>> = if self.gamma_zero {
            self.motor_power_w.iter().map(|&p| vec![p]).collect()
        } else {
            self.motor_power_w
                .iter()
                .zip(&self.gamma_deg)
                .map(|(&p, &g)| vec![p, g])
                .collect()
        };
        let whole = [Segment {
            start: 0,
            len: samples.len(),
            source: String::new(),
            end: SequenceEnd::Stop,
        }];
        let segments = if self.segments.is_empty() {
            &whole[..]
        } else {
            &self.segments[..]
        };
        let mut sequences = Vec::with_capacity(segments.len());
        for s in segments {
            let slice =
                samples
                    .get(s.start..s.start + s.len)
                    .ok_or_else(|| Error::InvalidParameter {
                        name: "mission.segments".into(),
                        value: format!("{}..{}", s.start, s.start + s.len),
                        expected: format!("within the {} samples", samples.len()),
                    })?;
            sequences.push((slice, s.end));
        }
        let axes = self.chain_axes(cfg);
        Ok(EstimatedChain::from_sequences_with(
            &axes, &sequences, &cfg.prior,
        )?)
    }

    /// The chain's axes and their cells as `cfg` sets them ([`POWER_AXIS`], and
    /// [`GAMMA_AXIS`] unless the mission is level): explicit edges, else equal bins over the
    /// envelope, else over the range of the data counted.
    pub fn chain_axes(&self, cfg: &ChainConfig) -> Vec<(&'static str, Binning)> {
        let power = binning(&cfg.power_edges_w, cfg.power_envelope_w, cfg.power_bins);
        if self.gamma_zero {
            return vec![(POWER_AXIS, power)];
        }
        let gamma = binning(&cfg.gamma_edges_deg, cfg.gamma_envelope_deg, cfg.gamma_bins);
        vec![(POWER_AXIS, power), (GAMMA_AXIS, gamma)]
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn airspeed_respects_floor_and_rate() {
        let cfg = MissionConfig::default();
        let v: Vec<f64> = (0..200)
            .map(|k| if (50..120).contains(&k) { 30.0 } else { 0.0 })
            .collect();
        let a = airspeed(&cfg, &v);
        assert!(a.iter().all(|&x| x >= cfg.stall_floor_mps));
        for w in a.windows(2) {
            assert!((w[1] - w[0]).abs() <= cfg.accel_limit_mps2 * cfg.time_step_s + 1e-12);
        }
        assert_relative_eq!(a[0], 10.0);
        assert_relative_eq!(a[110], 30.0);
    }

    #[test]
    fn derivative_of_a_line() {
        let y: Vec<f64> = (0..5).map(|k| 2.0 * k as f64).collect();
        for d in derivative(&y, 0.5) {
            assert_relative_eq!(d, 4.0);
        }
    }
}

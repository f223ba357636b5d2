//! PX4 flight logs (ULog, `.ulg`) read into a [`FlightLog`]: speed, altitude, climb angle and,
//! where logged, battery voltage and current, resampled to a fixed step, and the forward-flight
//! part of the log cut out of it.
//!
//! # Parsing
//! The records are decoded by the `px4-ulog` crate (PX4's own Rust parser) from the documented
//! format (<https://docs.px4.io/main/en/dev_log/ulog_file_format.html>: a 16-byte header, then
//! length-prefixed records: flag bits `B`, formats `F`, subscriptions `A`, data `D`, info `I`/`M`,
//! parameters `P`/`Q`, strings `L`/`C`, ...). Before the crate sees the bytes, this module walks
//! the record framing itself and refuses:
//! * a file that does not start with the ULog magic (`not a ULog file`);
//! * a file whose last record runs past its end (`truncated ULog file`, with the byte offset;
//!   a file cut exactly at a record boundary cannot be told from a shorter log);
//! * a `P` record whose key runs past its payload and an `A` record under 3 bytes (`px4-ulog`
//!   0.6.1 would index out of bounds on these), and appended-data offsets outside the file.
//!
//! A record the crate rejects is refused too (`malformed ULog record`); nothing is salvaged from
//! a broken file. Data samples are decoded with bounds-checked reads, so no input panics.
//!
//! # Sources, in order of preference
//! Of a topic logged in several instances, the lowest instance with samples is used. Samples with
//! timestamp 0 or a non-finite value are dropped; timestamps are sorted.
//! * **speed:** `airspeed_validated.true_airspeed_m_s`, `airspeed_validated.calibrated_airspeed_m_s`,
//!   `airspeed.true_airspeed_m_s`, `airspeed.indicated_airspeed_m_s`; when none is logged, ground
//!   speed `hypot(vx, vy)` of `vehicle_local_position`, then `vehicle_gps_position.vel_m_s`, then
//!   `sensor_gps.vel_m_s`, and [`FlightLog::speed_is_ground_speed`] is set (the caller warns).
//!   Negative airspeeds (a pitot offset at rest) are kept as logged, with a note.
//! * **altitude:** `vehicle_global_position.alt` (above mean sea level), `-vehicle_local_position.z`
//!   (height above the local origin, with a note), `vehicle_air_data.baro_alt_meter`.
//! * **climb angle:** `gamma = atan2(-vz, hypot(vx, vy))` from the `vehicle_local_position`
//!   velocities (NED); without them, from the altitude rate `hdot` (central differences of the
//!   resampled altitude): `atan2(hdot, sqrt(max(v^2 - hdot^2, 0)))` over an airspeed `v`,
//!   `atan2(hdot, v)` over a ground speed.
//! * **battery:** `battery_status.voltage_v` (else `voltage_filtered_v`) and `current_a` (else
//!   `current_filtered_a`); the electrical power is `V * I` ([`FlightLog::electrical_power_w`]).
//! * **arming:** `vehicle_status.arming_state` (armed when it equals [`ARMING_STATE_ARMED`]);
//!   **land detector:** `vehicle_land_detected.landed`.
//!
//! No speed source, or no altitude source, is refused with the file and the topics looked for.
//!
//! # Resampling
//! The grid runs from the later of the first speed and first altitude samples to the earlier of
//! their last samples, every `step_s` ([`DEFAULT_STEP_S`] = 1 s); `t_s` counts from its first
//! point. Continuous signals are interpolated linearly (held at their first/last value outside
//! their own span, with a note when that exceeds one step); arming and land detection are held
//! from their last sample at or before each point (the first sample before it). Gaps in a topic
//! are bridged by the interpolation.
//!
//! # Segmentation ([`forward_flight_mask`], [`forward_flight_segments`])
//! A resampled point is forward flight when its speed is at or above the stall floor AND, where
//! `vehicle_status` is logged, the vehicle is armed AND, where `vehicle_land_detected` is logged,
//! it is not landed. Runs of consecutive such points lasting at least `min_duration_s`
//! (`t_last - t_first`) are the segments; [`FlightLog::segments`] returns all of them and
//! [`FlightLog::longest_segment`] the longest (the first of equals), each with its time counted
//! from its own first point. A log with no segment is refused with the reason and the speed
//! range found (`no forward-flight segment: airspeed never reaches the stall floor 10 m/s
//! (range -3.2 to -1.7 m/s)`).
//!
//! [`write_synthetic_fixed_wing`] writes a synthetic fixed-wing log, for tests and examples.
//!
//! # Files
//! This file holds [`FlightLog`], the segmentation and the readers; `parse` checks the record
//! framing and collects the topics' samples, `resample` builds the resampled log from them and
//! `synthetic` writes the synthetic fixed-wing log.

mod parse;
mod resample;
mod synthetic;

pub use synthetic::{
    SYNTHETIC_FIELD_ELEVATION_M, SYNTHETIC_TOPICS, SyntheticFlight, SyntheticState,
    write_synthetic_fixed_wing,
};

use crate::{Error, Result};
use parse::parse_topics;
use resample::{build, finite_range};
use std::ops::Range;
use std::path::{Path, PathBuf};

/// Default resampling step \[s\].
pub const DEFAULT_STEP_S: f64 = 1.0;
/// `vehicle_status.arming_state` of an armed vehicle (PX4 `ARMING_STATE_ARMED`).
pub const ARMING_STATE_ARMED: u8 = 2;
/// The first 7 bytes of every ULog file: `ULog` then `01 12 35`.
pub const ULOG_MAGIC: [u8; 7] = [b'U', b'L', b'o', b'g', 0x01, 0x12, 0x35];

/// Length of the ULog file header \[bytes\].
const HEADER_LEN: usize = 16;
/// Most points a resampled log may hold.
const MAX_SAMPLES: usize = 1_000_000;

/// A flight log resampled to a constant step: one value per point in each vector.
#[derive(Debug, Clone, PartialEq)]
pub struct FlightLog {
    /// The file read (or the name given to [`read_ulog_bytes`]).
    pub source: PathBuf,
    /// Resampling step \[s\].
    pub step_s: f64,
    /// Log timestamp (PX4 time since boot) of the first point \[s\].
    pub log_start_s: f64,
    /// Time from the first point \[s\]: `0, step_s, 2 step_s, ...`.
    pub t_s: Vec<f64>,
    /// Speed \[m/s\]: airspeed, or ground speed when [`Self::speed_is_ground_speed`].
    pub speed_mps: Vec<f64>,
    /// True when no airspeed topic was logged and `speed_mps` is the ground speed.
    pub speed_is_ground_speed: bool,
    /// Altitude \[m\] (see the notes for its reference: sea level, local origin or baro).
    pub altitude_m: Vec<f64>,
    /// Flight-path (climb) angle `gamma` \[deg\].
    pub gamma_deg: Vec<f64>,
    /// Battery voltage \[V\], where `battery_status` is logged.
    pub voltage_v: Option<Vec<f64>>,
    /// Battery current \[A\], where `battery_status` is logged.
    pub current_a: Option<Vec<f64>>,
    /// Armed at each point, where `vehicle_status` is logged.
    pub armed: Option<Vec<bool>>,
    /// Landed at each point, where `vehicle_land_detected` is logged.
    pub landed: Option<Vec<bool>>,
    /// What was used, what was missing, what was assumed.
    pub notes: Vec<String>,
}

impl FlightLog {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// True when the log has no point.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// Time from the first to the last point \[s\].
    pub fn duration_s(&self) -> f64 {
        self.t_s.last().copied().unwrap_or(0.0)
    }

    /// Smallest and largest speed \[m/s\], `None` for an empty log.
    pub fn speed_range_mps(&self) -> Option<(f64, f64)> {
        finite_range(&self.speed_mps)
    }

    /// Measured electrical power `V * I` \[W\], where both voltage and current are logged.
    pub fn electrical_power_w(&self) -> Option<Vec<f64>> {
        let (v, i) = (self.voltage_v.as_ref()?, self.current_a.as_ref()?);
        Some(v.iter().zip(i).map(|(v, i)| v * i).collect())
    }

    /// The points `range` (clamped to the log) as a log of their own, time counted from the
    /// first of them.
    pub fn slice(&self, range: Range<usize>) -> FlightLog {
        let end = range.end.min(self.len());
        let start = range.start.min(end);
        let r = start..end;
        let t0 = self.t_s.get(start).copied().unwrap_or(0.0);
        FlightLog {
            source: self.source.clone(),
            step_s: self.step_s,
            log_start_s: self.log_start_s + t0,
            t_s: cut(&self.t_s, &r).iter().map(|t| t - t0).collect(),
            speed_mps: cut(&self.speed_mps, &r),
            speed_is_ground_speed: self.speed_is_ground_speed,
            altitude_m: cut(&self.altitude_m, &r),
            gamma_deg: cut(&self.gamma_deg, &r),
            voltage_v: self.voltage_v.as_ref().map(|v| cut(v, &r)),
            current_a: self.current_a.as_ref().map(|v| cut(v, &r)),
            armed: self.armed.as_ref().map(|v| cut(v, &r)),
            landed: self.landed.as_ref().map(|v| cut(v, &r)),
            notes: self.notes.clone(),
        }
    }

    /// All forward-flight segments of at least `min_duration_s` (see the module doc for the
    /// rule), in time order; refused with the reason and the speed range when there is none.
    pub fn segments(&self, stall_floor_mps: f64, min_duration_s: f64) -> Result<Vec<FlightLog>> {
        check_segment_args(stall_floor_mps, min_duration_s)?;
        let ranges = forward_flight_segments(self, stall_floor_mps, min_duration_s);
        if ranges.is_empty() {
            return Err(self.no_segment_error(stall_floor_mps, min_duration_s));
        }
        let count = ranges.len();
        Ok(ranges
            .into_iter()
            .enumerate()
            .map(|(k, r)| self.segment_log(r, k, count))
            .collect())
    }

    /// The longest forward-flight segment of at least `min_duration_s` (the first of equals);
    /// refused with the reason and the speed range when there is none.
    pub fn longest_segment(&self, stall_floor_mps: f64, min_duration_s: f64) -> Result<FlightLog> {
        check_segment_args(stall_floor_mps, min_duration_s)?;
        let ranges = forward_flight_segments(self, stall_floor_mps, min_duration_s);
        let count = ranges.len();
        let mut best: Option<(usize, Range<usize>)> = None;
        for (k, r) in ranges.into_iter().enumerate() {
            if best.as_ref().is_none_or(|(_, b)| r.len() > b.len()) {
                best = Some((k, r));
            }
        }
        match best {
            Some((k, r)) => Ok(self.segment_log(r, k, count)),
            None => Err(self.no_segment_error(stall_floor_mps, min_duration_s)),
        }
    }

    fn segment_log(&self, r: Range<usize>, k: usize, count: usize) -> FlightLog {
        let (a, b) = (r.start, r.end.saturating_sub(1));
        let (ta, tb) = (
            self.log_start_s + self.t_s.get(a).copied().unwrap_or(0.0),
            self.log_start_s + self.t_s.get(b).copied().unwrap_or(0.0),
        );
        let mut seg = self.slice(r);
        seg.notes.push(format!(
            "forward-flight segment {} of {count}: log time {ta:.1} to {tb:.1} s (points {a} to {b} of the resampled log)",
            k + 1
        ));
        seg
    }

    fn speed_kind(&self) -> &'static str {
        if self.speed_is_ground_speed {
            "ground speed"
        } else {
            "airspeed"
        }
    }

    fn no_segment_error(&self, floor: f64, min_duration_s: f64) -> Error {
        let kind = self.speed_kind();
        let reason = match self.speed_range_mps() {
            None => "no forward-flight segment: the log has no point".to_string(),
            Some((lo, hi)) => {
                let range = format!("range {lo:.1} to {hi:.1} m/s");
                let mask = forward_flight_mask(self, floor);
                let never_armed = self.armed.as_ref().is_some_and(|a| !a.iter().any(|&x| x));
                if hi < floor {
                    format!(
                        "no forward-flight segment: {kind} never reaches the stall floor {floor} m/s ({range})"
                    )
                } else if never_armed {
                    format!(
                        "no forward-flight segment: the vehicle is never armed (vehicle_status.arming_state never {ARMING_STATE_ARMED}); {kind} {range}"
                    )
                } else if !mask.iter().any(|&m| m) {
                    format!(
                        "no forward-flight segment: {kind} reaches the stall floor {floor} m/s only while disarmed or landed ({kind} {range})"
                    )
                } else {
                    let longest = runs(&mask).map(|r| r.len()).max().unwrap_or(1);
                    let lasts = longest.saturating_sub(1) as f64 * self.step_s;
                    format!(
                        "no forward-flight segment of at least {min_duration_s} s: the longest run armed, not landed and at or above the stall floor {floor} m/s lasts {lasts} s ({kind} {range})"
                    )
                }
            }
        };
        input_error(&self.source, reason)
    }
}

/// `v[r]`, clamped to `v`.
fn cut<T: Clone>(v: &[T], r: &Range<usize>) -> Vec<T> {
    let end = r.end.min(v.len());
    v[r.start.min(end)..end].to_vec()
}

/// The forward-flight points of `log`, one per point of `t_s`: speed at or above
/// `stall_floor_mps`, armed (where `vehicle_status` is logged) and not landed (where
/// `vehicle_land_detected` is logged). A point missing from a shorter vector is not forward flight.
pub fn forward_flight_mask(log: &FlightLog, stall_floor_mps: f64) -> Vec<bool> {
    (0..log.len())
        .map(|i| {
            log.speed_mps.get(i).is_some_and(|&v| v >= stall_floor_mps)
                && log
                    .armed
                    .as_ref()
                    .is_none_or(|a| a.get(i).copied().unwrap_or(false))
                && log
                    .landed
                    .as_ref()
                    .is_none_or(|l| !l.get(i).copied().unwrap_or(true))
        })
        .collect()
}

/// The runs of [`forward_flight_mask`] lasting at least `min_duration_s` (`t_last - t_first`),
/// as index ranges into `log`, in time order.
pub fn forward_flight_segments(
    log: &FlightLog,
    stall_floor_mps: f64,
    min_duration_s: f64,
) -> Vec<Range<usize>> {
    let mask = forward_flight_mask(log, stall_floor_mps);
    let tol = 1e-9 * min_duration_s.abs().max(1.0);
    runs(&mask)
        .filter(|r| {
            let d = log.t_s[r.end - 1] - log.t_s[r.start];
            d >= min_duration_s - tol
        })
        .collect()
}

/// Runs of `true` in `mask`, as index ranges (never empty).
fn runs(mask: &[bool]) -> impl Iterator<Item = Range<usize>> + '_ {
    let mut i = 0;
    std::iter::from_fn(move || {
        while i < mask.len() && !mask[i] {
            i += 1;
        }
        if i >= mask.len() {
            return None;
        }
        let start = i;
        while i < mask.len() && mask[i] {
            i += 1;
        }
        Some(start..i)
    })
}

fn check_segment_args(stall_floor_mps: f64, min_duration_s: f64) -> Result<()> {
    if !stall_floor_mps.is_finite() {
        return Err(Error::InvalidParameter {
            name: "stall_floor_mps".into(),
            value: stall_floor_mps.to_string(),
            expected: "a finite speed in m/s".into(),
        });
    }
    if !(min_duration_s.is_finite() && min_duration_s >= 0.0) {
        return Err(Error::InvalidParameter {
            name: "min_duration_s".into(),
            value: min_duration_s.to_string(),
            expected: "a finite duration >= 0 s".into(),
        });
    }
    Ok(())
}

/// Reads a ULog file resampled every [`DEFAULT_STEP_S`].
pub fn read_ulog(path: &Path) -> Result<FlightLog> {
    read_ulog_with_step(path, DEFAULT_STEP_S)
}

/// Reads a ULog file resampled every `step_s` seconds.
pub fn read_ulog_with_step(path: &Path, step_s: f64) -> Result<FlightLog> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    read_ulog_bytes_with_step(&bytes, path, step_s)
}

/// Reads a ULog byte stream resampled every [`DEFAULT_STEP_S`]; `source` names it in messages.
pub fn read_ulog_bytes(bytes: &[u8], source: &Path) -> Result<FlightLog> {
    read_ulog_bytes_with_step(bytes, source, DEFAULT_STEP_S)
}

/// Reads a ULog byte stream resampled every `step_s` seconds; `source` names it in messages.
pub fn read_ulog_bytes_with_step(bytes: &[u8], source: &Path, step_s: f64) -> Result<FlightLog> {
    if !(step_s.is_finite() && step_s > 0.0) {
        return Err(Error::InvalidParameter {
            name: "step_s".into(),
            value: step_s.to_string(),
            expected: "a finite step > 0 s".into(),
        });
    }
    let topics = parse_topics(bytes, source)?;
    build(topics, source, step_s)
}

fn input_error(source: &Path, reason: String) -> Error {
    Error::Input {
        file: source.to_path_buf(),
        line: None,
        reason,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn log_with(speed: &[f64], armed: Option<&[bool]>, landed: Option<&[bool]>) -> FlightLog {
        let n = speed.len();
        FlightLog {
            source: PathBuf::from("unit.ulg"),
            step_s: 1.0,
            log_start_s: 100.0,
            t_s: (0..n).map(|k| k as f64).collect(),
            speed_mps: speed.to_vec(),
            speed_is_ground_speed: false,
            altitude_m: vec![0.0; n],
            gamma_deg: vec![0.0; n],
            voltage_v: None,
            current_a: None,
            armed: armed.map(<[bool]>::to_vec),
            landed: landed.map(<[bool]>::to_vec),
            notes: Vec::new(),
        }
    }

    #[test]
    fn segments_follow_the_rule() {
        let speed = [0.0, 12.0, 12.0, 12.0, 5.0, 12.0, 12.0, 12.0, 12.0, 12.0];
        let armed = [true; 10];
        let mut landed = [false; 10];
        landed[7] = true;
        let log = log_with(&speed, Some(&armed), Some(&landed));
        assert_eq!(
            forward_flight_mask(&log, 10.0),
            vec![
                false, true, true, true, false, true, true, false, true, true
            ]
        );
        assert_eq!(
            forward_flight_segments(&log, 10.0, 1.0),
            vec![1..4, 5..7, 8..10]
        );
        assert_eq!(forward_flight_segments(&log, 10.0, 2.0), vec![1..4]);
        let seg = log.longest_segment(10.0, 1.0).unwrap();
        assert_eq!(seg.t_s, vec![0.0, 1.0, 2.0]);
        assert_eq!(seg.log_start_s, 101.0);
        assert_eq!(log.segments(10.0, 0.0).unwrap().len(), 3);
        // Without arming and land detector, only the speed counts.
        let free = log_with(&speed, None, None);
        assert_eq!(forward_flight_segments(&free, 10.0, 0.0), vec![1..4, 5..10]);
    }

    #[test]
    fn no_segment_reasons() {
        let slow = log_with(&[1.0, 3.2, 2.0], None, None);
        let e = slow.longest_segment(10.0, 0.0).unwrap_err().to_string();
        assert!(e.contains("unit.ulg"), "{e}");
        assert!(
            e.contains("airspeed never reaches the stall floor 10 m/s (range 1.0 to 3.2 m/s)"),
            "{e}"
        );
        let disarmed = log_with(&[12.0; 3], Some(&[false; 3]), None);
        let e = disarmed.segments(10.0, 0.0).unwrap_err().to_string();
        assert!(e.contains("never armed"), "{e}");
        let landed = log_with(&[12.0; 3], Some(&[true; 3]), Some(&[true; 3]));
        let e = landed.segments(10.0, 0.0).unwrap_err().to_string();
        assert!(e.contains("only while disarmed or landed"), "{e}");
        let short = log_with(&[12.0; 3], None, None);
        let e = short.segments(10.0, 5.0).unwrap_err().to_string();
        assert!(
            e.contains("of at least 5 s") && e.contains("lasts 2 s"),
            "{e}"
        );
        assert!(short.segments(f64::NAN, 5.0).is_err());
        assert!(short.segments(10.0, -1.0).is_err());
    }
}

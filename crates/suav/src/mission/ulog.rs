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

use crate::{Error, Result};
use px4_ulog::stream_parser::model::FlattenedFieldType;
use px4_ulog::stream_parser::{DataMessage, LogParser};
use std::collections::HashMap;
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

// ---------------------------------------------------------------------------------------------
// Framing check and parsing.

/// Checks the record framing and returns the byte ranges to feed the parser: the primary
/// section (from byte 0, header included) and any appended-data sections.
fn sections(bytes: &[u8], source: &Path) -> Result<Vec<Range<usize>>> {
    let len = bytes.len();
    if len < HEADER_LEN {
        let reason = if len > 0 && ULOG_MAGIC.starts_with(&bytes[..len.min(ULOG_MAGIC.len())]) {
            format!("truncated ULog file: {len} bytes, shorter than the {HEADER_LEN}-byte header")
        } else {
            format!("not a ULog file: {len} bytes, shorter than the {HEADER_LEN}-byte ULog header")
        };
        return Err(input_error(source, reason));
    }
    if bytes[..ULOG_MAGIC.len()] != ULOG_MAGIC {
        return Err(input_error(
            source,
            "not a ULog file: it does not start with the ULog magic bytes `ULog` 01 12 35".into(),
        ));
    }
    let malformed = |reason: String| input_error(source, format!("malformed ULog file: {reason}"));
    // Appended-data offsets from a flag-bits record right after the header.
    let mut offsets = Vec::new();
    if let Some(&[lo, hi, b'B']) = bytes.get(HEADER_LEN..HEADER_LEN + 3) {
        let size = usize::from(u16::from_le_bytes([lo, hi]));
        let payload = bytes.get(HEADER_LEN + 3..HEADER_LEN + 3 + size);
        if let Some(p) = payload.filter(|p| p.len() >= 40 && p[8] & 1 != 0) {
            offsets.extend(
                (0..3)
                    .filter_map(|k| read_u64(p, 16 + 8 * k))
                    .filter(|&o| o != 0),
            );
        }
    }
    let mut bounds = vec![0usize];
    for o in offsets {
        let o = usize::try_from(o).unwrap_or(usize::MAX);
        let prev = bounds.last().copied().unwrap_or(0).max(HEADER_LEN);
        if o <= prev || o > len {
            return Err(malformed(format!(
                "appended-data offset {o} outside the file ({len} bytes) or out of order"
            )));
        }
        bounds.push(o);
    }
    bounds.push(len);
    let n_sections = bounds.len() - 1;
    let mut out = Vec::with_capacity(n_sections);
    for s in 0..n_sections {
        let (start, end) = (bounds[s], bounds[s + 1]);
        let last = s + 1 == n_sections;
        let mut p = if s == 0 { HEADER_LEN } else { start };
        while p < end {
            let Some(&[lo, hi, ty]) = bytes.get(p..p + 3).filter(|_| p + 3 <= end) else {
                if last {
                    return Err(truncated(source, p, None, len));
                }
                break; // a cut record before appended data: dropped, as PX4 does
            };
            let size = usize::from(u16::from_le_bytes([lo, hi]));
            let rec_end = p + 3 + size;
            if rec_end > end {
                if last {
                    return Err(truncated(source, p, Some((ty, size)), len));
                }
                break;
            }
            let payload = &bytes[p + 3..rec_end];
            match ty {
                b'P' => {
                    let key_len = payload.first().map(|&k| usize::from(k));
                    if key_len.is_none_or(|k| 1 + k > payload.len()) {
                        return Err(malformed(format!(
                            "parameter record at byte {p}: its key runs past its {size}-byte payload"
                        )));
                    }
                }
                b'A' if size < 3 => {
                    return Err(malformed(format!(
                        "subscription record at byte {p}: {size} bytes, under the 3 of its header"
                    )));
                }
                _ => {}
            }
            p = rec_end;
        }
        out.push(start..end);
    }
    Ok(out)
}

fn truncated(source: &Path, at: usize, rec: Option<(u8, usize)>, len: usize) -> Error {
    let what = match rec {
        Some((ty, size)) => format!(
            "the record at byte {at} (type {}, {size} bytes of payload) runs past the end of the file ({len} bytes)",
            if ty.is_ascii_graphic() {
                format!("'{}'", ty as char)
            } else {
                format!("0x{ty:02x}")
            }
        ),
        None => format!("the file ({len} bytes) ends inside the record header at byte {at}"),
    };
    input_error(source, format!("truncated ULog file: {what}"))
}

/// The topics read, with the fields looked for in each (by preference).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Topic {
    AirspeedValidated,
    Airspeed,
    LocalPosition,
    GpsPosition,
    SensorGps,
    GlobalPosition,
    AirData,
    Battery,
    Status,
    LandDetected,
}

impl Topic {
    const ALL: [Topic; 10] = [
        Topic::AirspeedValidated,
        Topic::Airspeed,
        Topic::LocalPosition,
        Topic::GpsPosition,
        Topic::SensorGps,
        Topic::GlobalPosition,
        Topic::AirData,
        Topic::Battery,
        Topic::Status,
        Topic::LandDetected,
    ];

    fn name(self) -> &'static str {
        match self {
            Topic::AirspeedValidated => "airspeed_validated",
            Topic::Airspeed => "airspeed",
            Topic::LocalPosition => "vehicle_local_position",
            Topic::GpsPosition => "vehicle_gps_position",
            Topic::SensorGps => "sensor_gps",
            Topic::GlobalPosition => "vehicle_global_position",
            Topic::AirData => "vehicle_air_data",
            Topic::Battery => "battery_status",
            Topic::Status => "vehicle_status",
            Topic::LandDetected => "vehicle_land_detected",
        }
    }

    fn fields(self) -> &'static [&'static str] {
        match self {
            Topic::AirspeedValidated => &["true_airspeed_m_s", "calibrated_airspeed_m_s"],
            Topic::Airspeed => &["true_airspeed_m_s", "indicated_airspeed_m_s"],
            Topic::LocalPosition => &["vx", "vy", "vz", "z"],
            Topic::GpsPosition | Topic::SensorGps => &["vel_m_s"],
            Topic::GlobalPosition => &["alt"],
            Topic::AirData => &["baro_alt_meter"],
            Topic::Battery => &[
                "voltage_v",
                "voltage_filtered_v",
                "current_a",
                "current_filtered_a",
            ],
            Topic::Status => &["arming_state"],
            Topic::LandDetected => &["landed"],
        }
    }

    fn from_name(name: &str) -> Option<Topic> {
        Topic::ALL.into_iter().find(|t| t.name() == name)
    }
}

/// Samples of one topic instance: for each field of [`Topic::fields`], whether the format has
/// it and its values (NaN where absent).
#[derive(Debug, Default)]
struct RawTopic {
    present: Vec<bool>,
    t_s: Vec<f64>,
    cols: Vec<Vec<f64>>,
}

/// How to decode the data records of one subscription.
struct Plan {
    topic: Topic,
    multi_id: u8,
    timestamp_offset: usize,
    fields: Vec<Option<(FlattenedFieldType, usize)>>,
}

#[derive(Default)]
struct Collector {
    plans: Vec<Option<Option<Plan>>>,
    topics: HashMap<(Topic, u8), RawTopic>,
}

impl Collector {
    fn add(&mut self, m: &DataMessage) {
        let id = usize::from(m.msg_id);
        if id >= self.plans.len() {
            self.plans.resize_with(id + 1, || None);
        }
        let plan = self.plans[id].get_or_insert_with(|| make_plan(m));
        let Some(plan) = plan.as_ref() else {
            return;
        };
        let Some(ts) = read_u64(m.data, plan.timestamp_offset) else {
            return;
        };
        if ts == 0 {
            return;
        }
        let raw = self
            .topics
            .entry((plan.topic, plan.multi_id))
            .or_insert_with(|| RawTopic {
                present: plan.fields.iter().map(Option::is_some).collect(),
                t_s: Vec::new(),
                cols: vec![Vec::new(); plan.fields.len()],
            });
        raw.t_s.push(ts as f64 * 1e-6);
        for (col, f) in raw.cols.iter_mut().zip(&plan.fields) {
            let v = f
                .as_ref()
                .and_then(|(ty, off)| read_value(m.data, ty, *off))
                .unwrap_or(f64::NAN);
            col.push(v);
        }
    }
}

fn make_plan(m: &DataMessage) -> Option<Plan> {
    let format = m.flattened_format;
    let topic = Topic::from_name(format.message_name())?;
    let timestamp_offset = usize::from(format.timestamp_field.as_ref()?.offset);
    let fields = topic
        .fields()
        .iter()
        .map(|name| {
            format
                .field_iter()
                .find(|f| f.flattened_field_name == *name)
                .map(|f| (f.field_type.clone(), usize::from(f.offset)))
        })
        .collect();
    Some(Plan {
        topic,
        multi_id: m.multi_id.value(),
        timestamp_offset,
        fields,
    })
}

fn read_bytes<const N: usize>(data: &[u8], off: usize) -> Option<[u8; N]> {
    data.get(off..off.checked_add(N)?)?.try_into().ok()
}

fn read_u64(data: &[u8], off: usize) -> Option<u64> {
    read_bytes::<8>(data, off).map(u64::from_le_bytes)
}

fn read_value(data: &[u8], ty: &FlattenedFieldType, off: usize) -> Option<f64> {
    use FlattenedFieldType as T;
    Some(match ty {
        T::Int8 => f64::from(i8::from_le_bytes(read_bytes(data, off)?)),
        T::UInt8 | T::Char => f64::from(u8::from_le_bytes(read_bytes(data, off)?)),
        T::Bool => f64::from(u8::from(read_bytes::<1>(data, off)?[0] != 0)),
        T::Int16 => f64::from(i16::from_le_bytes(read_bytes(data, off)?)),
        T::UInt16 => f64::from(u16::from_le_bytes(read_bytes(data, off)?)),
        T::Int32 => f64::from(i32::from_le_bytes(read_bytes(data, off)?)),
        T::UInt32 => f64::from(u32::from_le_bytes(read_bytes(data, off)?)),
        T::Int64 => i64::from_le_bytes(read_bytes(data, off)?) as f64,
        T::UInt64 => u64::from_le_bytes(read_bytes(data, off)?) as f64,
        T::Float => f64::from(f32::from_le_bytes(read_bytes(data, off)?)),
        T::Double => f64::from_le_bytes(read_bytes(data, off)?),
    })
}

fn parse_topics(bytes: &[u8], source: &Path) -> Result<HashMap<(Topic, u8), RawTopic>> {
    let sections = sections(bytes, source)?;
    let mut collector = Collector::default();
    {
        let mut callback = |m: &DataMessage| collector.add(m);
        let mut parser = LogParser::default();
        parser.set_data_message_callback(&mut callback);
        for (k, s) in sections.iter().enumerate() {
            if k > 0 {
                parser.clear_leftover();
            }
            parser.consume_bytes(&bytes[s.clone()]).map_err(|e| {
                input_error(source, format!("malformed ULog record: {}", e.description))
            })?;
        }
        if parser.has_leftover() {
            return Err(input_error(
                source,
                "truncated ULog file: it ends inside a record".into(),
            ));
        }
    }
    Ok(collector.topics)
}

// ---------------------------------------------------------------------------------------------
// From raw topics to the resampled log.

/// Samples of some fields of a topic, all finite, timestamps strictly increasing.
#[derive(Debug, Clone, Default)]
struct Series {
    t_s: Vec<f64>,
    cols: Vec<Vec<f64>>,
}

impl Series {
    fn from_raw(raw: &RawTopic, cols: &[usize]) -> Series {
        let mut idx: Vec<usize> = (0..raw.t_s.len())
            .filter(|&i| {
                raw.t_s[i].is_finite()
                    && cols
                        .iter()
                        .all(|&c| raw.cols.get(c).is_some_and(|v| v[i].is_finite()))
            })
            .collect();
        idx.sort_by(|&a, &b| raw.t_s[a].total_cmp(&raw.t_s[b]));
        // Equal timestamps: keep the later record.
        let mut keep: Vec<usize> = Vec::with_capacity(idx.len());
        for i in idx {
            match keep.last_mut() {
                Some(last) if raw.t_s[*last] == raw.t_s[i] => *last = i,
                _ => keep.push(i),
            }
        }
        Series {
            t_s: keep.iter().map(|&i| raw.t_s[i]).collect(),
            cols: cols
                .iter()
                .map(|&c| keep.iter().map(|&i| raw.cols[c][i]).collect())
                .collect(),
        }
    }

    fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    fn span(&self) -> (f64, f64) {
        (
            self.t_s.first().copied().unwrap_or(f64::NAN),
            self.t_s.last().copied().unwrap_or(f64::NAN),
        )
    }
}

/// Linear interpolation of `(t, v)` (sorted) at the sorted `grid`, held at the ends.
fn interp(t: &[f64], v: &[f64], grid: &[f64]) -> Vec<f64> {
    let mut j = 0;
    grid.iter()
        .map(|&g| {
            if t.is_empty() {
                return f64::NAN;
            }
            while j + 1 < t.len() && t[j + 1] <= g {
                j += 1;
            }
            if g <= t[0] {
                v[0]
            } else if j + 1 >= t.len() {
                v[t.len() - 1]
            } else {
                let w = (g - t[j]) / (t[j + 1] - t[j]);
                v[j] + w * (v[j + 1] - v[j])
            }
        })
        .collect()
}

/// Zero-order hold of `(t, v)` (sorted) at the sorted `grid`: the last sample at or before each
/// point, the first sample before the first.
fn hold(t: &[f64], v: &[f64], grid: &[f64]) -> Vec<f64> {
    let mut j = 0;
    grid.iter()
        .map(|&g| {
            if t.is_empty() {
                return f64::NAN;
            }
            while j + 1 < t.len() && t[j + 1] <= g {
                j += 1;
            }
            v[j]
        })
        .collect()
}

fn finite_range(v: &[f64]) -> Option<(f64, f64)> {
    v.iter()
        .filter(|x| x.is_finite())
        .fold(None, |acc, &x| match acc {
            None => Some((x, x)),
            Some((lo, hi)) => Some((lo.min(x), hi.max(x))),
        })
}

struct Picked<'a> {
    raw: &'a RawTopic,
    topic: Topic,
    multi_id: u8,
    instances: usize,
}

/// The lowest instance of `topic` with samples.
fn pick(topics: &HashMap<(Topic, u8), RawTopic>, topic: Topic) -> Option<Picked<'_>> {
    let mut inst: Vec<(u8, &RawTopic)> = topics
        .iter()
        .filter(|((t, _), r)| *t == topic && !r.t_s.is_empty())
        .map(|((_, m), r)| (*m, r))
        .collect();
    inst.sort_by_key(|(m, _)| *m);
    let (multi_id, raw) = *inst.first()?;
    Some(Picked {
        raw,
        topic,
        multi_id,
        instances: inst.len(),
    })
}

impl Picked<'_> {
    fn label(&self, field: &str) -> String {
        let mut s = format!("{}.{field}", self.topic.name());
        if self.instances > 1 {
            s.push_str(&format!(
                " (instance {} of {})",
                self.multi_id, self.instances
            ));
        }
        s
    }

    /// The series of the given fields (indices into [`Topic::fields`]) when all are in the
    /// format and some sample has them all finite.
    fn series(&self, cols: &[usize]) -> Option<Series> {
        if !cols
            .iter()
            .all(|&c| self.raw.present.get(c).copied().unwrap_or(false))
        {
            return None;
        }
        Some(Series::from_raw(self.raw, cols)).filter(|s| !s.is_empty())
    }
}

fn build(topics: HashMap<(Topic, u8), RawTopic>, source: &Path, step_s: f64) -> Result<FlightLog> {
    let mut notes = Vec::new();
    let get = |t: Topic| pick(&topics, t);
    let local = get(Topic::LocalPosition);

    // Speed.
    let mut speed: Option<(Series, String, bool)> = None;
    'air: for (topic, cols) in [
        (Topic::AirspeedValidated, [0usize, 1]),
        (Topic::Airspeed, [0, 1]),
    ] {
        if let Some(p) = get(topic) {
            for c in cols {
                if let Some(s) = p.series(&[c]) {
                    speed = Some((s, p.label(topic.fields()[c]), false));
                    break 'air;
                }
            }
            notes.push(format!(
                "{} is logged but holds no finite airspeed",
                topic.name()
            ));
        }
    }
    if speed.is_none()
        && let Some(p) = local.as_ref()
        && let Some(s) = p.series(&[0, 1])
    {
        let v: Vec<f64> = s.cols[0]
            .iter()
            .zip(&s.cols[1])
            .map(|(x, y)| x.hypot(*y))
            .collect();
        let series = Series {
            t_s: s.t_s,
            cols: vec![v],
        };
        speed = Some((series, p.label("hypot(vx, vy)"), true));
    }
    if speed.is_none() {
        speed = [Topic::GpsPosition, Topic::SensorGps]
            .into_iter()
            .filter_map(get)
            .find_map(|p| Some((p.series(&[0])?, p.label("vel_m_s"), true)));
    }
    let Some((speed, speed_label, ground)) = speed else {
        return Err(input_error(
            source,
            format!(
                "no speed source: none of the topics {} is logged with finite samples",
                "airspeed_validated (true_airspeed_m_s, calibrated_airspeed_m_s), \
                 airspeed (true_airspeed_m_s, indicated_airspeed_m_s), \
                 vehicle_local_position (vx, vy), vehicle_gps_position (vel_m_s), \
                 sensor_gps (vel_m_s)"
            ),
        ));
    };
    if ground {
        notes.push(format!(
            "speed: GROUND speed from {speed_label}: no airspeed topic (airspeed_validated, airspeed) is logged"
        ));
    } else {
        notes.push(format!("speed: airspeed from {speed_label}"));
        if let Some((lo, _)) = finite_range(&speed.cols[0]).filter(|(lo, _)| *lo < 0.0) {
            notes.push(format!(
                "speed: {speed_label} has negative values (min {lo:.2} m/s), kept as logged"
            ));
        }
    }

    // Altitude.
    let global_alt = || {
        let p = get(Topic::GlobalPosition)?;
        Some((
            p.series(&[0])?,
            format!("{} (above mean sea level)", p.label("alt")),
        ))
    };
    let local_alt = || {
        let p = local.as_ref()?;
        let mut s = p.series(&[3])?;
        s.cols[0].iter_mut().for_each(|z| *z = -*z);
        let label = format!(
            "-{} (height above the local origin, not above sea level)",
            p.label("z")
        );
        Some((s, label))
    };
    let baro_alt = || {
        let p = get(Topic::AirData)?;
        Some((
            p.series(&[0])?,
            format!("{} (barometric)", p.label("baro_alt_meter")),
        ))
    };
    let alt = global_alt().or_else(local_alt).or_else(baro_alt);
    let Some((alt, alt_label)) = alt else {
        return Err(input_error(
            source,
            format!(
                "no altitude source: none of the topics {}, {}, {} is logged with finite samples",
                "vehicle_global_position (alt)",
                "vehicle_local_position (z)",
                "vehicle_air_data (baro_alt_meter)"
            ),
        ));
    };
    notes.push(format!("altitude: {alt_label}"));

    // Grid.
    let (s0, s1) = speed.span();
    let (a0, a1) = alt.span();
    let (t0, t1) = (s0.max(a0), s1.min(a1));
    if t1 < t0 {
        return Err(input_error(
            source,
            format!(
                "speed ({speed_label}, {s0:.1} to {s1:.1} s) and altitude ({a0:.1} to {a1:.1} s) samples do not overlap in time"
            ),
        ));
    }
    let span_steps = (t1 - t0) / step_s;
    if span_steps >= MAX_SAMPLES as f64 {
        return Err(input_error(
            source,
            format!(
                "speed and altitude samples span {:.0} s (log time {t0:.1} to {t1:.1} s): more than {MAX_SAMPLES} points at a step of {step_s} s (a corrupt timestamp?)",
                t1 - t0
            ),
        ));
    }
    let n = (span_steps + 1e-9).floor() as usize + 1;
    let t_s: Vec<f64> = (0..n).map(|k| k as f64 * step_s).collect();
    let grid: Vec<f64> = t_s.iter().map(|t| t0 + t).collect();
    let cover_note = |label: &str, s: &Series| -> Option<String> {
        let (b0, b1) = s.span();
        (b0 > t0 + step_s || b1 < t0 + t_s[n - 1] - step_s).then(|| {
            format!(
                "{label} covers log time {b0:.1} to {b1:.1} s only: held at its end values outside"
            )
        })
    };
    let speed_mps = interp(&speed.t_s, &speed.cols[0], &grid);
    let altitude_m = interp(&alt.t_s, &alt.cols[0], &grid);

    // Climb angle.
    let vel = local.as_ref().and_then(|p| p.series(&[0, 1, 2]));
    let gamma_deg: Vec<f64> = if let Some(s) = vel {
        let label = local
            .as_ref()
            .map(|p| p.label("(vx, vy, vz)"))
            .unwrap_or_default();
        notes.push(format!("gamma: atan2(-vz, hypot(vx, vy)) from {label}"));
        if let Some(c) = cover_note(&label, &s) {
            notes.push(c);
        }
        let vx = interp(&s.t_s, &s.cols[0], &grid);
        let vy = interp(&s.t_s, &s.cols[1], &grid);
        let vz = interp(&s.t_s, &s.cols[2], &grid);
        (0..n)
            .map(|i| (-vz[i]).atan2(vx[i].hypot(vy[i])).to_degrees())
            .collect()
    } else {
        notes.push(format!(
            "gamma: from the altitude rate over the {} (vehicle_local_position vx, vy, vz not logged)",
            if ground { "ground speed" } else { "airspeed" }
        ));
        let hdot = derivative(&altitude_m, step_s);
        (0..n)
            .map(|i| {
                let (h, v) = (hdot[i], speed_mps[i]);
                let horizontal = if ground {
                    v
                } else {
                    (v * v - h * h).max(0.0).sqrt()
                };
                h.atan2(horizontal).to_degrees()
            })
            .collect()
    };

    // Battery.
    let (mut voltage_v, mut current_a) = (None, None);
    if let Some(p) = get(Topic::Battery) {
        let mut one = |cols: [usize; 2], what: &str| -> Option<Vec<f64>> {
            for c in cols {
                if let Some(s) = p.series(&[c]) {
                    let label = p.label(Topic::Battery.fields()[c]);
                    notes.push(format!("{what}: {label}"));
                    if let Some(cn) = cover_note(&label, &s) {
                        notes.push(cn);
                    }
                    return Some(interp(&s.t_s, &s.cols[0], &grid));
                }
            }
            notes.push(format!("{what}: not in battery_status"));
            None
        };
        voltage_v = one([0, 1], "battery voltage");
        current_a = one([2, 3], "battery current");
        if current_a
            .as_ref()
            .is_some_and(|i| i.iter().all(|&x| x < 0.0))
        {
            notes.push(
                "battery current is negative throughout (PX4 logs -1 when it is not measured)"
                    .into(),
            );
        }
    } else {
        notes.push("battery: battery_status not logged (no electrical power)".into());
    }

    // Arming and land detector.
    let armed = match get(Topic::Status).and_then(|p| p.series(&[0]).map(|s| (p, s))) {
        Some((p, s)) => {
            notes.push(format!(
                "arming: {} == {ARMING_STATE_ARMED}",
                p.label("arming_state")
            ));
            Some(
                hold(&s.t_s, &s.cols[0], &grid)
                    .into_iter()
                    .map(|v| v == f64::from(ARMING_STATE_ARMED))
                    .collect(),
            )
        }
        None => {
            notes.push("arming: vehicle_status.arming_state not logged, not checked".into());
            None
        }
    };
    let landed = match get(Topic::LandDetected).and_then(|p| p.series(&[0]).map(|s| (p, s))) {
        Some((p, s)) => {
            notes.push(format!("land detector: {}", p.label("landed")));
            Some(
                hold(&s.t_s, &s.cols[0], &grid)
                    .into_iter()
                    .map(|v| v != 0.0)
                    .collect(),
            )
        }
        None => {
            notes
                .push("land detector: vehicle_land_detected.landed not logged, not checked".into());
            None
        }
    };
    notes.push(format!(
        "resampled every {step_s} s: {n} points over log time {t0:.1} to {:.1} s",
        t0 + t_s[n - 1]
    ));

    Ok(FlightLog {
        source: source.to_path_buf(),
        step_s,
        log_start_s: t0,
        t_s,
        speed_mps,
        speed_is_ground_speed: ground,
        altitude_m,
        gamma_deg,
        voltage_v,
        current_a,
        armed,
        landed,
        notes,
    })
}

/// Central differences (one-sided at the ends) of `v` at step `dt`.
fn derivative(v: &[f64], dt: f64) -> Vec<f64> {
    let n = v.len();
    (0..n)
        .map(|i| match (i.checked_sub(1), (i + 1 < n).then_some(i + 1)) {
            (Some(a), Some(b)) => (v[b] - v[a]) / (2.0 * dt),
            (None, Some(b)) => (v[b] - v[i]) / dt,
            (Some(a), None) => (v[i] - v[a]) / dt,
            (None, None) => 0.0,
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Synthetic fixed-wing log, for tests and examples.

/// The topics [`write_synthetic_fixed_wing`] writes.
pub const SYNTHETIC_TOPICS: [&str; 6] = [
    "vehicle_status",
    "airspeed_validated",
    "vehicle_local_position",
    "vehicle_global_position",
    "battery_status",
    "vehicle_land_detected",
];

/// Elevation of the synthetic airfield above mean sea level \[m\].
pub const SYNTHETIC_FIELD_ELEVATION_M: f64 = 250.0;

// Timeline of the synthetic flight [s from the log start].
const SYN_ARM_S: f64 = 10.0;
const SYN_ROLL_END_S: f64 = 20.0;
const SYN_ROLL_ACCEL: f64 = 1.6;
const SYN_LIFT_OFF_SPEED: f64 = 12.0;
const SYN_CLIMB_END_S: f64 = 60.0;
const SYN_CLIMB_HEIGHT_M: f64 = 100.0;
const SYN_APPROACH_S: f64 = 60.0;
const SYN_TOUCHDOWN_SPEED: f64 = 14.0;
const SYN_ROLLOUT_DECEL: f64 = 1.0;

/// A synthetic fixed-wing flight, written by [`write_synthetic_fixed_wing`] (for tests and
/// examples; not a real log).
///
/// Timeline (seconds from the log start): disarmed on the ground until 10 s; armed, take-off roll
/// accelerating at 1.6 m/s^2, lift-off (land detector off) at 12 m/s (17.5 s); climb to 100 m
/// from 20 to 60 s while the airspeed goes from 16 to 20 m/s; cruise of `cruise_s` with the
/// airspeed `20 + 5 sin(2 pi tau / 150)` (15 to 25 m/s) and the height
/// `100 + 25 (1 - cos(2 pi tau / 120))` (climbs and descents of up to about 5 deg); a 60 s
/// approach down to the runway slowing to 14 m/s; touchdown (land detector on), roll-out at
/// -1 m/s^2, disarm 5 s after stopping, 5 s more of log. The heading turns at 2 pi / 400 rad/s;
/// no wind, so the ground velocity is the air velocity.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntheticFlight {
    /// Duration of the cruise \[s\].
    pub cruise_s: f64,
    /// PX4 timestamp (time since boot) of the log start \[s\].
    pub boot_offset_s: f64,
    /// Topics of [`SYNTHETIC_TOPICS`] left out (to write broken variants).
    pub omit_topics: Vec<String>,
}

impl Default for SyntheticFlight {
    fn default() -> Self {
        SyntheticFlight {
            cruise_s: 600.0,
            boot_offset_s: 5.0,
            omit_topics: Vec::new(),
        }
    }
}

/// The true state of a [`SyntheticFlight`] at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SyntheticState {
    /// Airspeed \[m/s\].
    pub airspeed_mps: f64,
    /// Climb angle \[deg\].
    pub gamma_deg: f64,
    /// Height above the airfield \[m\] (`-vehicle_local_position.z`).
    pub height_m: f64,
    /// Altitude above mean sea level \[m\] (`vehicle_global_position.alt`).
    pub altitude_m: f64,
    /// North, east, down velocity \[m/s\].
    pub v_ned_mps: [f64; 3],
    /// Armed.
    pub armed: bool,
    /// Landed (land detector).
    pub landed: bool,
    /// Battery voltage \[V\].
    pub voltage_v: f64,
    /// Battery current \[A\].
    pub current_a: f64,
}

fn smootherstep(x: f64) -> (f64, f64) {
    let x = x.clamp(0.0, 1.0);
    (
        x * x * x * (x * (6.0 * x - 15.0) + 10.0),
        30.0 * x * x * (x - 1.0) * (x - 1.0),
    )
}

impl SyntheticFlight {
    /// End of the cruise \[s from the log start\].
    fn cruise_end_s(&self) -> f64 {
        SYN_CLIMB_END_S + self.cruise_s.max(0.0)
    }

    /// Lift-off: the land detector turns off \[s from the log start\].
    pub fn lift_off_s(&self) -> f64 {
        SYN_ARM_S + SYN_LIFT_OFF_SPEED / SYN_ROLL_ACCEL
    }

    /// Touchdown: the land detector turns on \[s from the log start\].
    pub fn touchdown_s(&self) -> f64 {
        self.cruise_end_s() + SYN_APPROACH_S
    }

    /// Disarm \[s from the log start\].
    pub fn disarm_s(&self) -> f64 {
        self.touchdown_s() + SYN_TOUCHDOWN_SPEED / SYN_ROLLOUT_DECEL + 5.0
    }

    /// Length of the log \[s\].
    pub fn duration_s(&self) -> f64 {
        self.disarm_s() + 5.0
    }

    /// Airspeed, height and height rate in cruise at `tau` s after its start.
    fn cruise(tau: f64) -> (f64, f64, f64) {
        let (wv, wh) = (
            2.0 * std::f64::consts::PI / 150.0,
            2.0 * std::f64::consts::PI / 120.0,
        );
        (
            20.0 + 5.0 * (wv * tau).sin(),
            SYN_CLIMB_HEIGHT_M + 25.0 * (1.0 - (wh * tau).cos()),
            25.0 * wh * (wh * tau).sin(),
        )
    }

    /// The true state at `t_s` seconds from the log start.
    pub fn state_at(&self, t_s: f64) -> SyntheticState {
        let t = t_s;
        let (t_ce, t_td) = (self.cruise_end_s(), self.touchdown_s());
        let (v, h, hdot) = if t < SYN_ARM_S {
            (0.0, 0.0, 0.0)
        } else if t < SYN_ROLL_END_S {
            (SYN_ROLL_ACCEL * (t - SYN_ARM_S), 0.0, 0.0)
        } else if t < SYN_CLIMB_END_S {
            let d = SYN_CLIMB_END_S - SYN_ROLL_END_S;
            let x = (t - SYN_ROLL_END_S) / d;
            let (s, ds) = smootherstep(x);
            let v0 = SYN_ROLL_ACCEL * (SYN_ROLL_END_S - SYN_ARM_S);
            (
                v0 + (20.0 - v0) * x,
                SYN_CLIMB_HEIGHT_M * s,
                SYN_CLIMB_HEIGHT_M * ds / d,
            )
        } else if t < t_ce {
            Self::cruise(t - SYN_CLIMB_END_S)
        } else if t < t_td {
            let (ve, he, _) = Self::cruise(t_ce - SYN_CLIMB_END_S);
            let x = (t - t_ce) / SYN_APPROACH_S;
            let (s, ds) = smootherstep(x);
            (
                ve + (SYN_TOUCHDOWN_SPEED - ve) * x,
                he * (1.0 - s),
                -he * ds / SYN_APPROACH_S,
            )
        } else {
            (
                (SYN_TOUCHDOWN_SPEED - SYN_ROLLOUT_DECEL * (t - t_td)).max(0.0),
                0.0,
                0.0,
            )
        };
        let gamma = if v > 0.0 {
            (hdot / v).clamp(-1.0, 1.0).asin()
        } else {
            0.0
        };
        let psi = 0.3 + 2.0 * std::f64::consts::PI * t / 400.0;
        let vh = v * gamma.cos();
        let armed = (SYN_ARM_S..self.disarm_s()).contains(&t);
        let landed = t < self.lift_off_s() || t >= t_td;
        let current_a = if armed {
            (4.0 + 0.6 * v + 2.5 * hdot).clamp(1.0, 60.0)
        } else {
            0.5
        };
        let voltage_v = 25.2 - 0.015 * current_a - 0.0006 * (t - SYN_ARM_S).max(0.0);
        SyntheticState {
            airspeed_mps: v,
            gamma_deg: gamma.to_degrees(),
            height_m: h,
            altitude_m: SYNTHETIC_FIELD_ELEVATION_M + h,
            v_ned_mps: [vh * psi.cos(), vh * psi.sin(), -v * gamma.sin()],
            armed,
            landed,
            voltage_v,
            current_a,
        }
    }
}

/// Appends one ULog record (size, type, payload).
fn push_record(out: &mut Vec<u8>, ty: u8, payload: &[u8]) {
    let size = u16::try_from(payload.len()).unwrap_or(u16::MAX);
    out.extend_from_slice(&size.to_le_bytes());
    out.push(ty);
    out.extend_from_slice(&payload[..usize::from(size)]);
}

/// Writes a [`SyntheticFlight`] as a ULog byte stream (for tests and examples; synthetic, not a
/// real log): header, flag bits, an info and a parameter record, formats, subscriptions and data
/// records of the topics of [`SYNTHETIC_TOPICS`] not omitted, interleaved in time order, and a
/// logged string at arming. Rates: airspeed and local position 10 Hz, global position 5 Hz,
/// battery 2 Hz, vehicle status and land detector 1 Hz plus a record at each change. A broken
/// variant: omit topics, or truncate the returned bytes.
pub fn write_synthetic_fixed_wing(flight: &SyntheticFlight) -> Vec<u8> {
    let mut out = Vec::new();
    let boot_us = |t: f64| ((flight.boot_offset_s.max(0.0) + t) * 1e6).round() as u64;
    out.extend_from_slice(&ULOG_MAGIC);
    out.push(1);
    out.extend_from_slice(&boot_us(0.0).to_le_bytes());
    push_record(&mut out, b'B', &[0u8; 40]);
    let mut info = vec![17u8];
    info.extend_from_slice(b"char[10] sys_name");
    info.extend_from_slice(b"SUAV-SYNTH");
    push_record(&mut out, b'I', &info);
    let mut param = vec![19u8];
    param.extend_from_slice(b"float FW_AIRSPD_MIN");
    param.extend_from_slice(&10.0f32.to_le_bytes());
    push_record(&mut out, b'P', &param);

    let formats: [TopicSpec; 6] = [
        (
            "vehicle_status",
            "uint64_t timestamp;uint8_t arming_state;uint8_t nav_state",
            1.0,
            0.0,
        ),
        (
            "airspeed_validated",
            "uint64_t timestamp;float indicated_airspeed_m_s;float calibrated_airspeed_m_s;float true_airspeed_m_s",
            10.0,
            0.003,
        ),
        (
            "vehicle_local_position",
            "uint64_t timestamp;float x;float y;float z;float vx;float vy;float vz",
            10.0,
            0.006,
        ),
        (
            "vehicle_global_position",
            "uint64_t timestamp;double lat;double lon;float alt",
            5.0,
            0.011,
        ),
        (
            "battery_status",
            "uint64_t timestamp;float voltage_v;float current_a;float remaining",
            2.0,
            0.017,
        ),
        (
            "vehicle_land_detected",
            "uint64_t timestamp;bool landed",
            1.0,
            0.02,
        ),
    ];
    type TopicSpec<'a> = (&'a str, &'a str, f64, f64);
    let kept: Vec<(u16, TopicSpec)> = formats
        .into_iter()
        .filter(|(name, ..)| !flight.omit_topics.iter().any(|o| o == name))
        .enumerate()
        .map(|(i, f)| (i as u16, f))
        .collect();
    for (_, (name, fields, ..)) in &kept {
        push_record(&mut out, b'F', format!("{name}:{fields}").as_bytes());
    }
    for (id, (name, ..)) in &kept {
        let mut a = vec![0u8];
        a.extend_from_slice(&id.to_le_bytes());
        a.extend_from_slice(name.as_bytes());
        push_record(&mut out, b'A', &a);
    }

    // Sample times of each topic, then all records in time order.
    let duration = flight.duration_s();
    let mut events: Vec<(f64, u16, &str)> = Vec::new();
    for (id, (name, _, rate, offset)) in &kept {
        let mut k = 0u64;
        loop {
            let t = offset + k as f64 / rate;
            if t > duration {
                break;
            }
            events.push((t, *id, name));
            k += 1;
        }
        let changes: &[f64] = match *name {
            "vehicle_status" => &[SYN_ARM_S, flight.disarm_s()],
            "vehicle_land_detected" => &[flight.lift_off_s(), flight.touchdown_s()],
            _ => &[],
        };
        events.extend(changes.iter().map(|&t| (t, *id, *name)));
    }
    events.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let (mut x, mut y, mut t_prev) = (0.0f64, 0.0f64, 0.0f64);
    let mut logged_arm = false;
    for (t, id, name) in events {
        let s = flight.state_at(t);
        if !logged_arm && s.armed {
            logged_arm = true;
            let mut l = vec![b'6'];
            l.extend_from_slice(&boot_us(t).to_le_bytes());
            l.extend_from_slice(b"Armed by the synthetic log writer");
            push_record(&mut out, b'L', &l);
        }
        let mut d = id.to_le_bytes().to_vec();
        d.extend_from_slice(&boot_us(t).to_le_bytes());
        let f = |d: &mut Vec<u8>, v: f64| d.extend_from_slice(&(v as f32).to_le_bytes());
        match name {
            "vehicle_status" => {
                d.extend_from_slice(&[if s.armed { ARMING_STATE_ARMED } else { 1 }, 3])
            }
            "airspeed_validated" => {
                for v in [s.airspeed_mps, s.airspeed_mps, s.airspeed_mps] {
                    f(&mut d, v);
                }
            }
            "vehicle_local_position" => {
                x += s.v_ned_mps[0] * (t - t_prev);
                y += s.v_ned_mps[1] * (t - t_prev);
                t_prev = t;
                for v in [
                    x,
                    y,
                    -s.height_m,
                    s.v_ned_mps[0],
                    s.v_ned_mps[1],
                    s.v_ned_mps[2],
                ] {
                    f(&mut d, v);
                }
            }
            "vehicle_global_position" => {
                let lat0: f64 = 47.397;
                d.extend_from_slice(&(lat0 + x / 111_320.0).to_le_bytes());
                d.extend_from_slice(
                    &(8.545 + y / (111_320.0 * lat0.to_radians().cos())).to_le_bytes(),
                );
                f(&mut d, s.altitude_m);
            }
            "battery_status" => {
                for v in [s.voltage_v, s.current_a, 0.8] {
                    f(&mut d, v);
                }
            }
            _ => d.push(u8::from(s.landed)),
        }
        push_record(&mut out, b'D', &d);
    }
    out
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
    fn interpolation_and_hold() {
        let t = [1.0, 2.0, 4.0];
        let v = [10.0, 20.0, 0.0];
        let g = [0.0, 1.5, 2.0, 3.0, 5.0];
        assert_eq!(interp(&t, &v, &g), vec![10.0, 15.0, 20.0, 10.0, 0.0]);
        assert_eq!(hold(&t, &v, &g), vec![10.0, 10.0, 20.0, 20.0, 0.0]);
    }

    #[test]
    fn derivative_is_central_inside() {
        let d = derivative(&[0.0, 1.0, 4.0, 9.0], 1.0);
        assert_eq!(d, vec![1.0, 2.0, 4.0, 5.0]);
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

    #[test]
    fn framing_refuses_bad_parameter_and_subscription_records() {
        let mut b = ULOG_MAGIC.to_vec();
        b.extend_from_slice(&[1, 0, 0, 0, 0, 0, 0, 0, 0]);
        let mut bad_p = b.clone();
        push_record(&mut bad_p, b'P', &[200, b'x']);
        let e = sections(&bad_p, Path::new("p.ulg"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("parameter record at byte 16"), "{e}");
        let mut bad_a = b.clone();
        push_record(&mut bad_a, b'A', &[0, 1]);
        let e = sections(&bad_a, Path::new("a.ulg"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("subscription record"), "{e}");
        let mut cut = b;
        push_record(&mut cut, b'I', &[0, 1, 2, 3]);
        cut.pop();
        let e = sections(&cut, Path::new("c.ulg")).unwrap_err().to_string();
        assert!(
            e.contains("truncated ULog file") && e.contains("type 'I'"),
            "{e}"
        );
    }

    #[test]
    fn synthetic_state_is_continuous_and_in_range() {
        let f = SyntheticFlight::default();
        let mut prev = f.state_at(0.0);
        let mut t = 0.0;
        while t <= f.duration_s() {
            let s = f.state_at(t);
            assert!((s.airspeed_mps - prev.airspeed_mps).abs() < 0.2, "t = {t}");
            assert!((s.height_m - prev.height_m).abs() < 0.6, "t = {t}");
            if (SYN_CLIMB_END_S..f.cruise_end_s()).contains(&t) {
                assert!((15.0..=25.0).contains(&s.airspeed_mps));
                assert!(s.gamma_deg.abs() < 6.0);
            }
            prev = s;
            t += 0.1;
        }
    }
}

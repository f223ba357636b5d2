//! Where a mission's samples come from: the `[[mission.sources]]` of the configuration
//! (paper Section 3.3: the chain is counted from "historical data representing typical
//! missions"; Section 5.1 uses the EPA Highway cycle over a terrain profile).
//!
//! Each source becomes `(P_M, gamma)` samples at the mission's time step
//! ([`super::MissionConfig::time_step_s`]):
//! - **`builtin`**: the embedded HWFET trace over the embedded Appalachian profile (the
//!   paper's mission; the default when no source is given);
//! - **`speed_elevation`**: a speed trace CSV and an elevation profile (CSV or GPX), either
//!   one defaulting to the built-in file; the sUAV follows a vehicle driving the trace along
//!   the profile ([`super::Mission::build`]): the speed becomes an airspeed (floor, smoothing,
//!   rate limit), the climb angle is the angle of the smoothed profile at the distance flown;
//! - **`gpx_track`**: one GPX track whose points carry times: its timing gives the speed
//!   trace (the distance between consecutive points over their time difference, assigned to
//!   the later point; the first point takes the first interval's speed) and its points the
//!   elevation profile, then the same steps as `speed_elevation`; the track is taken as the
//!   route at [`super::MissionConfig::height_above_ground_m`] above it and the speed as an
//!   airspeed (no wind);
//! - **`power_trace`**: a CSV of the operating variables measured directly, `time_s` (or
//!   `t_s`), `motor_power_w` and `gamma_deg` (optional `speed_mps`, `altitude_m`), resampled
//!   linearly to the time step; no model between the data and the chain;
//! - **`px4_ulog`**: a PX4 flight log, its longest forward-flight segment (or every one,
//!   `segments = "all"`), speed, climb angle and altitude through the component models to the
//!   motor power ([`super::flight`]).
//!
//! `repetitions` applies to `builtin` and `speed_elevation` (the trace flown back to back);
//! a GPX track, a power trace or a log is flown once. Each source has an `end`
//! ([`SequenceEnd`]): `stop` (default, a one-way mission) or `loop` (flown in a loop: the
//! last sample is followed by the first). Several sources are pooled into one chain, each
//! one's transitions counted within it only ([`super::Mission::chain`]). Paths are relative
//! to the configuration file ([`super::MissionConfig::resolve_paths`]).

use super::profile::{ElevationProfile, haversine_m};
use super::table::{Table, check_increasing, input_error, read_bytes, read_capped, read_text};
use super::trace::SpeedTrace;
use crate::Result;
use sdcoc::markov::SequenceEnd;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One mission source, a `[[mission.sources]]` entry (`kind = "..."`; see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum SourceSpec {
    /// The embedded HWFET trace over the embedded terrain profile.
    Builtin {
        /// What follows the last sample.
        #[serde(default)]
        end: SequenceEnd,
    },
    /// A speed trace and an elevation profile (either one `None`: the built-in one).
    SpeedElevation {
        /// Speed trace CSV (`time_s` with `speed_mps` or `speed_mph`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        speed: Option<PathBuf>,
        /// Elevation profile: CSV (`distance_m`, `elevation_m`) or GPX with elevations.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        elevation: Option<PathBuf>,
        /// What follows the last sample.
        #[serde(default)]
        end: SequenceEnd,
    },
    /// A GPX track with times: speed and route from the track itself.
    GpxTrack {
        /// The GPX file.
        path: PathBuf,
        /// What follows the last sample.
        #[serde(default)]
        end: SequenceEnd,
    },
    /// Measured operating variables: `time_s`, `motor_power_w`, `gamma_deg`.
    PowerTrace {
        /// The CSV file.
        path: PathBuf,
        /// What follows the last sample.
        #[serde(default)]
        end: SequenceEnd,
    },
    /// A PX4 flight log (ULog): its forward flight ([`super::flight`]).
    Px4Ulog {
        /// The `.ulg` file.
        path: PathBuf,
        /// The longest forward-flight segment, or every one (pooled).
        #[serde(default)]
        segments: super::flight::LogSegments,
        /// What follows each segment's last sample.
        #[serde(default)]
        end: SequenceEnd,
    },
}

impl Default for SourceSpec {
    fn default() -> Self {
        Self::Builtin {
            end: SequenceEnd::Stop,
        }
    }
}

impl SourceSpec {
    /// What follows the source's last sample.
    pub fn end(&self) -> SequenceEnd {
        match self {
            Self::Builtin { end }
            | Self::SpeedElevation { end, .. }
            | Self::GpxTrack { end, .. }
            | Self::PowerTrace { end, .. }
            | Self::Px4Ulog { end, .. } => *end,
        }
    }

    /// The source with its `end` replaced.
    pub fn with_end(mut self, new: SequenceEnd) -> Self {
        match &mut self {
            Self::Builtin { end }
            | Self::SpeedElevation { end, .. }
            | Self::GpxTrack { end, .. }
            | Self::PowerTrace { end, .. }
            | Self::Px4Ulog { end, .. } => *end = new,
        }
        self
    }

    /// The files the source reads.
    pub fn paths(&self) -> Vec<&Path> {
        match self {
            Self::Builtin { .. } => Vec::new(),
            Self::SpeedElevation {
                speed, elevation, ..
            } => speed
                .iter()
                .chain(elevation)
                .map(PathBuf::as_path)
                .collect(),
            Self::GpxTrack { path, .. }
            | Self::PowerTrace { path, .. }
            | Self::Px4Ulog { path, .. } => vec![path.as_path()],
        }
    }

    /// Makes relative paths relative to `base` (the configuration file's folder).
    pub fn resolve_paths(&mut self, base: &Path) {
        let fix = |p: &mut PathBuf| {
            if p.is_relative() {
                *p = base.join(&*p);
            }
        };
        match self {
            Self::Builtin { .. } => {}
            Self::SpeedElevation {
                speed, elevation, ..
            } => {
                speed.iter_mut().for_each(fix);
                elevation.iter_mut().for_each(fix);
            }
            Self::GpxTrack { path, .. }
            | Self::PowerTrace { path, .. }
            | Self::Px4Ulog { path, .. } => fix(path),
        }
    }

    /// One line saying what the source is: `speed_elevation: speed a.csv, elevation b.gpx
    /// (stop)`.
    pub fn describe(&self) -> String {
        let end = match self.end() {
            SequenceEnd::Stop => "stop",
            SequenceEnd::Loop => "loop",
        };
        let body = match self {
            Self::Builtin { .. } => {
                "builtin: EPA HWFET over the Appalachian profile (data/)".to_string()
            }
            Self::SpeedElevation {
                speed, elevation, ..
            } => {
                let show = |p: &Option<PathBuf>, default: &str| {
                    p.as_ref()
                        .map_or(default.to_string(), |p| p.display().to_string())
                };
                format!(
                    "speed_elevation: speed {}, elevation {}",
                    show(speed, "built-in HWFET"),
                    show(elevation, "built-in Appalachian profile")
                )
            }
            Self::GpxTrack { path, .. } => format!("gpx_track: {}", path.display()),
            Self::PowerTrace { path, .. } => format!("power_trace: {}", path.display()),
            Self::Px4Ulog { path, segments, .. } => format!(
                "px4_ulog: {} ({} forward-flight segment{})",
                path.display(),
                match segments {
                    super::flight::LogSegments::Longest => "longest",
                    super::flight::LogSegments::All => "every",
                },
                match segments {
                    super::flight::LogSegments::Longest => "",
                    super::flight::LogSegments::All => "s, pooled",
                }
            ),
        };
        format!("{body} ({end})")
    }
}

/// Reads a GPX track with times into its speed trace and its route's elevation profile (see
/// the module docs). Every point needs a time and an elevation; times must increase. Points
/// at the same position as the one before keep their time (a hover or a stop: speed 0) but
/// add no profile point.
pub fn read_gpx_track(path: &Path) -> Result<(SpeedTrace, ElevationProfile)> {
    gpx_track_of_bytes(&read_bytes(path)?, path)
}

/// [`read_gpx_track`] from a reader (at most [`super::MAX_DATA_FILE_BYTES`]); `file` names it
/// in errors.
pub fn read_gpx_track_from<R: std::io::Read>(
    reader: R,
    file: &Path,
) -> Result<(SpeedTrace, ElevationProfile)> {
    gpx_track_of_bytes(&read_capped(reader, file)?, file)
}

/// [`read_gpx_track`] of the file's bytes; errors give the line and the track point.
fn gpx_track_of_bytes(bytes: &[u8], file: &Path) -> Result<(SpeedTrace, ElevationProfile)> {
    let (g, lines) = super::gpxfile::parse(bytes, file)?;
    let points: Vec<&gpx::Waypoint> = g
        .tracks
        .iter()
        .flat_map(|t| &t.segments)
        .flat_map(|s| &s.points)
        .collect();
    if points.len() < 2 {
        return Err(input_error(
            file,
            None,
            format!(
                "a GPX track with times needs at least two track points, found {}",
                points.len()
            ),
        ));
    }
    let mut t0: Option<time::OffsetDateTime> = None;
    let mut times = Vec::with_capacity(points.len());
    let mut steps = Vec::with_capacity(points.len());
    let (mut dist, mut ele) = (Vec::new(), Vec::new());
    let mut prev: Option<(f64, f64)> = None;
    let mut s = 0.0;
    let n = points.len();
    for (k, w) in points.iter().enumerate() {
        let p = w.point();
        let (lon, lat) = (p.x(), p.y());
        let line = lines.track(k, n);
        let at = || format!("track point {} (lat {lat}, lon {lon})", k + 1);
        let when: time::OffsetDateTime = w
            .time
            .ok_or_else(|| input_error(file, line, format!("{} has no time", at())))?
            .into();
        let start = *t0.get_or_insert(when);
        times.push((line, (when - start).as_seconds_f64()));
        let e = w
            .elevation
            .ok_or_else(|| input_error(file, line, format!("{} has no elevation", at())))?;
        if !(e.is_finite() && lat.is_finite() && lon.is_finite()) {
            return Err(input_error(
                file,
                line,
                format!("{} is not finite (ele {e})", at()),
            ));
        }
        let step = prev.map_or(0.0, |(la, lo)| haversine_m(la, lo, lat, lon));
        steps.push(step);
        if prev.is_none() || step > 0.0 {
            s += step;
            dist.push(s);
            ele.push(e);
        }
        prev = Some((lat, lon));
    }
    if let Some(k) = (1..times.len()).find(|&k| times[k].1 <= times[k - 1].1) {
        return Err(input_error(
            file,
            times[k].0,
            format!(
                "track point {} is not later than track point {} ({} s after the first point, \
                 then {} s): the times must increase",
                k + 1,
                k,
                times[k - 1].1,
                times[k].1
            ),
        ));
    }
    let t: Vec<f64> = times.iter().map(|&(_, t)| t).collect();
    let mut v: Vec<f64> = (1..t.len()).map(|k| steps[k] / (t[k] - t[k - 1])).collect();
    v.insert(0, v[0]);
    let trace = SpeedTrace::new(&file.display().to_string(), t, v)?;
    let profile = ElevationProfile::new(&file.display().to_string(), dist, ele)?;
    Ok((trace, profile))
}

/// A measured trace of the operating variables (`power_trace`): times, `P_M` and `gamma`, and
/// the speed and altitude where given.
#[derive(Debug, Clone, PartialEq)]
pub struct OperatingTrace {
    /// The file.
    pub source: PathBuf,
    /// Times \[s\], strictly increasing.
    pub time_s: Vec<f64>,
    /// Motor power \[W\].
    pub motor_power_w: Vec<f64>,
    /// Climb angle \[deg\].
    pub gamma_deg: Vec<f64>,
    /// Airspeed \[m/s\], if given.
    pub speed_mps: Option<Vec<f64>>,
    /// Altitude \[m\], if given.
    pub altitude_m: Option<Vec<f64>>,
}

impl OperatingTrace {
    /// Reads a `power_trace` CSV: `time_s` (or `t_s`), `motor_power_w`, `gamma_deg`; optional
    /// `speed_mps`, `altitude_m`. Every value finite, `motor_power_w >= 0`, `|gamma| < 90`,
    /// at least two samples, times strictly increasing; errors name the file, line and column.
    pub fn from_csv_path(path: &Path) -> Result<Self> {
        Self::from_csv_str(&read_text(path)?, path)
    }

    /// Parses CSV text; `file` names it in errors.
    pub fn from_csv_str(text: &str, file: &Path) -> Result<Self> {
        let t = Table::parse(text, file)?;
        let need = |names: &[&str]| {
            t.find(names).ok_or_else(|| {
                input_error(
                    file,
                    Some(1),
                    format!(
                        "no `{}` column among the headers `{}`",
                        names.join("` or `"),
                        t.headers()
                    ),
                )
            })
        };
        let column = |names: &[&str]| -> Result<Vec<(usize, f64)>> {
            let (c, name) = need(names)?;
            t.column(c, &name)
        };
        let time = column(&["time_s", "t_s"])?;
        check_increasing(file, "time_s", &time)?;
        if time.len() < 2 {
            return Err(input_error(
                file,
                None,
                "a power trace needs at least two samples",
            ));
        }
        let power = column(&["motor_power_w"])?;
        if let Some(&(line, p)) = power.iter().find(|(_, p)| *p < 0.0) {
            return Err(input_error(
                file,
                Some(line),
                format!("negative `motor_power_w` = {p}"),
            ));
        }
        let gamma = column(&["gamma_deg"])?;
        if let Some(&(line, g)) = gamma.iter().find(|(_, g)| g.abs() >= 90.0) {
            return Err(input_error(
                file,
                Some(line),
                format!("`gamma_deg` = {g}, expected |gamma| < 90 deg"),
            ));
        }
        let optional = |name: &str| -> Result<Option<Vec<f64>>> {
            match t.find(&[name]) {
                Some((c, n)) => Ok(Some(t.column(c, &n)?.into_iter().map(|(_, v)| v).collect())),
                None => Ok(None),
            }
        };
        let values = |c: Vec<(usize, f64)>| c.into_iter().map(|(_, v)| v).collect();
        // The altitude gives the air density written beside the samples (ISA, eq. 4): outside
        // the model's troposphere it would be a clamped number that means nothing.
        if let Some((c, n)) = t.find(&["altitude_m"]) {
            let (lo, hi) = (-500.0, crate::components::atmosphere::TROPOPAUSE_M);
            if let Some(&(line, h)) = t
                .column(c, &n)?
                .iter()
                .find(|(_, h)| !(lo..=hi).contains(h))
            {
                return Err(input_error(
                    file,
                    Some(line),
                    format!(
                        "`altitude_m` = {}, outside the ISA troposphere [{lo}, {hi}] m of the \
                         models' envelope",
                        crate::error::show(h)
                    ),
                ));
            }
        }
        Ok(Self {
            source: file.to_path_buf(),
            time_s: values(time),
            motor_power_w: values(power),
            gamma_deg: values(gamma),
            speed_mps: optional("speed_mps")?,
            altitude_m: optional("altitude_m")?,
        })
    }

    /// Linear interpolation of `y` (on `time_s`) at `t`, held at the ends.
    pub fn at(&self, y: &[f64], t: f64) -> f64 {
        let x = &self.time_s;
        let k = x.partition_point(|&xi| xi <= t);
        if k == 0 {
            return y[0];
        }
        if k >= x.len() {
            return y[x.len() - 1];
        }
        let f = (t - x[k - 1]) / (x[k] - x[k - 1]);
        y[k - 1] + f * (y[k] - y[k - 1])
    }

    /// Duration \[s\].
    pub fn duration_s(&self) -> f64 {
        self.time_s[self.time_s.len() - 1] - self.time_s[0]
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse_resolve_and_describe() {
        #[derive(Deserialize)]
        struct Doc {
            sources: Vec<SourceSpec>,
        }
        let d: Doc = toml::from_str(
            "[[sources]]\nkind = \"builtin\"\n\
             [[sources]]\nkind = \"speed_elevation\"\nspeed = \"s.csv\"\n\
             [[sources]]\nkind = \"gpx_track\"\npath = \"/abs/t.gpx\"\nend = \"loop\"\n",
        )
        .unwrap();
        let mut s = d.sources;
        assert_eq!(s[0], SourceSpec::default());
        assert_eq!(s[2].end(), SequenceEnd::Loop);
        for x in &mut s {
            x.resolve_paths(Path::new("/cfg"));
        }
        assert_eq!(s[1].paths(), vec![Path::new("/cfg/s.csv")]);
        assert_eq!(s[2].paths(), vec![Path::new("/abs/t.gpx")]);
        assert!(
            s[1].describe().contains("built-in Appalachian"),
            "{}",
            s[1].describe()
        );
        assert!(s[2].describe().ends_with("(loop)"));
        // unknown kinds and keys are refused
        assert!(toml::from_str::<Doc>("[[sources]]\nkind = \"ulog\"\n").is_err());
        assert!(toml::from_str::<Doc>("[[sources]]\nkind = \"builtin\"\npath = \"x\"\n").is_err());
    }

    #[test]
    fn power_trace_reads_and_refuses() {
        let f = Path::new("p.csv");
        let t =
            OperatingTrace::from_csv_str("time_s,motor_power_w,gamma_deg\n0,100,0\n2,120,2\n", f)
                .unwrap();
        assert_eq!(t.at(&t.motor_power_w, 1.0), 110.0);
        assert_eq!(t.at(&t.gamma_deg, 5.0), 2.0);
        assert!(t.speed_mps.is_none());
        let err = |text: &str| {
            OperatingTrace::from_csv_str(text, f)
                .unwrap_err()
                .to_string()
        };
        assert!(err("time_s,gamma_deg\n0,0\n1,0\n").contains("motor_power_w"));
        let e = err("time_s,motor_power_w,gamma_deg\n0,100,0\n1,-5,0\n");
        assert!(e.contains("p.csv:3") && e.contains("negative"), "{e}");
        assert!(err("time_s,motor_power_w,gamma_deg\n0,100,95\n1,1,0\n").contains("90"));
        assert!(err("time_s,motor_power_w,gamma_deg\n1,100,0\n0,1,0\n").contains("time_s"));
    }

    #[test]
    fn gpx_track_gives_speed_and_profile() {
        // three points 0.001 deg of latitude apart (111.2 m), 10 s apart
        let mut text = String::from(
            "<?xml version=\"1.0\"?><gpx version=\"1.1\" creator=\"t\" \
             xmlns=\"http://www.topografix.com/GPX/1/1\"><trk><trkseg>",
        );
        for k in 0..3 {
            text.push_str(&format!(
                "<trkpt lat=\"{}\" lon=\"0\"><ele>{}</ele><time>2026-01-01T00:00:{:02}Z</time></trkpt>",
                0.001 * k as f64,
                100.0 + k as f64,
                10 * k
            ));
        }
        text.push_str("</trkseg></trk></gpx>");
        let (trace, profile) = read_gpx_track_from(text.as_bytes(), Path::new("t.gpx")).unwrap();
        assert_eq!(trace.time_s(), &[0.0, 10.0, 20.0]);
        let step = haversine_m(0.0, 0.0, 0.001, 0.0);
        for v in trace.speed_mps() {
            assert!((v - step / 10.0).abs() < 1e-9);
        }
        assert_eq!(profile.elevation_m(), &[100.0, 101.0, 102.0]);
        // a point without time is refused, named
        let bad = text.replacen("<time>2026-01-01T00:00:10Z</time>", "", 1);
        let e = read_gpx_track_from(bad.as_bytes(), Path::new("t.gpx"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("t.gpx") && e.contains("track point 2") && e.contains("no time"),
            "{e}"
        );
    }
}

//! Speed traces of the ground vehicle that the sUAV follows (paper Section 5.1: the EPA
//! Highway cycle, concatenated nine times).

use super::table::{Table, check_increasing, input_error, read_text};
use crate::Result;
use std::path::{Path, PathBuf};

/// The EPA HWFET trace shipped in the project's `data/` folder (public domain; see
/// `data/README.md`), embedded so that the default mission needs no file.
pub const HWFET_CSV: &str = include_str!("../../../../data/hwfet_1hz.csv");

/// Metres per second in one mile per hour (exact).
pub const MPS_PER_MPH: f64 = 0.44704;

/// A speed trace: strictly increasing times and non-negative speeds.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeedTrace {
    source: PathBuf,
    time_s: Vec<f64>,
    speed_mps: Vec<f64>,
}

impl SpeedTrace {
    /// The embedded EPA HWFET trace (766 samples, 0 to 765 s).
    pub fn hwfet() -> Result<Self> {
        Self::from_csv_str(HWFET_CSV, Path::new("<embedded data/hwfet_1hz.csv>"))
    }

    /// Reads a CSV file with a `time_s` column and a `speed_mps` or `speed_mph` column
    /// (`speed_mps` is used when both are present; other columns are ignored).
    pub fn from_csv_path(path: &Path) -> Result<Self> {
        Self::from_csv_str(&read_text(path)?, path)
    }

    /// Parses CSV text; `file` names it in errors.
    pub fn from_csv_str(text: &str, file: &Path) -> Result<Self> {
        let t = Table::parse(text, file)?;
        let (tc, _) = t.find(&["time_s"]).ok_or_else(|| {
            input_error(
                file,
                Some(1),
                format!("no `time_s` column among the headers `{}`", t.headers()),
            )
        })?;
        let (sc, sname) = t.find(&["speed_mps", "speed_mph"]).ok_or_else(|| {
            input_error(
                file,
                Some(1),
                format!(
                    "no `speed_mps` or `speed_mph` column among the headers `{}`",
                    t.headers()
                ),
            )
        })?;
        let time = t.column(tc, "time_s")?;
        let speed = t.column(sc, &sname)?;
        check_increasing(t.file(), "time_s", &time)?;
        if let Some(&(line, v)) = speed.iter().find(|(_, v)| *v < 0.0) {
            return Err(input_error(
                file,
                Some(line),
                format!("negative speed `{sname}` = {v}"),
            ));
        }
        if time.len() < 2 {
            return Err(input_error(
                file,
                None,
                "a speed trace needs at least two samples",
            ));
        }
        let factor = if sname == "speed_mph" {
            MPS_PER_MPH
        } else {
            1.0
        };
        Ok(Self {
            source: file.to_path_buf(),
            time_s: time.iter().map(|&(_, t)| t).collect(),
            speed_mps: speed.iter().map(|&(_, v)| v * factor).collect(),
        })
    }

    /// A trace from vectors (times strictly increasing, speeds finite and non-negative).
    pub fn new(source: &str, time_s: Vec<f64>, speed_mps: Vec<f64>) -> Result<Self> {
        let file = Path::new(source);
        if time_s.len() != speed_mps.len() || time_s.len() < 2 {
            return Err(input_error(
                file,
                None,
                "a speed trace needs at least two samples and as many speeds as times",
            ));
        }
        let t: Vec<(usize, f64)> = time_s.iter().copied().enumerate().collect();
        if let Some((k, v)) = t.iter().find(|(_, v)| !v.is_finite()) {
            return Err(input_error(file, None, format!("time {k} is {v}")));
        }
        check_increasing(file, "time_s", &t)?;
        if let Some((k, v)) = speed_mps
            .iter()
            .enumerate()
            .find(|(_, v)| !(**v >= 0.0 && v.is_finite()))
        {
            return Err(input_error(
                file,
                None,
                format!("speed {k} is {v}, not a finite non-negative number"),
            ));
        }
        Ok(Self {
            source: file.to_path_buf(),
            time_s,
            speed_mps,
        })
    }

    /// Where the trace came from (a path, or a description of embedded data).
    pub fn source(&self) -> &Path {
        &self.source
    }

    /// The sample times \[s\].
    pub fn time_s(&self) -> &[f64] {
        &self.time_s
    }

    /// The speeds \[m/s\].
    pub fn speed_mps(&self) -> &[f64] {
        &self.speed_mps
    }

    /// Duration from the first to the last sample \[s\].
    pub fn duration_s(&self) -> f64 {
        self.time_s[self.time_s.len() - 1] - self.time_s[0]
    }

    /// Distance by trapezoidal integration \[m\].
    pub fn distance_m(&self) -> f64 {
        self.time_s
            .windows(2)
            .zip(self.speed_mps.windows(2))
            .map(|(t, v)| 0.5 * (v[0] + v[1]) * (t[1] - t[0]))
            .sum()
    }

    /// Mean speed over the duration (distance / duration) \[m/s\].
    pub fn mean_speed_mps(&self) -> f64 {
        self.distance_m() / self.duration_s()
    }

    /// Highest speed \[m/s\].
    pub fn max_speed_mps(&self) -> f64 {
        self.speed_mps.iter().copied().fold(0.0, f64::max)
    }

    /// The trace flown `n` times back to back (`n >= 1`): each copy after the first drops its
    /// first sample, which would duplicate the last sample of the copy before (so nine HWFET
    /// cycles give 6886 samples over 6885 s).
    pub fn repeat(&self, n: usize) -> Self {
        let d = self.duration_s();
        let t0 = self.time_s[0];
        let mut time_s = self.time_s.clone();
        let mut speed_mps = self.speed_mps.clone();
        for k in 1..n.max(1) {
            let off = d * k as f64;
            for (t, v) in self.time_s.iter().zip(&self.speed_mps).skip(1) {
                time_s.push(t0 + (t - t0) + off);
                speed_mps.push(*v);
            }
        }
        Self {
            source: self.source.clone(),
            time_s,
            speed_mps,
        }
    }

    /// The speed at time `t` by linear interpolation, held constant outside the trace.
    pub fn speed_at(&self, t: f64) -> f64 {
        interp(&self.time_s, &self.speed_mps, t)
    }
}

/// Linear interpolation of `(xs, ys)` at `x` (xs strictly increasing), constant outside.
pub(crate) fn interp(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let n = xs.len();
    if n == 0 {
        return f64::NAN;
    }
    if x <= xs[0] {
        return ys[0];
    }
    if x >= xs[n - 1] {
        return ys[n - 1];
    }
    let k = xs.partition_point(|&v| v <= x).clamp(1, n - 1);
    let (x0, x1, y0, y1) = (xs[k - 1], xs[k], ys[k - 1], ys[k]);
    y0 + (y1 - y0) * (x - x0) / (x1 - x0)
}

//! Elevation profiles along the ground path (paper Section 5.1: the climb angle follows a road
//! elevation profile), from CSV or GPX, with the smoothing and the climb angle `gamma` as the
//! angle of the smoothed profile.

use super::table::{Table, check_increasing, input_error, read_bytes, read_capped, read_text};
use super::trace::interp;
use crate::Result;
use std::path::{Path, PathBuf};

/// The default terrain (USGS DEM of the Appalachians, public domain; see `data/README.md`),
/// embedded so that the default mission needs no file.
pub const APPALACHIAN_CSV: &str = include_str!("../../../../data/appalachian_survey_profile.csv");

/// Mean Earth radius used for distances between GPX points \[m\] (IUGG mean radius).
pub const EARTH_RADIUS_M: f64 = 6_371_008.8;

/// An elevation profile: strictly increasing distances along the path and elevations.
#[derive(Debug, Clone, PartialEq)]
pub struct ElevationProfile {
    source: PathBuf,
    distance_m: Vec<f64>,
    elevation_m: Vec<f64>,
}

impl ElevationProfile {
    /// The embedded default terrain profile (7345 points, 220.5 km).
    pub fn appalachian() -> Result<Self> {
        Self::from_csv_str(
            APPALACHIAN_CSV,
            Path::new("<embedded data/appalachian_survey_profile.csv>"),
        )
    }

    /// Reads a profile, choosing the reader by extension and content: GPX for a `.gpx` file
    /// or one that starts like XML (`<?xml` or `<gpx`, whatever its name), CSV otherwise.
    pub fn from_path(path: &Path) -> Result<Self> {
        let is_gpx = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("gpx"));
        let bytes = read_bytes(path)?;
        if is_gpx || super::sniff::looks_like_xml(&bytes) {
            Self::from_gpx_bytes(&bytes, path)
        } else {
            let text = String::from_utf8(bytes)
                .map_err(|e| input_error(path, None, format!("not UTF-8 text: {e}")))?;
            Self::from_csv_str(&text, path)
        }
    }

    /// Reads a CSV file with `distance_m` and `elevation_m` columns (others are ignored).
    pub fn from_csv_path(path: &Path) -> Result<Self> {
        Self::from_csv_str(&read_text(path)?, path)
    }

    /// Parses CSV text; `file` names it in errors.
    pub fn from_csv_str(text: &str, file: &Path) -> Result<Self> {
        let t = Table::parse(text, file)?;
        let find = |name: &str| {
            t.find(&[name]).ok_or_else(|| {
                input_error(
                    file,
                    Some(1),
                    format!("no `{name}` column among the headers `{}`", t.headers()),
                )
            })
        };
        let (dc, _) = find("distance_m")?;
        let (ec, _) = find("elevation_m")?;
        let d = t.column(dc, "distance_m")?;
        let e = t.column(ec, "elevation_m")?;
        check_increasing(file, "distance_m", &d)?;
        if d.len() < 2 {
            return Err(input_error(
                file,
                None,
                "a profile needs at least two points",
            ));
        }
        Ok(Self {
            source: file.to_path_buf(),
            distance_m: d.iter().map(|&(_, x)| x).collect(),
            elevation_m: e.iter().map(|&(_, x)| x).collect(),
        })
    }

    /// Reads a GPX file: the points of all track segments in order (or, without tracks, of all
    /// routes), distance by haversine on a sphere of radius [`EARTH_RADIUS_M`]. Every point must
    /// have an elevation. Consecutive points at the same position (a stop) are merged, keeping
    /// the first (project's choice: a GPX log cannot be edited by hand as easily as a CSV).
    pub fn from_gpx_path(path: &Path) -> Result<Self> {
        Self::from_gpx_bytes(&read_bytes(path)?, path)
    }

    /// Parses GPX from a reader (at most [`super::MAX_DATA_FILE_BYTES`]); `file` names it in
    /// errors.
    pub fn from_gpx_reader<R: std::io::Read>(reader: R, file: &Path) -> Result<Self> {
        Self::from_gpx_bytes(&read_capped(reader, file)?, file)
    }

    /// Parses GPX bytes; `file` names it in errors, which give the line and the point.
    fn from_gpx_bytes(bytes: &[u8], file: &Path) -> Result<Self> {
        let (g, lines) = super::gpxfile::parse(bytes, file)?;
        let mut points: Vec<&gpx::Waypoint> = g
            .tracks
            .iter()
            .flat_map(|t| &t.segments)
            .flat_map(|s| &s.points)
            .collect();
        let mut kind = "track point";
        if points.is_empty() {
            points = g.routes.iter().flat_map(|r| &r.points).collect();
            kind = "route point";
        }
        if points.len() < 2 {
            return Err(input_error(
                file,
                None,
                format!(
                    "a profile needs at least two track or route points, found {}",
                    points.len()
                ),
            ));
        }
        let n = points.len();
        let line = |k: usize| {
            if kind == "track point" {
                lines.track(k, n)
            } else {
                lines.route(k, n)
            }
        };
        let mut distance_m = Vec::with_capacity(points.len());
        let mut elevation_m = Vec::with_capacity(points.len());
        let mut prev: Option<(f64, f64)> = None;
        let mut s = 0.0;
        for (k, w) in points.iter().enumerate() {
            let p = w.point();
            let (lon, lat) = (p.x(), p.y());
            let ele = w.elevation.ok_or_else(|| {
                input_error(
                    file,
                    line(k),
                    format!("{kind} {} (lat {lat}, lon {lon}) has no elevation", k + 1),
                )
            })?;
            if !ele.is_finite() || !lat.is_finite() || !lon.is_finite() {
                return Err(input_error(
                    file,
                    line(k),
                    format!(
                        "{kind} {} is not finite (lat {lat}, lon {lon}, ele {ele})",
                        k + 1
                    ),
                ));
            }
            if let Some((lat0, lon0)) = prev {
                let step = haversine_m(lat0, lon0, lat, lon);
                if step <= 0.0 {
                    continue;
                }
                s += step;
            }
            prev = Some((lat, lon));
            distance_m.push(s);
            elevation_m.push(ele);
        }
        if distance_m.len() < 2 {
            return Err(input_error(
                file,
                None,
                "all points are at the same position",
            ));
        }
        Ok(Self {
            source: file.to_path_buf(),
            distance_m,
            elevation_m,
        })
    }

    /// A profile from vectors (distances strictly increasing, all finite).
    pub fn new(source: &str, distance_m: Vec<f64>, elevation_m: Vec<f64>) -> Result<Self> {
        let file = Path::new(source);
        if distance_m.len() != elevation_m.len() || distance_m.len() < 2 {
            return Err(input_error(
                file,
                None,
                "a profile needs at least two points and as many elevations as distances",
            ));
        }
        if distance_m
            .iter()
            .chain(&elevation_m)
            .any(|v| !v.is_finite())
        {
            return Err(input_error(
                file,
                None,
                "a distance or elevation is not finite",
            ));
        }
        let d: Vec<(usize, f64)> = distance_m.iter().copied().enumerate().collect();
        check_increasing(file, "distance_m", &d)?;
        Ok(Self {
            source: file.to_path_buf(),
            distance_m,
            elevation_m,
        })
    }

    /// Where the profile came from.
    pub fn source(&self) -> &Path {
        &self.source
    }

    /// Distances along the path \[m\].
    pub fn distance_m(&self) -> &[f64] {
        &self.distance_m
    }

    /// Elevations \[m\].
    pub fn elevation_m(&self) -> &[f64] {
        &self.elevation_m
    }

    /// Length from the first to the last point \[m\].
    pub fn length_m(&self) -> f64 {
        self.distance_m[self.distance_m.len() - 1] - self.distance_m[0]
    }

    /// The profile resampled every `step_m` from its start (linear interpolation) and smoothed
    /// by a centred moving average `window_m` wide (shrunk at the ends so that it stays
    /// centred); the climb angle is then the angle of this smoothed profile.
    pub fn smoothed(&self, step_m: f64, window_m: f64) -> SmoothedProfile {
        let d0 = self.distance_m[0];
        let len = self.length_m();
        let n = ((len / step_m).floor() as usize).max(1);
        let step = len / n as f64;
        let raw: Vec<f64> = (0..=n)
            .map(|k| interp(&self.distance_m, &self.elevation_m, d0 + step * k as f64))
            .collect();
        let half = ((window_m / step) / 2.0).round() as usize;
        let elevation_m = centred_mean(&raw, half);
        SmoothedProfile {
            step_m: step,
            elevation_m,
        }
    }
}

/// The relative overshoot of a profile's end that [`SmoothedProfile::fold`] takes for the end
/// (and [`super::Mission::summary`] for one pass).
pub const FOLD_TOLERANCE: f64 = 1e-9;

/// A profile on a uniform distance grid from 0, smoothed: elevation and climb angle at any
/// distance flown, flown back and forth when the distance exceeds its length.
#[derive(Debug, Clone, PartialEq)]
pub struct SmoothedProfile {
    step_m: f64,
    elevation_m: Vec<f64>,
}

impl SmoothedProfile {
    /// Length of the profile \[m\].
    pub fn length_m(&self) -> f64 {
        self.step_m * (self.elevation_m.len() - 1) as f64
    }

    /// The position on the profile and the direction of flight (+1 outward, -1 back) at
    /// distance flown `s`: the profile is flown back and forth (project's choice, for missions
    /// longer than the profile).
    ///
    /// A distance beyond the end by no more than [`FOLD_TOLERANCE`] of the length (rounding:
    /// a profile read from GPX is the same route as its CSV to 1e-12, not to the bit) is the
    /// end itself, flown outward.
    pub fn fold(&self, s: f64) -> (f64, f64) {
        let l = self.length_m();
        if s >= l && s <= l * (1.0 + FOLD_TOLERANCE) {
            return (l, 1.0);
        }
        let u = s.rem_euclid(2.0 * l);
        if u <= l {
            (u, 1.0)
        } else {
            (2.0 * l - u, -1.0)
        }
    }

    /// Elevation at distance flown `s` \[m\].
    pub fn elevation_at(&self, s: f64) -> f64 {
        let (x, _) = self.fold(s);
        let k = x / self.step_m;
        let n = self.elevation_m.len() - 1;
        let i = (k.floor() as usize).min(n - 1);
        let f = k - i as f64;
        self.elevation_m[i] * (1.0 - f) + self.elevation_m[i + 1] * f
    }

    /// Climb angle at distance flown `s` \[deg\]: `atan(dh/ds)` of the smoothed profile in the
    /// direction of flight, the slope taken on the grid interval holding `s`.
    pub fn gamma_deg_at(&self, s: f64) -> f64 {
        let (x, dir) = self.fold(s);
        let n = self.elevation_m.len() - 1;
        let i = ((x / self.step_m).floor() as usize).min(n - 1);
        let slope = (self.elevation_m[i + 1] - self.elevation_m[i]) / self.step_m;
        (dir * slope).atan().to_degrees()
    }
}

/// Centred moving average with half-width `half` samples, the window shrunk symmetrically near
/// the ends.
pub(crate) fn centred_mean(x: &[f64], half: usize) -> Vec<f64> {
    if half == 0 || x.len() < 3 {
        return x.to_vec();
    }
    let mut prefix = Vec::with_capacity(x.len() + 1);
    prefix.push(0.0);
    for v in x {
        let last = prefix[prefix.len() - 1];
        prefix.push(last + v);
    }
    let n = x.len();
    (0..n)
        .map(|i| {
            let h = half.min(i).min(n - 1 - i);
            let (a, b) = (i - h, i + h + 1);
            (prefix[b] - prefix[a]) / (b - a) as f64
        })
        .collect()
}

/// Great-circle distance between two WGS-84 points on a sphere \[m\].
pub fn haversine_m(lat1_deg: f64, lon1_deg: f64, lat2_deg: f64, lon2_deg: f64) -> f64 {
    let (p1, p2) = (lat1_deg.to_radians(), lat2_deg.to_radians());
    let dp = p2 - p1;
    let dl = (lon2_deg - lon1_deg).to_radians();
    let a = (dp / 2.0).sin().powi(2) + p1.cos() * p2.cos() * (dl / 2.0).sin().powi(2);
    2.0 * EARTH_RADIUS_M * a.sqrt().min(1.0).asin()
}

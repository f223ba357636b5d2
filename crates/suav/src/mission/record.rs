//! A built mission as a record: read back from the `mission.csv` that `suav mission` and
//! `suav solve` write (so a solve can take the folder `suav mission` wrote, its chain as
//! built), its fingerprint (recorded in every output), and the notes on a thin chain.

use super::table::{Table, input_error, read_text};
use super::{Mission, Segment, SequenceEnd};
use crate::Result;
use sdcoc::markov::EstimatedChain;
use sha2::{Digest, Sha256};
use std::path::Path;

/// A cell holding fewer samples than this is reported as thin ([`thin_chain_warnings`]).
pub const THIN_CELL_SAMPLES: usize = 5;
/// A row estimated from fewer transitions than this is reported as thin.
pub const THIN_ROW_TRANSITIONS: u64 = 10;

/// The columns of `mission.csv`, in order.
pub const MISSION_CSV_COLUMNS: [&str; 9] = [
    "t_s",
    "speed_mps",
    "accel_mps2",
    "gamma_deg",
    "gamma_rate_degps",
    "altitude_m",
    "rho_kgpm3",
    "thrust_n",
    "motor_power_w",
];

impl Mission {
    /// Reads a `mission.csv` (the columns [`MISSION_CSV_COLUMNS`]; `NaN` allowed where a
    /// source gives no value, `motor_power_w` and `gamma_deg` must be finite). One segment;
    /// the time step is the first interval.
    pub fn from_mission_csv(path: &Path) -> Result<Self> {
        let text = read_text(path)?;
        let t = Table::parse(&text, path)?;
        let mut cols = Vec::with_capacity(MISSION_CSV_COLUMNS.len());
        for name in MISSION_CSV_COLUMNS {
            let (c, n) = t.find(&[name]).ok_or_else(|| {
                input_error(
                    path,
                    Some(1),
                    format!("no `{name}` column among the headers `{}`", t.headers()),
                )
            })?;
            let values: Vec<f64> = if matches!(name, "t_s" | "motor_power_w" | "gamma_deg") {
                t.column(c, &n)?.into_iter().map(|(_, v)| v).collect()
            } else {
                t.column_or_nan(c, &n)?
            };
            cols.push(values);
        }
        let n = cols[0].len();
        if n < 2 {
            return Err(input_error(
                path,
                None,
                "a mission needs at least two samples",
            ));
        }
        let dt = cols[0][1] - cols[0][0];
        if dt.is_nan() || dt <= 0.0 {
            return Err(input_error(path, Some(3), "`t_s` must increase"));
        }
        let mut it = cols.into_iter();
        let mut next = || it.next().unwrap_or_default();
        let (t_s, speed_mps, accel_mps2, gamma_deg, gamma_rate_degps) =
            (next(), next(), next(), next(), next());
        let (altitude_m, rho_kgpm3, thrust_n, motor_power_w) = (next(), next(), next(), next());
        let distance_m = super::distance_flown(&speed_mps, dt);
        Ok(Self {
            vehicle_speed_mps: vec![f64::NAN; n],
            distance_m,
            gamma_zero: gamma_deg.iter().all(|&g| g == 0.0),
            t_s,
            speed_mps,
            accel_mps2,
            gamma_deg,
            gamma_rate_degps,
            altitude_m,
            rho_kgpm3,
            thrust_n,
            motor_power_w,
            time_step_s: dt,
            profile_length_m: 0.0,
            speed_source: path.to_path_buf(),
            elevation_source: path.to_path_buf(),
            segments: vec![Segment {
                start: 0,
                len: n,
                source: format!("mission.csv: {}", path.display()),
                end: SequenceEnd::Stop,
            }],
        })
    }

    /// SHA-256 (hex) of what the chain is counted from: the `(P_M, gamma)` samples (`f64`
    /// little-endian) and each segment's bounds and end. Equal fingerprints, equal chains
    /// for equal chain settings.
    pub fn fingerprint(&self) -> String {
        let mut h = Sha256::new();
        for (p, g) in self.motor_power_w.iter().zip(&self.gamma_deg) {
            h.update(p.to_le_bytes());
            h.update(g.to_le_bytes());
        }
        for s in &self.segments {
            h.update((s.start as u64).to_le_bytes());
            h.update((s.len as u64).to_le_bytes());
            h.update([u8::from(s.end == SequenceEnd::Loop)]);
        }
        h.finalize().iter().map(|b| format!("{b:02x}")).collect()
    }
}

/// A note when some samples need more motor power than the fuel cell (at their climb angle)
/// and the battery (at `SOC_max`, within its current limit) can supply together: no control
/// flies them, so a policy solved for this mission leaves G there whatever it does.
pub fn unflyable_warning(params: &crate::params::SuavParams, mission: &Mission) -> Option<String> {
    use crate::components::{battery, fuel_cell};
    let b = &params.battery;
    let battery_w =
        battery::max_power_w(b, params.limits.soc_max).min(battery::current_limited_power_w(b));
    let over: Vec<(f64, f64, f64)> = mission
        .motor_power_w
        .iter()
        .zip(&mission.gamma_deg)
        .zip(&mission.t_s)
        .filter_map(|((&p, &g), &t)| {
            let supply = fuel_cell::max_load_power_w(&params.fuel_cell, g) + battery_w;
            (p > supply).then_some((t, p, supply))
        })
        .collect();
    let &(t, p, supply) = over
        .iter()
        .max_by(|a, b| (a.1 - a.2).total_cmp(&(b.1 - b.2)))?;
    Some(format!(
        "{} of {} samples need more motor power than the fuel cell and the battery can supply \
         together (worst at t = {t:.0} s: {p:.0} W against {supply:.0} W): no control flies them",
        over.len(),
        mission.len()
    ))
}

/// Notes on a thin chain (the policy's quality rests on it): cells with fewer than
/// [`THIN_CELL_SAMPLES`] samples and rows estimated from fewer than [`THIN_ROW_TRANSITIONS`]
/// transitions, with the counts ([`EstimatedChain::thin_warnings`]); and, when
/// `flight_s` is given, a mission shorter than the flight it plans.
pub fn thin_chain_warnings(
    mission: &Mission,
    chain: &EstimatedChain,
    flight_s: Option<f64>,
) -> Vec<String> {
    let mut out = chain.thin_warnings(THIN_CELL_SAMPLES, THIN_ROW_TRANSITIONS);
    let duration = mission.summary().duration_s;
    if let Some(f) = flight_s
        && f > duration
    {
        out.push(format!(
            "the mission ({duration:.0} s of data) is shorter than the flight it plans \
             ({f:.0} s): the chain is used beyond the conditions it has seen"
        ));
    }
    out
}

/// What the `generator` block of a `chain.json` (written by `suav mission` and `suav solve`)
/// says about the mission its chain was counted from, as a folder of `suav mission` is read
/// back (`solve --mission`, `simulate --mission`). The rest of the block (the tool, sources,
/// summary, fingerprint and the other configuration tables) is not read.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainGenerator {
    /// The `[mission]` settings the chain was built with (`generator.config.mission`).
    pub mission: super::MissionConfig,
    /// The missions pooled in it (`generator.segments`); `None` where the block has none or
    /// they do not read as segments (the samples are then one mission).
    pub segments: Option<Vec<Segment>>,
}

/// `chain.json` as [`ChainGenerator`] reads it.
#[derive(serde::Deserialize)]
struct GeneratedChain {
    generator: GeneratorBlock,
}

#[derive(serde::Deserialize)]
struct GeneratorBlock {
    config: GeneratorConfig,
    #[serde(default)]
    segments: serde_json::Value,
}

#[derive(serde::Deserialize)]
struct GeneratorConfig {
    mission: super::MissionConfig,
}

impl ChainGenerator {
    /// Reads the generator block of the `chain.json` at `path`; an error names the file and
    /// says that a folder written by `suav mission` was expected.
    pub fn read(path: &Path) -> Result<Self> {
        let doc: GeneratedChain = crate::experiment::read_document(
            path,
            "a chain.json with a `generator.config.mission` block (expected a folder written by \
             `suav mission`)",
        )?;
        Ok(Self {
            mission: doc.generator.config.mission,
            segments: serde_json::from_value(doc.generator.segments).ok(),
        })
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn the_generator_block_is_read_and_a_missing_one_named() {
        let t = tempfile::tempdir().unwrap();
        let path = t.path().join("chain.json");
        let read = |text: String| {
            std::fs::write(&path, text).unwrap();
            ChainGenerator::read(&path)
        };
        let mission = serde_json::to_value(super::super::MissionConfig::default()).unwrap();
        let seg = serde_json::json!([{"start": 0, "len": 3, "source": "a", "end": "stop"}]);
        let text = serde_json::json!({
            "states": [],
            "generator": {"tool": "suav", "segments": seg, "config": {"mission": mission, "grid": {}}},
        });
        let g = read(text.to_string()).unwrap();
        assert_eq!(g.mission, super::super::MissionConfig::default());
        assert_eq!(g.segments.unwrap()[0].len, 3);
        // Segments that do not read are left out; a missing mission block is an error.
        let text =
            serde_json::json!({"generator": {"segments": 1, "config": {"mission": mission}}});
        assert!(read(text.to_string()).unwrap().segments.is_none());
        let e = read("{\"states\": []}".into()).unwrap_err().to_string();
        assert!(
            e.contains("chain.json") && e.contains("generator.config.mission"),
            "{e}"
        );
        assert!(read("{".into()).is_err());
    }
}

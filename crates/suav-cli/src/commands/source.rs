//! The mission-source flags shared by every command that builds a mission (`mission`,
//! `solve`, `compare`, `reproduce`, `accuracy`): given, they replace the configuration's
//! `[[mission.sources]]` (see `suav::mission::SourceSpec`).

use clap::Args;
use std::path::PathBuf;
use suav::mission::{SequenceEnd, SourceSpec};

/// Where the mission comes from (overrides `[[mission.sources]]` of the configuration).
#[derive(Debug, Clone, Default, Args)]
pub struct SourceArgs {
    /// Speed trace CSV (`time_s` with `speed_mps` or `speed_mph`; default: the EPA HWFET).
    #[arg(long, value_name = "CSV")]
    pub speed: Option<PathBuf>,
    /// Elevation profile, CSV (`distance_m`, `elevation_m`) or GPX with elevations (default:
    /// the Appalachian terrain profile).
    #[arg(long, value_name = "CSV|GPX")]
    pub elevation: Option<PathBuf>,
    /// A GPX track with times: speed and route from the track itself (repeatable: the tracks
    /// are pooled into one chain).
    #[arg(long, value_name = "GPX")]
    pub gpx_track: Vec<PathBuf>,
    /// Measured operating variables: CSV with `time_s`, `motor_power_w`, `gamma_deg`
    /// (repeatable: pooled).
    #[arg(long, value_name = "CSV")]
    pub power_trace: Vec<PathBuf>,
    /// A PX4 flight log (ULog): its longest forward-flight segment (repeatable: pooled).
    #[arg(long, value_name = "ULG")]
    pub ulog: Vec<PathBuf>,
    /// The missions are flown in a loop: each one's last sample is followed by its first
    /// (default: nothing follows it).
    #[arg(long)]
    pub loop_mission: bool,
}

impl SourceArgs {
    /// The sources the flags give (empty when none is given).
    pub fn sources(&self) -> Vec<SourceSpec> {
        let end = if self.loop_mission {
            SequenceEnd::Loop
        } else {
            SequenceEnd::Stop
        };
        let mut out = Vec::new();
        if self.speed.is_some() || self.elevation.is_some() {
            out.push(SourceSpec::SpeedElevation {
                speed: self.speed.clone(),
                elevation: self.elevation.clone(),
                end,
            });
        }
        out.extend(self.gpx_track.iter().map(|p| SourceSpec::GpxTrack {
            path: p.clone(),
            end,
        }));
        out.extend(self.power_trace.iter().map(|p| SourceSpec::PowerTrace {
            path: p.clone(),
            end,
        }));
        out.extend(self.ulog.iter().map(|p| SourceSpec::Px4Ulog {
            path: p.clone(),
            segments: suav::mission::flight::LogSegments::Longest,
            end,
        }));
        out
    }

    /// Applies the flags to `cfg`: the given sources replace the configuration's (paths as
    /// given, relative to the working directory); `--loop-mission` alone sets every
    /// configured source's end to `loop`.
    pub fn apply(&self, cfg: &mut suav::Config) {
        let given = self.sources();
        if !given.is_empty() {
            cfg.mission.sources = given;
        } else if self.loop_mission {
            if cfg.mission.sources.is_empty() {
                cfg.mission.sources.push(SourceSpec::default());
            }
            cfg.mission.sources = std::mem::take(&mut cfg.mission.sources)
                .into_iter()
                .map(|s| s.with_end(SequenceEnd::Loop))
                .collect();
        }
    }
}

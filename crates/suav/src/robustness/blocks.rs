//! The blocks of the data-sufficiency study: the mission's samples cut into the cycles of one
//! source or the logs of a pooled mission ([`BlockKind`]), the chain counted from some of them,
//! and the block-bootstrap draws.

use super::{StudyConfig, bad};
use crate::experiment::Setup;
use crate::{Config, Result};
use rand::RngExt;
use sdcoc::markov::{Binning, EstimatedChain, Prior, SequenceEnd};
use serde::Serialize;

/// What the blocks of the study are.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BlockKind {
    /// The repetitions of a one-source mission's cycle (`[mission] repetitions`): blocks of
    /// equal length, joined end to start in the mission.
    Cycles,
    /// The logs of a pooled mission (its segments: one per source, or per forward-flight
    /// segment of a PX4 log), each counted as its own sequence with its own end.
    Logs,
}

impl BlockKind {
    /// What a block is called in tables and captions: `cycles` or `logs` (the serialized
    /// name).
    pub fn label(self) -> &'static str {
        match self {
            BlockKind::Cycles => "cycles",
            BlockKind::Logs => "logs",
        }
    }
}

/// The mission's samples cut into blocks.
pub(super) struct Blocks {
    /// Cycles of one source, or logs.
    pub(super) kind: BlockKind,
    /// Per block, the samples whose transitions it counts (a cycle's range includes the
    /// next cycle's first sample, where the mission joins them).
    pub(super) counted: Vec<std::ops::Range<usize>>,
    /// Per block, the samples its held-out replay flies.
    pub(super) replayed: Vec<std::ops::Range<usize>>,
    /// Per block, what follows its last counted sample.
    ends: Vec<SequenceEnd>,
}

impl Blocks {
    /// Transitions counted in block `b` (a log flown in a loop counts its last sample's
    /// transition to its first too).
    pub(super) fn transitions(&self, b: usize) -> usize {
        self.counted[b].len() - 1 + usize::from(self.ends[b] == SequenceEnd::Loop)
    }
}

/// The chain of the blocks `picked` of `samples` (each counted as its own sequence) on the
/// cells `axes`, with `prior`.
pub(super) fn chain_of(
    samples: &[Vec<f64>],
    blocks: &Blocks,
    picked: &[usize],
    axes: &[(&str, Binning)],
    prior: &Prior,
) -> Result<EstimatedChain> {
    let seqs: Vec<(&[Vec<f64>], SequenceEnd)> = picked
        .iter()
        .map(|&b| (&samples[blocks.counted[b].clone()], blocks.ends[b]))
        .collect();
    Ok(EstimatedChain::from_sequences_with(axes, &seqs, prior)?)
}

/// The number of blocks the study cuts the mission of `cfg` into, where the configuration
/// alone says it: `mission.repetitions` for one source, one per source for several; `None`
/// where it takes reading the data (a PX4 log whose every forward-flight segment is used: each
/// segment is a log of its own). [`run`] checks the amounts against the blocks it finds.
pub fn blocks_in(cfg: &Config) -> Option<usize> {
    use crate::mission::{SourceSpec, flight::LogSegments};
    let sources = &cfg.mission.sources;
    let every_segment = |s: &SourceSpec| {
        matches!(
            s,
            SourceSpec::Px4Ulog {
                segments: LogSegments::All,
                ..
            }
        )
    };
    if sources.iter().any(every_segment) {
        None
    } else if sources.len() > 1 {
        Some(sources.len())
    } else {
        Some(cfg.mission.repetitions)
    }
}

/// The blocks of the mission of `full`, after checking the study's settings against their
/// number: with one segment, its `mission.repetitions` cycles (at least 2 transitions each);
/// with several, each segment (each with at least 2 transitions).
pub(super) fn blocks_of(full: &Setup, cfg: &Config, study: &StudyConfig) -> Result<Blocks> {
    let segments = &full.mission.segments;
    let cut = if segments.len() > 1 {
        if let Some(s) = segments.iter().find(|s| s.len < 3) {
            return Err(bad(
                "mission",
                s.len,
                &format!(
                    "at least 3 samples in each log ({} has {})",
                    s.source, s.len
                ),
            ));
        }
        Blocks {
            kind: BlockKind::Logs,
            counted: segments.iter().map(|s| s.start..s.start + s.len).collect(),
            replayed: segments.iter().map(|s| s.start..s.start + s.len).collect(),
            ends: segments.iter().map(|s| s.end).collect(),
        }
    } else {
        let blocks = cfg.mission.repetitions;
        let n = full.mission.len();
        let block = (n - 1) / blocks;
        if block < 2 {
            return Err(bad(
                "mission",
                n,
                "at least 2 transitions (3 samples) per repetition",
            ));
        }
        Blocks {
            kind: BlockKind::Cycles,
            counted: (0..blocks)
                .map(|b| b * block..(b + 1) * block + 1)
                .collect(),
            replayed: (0..blocks).map(|b| b * block..(b + 1) * block).collect(),
            ends: vec![SequenceEnd::Stop; blocks],
        }
    };
    study.check(cut.counted.len())?;
    Ok(cut)
}

/// The mission's samples as the coordinates of the chain of `full` (`P_M`, and `gamma` when
/// the chain has two axes).
pub(super) fn chain_coordinates(full: &Setup) -> Vec<Vec<f64>> {
    full.mission_samples()
        .iter()
        .map(|o| {
            if full.chain.grid().n_axes() == 1 {
                vec![o.p_m_w]
            } else {
                vec![o.p_m_w, o.gamma_deg]
            }
        })
        .collect()
}

/// The cells of the full-data chain, as the binning every case's chain is counted on.
pub(super) fn cells_of(full: &Setup) -> Vec<(&str, Binning)> {
    full.chain
        .grid()
        .axes()
        .iter()
        .map(|a| (a.name(), Binning::Edges(a.edges().to_vec())))
        .collect()
}

/// The blocks of each chain of one amount: the first `amount` blocks (`None`), then
/// `resamples` block-bootstrap draws of `amount` blocks from `rng`.
pub(super) fn draws(
    amount: usize,
    resamples: usize,
    blocks: usize,
    rng: &mut rand_chacha::ChaCha8Rng,
) -> Vec<(Option<usize>, Vec<usize>)> {
    let mut draws: Vec<(Option<usize>, Vec<usize>)> = vec![(None, (0..amount).collect())];
    for r in 0..resamples {
        draws.push((
            Some(r),
            (0..amount).map(|_| rng.random_range(0..blocks)).collect(),
        ));
    }
    draws
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_are_cycles_of_one_source_or_logs() {
        use crate::mission::{SourceSpec, flight::LogSegments};
        let mut cfg = Config::default();
        assert_eq!(blocks_in(&cfg), Some(9));
        let speed = |name: &str| SourceSpec::SpeedElevation {
            speed: Some(name.into()),
            elevation: None,
            end: SequenceEnd::Stop,
        };
        cfg.mission.sources = vec![speed("a.csv")];
        assert_eq!(blocks_in(&cfg), Some(9));
        cfg.mission.sources = vec![speed("a.csv"), speed("b.csv"), speed("c.csv")];
        assert_eq!(blocks_in(&cfg), Some(3));
        cfg.mission.sources.push(SourceSpec::Px4Ulog {
            path: "f.ulg".into(),
            segments: LogSegments::All,
            end: SequenceEnd::Stop,
        });
        assert_eq!(blocks_in(&cfg), None);
    }

    /// The label is the serialized name, so tables, captions and `robustness.json` agree.
    #[test]
    fn block_kind_label_is_its_serialized_name() {
        for kind in [BlockKind::Cycles, BlockKind::Logs] {
            let json = serde_json::to_string(&kind).unwrap();
            assert_eq!(json, format!("\"{}\"", kind.label()));
        }
    }
}

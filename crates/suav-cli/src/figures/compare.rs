//! Exit-time distributions of the strategies of `suav compare` (beyond the paper): for each
//! scenario, the share of runs still flying against time, one curve per strategy, and the
//! clairvoyant bound dashed. Read from `compare.json` (in the folder, or in its `compare/`
//! subfolder as `suav reproduce` writes it).

use super::Spec;
use super::draw::{Dash, Panel, Plot, colors, lines_csv};
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use suav::compare::CompareDocument;

/// Where the comparison of a run folder is, if any.
pub(crate) fn compare_json(dir: &Path) -> Option<PathBuf> {
    [
        dir.join("compare.json"),
        dir.join("compare").join("compare.json"),
    ]
    .into_iter()
    .find(|p| p.exists())
}

/// Survival curve of a sample: `(t, share of values > t)`, as steps.
fn survival(mut v: Vec<f64>) -> Vec<(f64, f64)> {
    v.sort_by(f64::total_cmp);
    let n = v.len() as f64;
    let mut pts = vec![(0.0, 1.0)];
    for (i, &t) in v.iter().enumerate() {
        let before = 1.0 - i as f64 / n;
        pts.push((t, before));
        pts.push((t, 1.0 - (i + 1) as f64 / n));
    }
    pts
}

/// The figure `compare_exit_times`.
pub(crate) fn exit_times(dir: &Path) -> Result<Spec> {
    let Some(path) = compare_json(dir) else {
        bail!(
            "no compare.json in {} or {}/compare/",
            dir.display(),
            dir.display()
        );
    };
    let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
    let doc: CompareDocument =
        serde_json::from_slice(&bytes).with_context(|| format!("parsing {}", path.display()))?;
    let mut panels = Vec::new();
    for sc in &doc.scenarios {
        let mut panel = Panel::new(
            &format!(
                "Scenario {} (SOC_0 = {})",
                sc.name,
                crate::io::json_number(sc.soc0)
            ),
            "time t [s]",
            "share of runs still flying",
        );
        panel.y_range = Some((0.0, 1.02));
        for (k, strategy) in sc.strategies.iter().enumerate() {
            let v: Vec<f64> = sc
                .runs
                .iter()
                .filter_map(|r| r.exit_s.get(&strategy.name).copied())
                .collect();
            panel = panel.line(
                &strategy.name,
                survival(v),
                colors::CYCLE[k % colors::CYCLE.len()],
                Dash::Solid,
            );
        }
        let bound: Vec<f64> = sc.runs.iter().map(|r| r.clairvoyant_s).collect();
        panel = panel.line(
            "clairvoyant bound",
            survival(bound),
            colors::GREY,
            Dash::Dashed,
        );
        panels.push(panel);
    }
    if panels.is_empty() {
        bail!("{}: no scenarios", path.display());
    }
    let csv = lines_csv(&panels)?;
    Ok(Spec {
        plot: Plot::new(
            "compare_exit_times",
            "Exit times of the strategies on the same disturbance sequences",
            panels,
            csv,
        ),
        caption: "For each scenario, the share of the Monte Carlo runs still inside the \
                  admissible set against time, for each strategy flown on the same \
                  disturbance sequences (from compare.json); the dashed grey curve is the \
                  clairvoyant upper bound of each sequence. A curve further right flies longer."
            .into(),
        paper_figure: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn survival_steps_down_to_zero() {
        let s = survival(vec![3.0, 1.0, 2.0, 2.0]);
        assert_eq!(s.first(), Some(&(0.0, 1.0)));
        assert_eq!(s.last(), Some(&(3.0, 0.0)));
        assert!(s.windows(2).all(|w| w[1].0 >= w[0].0 && w[1].1 <= w[0].1));
    }
}

//! The accuracy of the predicted flight time (beyond the paper): for each grid of
//! `accuracy.json`, the solver's predicted exit time and the closed-loop Monte Carlo mean with
//! its 95% interval, over the start SOC. Read from `accuracy.json` (in the folder, or in its
//! `accuracy/` subfolder as `suav reproduce` writes it).

use super::Spec;
use super::draw::{Dash, Layer, Panel, Plot, colors};
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use suav::accuracy::AccuracyReport;

/// Where the accuracy study of a run folder is, if any.
pub(crate) fn accuracy_json(dir: &Path) -> Option<PathBuf> {
    [
        dir.join("accuracy.json"),
        dir.join("accuracy").join("accuracy.json"),
    ]
    .into_iter()
    .find(|p| p.exists())
}

/// Reads an `accuracy.json`.
pub(crate) fn read_report(path: &Path) -> Result<AccuracyReport> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_slice(&bytes).with_context(|| format!("parsing {}", path.display()))
}

/// The figure `accuracy_exit_time`: two panels, the exit time over SOC_0 and the
/// relative error of the prediction.
pub(crate) fn exit_time(dir: &Path) -> Result<Spec> {
    let Some(path) = accuracy_json(dir) else {
        bail!(
            "no accuracy.json in {} or {}/accuracy/",
            dir.display(),
            dir.display()
        );
    };
    let doc = read_report(&path)?;
    let mut top = Panel::new(
        "Predicted and flown exit time (delta = 1)",
        "start SOC_0 [-]",
        "exit time [s]",
    );
    top.legend_upper = false;
    let mut bottom = Panel::new(
        "Error of the prediction",
        "start SOC_0 [-]",
        "(predicted - mean) / mean [%]",
    );
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.write_record([
        "grid",
        "soc0",
        "m_fr0_g",
        "p_fc0_w",
        "random",
        "predicted_s",
        "mean_s",
        "ci95_lo_s",
        "ci95_hi_s",
        "inside",
    ])?;
    for (k, g) in doc.grids.iter().enumerate() {
        let color = colors::CYCLE[k % colors::CYCLE.len()];
        let listed: Vec<_> = g.starts.iter().filter(|s| !s.random).collect();
        top.layers.push(Layer::Band {
            label: format!("{}: Monte Carlo 95% interval", g.name),
            points: listed
                .iter()
                .map(|s| (s.x0[0], s.ci95_s[0], s.ci95_s[1]))
                .collect(),
            color,
        });
        top = top
            .line(
                &format!("{}: Monte Carlo mean ({} nodes)", g.name, g.nodes),
                listed.iter().map(|s| (s.x0[0], s.mean_s)).collect(),
                color,
                Dash::Solid,
            )
            .line(
                &format!("{}: predicted V", g.name),
                listed.iter().map(|s| (s.x0[0], s.predicted_s)).collect(),
                color,
                Dash::Dashed,
            );
        bottom = bottom.line(
            &g.name,
            listed
                .iter()
                .map(|s| (s.x0[0], 100.0 * (s.predicted_s - s.mean_s) / s.mean_s))
                .collect(),
            color,
            Dash::Solid,
        );
        for s in &g.starts {
            csv.write_record(&[
                g.name.clone(),
                s.x0[0].to_string(),
                s.x0[1].to_string(),
                s.x0[2].to_string(),
                s.random.to_string(),
                s.predicted_s.to_string(),
                s.mean_s.to_string(),
                s.ci95_s[0].to_string(),
                s.ci95_s[1].to_string(),
                s.inside.to_string(),
            ])?;
        }
    }
    let plot = Plot::new(
        "accuracy_exit_time",
        "Predicted flight time against the closed loop",
        vec![top, bottom],
        csv.into_inner()?,
    );
    Ok(Spec {
        plot,
        caption: format!(
            "The solver's expected exit time V(x0) at delta = 1 (dashed) beside the mean of {} \
             closed-loop runs (solid) and its 95% interval (band), over the start SOC \
             (M_FR,0 = {} g, P_FC,0 = {} W), for each grid; below, the relative error of the \
             prediction. From {}.",
            doc.simulation.runs,
            doc.simulation.m_fr0_g,
            doc.simulation.p_fc0_w,
            path.strip_prefix(dir).unwrap_or(&path).display()
        ),
        paper_figure: None,
    })
}

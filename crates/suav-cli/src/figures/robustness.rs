//! The learning curve of the data-sufficiency study (`suav robustness`): the loss against the
//! full-data policy over the minutes of data, per policy and start, with the range over the
//! resamples as a band.

use super::Spec;
use super::draw::{Dash, Layer, Panel, Plot, colors, lines_csv};
use anyhow::Result;
use suav::robustness::{Study, Variant};

/// The figure `robustness_learning_curve`: one panel per start SOC.
pub(crate) fn learning_curve(study: &Study) -> Result<Spec> {
    let mut panels = Vec::new();
    for &soc in &study.config.starts {
        let mut p = Panel::new(
            &format!("start SOC_0 = {soc}"),
            "minutes of data",
            "loss against the full-data policy [%]",
        );
        for variant in &study.config.variants {
            // The colour of a policy does not depend on which others the study ran.
            let k = Variant::ALL.iter().position(|v| v == variant).unwrap_or(0);
            let color = colors::CYCLE[k % colors::CYCLE.len()];
            let rows: Vec<_> = study
                .summary
                .iter()
                .filter(|r| r.variant == *variant && r.soc0 == soc)
                .collect();
            p.layers.push(Layer::Band {
                label: format!("{}: range over resamples", variant.label()),
                points: rows
                    .iter()
                    .map(|r| (r.minutes, 100.0 * r.loss_range[0], 100.0 * r.loss_range[1]))
                    .collect(),
                color,
            });
            p = p.line(
                &format!("{}: mean", variant.label()),
                rows.iter()
                    .map(|r| (r.minutes, 100.0 * r.loss_mean))
                    .collect(),
                color,
                Dash::Solid,
            );
        }
        panels.push(p);
    }
    let csv = lines_csv(&panels)?;
    Ok(Spec {
        plot: Plot::new(
            "robustness_learning_curve",
            "Loss of the policy over the amount of data",
            panels,
            csv,
        ),
        caption: format!(
            "Loss of the study's policies ({}; delta = 1), flown {} runs in the full-data chain, \
             against the full-data policy, over the minutes of data (the first {} and {} \
             block-bootstrap resamples per amount: mean line, range band).",
            study
                .config
                .variants
                .iter()
                .map(|v| v.label())
                .collect::<Vec<_>>()
                .join(", "),
            study.config.runs,
            study.block_kind.label(),
            study.config.resamples
        ),
        paper_figure: None,
    })
}

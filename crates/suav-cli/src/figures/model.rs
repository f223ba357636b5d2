//! Fig. 2: the polarization curve of one cell, nonlinear (eq. 13) and linearized (eq. 14), and
//! the stack power of both, from `polarization.csv`.

use super::Spec;
use super::draw::{Dash, Panel, Plot, colors, lines_csv};
use anyhow::Result;
use std::path::Path;

/// Fig. 2 from `DIR/polarization.csv`.
pub(crate) fn polarization(dir: &Path) -> Result<Spec> {
    let path = dir.join("polarization.csv");
    let c = super::read_columns(
        &path,
        &[
            "current_density_acm2",
            "voltage_nonlinear_v",
            "voltage_linear_v",
            "stack_power_nonlinear_w",
            "stack_power_w",
        ],
    )?;
    let pts =
        |k: usize| -> Vec<(f64, f64)> { c[0].iter().copied().zip(c[k].iter().copied()).collect() };
    let xlab = "current density i_FC [A/cm²]";
    let v = Panel::new("Cell voltage", xlab, "cell voltage [V]")
        .line("nonlinear (eq. 13)", pts(1), colors::BLUE, Dash::Solid)
        .line("linearized (eq. 14)", pts(2), colors::RED, Dash::Dashed);
    let mut p = Panel::new("Stack power", xlab, "stack power [W]")
        .line("nonlinear", pts(3), colors::BLUE, Dash::Solid)
        .line("linearized", pts(4), colors::RED, Dash::Dashed);
    p.legend_upper = false;
    let panels = vec![v, p];
    let csv = lines_csv(&panels)?;
    Ok(Spec {
        plot: Plot::new(
            "fig02_polarization",
            "Polarization curve of the PEM fuel cell",
            panels,
            csv,
        ),
        caption: "Polarization curve of one cell: voltage against current density, the nonlinear \
                  model (eq. 13) and its linearization (eq. 14, valid above 0.1 A/cm²), and the \
                  stack power of both (the paper shows the voltage only)."
            .into(),
        paper_figure: Some("Fig. 2".into()),
    })
}

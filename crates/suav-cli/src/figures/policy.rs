//! Fig. 6: cross-sections of the control policy of the main solution as heat maps over
//! `(SOC, M_FR)`, at the mission's mean motor power (`gamma` near 0) and at two fuel cell
//! powers: 0 W and the `P_FC` grid node nearest the paper's 302.1 W.

use super::Spec;
use super::draw::{Layer, Panel, Plot};
use anyhow::{Context, Result};
use plotters::style::RGBColor;
use std::path::Path;
use suav::hybrid::Operating;

/// Cells per axis of the heat map.
const RES: (usize, usize) = (60, 70);

/// The paper's `P_FC` of the right-hand cross-section of Fig. 6 [W].
const PAPER_PFC_W: f64 = 302.1;

/// Both cross-sections.
pub(crate) fn cross_sections(dir: &Path) -> Result<Vec<Spec>> {
    let sol_dir = super::main_solution_dir(dir)?;
    let l = crate::folder::load_solution_dir(&sol_dir)
        .with_context(|| format!("loading the solution in {}", sol_dir.display()))?;
    let mission = super::read_columns(&sol_dir.join("mission.csv"), &["motor_power_w"])?;
    let p_m = mission[0].iter().sum::<f64>() / mission[0].len().max(1) as f64;
    let w = suav::experiment::states_of_samples(
        &l.chain,
        &l.cells,
        &[Operating {
            p_m_w: p_m,
            gamma_deg: 0.0,
        }],
    )[0];
    let op = l.problem.operating(w);
    let policy = sdcoc::policy::Policy::from_solution(&l.problem, &l.solution)
        .context("building the policy")?;
    let axes = l.solution.grid.axes();
    let (s0, s1) = (axes[0].min(), axes[0].max());
    let (f0, f1) = (axes[1].min(), axes[1].max());
    let pfc_nodes = axes[2].points();
    let nearest = pfc_nodes
        .iter()
        .copied()
        .min_by(|a, b| (a - PAPER_PFC_W).abs().total_cmp(&(b - PAPER_PFC_W).abs()))
        .unwrap_or(0.0);
    let classes: Vec<(String, RGBColor)> = vec![
        ("u = −1: decrease P_FC".into(), RGBColor(0, 114, 178)),
        ("u = 0: hold P_FC".into(), RGBColor(235, 235, 200)),
        ("u = +1: increase P_FC".into(), RGBColor(213, 94, 0)),
    ];
    let rel = sol_dir
        .strip_prefix(dir)
        .unwrap_or(&sol_dir)
        .display()
        .to_string();
    let mut out = Vec::new();
    for (side, p_fc, paper_pfc) in [("left", 0.0, 0.0), ("right", nearest, PAPER_PFC_W)] {
        let mut cells: Vec<(f64, f64, f64, f64, usize)> = Vec::with_capacity(RES.0 * RES.1);
        let mut w_csv = csv::Writer::from_writer(Vec::new());
        w_csv.write_record([
            "soc",
            "m_fr_g",
            "p_fc_w",
            "p_m_w",
            "gamma_deg",
            "control",
            "u",
        ])?;
        let ds = (s1 - s0) / RES.0 as f64;
        let df = (f1 - f0) / RES.1 as f64;
        for i in 0..RES.0 {
            for j in 0..RES.1 {
                let soc = s0 + (i as f64 + 0.5) * ds;
                let m = f0 + (j as f64 + 0.5) * df;
                let c = policy.control(&[soc, m, p_fc], w);
                // Runs of one control along M_FR are one rectangle (a smaller SVG).
                let top = f0 + (j + 1) as f64 * df;
                match cells.last_mut() {
                    // For j > 0 the last rectangle is of this SOC column.
                    Some(last) if j > 0 && last.4 == c => {
                        last.3 = top;
                    }
                    _ => cells.push((
                        s0 + i as f64 * ds,
                        f0 + j as f64 * df,
                        s0 + (i + 1) as f64 * ds,
                        top,
                        c,
                    )),
                }
                let u = suav::problem::CONTROLS.get(c).copied().unwrap_or(0);
                w_csv.write_record([
                    format!("{soc}"),
                    format!("{m}"),
                    format!("{p_fc}"),
                    format!("{}", op.p_m_w),
                    format!("{}", op.gamma_deg),
                    c.to_string(),
                    u.to_string(),
                ])?;
            }
        }
        let mut panel = Panel::new(
            &format!(
                "P_M = {p_m:.2} W (state P_M = {:.1} W, γ = {:.1}°), P_FC = {p_fc:.1} W",
                op.p_m_w, op.gamma_deg
            ),
            "state of charge SOC [-]",
            "remaining hydrogen M_FR [g]",
        );
        panel.x_range = Some((s0, s1));
        panel.y_range = Some((f0, f1));
        panel.layers.push(Layer::Cells {
            cells,
            classes: classes.clone(),
        });
        let name = format!("fig06_policy_pm{p_m:.1}w_pfc{p_fc:.1}w");
        let mut plot = Plot::new(
            &name,
            "Control policy cross-section",
            vec![panel],
            w_csv.into_inner()?,
        );
        plot.size = (1250, 800);
        out.push(Spec {
            plot,
            caption: format!(
                "Cross-section of the control policy u*(x, w) of {rel} over (SOC, M_FR) at \
                 P_FC = {p_fc:.1} W, for the mission's mean motor power P_M = {p_m:.2} W at γ = 0 \
                 (the chain state whose cell holds it: P_M = {:.1} W, γ = {:.1}°), evaluated on a \
                 {}×{} raster by the one-step lookahead of the solved value function. The paper's \
                 Fig. 6 {side} panel uses P_M = 132.52 W and P_FC = {paper_pfc} W.",
                op.p_m_w, op.gamma_deg, RES.0, RES.1
            ),
            paper_figure: Some("Fig. 6".into()),
        });
    }
    Ok(out)
}

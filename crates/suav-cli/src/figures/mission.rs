//! Figs. 3 and 4: the mission's climb angle and motor power against time, from the
//! `mission.csv` of the main solution folder.

use super::Spec;
use super::draw::{Dash, Panel, Plot, colors, lines_csv};
use anyhow::Result;
use std::path::Path;

/// `(t, column)` of the mission.
fn series(dir: &Path, col: &str) -> Result<(std::path::PathBuf, Vec<(f64, f64)>)> {
    let sol = super::main_solution_dir(dir)?;
    let c = super::read_columns(&sol.join("mission.csv"), &["t_s", col])?;
    Ok((
        sol,
        c[0].iter().copied().zip(c[1].iter().copied()).collect(),
    ))
}

fn rel(dir: &Path, p: &Path) -> String {
    p.strip_prefix(dir).unwrap_or(p).display().to_string()
}

/// Fig. 3: climb angle.
pub(crate) fn climb_angle(dir: &Path) -> Result<Spec> {
    let (sol, pts) = series(dir, "gamma_deg")?;
    let panels = vec![Panel::new("", "time t [s]", "climb angle γ [deg]").line(
        "",
        pts,
        colors::BLUE,
        Dash::Solid,
    )];
    let csv = lines_csv(&panels)?;
    Ok(Spec {
        plot: Plot::new("fig03_climb_angle", "Mission climb angle", panels, csv),
        caption: format!(
            "Climb angle γ of the mission against time (from {}/mission.csv).",
            rel(dir, &sol)
        ),
        paper_figure: Some("Fig. 3".into()),
    })
}

/// Fig. 4: motor power.
pub(crate) fn motor_power(dir: &Path) -> Result<Spec> {
    let (sol, pts) = series(dir, "motor_power_w")?;
    let mean = pts.iter().map(|p| p.1).sum::<f64>() / pts.len().max(1) as f64;
    let (t0, t1) = (
        pts.first().map_or(0.0, |p| p.0),
        pts.last().map_or(1.0, |p| p.0),
    );
    let panels = vec![
        Panel::new("", "time t [s]", "motor power P_M [W]")
            .line("P_M", pts, colors::BLUE, Dash::Solid)
            .line(
                &format!("mean {mean:.2} W"),
                vec![(t0, mean), (t1, mean)],
                colors::GREY,
                Dash::Dashed,
            ),
    ];
    let csv = lines_csv(&panels)?;
    Ok(Spec {
        plot: Plot::new("fig04_motor_power", "Mission motor power", panels, csv),
        caption: format!(
            "Motor power P_M of the mission against time (eqs. 4-8, from {}/mission.csv); the \
             dashed line is its mean, {mean:.2} W.",
            rel(dir, &sol)
        ),
        paper_figure: Some("Fig. 4".into()),
    })
}

//! Fig. 5: convergence of the value iteration for each discount factor delta, the residual
//! `max |V_n - V_{n-1}|` on a log scale against the iteration, from the `convergence.csv` of
//! the Table 2 solves (`table2/delta_<d>/`) and of the full solves (`solve_delta_<d>/`).

use super::Spec;
use super::draw::{Dash, Panel, Plot, colors, lines_csv};
use anyhow::{Result, bail};
use std::path::{Path, PathBuf};

/// The `(label, convergence.csv)` pairs present, Table 2 first, by decreasing delta.
fn sources(dir: &Path) -> Vec<(String, PathBuf)> {
    let mut out = Vec::new();
    let scan = |base: &Path, prefix: &str, what: &str, out: &mut Vec<(f64, String, PathBuf)>| {
        let Ok(rd) = std::fs::read_dir(base) else {
            return;
        };
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            let Some(d) = name.strip_prefix(prefix) else {
                continue;
            };
            let p = e.path().join("convergence.csv");
            // The delta actually solved with, from solve.json where there is one.
            let solved = suav::solution_dir::SolveDocument::read(&e.path())
                .ok()
                .map(|doc| doc.delta);
            if let (Ok(dv), true) = (d.parse::<f64>(), p.exists()) {
                let text = solved.map_or(d.to_string(), |x| format!("{x}"));
                out.push((solved.unwrap_or(dv), format!("δ = {text} ({what})"), p));
            }
        }
    };
    let mut t2 = Vec::new();
    scan(&dir.join("table2"), "delta_", "γ = 0", &mut t2);
    let mut full = Vec::new();
    scan(dir, "solve_delta_", "full", &mut full);
    for mut v in [t2, full] {
        v.sort_by(|a, b| b.0.total_cmp(&a.0));
        out.extend(v.into_iter().map(|(_, l, p)| (l, p)));
    }
    out
}

/// Fig. 5.
pub(crate) fn convergence(dir: &Path) -> Result<Spec> {
    let src = sources(dir);
    if src.is_empty() {
        bail!(
            "no convergence.csv in {}/table2/delta_*/ or solve_delta_*/",
            dir.display()
        );
    }
    let ylab = "residual max |V_n − V_n−1|";
    let mut panel = Panel::new("All iterations", "iteration n", ylab);
    panel.log_y = true;
    // The discounted solves end long before delta = 1: a second panel shows their range.
    let mut zoom_end: f64 = 0.0;
    for (k, (label, p)) in src.iter().enumerate() {
        let c = super::read_columns(p, &["iteration", "residual"])?;
        let pts: Vec<(f64, f64)> = c[0].iter().copied().zip(c[1].iter().copied()).collect();
        let dash = if label.contains("full") {
            Dash::Dashed
        } else {
            Dash::Solid
        };
        if !label.starts_with("δ = 1 ") {
            zoom_end = zoom_end.max(pts.last().map_or(0.0, |q| q.0));
        }
        panel = panel.line(label, pts, colors::CYCLE[k % colors::CYCLE.len()], dash);
    }
    let csv = lines_csv(std::slice::from_ref(&panel))?;
    let mut panels = vec![panel.clone()];
    if zoom_end > 0.0 {
        let end = zoom_end * 1.05;
        let mut zoom = panel;
        zoom.title = format!("First {} iterations", end.round());
        zoom.x_range = Some((0.0, end));
        for l in &mut zoom.layers {
            if let super::draw::Layer::Line { points, .. } = l {
                points.retain(|q| q.0 <= end);
            }
        }
        panels.push(zoom);
    }
    Ok(Spec {
        plot: Plot::new(
            "fig05_convergence",
            "Convergence of the value iteration",
            panels,
            csv,
        ),
        caption: "Residual max |V_n − V_{n−1}| of the value iteration against the iteration, log \
                  scale, for each discount factor δ (top: all iterations; bottom: the range of the \
                  discounted solves): solid lines the level-flight solves of \
                  Table 2 (γ = 0), dashed lines the full (P_M, γ) solves. Smaller δ converges \
                  faster (geometric rate δ). The δ = 1 solves use the configured undiscounted \
                  method (modified policy iteration by default, on Gauss-Seidel's plan): its \
                  iterations are passes over one fuel layer at a time, from low fuel upward, so \
                  its residual restarts at each new layer (the sawtooth); plain value iteration at δ = 1 needs about 20 000 \
                  sweeps (docs/performance.md)."
            .into(),
        paper_figure: Some("Fig. 5".into()),
    })
}

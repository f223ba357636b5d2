//! `report.html`: one self-contained page of a run (figures inlined as PNG data URLs) with the
//! run's settings, the tables of `summary.md` (the paper's numbers beside this run's), every
//! figure with its caption and paper figure, and the provenance.

use crate::figures::FigureInfo;
use anyhow::{Context, Result};
use base64::Engine;
use serde_json::Value;
use std::fmt::Write as _;
use std::path::Path;

/// Escapes text for HTML.
pub fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            _ => o.push(c),
        }
    }
    o
}

/// Inline markdown of a table cell or paragraph: escaped, with `code` and **bold**.
fn inline(s: &str) -> String {
    let e = escape(s.trim());
    let mut out = String::new();
    let mut code = false;
    for (k, part) in e.split('`').enumerate() {
        if k > 0 {
            out.push_str(if code { "</code>" } else { "<code>" });
            code = !code;
        }
        out.push_str(part);
    }
    if code {
        out.push_str("</code>");
    }
    let mut res = String::new();
    let mut bold = false;
    for (k, part) in out.split("**").enumerate() {
        if k > 0 {
            res.push_str(if bold { "</b>" } else { "<b>" });
            bold = !bold;
        }
        res.push_str(part);
    }
    if bold {
        res.push_str("</b>");
    }
    res
}

/// The cells of a markdown table row `| a | b |`.
fn cells(line: &str) -> Vec<&str> {
    let t = line.trim();
    let t = t.strip_prefix('|').unwrap_or(t);
    let t = t.strip_suffix('|').unwrap_or(t);
    t.split('|').collect()
}

/// Whether a table row is the `|---|:--:|` separator.
fn is_separator(line: &str) -> bool {
    cells(line)
        .iter()
        .all(|c| !c.trim().is_empty() && c.trim().chars().all(|ch| matches!(ch, '-' | ':' | ' ')))
}

/// Converts the markdown of `summary.md` to HTML: headings (two levels down), tables,
/// paragraphs and bullet lists. Enough for the tables the tool writes, not general markdown.
pub fn markdown_to_html(md: &str) -> String {
    let mut html = String::new();
    let lines: Vec<&str> = md.lines().collect();
    let mut i = 0;
    let mut para: Vec<&str> = Vec::new();
    let flush = |para: &mut Vec<&str>, html: &mut String| {
        if !para.is_empty() {
            let _ = writeln!(html, "<p>{}</p>", inline(&para.join(" ")));
            para.clear();
        }
    };
    while i < lines.len() {
        let l = lines[i].trim_end();
        let t = l.trim_start();
        if t.starts_with('|') {
            flush(&mut para, &mut html);
            let mut rows = Vec::new();
            while i < lines.len() && lines[i].trim_start().starts_with('|') {
                rows.push(lines[i]);
                i += 1;
            }
            html.push_str("<table>\n");
            let has_head = rows.len() > 1 && is_separator(rows[1]);
            for (k, r) in rows.iter().enumerate() {
                if has_head && k == 1 {
                    continue;
                }
                let tag = if has_head && k == 0 { "th" } else { "td" };
                html.push_str("<tr>");
                for c in cells(r) {
                    let _ = write!(html, "<{tag}>{}</{tag}>", inline(c));
                }
                html.push_str("</tr>\n");
            }
            html.push_str("</table>\n");
            continue;
        }
        if let Some(h) = t.strip_prefix('#') {
            flush(&mut para, &mut html);
            let level = 1 + h.chars().take_while(|&c| c == '#').count();
            let text = h.trim_start_matches('#');
            let lv = (level + 2).min(6);
            let _ = writeln!(html, "<h{lv}>{}</h{lv}>", inline(text));
        } else if let Some(item) = t.strip_prefix("- ").or_else(|| t.strip_prefix("* ")) {
            flush(&mut para, &mut html);
            html.push_str("<ul>");
            let _ = write!(html, "<li>{}</li>", inline(item));
            while i + 1 < lines.len() {
                let n = lines[i + 1].trim_start();
                match n.strip_prefix("- ").or_else(|| n.strip_prefix("* ")) {
                    Some(it) => {
                        let _ = write!(html, "<li>{}</li>", inline(it));
                        i += 1;
                    }
                    None => break,
                }
            }
            html.push_str("</ul>\n");
        } else if t.is_empty() {
            flush(&mut para, &mut html);
        } else {
            para.push(t);
        }
        i += 1;
    }
    flush(&mut para, &mut html);
    html
}

/// A JSON value flattened to `(dotted key, text)` rows.
fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, String)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, x, out);
            }
        }
        Value::Array(a) if a.iter().all(|x| !x.is_object() && !x.is_array()) => {
            let items: Vec<String> = a.iter().map(scalar).collect();
            out.push((prefix.to_string(), items.join(", ")));
        }
        Value::Array(a) => {
            for (k, x) in a.iter().enumerate() {
                flatten(&format!("{prefix}[{k}]"), x, out);
            }
        }
        _ => out.push((prefix.to_string(), scalar(v))),
    }
}

fn scalar(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Null => "—".into(),
        other => other.to_string(),
    }
}

/// A two-column key/value table of a JSON object.
fn kv_table(v: &Value) -> String {
    let mut rows = Vec::new();
    flatten("", v, &mut rows);
    kv_rows(rows)
}

/// A two-column key/value table of `(key, text)` rows.
fn kv_rows(rows: Vec<(String, String)>) -> String {
    let mut html = String::from("<table class=\"kv\">\n");
    for (k, x) in rows {
        let _ = writeln!(
            html,
            "<tr><th>{}</th><td>{}</td></tr>",
            escape(&k),
            escape(&x)
        );
    }
    html.push_str("</table>\n");
    html
}

/// A table of the scenario results found in `scenarios/*/*/simulation.json`, used when the run
/// has no `summary.md`.
fn scenario_table(dir: &Path) -> Option<String> {
    let mut rows = String::new();
    for tag in crate::figures::scenario::delta_tags(dir) {
        for name in crate::figures::scenario::scenario_names(dir, &tag) {
            let p = dir
                .join("scenarios")
                .join(&tag)
                .join(&name)
                .join("simulation.json");
            let Ok(sim) = suav::experiment::SimulationRecord::read(&p) else {
                continue;
            };
            let f = |x: f64| {
                if x.is_nan() {
                    "—".to_string()
                } else {
                    format!("{x:.1}")
                }
            };
            let bars = match &sim.prediction_uncertainty {
                Some(suav::robustness::PredictionUncertainty::Available(p)) => format!(
                    "{} [{}, {}]; robust {}",
                    f(p.posterior_mean_s),
                    f(p.posterior_q025_s),
                    f(p.posterior_q975_s),
                    f(p.robust_lower_s)
                ),
                Some(suav::robustness::PredictionUncertainty::Unavailable { .. }) => {
                    "unavailable (no counts)".to_string()
                }
                None => "—".to_string(),
            };
            let _ = writeln!(
                rows,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>[{}, {}]</td><td>{}</td></tr>",
                escape(&tag),
                escape(&name),
                crate::io::json_number(sim.x0.soc),
                sim.runs,
                f(sim.mean_exit_s),
                f(sim.ci95_s[0]),
                f(sim.ci95_s[1]),
                escape(&bars),
            );
        }
    }
    if rows.is_empty() {
        return None;
    }
    Some(format!(
        "<table>\n<tr><th>δ</th><th>scenario</th><th>SOC0</th><th>runs</th><th>mean exit [s]</th>\
         <th>95% CI [s]</th><th>prediction [s]: posterior mean [95%]; robust bound (95%)</th></tr>\n{rows}</table>\n"
    ))
}

const STYLE: &str = "body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;\
color:#222;line-height:1.45}h1{font-size:1.7em}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;\
margin-top:2em}table{border-collapse:collapse;margin:1em 0;font-size:.92em}th,td{border:1px solid \
#bbb;padding:.25em .6em;text-align:left;vertical-align:top}th{background:#f0f0f0}table.kv th{font-weight:\
normal;font-family:monospace}figure{margin:1.5em 0;padding:0;border-top:1px solid #eee}\
figure img{width:100%;height:auto;display:block}figcaption{font-size:.95em;margin-top:.4em}\
.missing{color:#a00}code,pre{font-family:monospace;font-size:.9em}pre{background:#f6f6f6;padding:.6em;\
overflow-x:auto}nav a{margin-right:.8em}";

/// What the report takes from `summary.json`: the run's settings and provenance (every other
/// number comes from `summary.md`, written from the same summary). A block that this version
/// cannot read (a summary of another version) is left out, as a missing one is.
#[derive(serde::Deserialize)]
struct SummaryHead {
    #[serde(default, deserialize_with = "lenient")]
    settings: Option<suav::protocol::SummarySettings>,
    #[serde(default, deserialize_with = "lenient")]
    provenance: Option<suav::protocol::Provenance>,
}

/// `Some` block of `summary.json` if it reads as `T`, `None` otherwise.
fn lenient<'de, D, T>(d: D) -> std::result::Result<Option<T>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: serde::de::DeserializeOwned,
{
    let block = <Value as serde::Deserialize>::deserialize(d)?;
    Ok(serde_json::from_value(block).ok())
}

/// A two-column key/value table of a serializable value (an object).
fn kv_table_of(v: &impl serde::Serialize) -> String {
    kv_table(&serde_json::to_value(v).unwrap_or_default())
}

/// Writes `dir/report.html` from the run's files and the figures of
/// [`render_all`](crate::figures::render_all).
pub fn write_report(dir: &Path, figures: &[FigureInfo]) -> Result<()> {
    let summary: Option<SummaryHead> = match std::fs::read(dir.join("summary.json")) {
        Ok(b) => Some(serde_json::from_slice(&b).context("parsing summary.json")?),
        Err(_) => None,
    };
    let summary = summary.as_ref();
    let mut h = head();
    settings_section(&mut h, dir, summary);
    results_section(&mut h, dir);
    figures_section(&mut h, dir, figures)?;
    provenance_section(&mut h, dir, summary);
    h.push_str("</body>\n</html>\n");
    crate::io::write_atomic(&dir.join("report.html"), h.as_bytes())
}

/// The page's head, title, introduction and navigation.
fn head() -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>suav run report</title>\n<style>{STYLE}</style>\n</head>\n<body>\n\
         <h1>Stochastic drift counteraction optimal control of a fuel-cell sUAV: run report</h1>\n\
         <p>Reproduction of Zhang, Kolmanovsky and Amini (2021). Generated by suav {} from the \
         files in this folder; every number and figure below comes from this run.</p>\n\
         <nav><a href=\"#settings\">Settings</a><a href=\"#results\">Results</a>\
         <a href=\"#figures\">Figures</a><a href=\"#provenance\">Provenance</a></nav>\n",
        env!("CARGO_PKG_VERSION")
    )
}

/// The settings of `summary.json` and the effective configuration of the main solution.
fn settings_section(h: &mut String, dir: &Path, summary: Option<&SummaryHead>) {
    h.push_str("<h2 id=\"settings\">Settings</h2>\n");
    match summary.and_then(|s| s.settings.as_ref()) {
        Some(v) => h.push_str(&kv_table_of(v)),
        None => h.push_str("<p>summary.json has no settings; the effective configuration of the main solution follows.</p>\n"),
    }
    if let Ok(sol) = crate::figures::main_solution_dir(dir)
        && let Ok(cfg) = std::fs::read_to_string(sol.join("config.toml"))
    {
        let rel = sol.strip_prefix(dir).unwrap_or(&sol).display().to_string();
        let _ = writeln!(
            h,
            "<details><summary>Effective configuration ({}/config.toml)</summary><pre>{}</pre></details>",
            escape(&rel),
            escape(&cfg)
        );
    }
}

/// The tables of `summary.md`, or without it the scenario results of the simulation files.
fn results_section(h: &mut String, dir: &Path) {
    h.push_str("<h2 id=\"results\">Results: this run beside the paper</h2>\n");
    match std::fs::read_to_string(dir.join("summary.md")) {
        Ok(md) => h.push_str(&markdown_to_html(&md)),
        Err(_) => {
            h.push_str("<p class=\"missing\">summary.md is absent from this folder.</p>\n");
            if let Some(t) = scenario_table(dir) {
                h.push_str("<p>Scenario results from the simulation files:</p>\n");
                h.push_str(&t);
            }
        }
    }
}

/// Every figure drawn, inlined, with its caption and files; then those not drawn, and why.
fn figures_section(h: &mut String, dir: &Path, figures: &[FigureInfo]) -> Result<()> {
    h.push_str("<h2 id=\"figures\">Figures</h2>\n");
    let drawn: Vec<&FigureInfo> = figures.iter().filter(|f| f.missing.is_none()).collect();
    let _ = writeln!(
        h,
        "<p>{} figures; each as PNG and SVG with the CSV of its data in <code>figures/</code>.</p>",
        drawn.len()
    );
    for f in &drawn {
        figure(h, dir, f)?;
    }
    let missing: Vec<&FigureInfo> = figures.iter().filter(|f| f.missing.is_some()).collect();
    if !missing.is_empty() {
        h.push_str("<h3>Figures not drawn</h3>\n<ul class=\"missing\">\n");
        for f in missing {
            let paper = f
                .paper_figure
                .as_deref()
                .map_or(String::new(), |p| format!(" ({p})"));
            let _ = writeln!(
                h,
                "<li><b>{}</b>{}: {}</li>",
                escape(&f.name),
                escape(&paper),
                escape(f.missing.as_deref().unwrap_or(""))
            );
        }
        h.push_str("</ul>\n");
    }
    Ok(())
}

/// One figure: its PNG inlined as a data URL, its caption, paper figure and files.
fn figure(h: &mut String, dir: &Path, f: &FigureInfo) -> Result<()> {
    let Some(png) = f.png() else { return Ok(()) };
    let bytes =
        std::fs::read(dir.join(png)).with_context(|| format!("reading {}", png.display()))?;
    let b64 = base64::engine::general_purpose::STANDARD.encode(&bytes);
    let paper = f
        .paper_figure
        .as_ref()
        .map_or("beyond the paper".to_string(), |p| format!("paper {p}"));
    let links: Vec<String> = f
        .files
        .iter()
        .map(|p| {
            let s = p.display().to_string();
            format!(
                "<a href=\"{0}\">{1}</a>",
                escape(&s),
                escape(p.extension().map_or("", |e| e.to_str().unwrap_or("")))
            )
        })
        .collect();
    let _ = write!(
        h,
        "<figure id=\"{id}\">\n<img src=\"data:image/png;base64,{b64}\" alt=\"{id}\">\n\
         <figcaption><b>{id}</b> ({paper}). {cap} Files: {links}.</figcaption>\n</figure>\n",
        id = escape(&f.name),
        paper = escape(&paper),
        cap = escape(&f.caption),
        links = links.join(", ")
    );
    Ok(())
}

/// What a solution folder's `solve.json` says of the solve, for a run without a summary.
#[derive(serde::Serialize)]
struct SolveProvenance {
    delta: f64,
    epsilon: f64,
    final_residual: f64,
    iterations: usize,
    method: sdcoc::solver::Method,
    seconds: f64,
    termination: sdcoc::Termination,
    tool: String,
}

/// The provenance of `summary.json`, or without it what the solution folders record.
fn provenance_section(h: &mut String, dir: &Path, summary: Option<&SummaryHead>) {
    h.push_str("<h2 id=\"provenance\">Provenance</h2>\n");
    let _ = writeln!(
        h,
        "<p>Report written by suav {} (<code>suav report --from</code> rebuilds it from this folder without solving).</p>",
        env!("CARGO_PKG_VERSION")
    );
    match summary.and_then(|s| s.provenance.as_ref()) {
        Some(v) => h.push_str(&kv_table_of(v)),
        None => {
            h.push_str("<p>summary.json has no provenance; from the solution folders:</p>\n");
            for d in ["solve_delta_0.95", "solve_delta_1"] {
                if let Ok(doc) = suav::solution_dir::SolveDocument::read(&dir.join(d)) {
                    let keep = SolveProvenance {
                        delta: doc.delta,
                        epsilon: doc.epsilon,
                        final_residual: doc.final_residual,
                        iterations: doc.iterations,
                        method: doc.method,
                        seconds: doc.seconds,
                        termination: doc.termination,
                        tool: doc.tool,
                    };
                    let mut rows = Vec::new();
                    flatten(
                        d,
                        &serde_json::to_value(&keep).unwrap_or_default(),
                        &mut rows,
                    );
                    h.push_str(&kv_rows(rows));
                }
            }
        }
    }
    h.push_str("<p>Data sources read for this report: <code>summary.json</code>, <code>summary.md</code>, \
                <code>polarization.csv</code>, <code>solve_delta_*/</code> (mission.csv, convergence.csv, \
                config.toml, chain.json, solution.sdcoc), <code>table2/delta_*/convergence.csv</code>, \
                <code>scenarios/*/*/</code> (trajectory.csv, runs.csv, simulation.json, soc_bands.csv).</p>\n");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_and_headings_convert() {
        let md = "# Title\n\nSome `x` text.\n\n| a | b |\n|---|--:|\n| 1 | **2** |\n";
        let h = markdown_to_html(md);
        assert!(h.contains("<h3>Title</h3>"));
        assert!(h.contains("<th>a</th><th>b</th>"));
        assert!(h.contains("<td>1</td><td><b>2</b></td>"));
        assert!(h.contains("<code>x</code>"));
        assert!(!h.contains("---"));
    }

    #[test]
    fn escapes() {
        assert_eq!(escape("<a & 'b'>"), "&lt;a &amp; &#39;b&#39;&gt;");
    }
}

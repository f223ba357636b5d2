//! Figs. 7-18: one closed-loop flight of each scenario (the first Monte Carlo run), and beyond
//! the paper, the distribution of the exit times over the runs and the SOC band (median and
//! quartiles over the runs) against time.
//!
//! Input: `DIR/scenarios/<delta_tag>/<name>/` with `trajectory.csv`, `runs.csv`,
//! `simulation.json` and `soc_bands.csv`. The paper's figures use the `delta_0.95` scenarios I
//! (Figs. 7-10), II+ (Figs. 11-14) and III (Figs. 15-18); other deltas get a `_delta<d>` suffix
//! and other scenarios (II as printed) are named `scenario_<name>_...`.

use super::Spec;
use super::draw::{Dash, Layer, Panel, Plot, colors, lines_csv};
use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};

/// A figure of a scenario, or why it could not be drawn: `(name, paper figure, result)`.
pub(crate) type Item = (String, Option<String>, Result<Spec>);

/// The `delta_*` folders under `DIR/scenarios/`, the paper's `delta_0.95` first.
pub(crate) fn delta_tags(dir: &Path) -> Vec<String> {
    let mut tags: Vec<String> = std::fs::read_dir(dir.join("scenarios"))
        .map(|rd| {
            rd.flatten()
                .filter(|e| e.path().is_dir())
                .map(|e| e.file_name().to_string_lossy().to_string())
                .filter(|n| n.starts_with("delta_"))
                .collect()
        })
        .unwrap_or_default();
    tags.sort_by_key(|t| (t != "delta_0.95", t.clone()));
    tags
}

/// The scenario folders of a delta tag, in the paper's order (I, II, II+, III, then others).
pub(crate) fn scenario_names(dir: &Path, tag: &str) -> Vec<String> {
    let order = |n: &str| match n {
        "I" => 0,
        "II" => 1,
        "II+" => 2,
        "III" => 3,
        _ => 4,
    };
    let mut names: Vec<String> = std::fs::read_dir(dir.join("scenarios").join(tag))
        .map(|rd| {
            rd.flatten()
                .filter(|e| e.path().is_dir())
                .map(|e| e.file_name().to_string_lossy().to_string())
                .collect()
        })
        .unwrap_or_default();
    names.sort_by_key(|n| (order(n), n.clone()));
    names
}

/// A scenario name usable in a file name (`II+` is `IIplus`).
pub fn file_safe(name: &str) -> String {
    name.replace('+', "plus")
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The first paper figure of a scenario's four (I: 7, II+: 11, III: 15).
fn paper_base(name: &str) -> Option<u32> {
    match name {
        "I" => Some(7),
        "II+" => Some(11),
        "III" => Some(15),
        _ => None,
    }
}

/// The settings of one scenario needed by its captions and constraint lines.
struct Context_ {
    tag: String,
    name: String,
    delta_text: String,
    x0_text: String,
    limits: suav::params::Limits,
    fc_max0: f64,
    fc_max20: f64,
    note: String,
}

/// Every figure of scenario `name` under delta tag `tag`.
pub(crate) fn figures(dir: &Path, tag: &str, name: &str) -> Vec<Item> {
    let folder = dir.join("scenarios").join(tag).join(name);
    let suffix = if tag == "delta_0.95" {
        String::new()
    } else {
        format!("_{}", tag.replace('_', ""))
    };
    let safe = file_safe(name);
    let base = paper_base(name);
    let fig_name = |k: u32, kind: &str| match base {
        Some(b) => format!("fig{:02}_{kind}_{safe}{suffix}", b + k),
        None => format!("scenario_{safe}_{kind}{suffix}"),
    };
    let paper = |k: u32| {
        let (b, what) = match (base, name) {
            (Some(b), _) => (b, String::new()),
            // The paper's Figs. 11-14 are of scenario II; here they are drawn from II+.
            (None, "II") => (11, "scenario II as printed".to_string()),
            _ => return None,
        };
        let mut notes = Vec::new();
        if !what.is_empty() {
            notes.push(what);
        }
        if !suffix.is_empty() {
            notes.push(format!("δ = {} variant", tag.trim_start_matches("delta_")));
        }
        Some(if notes.is_empty() {
            format!("Fig. {}", b + k)
        } else {
            format!("Fig. {}, {}", b + k, notes.join(", "))
        })
    };
    let ctx = context(dir, tag, name, &folder);
    let mut items: Vec<Item> = Vec::new();
    let traj = ctx
        .as_ref()
        .map_err(|e| anyhow::anyhow!("{e:#}"))
        .and_then(|c| read_trajectory(&folder).map(|t| (c, t)));
    let kinds = ["pm_gamma", "soc_mfr", "pfc_split", "battery"];
    for (k, kind) in kinds.iter().enumerate() {
        let n = fig_name(k as u32, kind);
        let r = match &traj {
            Ok((c, t)) => trajectory_figure(k, c, t).map(|(plot, caption)| Spec {
                plot: Plot {
                    name: n.clone(),
                    ..plot
                },
                caption,
                paper_figure: paper(k as u32),
            }),
            Err(e) => Err(anyhow::anyhow!("{e:#}")),
        };
        items.push((n, paper(k as u32), r));
    }
    let n = format!("exit_times_{safe}{suffix}");
    let r = ctx
        .as_ref()
        .map_err(|e| anyhow::anyhow!("{e:#}"))
        .and_then(|c| exit_times(&folder, c, &n));
    items.push((n, None, r));
    let n = format!("soc_band_{safe}{suffix}");
    let r = ctx
        .as_ref()
        .map_err(|e| anyhow::anyhow!("{e:#}"))
        .and_then(|c| soc_band(&folder, c, &n));
    items.push((n, None, r));
    items
}

fn context(dir: &Path, tag: &str, name: &str, folder: &Path) -> Result<Context_> {
    let sol = dir.join(format!("solve_{tag}"));
    let sol = if sol.join("config.toml").exists() {
        sol
    } else {
        super::main_solution_dir(dir)?
    };
    let cfg_path = sol.join("config.toml");
    let cfg = suav::Config::from_file(&cfg_path)
        .with_context(|| format!("reading {}", cfg_path.display()))?;
    let model = suav::hybrid::HybridModel::new(cfg.params.clone()).context("building the model")?;
    let sim_path = folder.join("simulation.json");
    let sim = if sim_path.exists() {
        Some(
            suav::experiment::SimulationRecord::read(&sim_path)
                .with_context(|| format!("parsing {}", sim_path.display()))?,
        )
    } else {
        None
    };
    let x0_text = sim.as_ref().map_or_else(
        || "initial state not recorded".to_string(),
        |s| {
            let x0 = s.x0;
            format!(
                "SOC0 = {}, M_FR0 = {} g, P_FC0 = {} W",
                x0.soc, x0.m_fr_g, x0.p_fc_w
            )
        },
    );
    let delta_text = sim.as_ref().map_or_else(
        || tag.trim_start_matches("delta_").to_string(),
        |s| format!("{}", s.delta),
    );
    let note = match name {
        "II+" => " Scenario II+ is the flyable variant of the paper's scenario II: II as printed \
                   leaves the admissible set at t = 1 s (its figures are scenario_II_*)."
            .to_string(),
        "II" => " Scenario II as printed in the paper: it leaves the admissible set at once, so \
                  its trajectory has only one or two samples; the paper's Figs. 11-14 are drawn \
                  from II+ here."
            .to_string(),
        _ => String::new(),
    };
    Ok(Context_ {
        tag: tag.to_string(),
        name: name.to_string(),
        delta_text,
        x0_text,
        limits: cfg.params.limits.clone(),
        fc_max0: model.fc_max_w(0.0),
        fc_max20: model.fc_max_w(20.0),
        note,
    })
}

/// The columns of `trajectory.csv`.
struct Trajectory {
    t: Vec<f64>,
    soc: Vec<f64>,
    m_fr: Vec<f64>,
    p_fc: Vec<f64>,
    p_m: Vec<f64>,
    gamma: Vec<f64>,
    p_b: Vec<f64>,
    split: Vec<f64>,
}

fn read_trajectory(folder: &Path) -> Result<Trajectory> {
    let p = folder.join("trajectory.csv");
    if !p.exists() {
        bail!("{} is absent", p.display());
    }
    let mut c = super::read_columns(
        &p,
        &[
            "t_s",
            "soc",
            "m_fr_g",
            "p_fc_w",
            "p_m_w",
            "gamma_deg",
            "p_b_w",
            "split_fraction",
        ],
    )?
    .into_iter();
    let mut next = || c.next().unwrap_or_default();
    let t = Trajectory {
        t: next(),
        soc: next(),
        m_fr: next(),
        p_fc: next(),
        p_m: next(),
        gamma: next(),
        p_b: next(),
        split: next(),
    };
    if t.t.is_empty() {
        bail!("{} has no rows", p.display());
    }
    Ok(t)
}

fn zip(t: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    t.iter().copied().zip(y.iter().copied()).collect()
}

fn hline(t: &[f64], y: f64) -> Vec<(f64, f64)> {
    let t0 = t.first().copied().unwrap_or(0.0);
    let t1 = t.last().copied().unwrap_or(1.0).max(t0 + 1.0);
    vec![(t0, y), (t1, y)]
}

/// Figure `k` of the four trajectory figures, with its caption.
fn trajectory_figure(k: usize, c: &Context_, tr: &Trajectory) -> Result<(Plot, String)> {
    let tl = "time t [s]";
    let t = &tr.t;
    let lim = &c.limits;
    let end = t.last().copied().unwrap_or(0.0);
    let head = format!(
        "Scenario {} (δ = {}, {}), first Monte Carlo run, {} samples to t = {end} s.",
        c.name,
        c.delta_text,
        c.x0_text,
        t.len()
    );
    let (title, panels, what) = match k {
        0 => (
            "Motor power and climb angle",
            vec![
                Panel::new("", tl, "motor power P_M [W]").line(
                    "",
                    zip(t, &tr.p_m),
                    colors::BLUE,
                    Dash::Solid,
                ),
                Panel::new("", tl, "climb angle γ [deg]").line(
                    "",
                    zip(t, &tr.gamma),
                    colors::RED,
                    Dash::Solid,
                ),
            ],
            "Motor power P_M and climb angle γ against time, drawn from the Markov chain.",
        ),
        1 => (
            "State of charge and remaining hydrogen",
            vec![
                Panel::new("", tl, "state of charge SOC [-]")
                    .line("SOC", zip(t, &tr.soc), colors::BLUE, Dash::Solid)
                    .line(
                        "SOC limits",
                        hline(t, lim.soc_min),
                        colors::GREY,
                        Dash::Dashed,
                    )
                    .line("", hline(t, lim.soc_max), colors::GREY, Dash::Dashed),
                Panel::new("", tl, "remaining hydrogen M_FR [g]")
                    .line("M_FR", zip(t, &tr.m_fr), colors::GREEN, Dash::Solid)
                    .line(
                        "M_FR limits",
                        hline(t, lim.fuel_min_g),
                        colors::GREY,
                        Dash::Dashed,
                    )
                    .line("", hline(t, lim.fuel_max_g), colors::GREY, Dash::Dashed),
            ],
            "SOC and remaining hydrogen M_FR against time; the dashed lines are the constraints \
             of the admissible set (eq. 33).",
        ),
        2 => (
            "Fuel cell power and split fraction",
            vec![
                Panel::new("", tl, "fuel cell power P_FC [W]")
                    .line("P_FC", zip(t, &tr.p_fc), colors::BLUE, Dash::Solid)
                    .line(
                        &format!("P_FC,max(|γ| = 0°) = {:.0} W", c.fc_max0),
                        hline(t, c.fc_max0),
                        colors::GREY,
                        Dash::Dashed,
                    )
                    .line(
                        &format!("P_FC,max(|γ| = 20°) = {:.0} W", c.fc_max20),
                        hline(t, c.fc_max20),
                        colors::BLACK,
                        Dash::Dotted,
                    ),
                Panel::new("", tl, "split fraction P_B / P_M [-]").line(
                    "",
                    zip(t, &tr.split),
                    colors::PURPLE,
                    Dash::Solid,
                ),
            ],
            "Fuel cell load power P_FC and the split fraction against time; the dashed and \
             short-dashed lines are P_FC,max (eq. 26) at |γ| = 0° and 20°.",
        ),
        _ => (
            "Battery power",
            vec![Panel::new("", tl, "battery power P_B [W]").line(
                "",
                zip(t, &tr.p_b),
                colors::ORANGE,
                Dash::Solid,
            )],
            "Battery power P_B against time (positive: discharging).",
        ),
    };
    let csv = lines_csv(&panels)?;
    let title = format!("{title}, scenario {} (δ = {})", c.name, c.delta_text);
    Ok((
        Plot::new("", &title, panels, csv),
        format!(
            "{what} {head}{} Data: scenarios/{}/{}/trajectory.csv.",
            c.note, c.tag, c.name
        ),
    ))
}

/// Histogram of the exit times of `runs.csv`.
fn exit_times(folder: &Path, c: &Context_, name: &str) -> Result<Spec> {
    let c_ = super::read_columns(&folder.join("runs.csv"), &["exit_s"])?;
    let v = &c_[0];
    if v.is_empty() {
        bail!("{} has no runs", folder.join("runs.csv").display());
    }
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let k = ((v.len() as f64).sqrt().ceil() as usize).clamp(5, 40);
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, lo + 0.5)
    };
    let w = (hi - lo) / k as f64;
    let mut counts = vec![0.0; k];
    for &x in v {
        let i = (((x - lo) / w) as usize).min(k - 1);
        counts[i] += 1.0;
    }
    let bins: Vec<(f64, f64, f64)> = (0..k)
        .map(|i| (lo + i as f64 * w, lo + (i + 1) as f64 * w, counts[i]))
        .collect();
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    let top = counts.iter().copied().fold(0.0, f64::max);
    let mut panel = Panel::new("", "exit time τ [s]", "runs [-]");
    panel.layers.push(Layer::Bars {
        label: format!("{} runs", v.len()),
        bins: bins.clone(),
        color: colors::BLUE,
    });
    panel = panel.line(
        &format!("mean {mean:.0} s"),
        vec![(mean, 0.0), (mean, top * 1.05)],
        colors::RED,
        Dash::Dashed,
    );
    panel.y_range = Some((0.0, top * 1.12 + 0.5));
    panel.x_range = Some((lo - 0.04 * (hi - lo), hi + 0.04 * (hi - lo)));
    let mut wr = csv::Writer::from_writer(Vec::new());
    wr.write_record(["bin_lo_s", "bin_hi_s", "count"])?;
    for (a, b, n) in &bins {
        wr.write_record([format!("{a}"), format!("{b}"), format!("{n}")])?;
    }
    Ok(Spec {
        plot: Plot::new(
            name,
            &format!("Exit times, scenario {} (δ = {})", c.name, c.delta_text),
            vec![panel],
            wr.into_inner()?,
        ),
        caption: format!(
            "Distribution of the exit times over the {} Monte Carlo runs of scenario {} (δ = {}, \
             {}); the dashed line is the mean, {mean:.1} s. Beyond the paper, which reports the \
             mean only.{} Data: scenarios/{}/{}/runs.csv.",
            v.len(),
            c.name,
            c.delta_text,
            c.x0_text,
            c.note,
            c.tag,
            c.name
        ),
        paper_figure: None,
    })
}

/// The SOC band of `soc_bands.csv`.
fn soc_band(folder: &Path, c: &Context_, name: &str) -> Result<Spec> {
    let p: PathBuf = folder.join("soc_bands.csv");
    if !p.exists() {
        bail!("{} is absent", p.display());
    }
    let b = super::read_columns(&p, &["t_s", "q25", "median", "q75"])?;
    if b[0].is_empty() {
        bail!("{} has no rows", p.display());
    }
    let t = &b[0];
    let mut panel = Panel::new("", "time t [s]", "state of charge SOC [-]");
    panel.layers.push(Layer::Band {
        label: "quartiles (25-75 %)".into(),
        points: t
            .iter()
            .zip(b[1].iter().zip(&b[3]))
            .map(|(&x, (&a, &c))| (x, a, c))
            .collect(),
        color: colors::SKY,
    });
    panel = panel
        .line("median", zip(t, &b[2]), colors::BLUE, Dash::Solid)
        .line(
            "SOC limits",
            hline(t, c.limits.soc_min),
            colors::GREY,
            Dash::Dashed,
        )
        .line("", hline(t, c.limits.soc_max), colors::GREY, Dash::Dashed);
    let mut wr = csv::Writer::from_writer(Vec::new());
    wr.write_record(["t_s", "q25", "median", "q75"])?;
    for i in 0..t.len() {
        wr.write_record([t[i], b[1][i], b[2][i], b[3][i]].map(|x| format!("{x}")))?;
    }
    Ok(Spec {
        plot: Plot::new(
            name,
            &format!(
                "SOC over the runs, scenario {} (δ = {})",
                c.name, c.delta_text
            ),
            vec![panel],
            wr.into_inner()?,
        ),
        caption: format!(
            "Median and quartiles of the SOC over the Monte Carlo runs still flying, against \
             time, scenario {} (δ = {}, {}): the band shows the SOC level the policy \
             holds (a turnpike, where there is one) better than one run. Beyond the paper.{} Data: scenarios/{}/{}/soc_bands.csv.",
            c.name, c.delta_text, c.x0_text, c.note, c.tag, c.name
        ),
        paper_figure: None,
    })
}

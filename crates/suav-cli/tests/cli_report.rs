//! `suav report --from DIR` after `suav reproduce --quick`: every figure is a valid, non-blank
//! PNG and SVG of the expected size with its CSV, and `report.html` is self-contained and opens
//! in a real browser (headless Chromium, skipped with a message where it is not installed).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use assert_cmd::Command;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// Runs `suav reproduce --quick` and then `suav report --from` once for all tests of this file.
fn run_dir() -> &'static Path {
    static RUN: OnceLock<tempfile::TempDir> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        Command::cargo_bin("suav")
            .unwrap()
            .args(["reproduce", "--quick", "--quiet", "--out"])
            .arg(dir.path())
            .assert()
            .success();
        Command::cargo_bin("suav")
            .unwrap()
            .args(["report", "--quiet", "--from"])
            .arg(dir.path())
            .assert()
            .success();
        dir
    })
    .path()
}

/// Width and height of a figure with `panels` panels (the sizes of `figures::draw::Plot::new`).
fn size_of(panels: u32) -> (u32, u32) {
    if panels == 1 {
        (1200, 650)
    } else {
        (1200, 80 + 430 * panels)
    }
}

/// The figures `suav reproduce --quick` must give, with their size in pixels.
fn expected() -> Vec<(String, (u32, u32))> {
    let mut v: Vec<(String, (u32, u32))> = vec![
        ("fig02_polarization".into(), size_of(2)),
        ("fig03_climb_angle".into(), size_of(1)),
        ("fig04_motor_power".into(), size_of(1)),
        ("fig05_convergence".into(), size_of(2)),
    ];
    let kinds = [
        ("pm_gamma", 2),
        ("soc_mfr", 2),
        ("pfc_split", 2),
        ("battery", 1),
    ];
    for suffix in ["", "_delta1"] {
        for (base, scen) in [(7, "I"), (11, "IIplus"), (15, "III")] {
            for (k, (kind, panels)) in kinds.iter().enumerate() {
                v.push((
                    format!("fig{:02}_{kind}_{scen}{suffix}", base + k),
                    size_of(*panels),
                ));
            }
        }
        for (kind, panels) in kinds {
            v.push((format!("scenario_II_{kind}{suffix}"), size_of(panels)));
        }
        for scen in ["I", "II", "IIplus", "III"] {
            v.push((format!("exit_times_{scen}{suffix}"), size_of(1)));
            v.push((format!("soc_band_{scen}{suffix}"), size_of(1)));
        }
    }
    v
}

/// Decodes a PNG: width, height and RGB(A) pixels as `[r, g, b]`.
fn decode_png(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let f = std::fs::File::open(path).unwrap();
    let mut r = png::Decoder::new(std::io::BufReader::new(f))
        .read_info()
        .unwrap_or_else(|e| panic!("{}: not a PNG: {e}", path.display()));
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    assert_eq!(info.bit_depth, png::BitDepth::Eight, "{}", path.display());
    let step = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => panic!("{}: colour type {other:?}", path.display()),
    };
    let px = buf[..info.buffer_size()]
        .chunks(step)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    (info.width, info.height, px)
}

/// Pixels far from grey: the drawn series, bars and maps (axes and text are black or grey).
fn coloured_pixels(px: &[[u8; 3]]) -> usize {
    px.iter()
        .filter(|p| {
            let (lo, hi) = (p.iter().min().unwrap(), p.iter().max().unwrap());
            hi - lo > 60
        })
        .count()
}

/// Pixels that are not white.
fn inked_pixels(px: &[[u8; 3]]) -> usize {
    px.iter().filter(|p| p.iter().any(|&c| c < 200)).count()
}

#[test]
fn every_figure_is_a_valid_png_and_svg_of_its_size_with_its_csv() {
    let fig = run_dir().join("figures");
    for (name, (w, h)) in expected() {
        let png_path = fig.join(format!("{name}.png"));
        assert!(png_path.exists(), "{name}.png is missing");
        let (pw, ph, px) = decode_png(&png_path);
        assert_eq!((pw, ph), (w, h), "{name}.png size");
        assert!(
            inked_pixels(&px) > px.len() / 200,
            "{name}.png is blank (no axes or text)"
        );
        assert!(
            coloured_pixels(&px) > 200,
            "{name}.png has no data drawn ({} coloured pixels)",
            coloured_pixels(&px)
        );
        let svg = std::fs::read_to_string(fig.join(format!("{name}.svg")))
            .unwrap_or_else(|e| panic!("{name}.svg: {e}"));
        assert!(
            svg.trim_start().starts_with("<svg"),
            "{name}.svg is not an SVG"
        );
        assert!(
            svg.trim_end().ends_with("</svg>"),
            "{name}.svg is truncated"
        );
        assert!(
            svg.contains(&format!("width=\"{w}\"")) && svg.contains(&format!("height=\"{h}\"")),
            "{name}.svg size"
        );
        assert!(svg.contains("<text"), "{name}.svg has no labels");
        assert!(
            svg.contains("<polyline") || svg.contains("<rect") || svg.contains("<path"),
            "{name}.svg draws nothing"
        );
        let csv = std::fs::read_to_string(fig.join(format!("{name}.csv")))
            .unwrap_or_else(|e| panic!("{name}.csv: {e}"));
        assert!(csv.lines().count() >= 2, "{name}.csv has no data");
    }
}

#[test]
fn policy_cross_sections_are_drawn_at_the_mean_motor_power() {
    let fig = run_dir().join("figures");
    let mut found: Vec<String> = std::fs::read_dir(&fig)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with("fig06_policy_pm") && n.ends_with(".png"))
        .collect();
    found.sort();
    assert_eq!(found.len(), 2, "{found:?}");
    assert!(found.iter().any(|n| n.contains("_pfc0.0w")), "{found:?}");
    for n in &found {
        let (w, h, px) = decode_png(&fig.join(n));
        assert_eq!((w, h), (1250, 800), "{n}");
        assert!(
            coloured_pixels(&px) > (w * h / 10) as usize,
            "{n}: no map drawn"
        );
        let csv = std::fs::read_to_string(fig.join(n.replace(".png", ".csv"))).unwrap();
        assert!(csv.starts_with("soc,m_fr_g,p_fc_w,p_m_w,gamma_deg,control,u"));
        assert_eq!(csv.lines().count(), 1 + 60 * 70, "{n}: raster size");
    }
}

#[test]
fn report_is_self_contained_with_tables_captions_and_provenance() {
    let dir = run_dir();
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    let pngs = std::fs::read_dir(dir.join("figures"))
        .unwrap()
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "png"))
        .count();
    assert_eq!(
        html.matches("<img src=\"data:image/png;base64,").count(),
        pngs,
        "every figure inlined"
    );
    assert!(
        !html.contains("src=\"http"),
        "nothing fetched from the network"
    );
    assert!(html.contains("<table>"), "summary tables rendered");
    assert!(html.contains("Provenance"));
    for k in 2..=18 {
        assert!(
            html.contains(&format!("(paper Fig. {k}")),
            "caption of Fig. {k}"
        );
    }
    assert!(!html.contains("Figures not drawn"), "a figure is missing");
}

/// A folder that is not a reproduce run (the issue: it exited 0 with "0 figures" and wrote
/// report.html into it) is refused, and nothing is written into it.
#[test]
fn report_of_a_folder_not_written_by_reproduce_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let pol = Command::cargo_bin("suav")
        .unwrap()
        .args(["params", "--polarization"])
        .output()
        .unwrap();
    assert!(pol.status.success());
    std::fs::write(dir.path().join("polarization.csv"), pol.stdout).unwrap();
    Command::cargo_bin("suav")
        .unwrap()
        .args(["report", "--from"])
        .arg(dir.path())
        .assert()
        .failure()
        .stderr(predicates::str::contains("manifest.json"));
    assert!(!dir.path().join("report.html").exists());
    assert!(!dir.path().join("figures").exists());
}

/// A reproduce run with a file removed after it was written is refused (its figures would
/// be drawn from part of a run), naming the file.
#[test]
fn report_of_a_damaged_run_is_refused() {
    use predicates::prelude::PredicateBooleanExt;
    let dir = tempfile::tempdir().unwrap();
    let src = run_dir();
    let status = std::process::Command::new("cp")
        .arg("-r")
        .arg(src)
        .arg(dir.path().join("run"))
        .status()
        .unwrap();
    assert!(status.success());
    let run = dir.path().join("run");
    std::fs::remove_file(run.join("summary.json")).unwrap();
    Command::cargo_bin("suav")
        .unwrap()
        .args(["report", "--from"])
        .arg(&run)
        .assert()
        .failure()
        .stderr(
            predicates::str::contains("summary.json").and(predicates::str::contains("missing")),
        );
}

/// Every file below `dir` with its bytes, by relative path.
fn tree(dir: &Path) -> std::collections::BTreeMap<PathBuf, Vec<u8>> {
    let mut out = std::collections::BTreeMap::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                todo.push(p);
            } else {
                out.insert(
                    p.strip_prefix(dir).unwrap().to_path_buf(),
                    std::fs::read(&p).unwrap(),
                );
            }
        }
    }
    out
}

/// The issue: `report --from` a run with `scenarios/` missing drew 7 of 55 figures beside 158
/// stale ones. A run with a whole sub-folder removed (`scenarios/`, `table2/`, `mission/`) is
/// refused naming a file of it, and its earlier figures and report are left as they were: not
/// redrawn in part, not removed.
#[test]
fn report_of_a_run_missing_a_sub_folder_is_refused_and_draws_nothing() {
    use predicates::prelude::PredicateBooleanExt;
    let src = run_dir();
    for sub in ["scenarios", "table2", "mission"] {
        assert!(src.join(sub).is_dir(), "reproduce --quick wrote no {sub}/");
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run");
        let status = std::process::Command::new("cp")
            .arg("-r")
            .arg(src)
            .arg(&run)
            .status()
            .unwrap();
        assert!(status.success());
        std::fs::remove_dir_all(run.join(sub)).unwrap();
        let before = tree(&run);
        assert!(
            before.keys().any(|p| p.starts_with("figures")),
            "no figures to keep"
        );
        Command::cargo_bin("suav")
            .unwrap()
            .args(["report", "--from"])
            .arg(&run)
            .assert()
            .failure()
            .stderr(
                predicates::str::contains(format!("{sub}/"))
                    .and(predicates::str::contains("missing")),
            );
        assert!(
            tree(&run) == before,
            "{sub}/ removed: the folder was changed"
        );
    }
}

#[test]
fn report_of_a_missing_folder_fails() {
    Command::cargo_bin("suav")
        .unwrap()
        .args(["report", "--from", "/nonexistent/run"])
        .assert()
        .failure()
        .stderr(predicates::str::contains("is not a folder"));
}

/// Chromium, where installed: `chromium` or `chromium-browser` on PATH, or /usr/bin/chromium.
fn chromium() -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    for d in std::env::split_paths(&path) {
        for n in ["chromium", "chromium-browser"] {
            let p = d.join(n);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    let p = PathBuf::from("/usr/bin/chromium");
    p.is_file().then_some(p)
}

/// Runs headless Chromium with the usual flags and a fresh profile; its standard output.
fn headless(chrome: &Path, args: &[String], page: &Path) -> Vec<u8> {
    let profile = tempfile::tempdir().unwrap();
    let mut child = std::process::Command::new(chrome)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            "--hide-scrollbars",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .args(args)
        .arg(format!("file://{}", page.display()))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut b = Vec::new();
        std::io::Read::read_to_end(&mut stdout, &mut b).unwrap();
        b
    });
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "chromium failed: {status}");
            break;
        }
        if start.elapsed() > Duration::from_secs(180) {
            let _ = child.kill();
            panic!("chromium did not finish in 180 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    reader.join().unwrap()
}

/// Writes each image's `naturalWidth` into the DOM after the page has loaded.
const IMAGE_PROBE: &str = "<script>window.addEventListener('load',function(){\
var im=document.images;var ok=0;for(var i=0;i<im.length;i++){\
im[i].setAttribute('data-natural-width',String(im[i].naturalWidth));\
if(im[i].complete&&im[i].naturalWidth>0){ok++;}}\
var d=document.createElement('div');d.id='image-check';\
d.textContent='loaded '+ok+' of '+im.length;document.body.appendChild(d);});</script>";

#[test]
fn report_renders_in_headless_chromium() {
    let Some(chrome) = chromium() else {
        eprintln!(
            "SKIPPED report_renders_in_headless_chromium: chromium not found on PATH or at \
             /usr/bin/chromium (.ci/run installs it with apt-get)"
        );
        return;
    };
    let dir = run_dir();
    let report = dir.join("report.html");
    let html = std::fs::read_to_string(&report).unwrap();
    let n_img = html.matches("<img ").count();
    assert!(n_img > 40, "{n_img} images in the report");

    // Every image decodes: a copy of the page with a probe script, its DOM after load.
    let work = tempfile::tempdir().unwrap();
    let probe = work.path().join("report_probe.html");
    std::fs::write(
        &probe,
        html.replace("</body>", &format!("{IMAGE_PROBE}</body>")),
    )
    .unwrap();
    let dom = String::from_utf8_lossy(&headless(
        &chrome,
        &["--virtual-time-budget=20000".into(), "--dump-dom".into()],
        &probe,
    ))
    .to_string();
    let expect = format!("loaded {n_img} of {n_img}");
    assert!(
        dom.contains(&expect),
        "not every image loaded: {:?}",
        dom.find("image-check")
            .map(|k| &dom[k..(k + 60).min(dom.len())])
    );
    let widths: Vec<u32> = dom
        .match_indices("data-natural-width=\"")
        .map(|(k, m)| {
            let rest = &dom[k + m.len()..];
            rest[..rest.find('"').unwrap()].parse().unwrap()
        })
        .collect();
    assert_eq!(widths.len(), n_img);
    assert!(widths.iter().all(|&w| w > 0), "an image has naturalWidth 0");

    // The page itself draws: a screenshot that is not blank.
    let shot = work.path().join("shot.png");
    headless(
        &chrome,
        &[
            format!("--screenshot={}", shot.display()),
            "--window-size=1280,3000".into(),
        ],
        &report,
    );
    let (w, h, px) = decode_png(&shot);
    assert_eq!((w, h), (1280, 3000));
    assert!(
        inked_pixels(&px) > px.len() / 100,
        "the screenshot is blank"
    );
    assert!(
        coloured_pixels(&px) > 1000,
        "no figure visible in the screenshot"
    );
}

//! `--report-html`: the page renders in a real headless browser (Debian's chromium) without a
//! console error and with every section, refers to nothing outside itself, says a refusal in
//! its first heading, escapes names from user files, and is the one output of a refused fit.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use planecal_core::report::html::{CALIBRATION_SECTIONS, OBSERVATION_SECTIONS, VERIFICATION_SECTIONS};

const BIN: &str = env!("CARGO_BIN_EXE_planecal");

/// Longest a page may take to load and draw in the headless browser.
const BROWSER_TIMEOUT_S: &str = "60";

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn data(dir: &str, name: &str) -> String {
    root().join("tests/data").join(dir).join(name).display().to_string()
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("planecal-tests-report-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[String]) -> Output {
    Command::new(BIN).args(args).output().expect("the binary runs")
}

fn args(a: &[&str]) -> Vec<String> {
    a.iter().map(|s| s.to_string()).collect()
}

/// The synthetic SCARA logs of tests/data/cli (known offset errors, three known planes).
fn scara(planes: &str, touches: &str) -> Vec<String> {
    args(&["--builtin", "scara_rrp", "--planes", &data("cli", planes), "--touches", &data("cli", touches)])
}

/// The MATE arm's real touches on three planes (FIGAROH data, tests/data/mate), with its
/// declared joint conventions, base pose and offsets free.
fn mate() -> Option<Vec<String>> {
    let urdf = data("mate", "mate.urdf");
    if !Path::new(&urdf).exists() {
        eprintln!("skipped: the MATE data (tests/data/mate) is not in this checkout");
        return None;
    }
    Some(args(&[
        "--urdf",
        &urdf,
        "--base",
        "Base",
        "--tip",
        "end_effector",
        "--planes",
        &data("mate", "planes.toml"),
        "--touches",
        &data("mate", "touches.csv"),
        "--joints",
        &data("mate", "joints.toml"),
        "--free",
        "base.*",
        "--free",
        "*.offset",
    ]))
}

/// Runs `planecal <command> <inputs> <extra> --report-html <dir>/<name>.html`, returns the page
/// and the exit code.
fn page(dir: &Path, name: &str, command: &str, inputs: &[String], extra: &[&str]) -> (PathBuf, String, Option<i32>) {
    let path = dir.join(format!("{name}.html"));
    let mut a = vec![command.to_string()];
    a.extend(inputs.iter().cloned());
    a.extend(args(extra));
    a.extend(["--report-html".to_string(), path.display().to_string()]);
    let o = run(&a);
    let html = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!("planecal {a:?} wrote no report ({e}); stderr:\n{}", String::from_utf8_lossy(&o.stderr))
    });
    (path, html, o.status.code())
}

/// The first `<h1>`'s text and the paragraph after it (the verdict banner).
fn banner(html: &str) -> (String, String) {
    let h1 = html.find("<h1>").expect("a first heading") + 4;
    let end = html[h1..].find("</h1>").unwrap() + h1;
    let p = html[end..].find("<p>").map_or(String::new(), |i| {
        let s = end + i + 3;
        html[s..s + html[s..].find("</p>").unwrap()].to_string()
    });
    (html[h1..end].to_string(), p)
}

/// Debian's chromium (or `PLANECAL_CHROMIUM`), when installed.
fn chromium() -> Option<String> {
    let candidates = std::env::var("PLANECAL_CHROMIUM")
        .into_iter()
        .chain(["chromium", "chromium-browser", "google-chrome"].map(String::from));
    candidates.into_iter().find(|c| Command::new(c).arg("--version").output().is_ok_and(|o| o.status.success()))
}

fn headless(browser: &str, extra: &[String], page: &Path) -> Output {
    let mut a = args(&[
        BROWSER_TIMEOUT_S,
        browser,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--hide-scrollbars",
        "--enable-logging=stderr",
        "--v=0",
    ]);
    a.extend(extra.iter().cloned());
    a.push(format!("file://{}", page.canonicalize().unwrap().display()));
    Command::new("timeout").args(&a).output().expect("timeout runs the browser")
}

/// Loads `page` in the browser: no console message, every section in the DOM, a screenshot.
fn check_in_browser(browser: &str, page: &Path, sections: &[&str]) {
    let dom = headless(browser, &args(&["--dump-dom"]), page);
    assert!(dom.status.success(), "{browser} failed on {}: {}", page.display(), String::from_utf8_lossy(&dom.stderr));
    let log = String::from_utf8_lossy(&dom.stderr);
    let console: Vec<&str> = log
        .lines()
        .filter(|l| {
            l.contains("CONSOLE")
                || l.contains("Uncaught")
                || l.contains("Failed to load resource")
                || l.contains("net::ERR")
        })
        .collect();
    assert!(console.is_empty(), "console errors loading {}:\n{}", page.display(), console.join("\n"));
    let dom = String::from_utf8_lossy(&dom.stdout);
    for id in sections {
        assert!(dom.contains(&format!("id=\"{id}\"")), "section `{id}` missing from the rendered {}", page.display());
    }
    assert!(dom.matches("<svg").count() >= 1, "no plot rendered in {}", page.display());
    let shots = Path::new(env!("CARGO_TARGET_TMPDIR")).join("report-screenshots");
    std::fs::create_dir_all(&shots).unwrap();
    let png = shots.join(page.with_extension("png").file_name().unwrap());
    let _ = std::fs::remove_file(&png);
    let shot = headless(browser, &[format!("--screenshot={}", png.display()), "--window-size=1000,2400".into()], page);
    assert!(shot.status.success(), "screenshot failed: {}", String::from_utf8_lossy(&shot.stderr));
    let bytes = std::fs::read(&png).expect("the screenshot is written");
    assert!(bytes.starts_with(b"\x89PNG") && bytes.len() > 10_000, "{} is not a screenshot of a page", png.display());
    eprintln!("screenshot: {}", png.display());
}

/// No script, no external reference: the file is read as it is, offline.
fn assert_self_contained(html: &str) {
    let lower = html.to_ascii_lowercase();
    for needle in ["<script", "http://", "https://", " src=", " href=", "url(", "@import", "<link", "<iframe", "<img"] {
        assert!(!lower.contains(needle), "the page contains `{needle}`");
    }
}

/// The report of the reference study's data: repetition 0 of the paper's set-up I (PUMA 560,
/// three planes, 40 touches each, noise type I), rebuilt from its random stream as the study
/// draws it, calibrated and rendered from memory.
fn paper_setup_i_page(dir: &Path) -> (PathBuf, String) {
    use planecal_core::simulate::{PAPER_STUDY, Repetition, Scenario};
    let scenario = Scenario::from_toml(PAPER_STUDY, Path::new("paper")).unwrap();
    let nominal = scenario.model().unwrap();
    let rep = Repetition::simulate(&scenario, &nominal, 0, 0).unwrap();
    let (readings, _) = rep.readings(&scenario, 0).unwrap();
    let data = rep.data(&readings, readings.len()).unwrap();
    assert_eq!(data.n_touches(), 120);
    let cal = planecal_core::identify::calibrate(&nominal, &data, &Default::default()).unwrap();
    let html = planecal_core::report::CalibrationReport::of_fit(&nominal, &data, &cal).unwrap().to_html();
    assert_eq!(banner(&html).0, "Calibration accepted", "set-up I calibrates in the study");
    let path = dir.join("paper-setup-I.html");
    std::fs::write(&path, &html).unwrap();
    (path, html)
}

#[test]
fn study_and_mate_reports_render_in_a_headless_browser() {
    let dir = temp_dir("browser");
    let mut pages = vec![];
    let (p, html, code) = page(
        &dir,
        "scara-calibrate",
        "calibrate",
        &scara("planes_estimated.toml", "touches.csv"),
        &["--loss", "huber"],
    );
    assert_eq!(code, Some(0));
    pages.push((p, html, &CALIBRATION_SECTIONS[..]));
    let (p, html, _) = page(&dir, "scara-observe", "observe", &scara("planes.toml", "touches_x_only.csv"), &[]);
    pages.push((p, html, &OBSERVATION_SECTIONS[..]));
    let (p, html, code) = page(&dir, "scara-verify", "verify", &scara("planes.toml", "heldout.csv"), &[]);
    assert_eq!(code, Some(0));
    pages.push((p, html, &VERIFICATION_SECTIONS[..]));
    let (p, html) = paper_setup_i_page(&dir);
    pages.push((p, html, &CALIBRATION_SECTIONS[..]));
    if let Some(m) = mate() {
        let (p, html, code) = page(&dir, "mate-calibrate", "calibrate", &m, &[]);
        assert_eq!(code, Some(0));
        pages.push((p, html, &CALIBRATION_SECTIONS[..]));
        let (p, html, code) = page(&dir, "mate-select", "calibrate", &m, &["--select"]);
        assert_eq!(code, Some(3), "the guard fires on MATE (docs/real-data.md)");
        pages.push((p, html, &CALIBRATION_SECTIONS[..]));
    }
    for (_, html, sections) in &pages {
        assert_self_contained(html);
        for id in sections.iter() {
            assert!(html.contains(&format!("id=\"{id}\"")), "section `{id}` missing");
        }
    }
    let Some(browser) = chromium() else {
        eprintln!(
            "skipped the browser check: no chromium found (apt-get install -y chromium, or set PLANECAL_CHROMIUM)"
        );
        return;
    };
    for (path, _, sections) in &pages {
        check_in_browser(&browser, path, sections);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_page_names_its_inputs_with_sha256_digests() {
    let dir = temp_dir("digest");
    let (_, html, _) = page(&dir, "p", "calibrate", &scara("planes.toml", "touches.csv"), &[]);
    // sha256sum tests/data/cli/touches.csv
    let bytes = std::fs::read(data("cli", "touches.csv")).unwrap();
    let digest = planecal_core::report::digest::sha256_hex(&bytes);
    assert!(
        html.contains(&digest) && html.contains(&format!(">{}<", bytes.len())),
        "digest {digest} of the touches not in the page"
    );
    assert!(html.contains("Calibration accepted"), "{}", banner(&html).0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_refused_calibration_says_so_in_its_first_heading_and_only_the_report_is_written() {
    let dir = temp_dir("refused");
    let out = dir.join("model.toml");
    let json = dir.join("report.json");
    // One plane cannot fix the SCARA's joint offsets: not a complete calibration (exit 1).
    let (_, html, code) = page(
        &dir,
        "incomplete",
        "calibrate",
        &scara("planes.toml", "touches_x_only.csv"),
        &["--out", &out.display().to_string(), "--report-out", &json.display().to_string()],
    );
    assert_eq!(code, Some(1));
    let (h1, why) = banner(&html);
    assert!(h1.starts_with("Incomplete calibration"), "{h1}");
    assert!(why.contains("No model file was written") && why.contains("link"), "{why}");
    assert!(!out.exists() && !json.exists(), "a refused fit writes no model and no JSON report");

    // A run-away guard far below the needed correction: the fit diverges.
    let (_, html, code) = page(
        &dir,
        "diverged",
        "calibrate",
        &scara("planes.toml", "touches.csv"),
        &["--max-angle-change", "0.01", "--out", &out.display().to_string()],
    );
    assert_eq!(code, Some(1));
    let (h1, why) = banner(&html);
    assert_eq!(h1, "Calibration refused: the fit diverged");
    assert!(!why.is_empty() && why.contains("No model file was written"), "{why}");
    assert!(!out.exists());

    if let Some(m) = mate() {
        let (_, html, code) = page(&dir, "guard", "calibrate", &m, &["--select", "--out", &out.display().to_string()]);
        assert_eq!(code, Some(3));
        let (h1, why) = banner(&html);
        assert_eq!(h1, "Calibration refused by the model-selection guard");
        assert!(why.starts_with("No candidate beats the nominal model on held-out data"), "{why}");
        assert!(html.contains("Guard: fired."));
        assert!(!out.exists());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn names_from_user_files_are_escaped() {
    let dir = temp_dir("escape");
    let planes = dir.join("planes.toml");
    let text = std::fs::read_to_string(data("cli", "planes.toml"))
        .unwrap()
        .replace("\"x_wall\"", "\"<script>alert(1)</script>&wall\"");
    std::fs::write(&planes, text).unwrap();
    let touches = std::fs::read_to_string(data("cli", "touches.csv"))
        .unwrap()
        .replace("x_wall", "<script>alert(1)</script>&wall");
    let touches_path = dir.join("touches.csv");
    std::fs::write(&touches_path, touches).unwrap();
    let inputs = args(&[
        "--builtin",
        "scara_rrp",
        "--planes",
        &planes.display().to_string(),
        "--touches",
        &touches_path.display().to_string(),
    ]);
    let (_, html, code) = page(&dir, "p", "calibrate", &inputs, &[]);
    assert_eq!(code, Some(0));
    assert!(!html.contains("<script") && html.contains("&lt;script&gt;alert(1)&lt;/script&gt;&amp;wall"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_report_is_never_written_over_an_input() {
    let dir = temp_dir("input");
    let touches = dir.join("touches.csv");
    std::fs::copy(data("cli", "touches.csv"), &touches).unwrap();
    let before = std::fs::read(&touches).unwrap();
    let mut a = vec!["calibrate".to_string()];
    a.extend(args(&[
        "--builtin",
        "scara_rrp",
        "--planes",
        &data("cli", "planes.toml"),
        "--touches",
        &touches.display().to_string(),
        "--report-html",
        &touches.display().to_string(),
    ]));
    let o = run(&a);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--report-html names the input given with --touches"));
    assert_eq!(std::fs::read(&touches).unwrap(), before);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_python_facing_constructors_render_from_memory() {
    use planecal_core::identify::{FitOptions, calibrate};
    use planecal_core::measure::{Estimate, Layout, Problem};
    use planecal_core::report::{CalibrationReport, ObservationReport};

    let model = planecal_core::model::scara_rrp().unwrap();
    let loaded = planecal_core::io::load_data(
        &model,
        Some(Path::new(&data("cli", "planes.toml"))),
        &[PathBuf::from(data("cli", "touches.csv"))],
        &[],
    )
    .unwrap();
    let cal = calibrate(&model, &loaded.data, &FitOptions::default()).unwrap();
    let page = CalibrationReport::of_fit(&model, &loaded.data, &cal).unwrap().to_html();
    assert_self_contained(&page);
    assert!(banner(&page).0 == "Calibration accepted" && page.contains("No file: the data were given in memory"));
    assert!(CALIBRATION_SECTIONS.iter().all(|id| page.contains(&format!("id=\"{id}\""))));

    let layout = Layout::new(&loaded.data, model.free_indices());
    let problem = Problem::new(&model, &loaded.data, &layout).unwrap();
    let analysis =
        planecal_core::observe::analyze(&problem, &Estimate::initial(&model, &loaded.data), &Default::default())
            .unwrap();
    let page = ObservationReport::of_analysis(&model, &loaded.data, analysis).to_html();
    assert_self_contained(&page);
    assert!(banner(&page).0.starts_with("Observability: "), "{}", banner(&page).0);
}

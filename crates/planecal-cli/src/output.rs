//! Human output (mm and degrees, units printed) and output files (prepared first, then written
//! atomically, so a failure never leaves a partial file).

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use planecal_core::identify::ResidualStats;
use planecal_core::io::{LoadedData, same_file, write_all_atomic};
use planecal_core::{Error, Model, ParamKind, Result};

/// Length in mm with three decimals.
pub fn mm(x: f64) -> String {
    if x.is_finite() { format!("{:.3}", x * 1e3) } else { "—".into() }
}

/// A parameter value with its unit (mm or deg).
pub fn value(kind: ParamKind, v: f64) -> String {
    match kind {
        ParamKind::Length => format!("{:.4} mm", v * 1e3),
        ParamKind::Angle => format!("{:.5} deg", v.to_degrees()),
    }
}

/// A signed parameter change with its unit (mm or deg).
pub fn delta(kind: ParamKind, v: f64) -> String {
    match kind {
        ParamKind::Length => format!("{:+.4} mm", v * 1e3),
        ParamKind::Angle => format!("{:+.5} deg", v.to_degrees()),
    }
}

/// Pretty JSON of anything serialisable.
pub fn json<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_string_pretty(v).expect("report types serialise")
}

/// One line about the model.
pub fn model_line(model: &Model) -> String {
    let free = model.free_indices().len();
    let joints: Vec<&str> = model.joints().iter().map(|j| j.name.as_str()).collect();
    format!(
        "model `{}`: {} joints ({}), {} parameters, {} free",
        model.name(),
        joints.len(),
        joints.join(", "),
        model.n_params(),
        free
    )
}

/// A few lines about the data and the reader's notes.
pub fn data_lines(loaded: &LoadedData) -> String {
    let d = &loaded.data;
    let mut s = String::new();
    let per: Vec<String> = d
        .planes()
        .iter()
        .zip(d.touches_per_plane())
        .map(|(p, n)| format!("{} {}{}", p.name, n, if p.estimated { " (estimated)" } else { " (known)" }))
        .collect();
    let _ = write!(s, "data: {} touches", d.n_touches());
    if !per.is_empty() {
        let _ = write!(s, " on {} planes [{}]", per.len(), per.join(", "));
    }
    let _ = writeln!(s, ", {} point measurements", d.n_points());
    for g in d.gauges() {
        let tol = g.tolerance.map_or(String::new(), |t| format!(" ± {:.4} mm", t * 1e3));
        let [a, b] = g.faces.map(|f| d.planes()[f].name.as_str());
        let _ = writeln!(s, "gauge block `{}`: faces {a} and {b}, {:.4} mm apart{tol}", g.name, g.separation * 1e3);
    }
    for n in &loaded.notes {
        let _ = writeln!(s, "note: {n}");
    }
    s
}

/// Residual table in mm; `before` optional.
pub fn residual_table(before: Option<&[ResidualStats]>, after: &[ResidualStats], after_label: &str) -> String {
    let mut s = String::new();
    let width = after.iter().map(|r| r.name.len()).max().unwrap_or(5).max(5);
    match before {
        Some(_) => {
            let _ = writeln!(s, "  {:<width$} {:>5}  {:>21}  {:>21}", "", "", "before", after_label);
            let _ = writeln!(
                s,
                "  {:<width$} {:>5}  {:>10} {:>10}  {:>10} {:>10}",
                "plane", "n", "RMS mm", "max mm", "RMS mm", "max mm"
            );
        }
        None => {
            let _ = writeln!(s, "  {:<width$} {:>5}  {:>10} {:>10}", "plane", "n", "RMS mm", "max mm");
        }
    }
    for (i, a) in after.iter().enumerate() {
        match before.and_then(|b| b.get(i)) {
            Some(b) => {
                let _ = writeln!(
                    s,
                    "  {:<width$} {:>5}  {:>10} {:>10}  {:>10} {:>10}",
                    a.name,
                    a.count,
                    mm(b.rms),
                    mm(b.max),
                    mm(a.rms),
                    mm(a.max)
                );
            }
            None => {
                let _ = writeln!(s, "  {:<width$} {:>5}  {:>10} {:>10}", a.name, a.count, mm(a.rms), mm(a.max));
            }
        }
    }
    s
}

/// Output files of one run: their targets are checked before any work ([`Outputs::plan`]),
/// their texts prepared in memory, and all of them written as one at the end
/// ([`write_all_atomic`]: every temporary first, then the renames).
pub struct Outputs {
    run_id: String,
    files: Vec<(PathBuf, String)>,
}

/// A command-line option and the path it names.
pub type Target<'a> = (&'a str, &'a Path);

impl Outputs {
    /// Refuses, before any work: an output that is one of the inputs (the same file, also
    /// through a symbolic or hard link: planecal never writes its inputs), two outputs on one
    /// file, and an output whose directory is missing or that is a directory.
    pub fn plan(inputs: &[Target<'_>], outputs: &[Target<'_>]) -> Result<Outputs> {
        for (i, &(flag, path)) in outputs.iter().enumerate() {
            let refuse = |message: String| {
                Err(Error::Io {
                    path: path.to_path_buf(),
                    source: std::io::Error::new(std::io::ErrorKind::InvalidInput, message),
                })
            };
            if let Some((input, _)) = inputs.iter().find(|(_, p)| same_file(path, p)) {
                return refuse(format!(
                    "{flag} names the input given with {input}: planecal never overwrites its inputs; choose another output path"
                ));
            }
            if let Some((other, _)) = outputs[..i].iter().find(|(_, p)| same_file(path, p)) {
                return refuse(format!("{flag} and {other} name the same file: each output needs its own path"));
            }
            let dir = match path.parent() {
                Some(d) if !d.as_os_str().is_empty() => d,
                _ => Path::new("."),
            };
            if !dir.is_dir() {
                return refuse(format!("{flag}: the directory {} does not exist", dir.display()));
            }
            if path.is_dir() {
                return refuse(format!("{flag}: is a directory"));
            }
        }
        Ok(Outputs { run_id: new_run_id(), files: vec![] })
    }

    /// The identifier written into every output of this run, so a reader can tell a set of
    /// files from one run from a mixed one.
    pub fn run_id(&self) -> &str {
        &self.run_id
    }

    /// Adds a file; `text` should already carry [`Outputs::run_id`] (see [`stamp_comment`]).
    pub fn add(&mut self, path: PathBuf, text: String) {
        self.files.push((path, text));
    }

    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }

    pub fn paths(&self) -> Vec<String> {
        self.files.iter().map(|(p, _)| p.display().to_string()).collect()
    }

    /// Writes every file, all or nothing (an error replaces none of them and leaves no
    /// temporary behind).
    pub fn write(&self) -> Result<()> {
        write_all_atomic(&self.files)
    }
}

/// Seconds and nanoseconds since the epoch and the process id: unique per run on one machine.
fn new_run_id() -> String {
    let t = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
    format!("{}.{:09}-{}", t.as_secs(), t.subsec_nanos(), std::process::id())
}

/// `text` with a first comment line naming the run: `# …` for TOML and CSV, `<!-- … -->` after
/// the XML declaration for URDF.
pub fn stamp_comment(text: &str, run_id: &str, xml: bool) -> String {
    if !xml {
        return format!("# planecal run-id: {run_id}\n{text}");
    }
    let comment = format!("<!-- planecal run-id: {run_id} -->\n");
    let declaration_end = if text.starts_with("<?xml") { text.find("?>").map(|i| i + 2) } else { None };
    match declaration_end {
        Some(end) => {
            let (decl, body) = text.split_at(end);
            format!("{decl}\n{comment}{}", body.trim_start_matches(['\r', '\n']))
        }
        None => format!("{comment}{text}"),
    }
}

/// Set once stdout is a closed pipe (`planecal … | head -1`): further output is dropped so the
/// command ends normally, with its own exit code and without a message (as grep and ripgrep
/// do). Output files are written before anything is printed, so none is affected.
static STDOUT_CLOSED: AtomicBool = AtomicBool::new(false);

/// What `print!`/`println!` do in this crate (see the macros in main.rs). Any other write error
/// of stdout (a full disk behind a redirect) is reported once on stderr, then output stops.
pub fn print_stdout(args: std::fmt::Arguments<'_>) {
    if STDOUT_CLOSED.load(Ordering::Relaxed) {
        return;
    }
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_fmt(args) {
        STDOUT_CLOSED.store(true, Ordering::Relaxed);
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            eprintln!("planecal: cannot write to stdout: {e}");
        }
    }
}

/// What `eprintln!` does in this crate (see the macros in main.rs): the message, or
/// nothing when stderr cannot take it — there is nowhere left to report that, and the exit
/// code still tells how the run ended.
pub fn print_stderr(args: std::fmt::Arguments<'_>) {
    let _ = std::io::stderr().lock().write_fmt(args);
}

//! Human output (mm and degrees, units printed) and output files (prepared first, then written
//! atomically, so a failure never leaves a partial file).

use std::fmt::Write as _;
use std::path::PathBuf;

use planecal_core::identify::ResidualStats;
use planecal_core::io::{write_atomic, LoadedData};
use planecal_core::{KinematicModel, ParamKind, Result};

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
pub fn model_line(model: &KinematicModel) -> String {
    let free = model.free_indices().len();
    let joints: Vec<&str> = model.joints().iter().map(|j| j.name.as_str()).collect();
    format!("model `{}`: {} joints ({}), {} parameters, {} free", model.name(), joints.len(), joints.join(", "), model.n_params(), free)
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
            let _ = writeln!(s, "  {:<width$} {:>5}  {:>10} {:>10}  {:>10} {:>10}", "plane", "n", "RMS mm", "max mm", "RMS mm", "max mm");
        }
        None => {
            let _ = writeln!(s, "  {:<width$} {:>5}  {:>10} {:>10}", "plane", "n", "RMS mm", "max mm");
        }
    }
    for (i, a) in after.iter().enumerate() {
        match before.and_then(|b| b.get(i)) {
            Some(b) => {
                let _ = writeln!(s, "  {:<width$} {:>5}  {:>10} {:>10}  {:>10} {:>10}", a.name, a.count, mm(b.rms), mm(b.max), mm(a.rms), mm(a.max));
            }
            None => {
                let _ = writeln!(s, "  {:<width$} {:>5}  {:>10} {:>10}", a.name, a.count, mm(a.rms), mm(a.max));
            }
        }
    }
    s
}

/// Output files, prepared in memory and written together at the end.
#[derive(Default)]
pub struct Outputs {
    files: Vec<(PathBuf, String)>,
}

impl Outputs {
    pub fn add(&mut self, path: PathBuf, text: String) {
        self.files.push((path, text));
    }

    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }

    pub fn paths(&self) -> Vec<String> {
        self.files.iter().map(|(p, _)| p.display().to_string()).collect()
    }

    /// Writes every file atomically (each one is complete or untouched). Every target is
    /// checked first, so a bad second path does not leave the first file written alone.
    pub fn write(&self) -> Result<()> {
        for (p, _) in &self.files {
            let dir = match p.parent() {
                Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
                _ => PathBuf::from("."),
            };
            let problem = if !dir.is_dir() {
                Some(format!("the directory {} does not exist", dir.display()))
            } else if p.is_dir() {
                Some("is a directory".to_string())
            } else {
                None
            };
            if let Some(m) = problem {
                return Err(planecal_core::Error::Io { path: p.clone(), source: std::io::Error::new(std::io::ErrorKind::NotFound, m) });
            }
        }
        for (p, t) in &self.files {
            write_atomic(p, t)?;
        }
        Ok(())
    }
}

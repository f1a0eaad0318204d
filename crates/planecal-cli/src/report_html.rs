//! `--report-html FILE` of `calibrate`, `observe` and `verify`: the flag, and what the page
//! needs from the command line (the input files to digest, the command as typed). The page
//! itself is drawn by `planecal_core::report::html`.

use std::path::PathBuf;

use clap::Args;
use planecal_core::Result;
use planecal_core::report::Inputs;

use crate::output::Target;

/// The flag, flattened into each command.
#[derive(Args, Debug, Clone)]
#[group(skip)]
pub struct ReportHtmlArgs {
    /// Write the report as one self-contained HTML file (inline plots, no script, no network).
    /// Also written when a calibration is refused: it says why.
    #[arg(long, value_name = "FILE", help_heading = "Output")]
    pub report_html: Option<PathBuf>,
}

impl ReportHtmlArgs {
    /// The output target, for [`crate::output::Outputs::plan`].
    pub fn target(&self) -> Option<Target<'_>> {
        self.report_html.as_deref().map(|p| ("--report-html", p))
    }

    /// The input files digested and the command line, for the page's "Inputs" section; left
    /// empty without `--report-html` (digesting a large log costs a read of it).
    pub fn inputs(&self, files: &[Target<'_>]) -> Result<Inputs> {
        if self.report_html.is_none() {
            return Ok(Inputs::default());
        }
        Inputs::read(files, command_line())
    }
}

/// The command line as typed, each argument quoted for a POSIX shell when it needs it.
fn command_line() -> String {
    let quote = |a: String| {
        if !a.is_empty() && a.chars().all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c)) {
            a
        } else {
            format!("'{}'", a.replace('\'', r"'\''"))
        }
    };
    let mut args = std::env::args();
    let program = args
        .next()
        .map(|p| std::path::Path::new(&p).file_name().map_or(p.clone(), |f| f.to_string_lossy().into_owned()));
    program.into_iter().chain(args.map(quote)).collect::<Vec<_>>().join(" ")
}

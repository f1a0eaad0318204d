//! `planecal`: the command-line front end. Thin: every computation lives in planecal-core.
//!
//! Exit codes: 0 success; 1 the command ran but the result is not usable (not a complete
//! calibration, nothing written; a base fit that did not converge; a target that could not be
//! compensated); 2 bad input or another error (one message on stderr naming the file, the line
//! and the column or key); 3 the model-selection guard fired (no candidate beats the nominal
//! model; nothing written without --force); 101 only for a bug (a Rust panic: please report).
//! docs/cli.md, "What planecal guarantees", says what the outputs and inputs can rely on.

/// Every `print!`/`println!` of the commands goes through [`output::print_stdout`], which
/// turns a closed pipe into a quiet end of output instead of std's panic (exit 101).
/// Declared before the modules so that it shadows std's macros in all of them.
macro_rules! print {
    ($($arg:tt)*) => { $crate::output::print_stdout(format_args!($($arg)*)) };
}

/// See [`print!`].
macro_rules! println {
    () => { $crate::output::print_stdout(format_args!("\n")) };
    ($($arg:tt)*) => { $crate::output::print_stdout(format_args!("{}\n", format_args!($($arg)*))) };
}

/// Every `eprintln!` (messages, warnings, progress lines) goes through
/// [`output::print_stderr`], which ignores write errors: a closed stderr (`2>&-` or a reader
/// that went away) must not turn a message into std's panic (exit 101). Shadows std's macro
/// like [`print!`].
macro_rules! eprintln {
    ($($arg:tt)*) => { $crate::output::print_stderr(format_args!("{}\n", format_args!($($arg)*))) };
}

mod bag;
mod calibrate;
mod checks;
mod compensate;
mod export;
mod flags;
mod model_args;
mod observe;
mod output;
mod plan;
mod report_html;
mod study;
mod verify;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Robot kinematic calibration with planar constraints.
#[derive(Parser)]
#[command(name = "planecal", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The subcommands. Parsed once per run, so the size of the largest variant does not matter.
#[derive(Subcommand)]
#[allow(clippy::large_enum_variant)]
enum Command {
    /// Run a built-in study: `paper` is the reference study (PUMA 560, set-ups I–IV, noise I–III).
    Study(study::StudyArgs),
    /// Run any scenario file (TOML).
    Simulate(study::SimulateArgs),
    /// Observability report of a touch/point log (or a plan of touches) before any fit.
    Observe(observe::ObserveCmd),
    /// Calibrate a model from touch/point logs; print the report, write the calibrated model.
    Calibrate(calibrate::CalibrateCmd),
    /// Apply a model to held-out logs: plane residuals, or point errors (optionally after
    /// fitting the measurement frame).
    Verify(verify::VerifyCmd),
    /// Export a calibrated URDF and the parameters as JSON.
    Export(export::ExportCmd),
    /// Joints and corrected targets that bring the calibrated robot's tool onto targets.
    Compensate(compensate::CompensateCmd),
    /// Plan a calibration: the touches to make on the planes, the predicted accuracy beside a
    /// random selection, or a ranking of plate layouts.
    Plan(plan::PlanCmd),
    /// ROS 2 recordings: inspect a bag, or extract its touches as a touch log.
    Bag(bag::BagCmd),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Study(a) => study::study(a),
        Command::Simulate(a) => study::simulate(a),
        Command::Observe(a) => observe::run(a),
        Command::Calibrate(a) => calibrate::run(a),
        Command::Verify(a) => verify::run(a),
        Command::Export(a) => export::run(a),
        Command::Compensate(a) => compensate::run(a),
        Command::Plan(a) => plan::run(a),
        Command::Bag(a) => bag::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

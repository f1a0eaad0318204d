//! `planecal`: the command-line front end. Thin: every computation lives in planecal-core.

mod study;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Robot kinematic calibration with planar constraints.
#[derive(Parser)]
#[command(name = "planecal", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a built-in study: `paper` is the reference study (PUMA 560, set-ups I–IV, noise I–III).
    Study(study::StudyArgs),
    /// Run any scenario file (TOML).
    Simulate(study::SimulateArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Study(a) => study::study(a),
        Command::Simulate(a) => study::simulate(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

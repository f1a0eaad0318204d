//! The tests of the `planecal` command line: one test binary, one module per area, each running
//! the built binary on fixtures and on bad input.

#[path = "../common/ctu.rs"]
mod ctu;

mod bag;
mod commands;
mod conventions;
mod gauge;
mod observe;
mod plan;
mod report;
mod robust;

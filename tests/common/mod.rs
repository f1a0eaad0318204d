//! What several test modules share: the robots, the study's set-ups, random models, the planning
//! study, the CTU Motoman data (when ../shared has it) and the benchmarks' touch-making pieces.
// Each module uses a part of every helper.
#![allow(dead_code, unused_imports)]

pub mod ctu;
#[path = "../../benches/peers_common.rs"]
pub mod peers;
pub mod plan_study;
pub mod random_models;
pub mod robots;
pub mod setups;

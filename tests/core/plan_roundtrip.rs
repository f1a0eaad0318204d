//! Touch programs end to end: written in a controller's joint conventions and read back
//! (bit for bit), executed on a simulated robot, and — the round trip of issue 18 — a plan's
//! program run on perturbed robots and calibrated gives the accuracy the plan predicted.

use crate::common::robots;

use nalgebra::Vector3;
use planecal_core::io::conventions::{ColumnUnit, Conventions, JointConvention};
use planecal_core::io::logs::{AngleUnit, LengthUnit};
use planecal_core::io::planes::{PlanesFile, planes_from_toml_str, planes_to_toml_string};
use planecal_core::io::touch_program::touch_program_from_str;
use planecal_core::io::{ProgramUnits, read_touch_program, touch_program_to_string, write_touch_program};
use planecal_core::measure::PlaneEntry;
use planecal_core::model::{JointType, Model};
use planecal_core::plan::{Candidate, PlanOptions, TaskRegion};
use planecal_core::simulate::{Execution, JointNoise, Sampling, execute, perturb, stream_rng};
use planecal_core::{Error, FitOptions, calibrate, load_data_with_conventions, scara_rrp, tool_pose};
use proptest::prelude::*;
use rand::Rng;

/// The planes file a program is read against: `planes` as written by the crate.
fn planes_file(planes: &[PlaneEntry]) -> PlanesFile {
    planes_from_toml_str(&planes_to_toml_string(planes, "test planes"), "planes.toml").unwrap()
}

/// `n` touches of `model` on `planes` (round robin), each approaching along −normal.
fn touches_on(model: &Model, planes: &[PlaneEntry], n: usize, seed: u64) -> Vec<Candidate> {
    let mut rng = stream_rng(seed, &[7]);
    let mut out = vec![];
    while out.len() < n {
        let plane = out.len() % planes.len();
        let q0 = robots::draw_q(model, &mut rng);
        if let Some(q) = robots::onto_plane(model, &planes[plane].plane, &q0) {
            // Into the plate, away from the base at the origin.
            let n = planes[plane].plane.normal();
            let approach = if planes[plane].plane.signed_distance(&Vector3::zeros()) >= 0.0 { -n } else { n };
            out.push(Candidate { plane, joints: q, approach });
        }
    }
    out
}

/// A random convention for each joint of `model`: sign, scale, zero offset, column unit.
fn random_conventions(model: &Model, seed: u64) -> Conventions {
    let mut rng = stream_rng(seed, &[11]);
    let joints = model
        .joints()
        .iter()
        .map(|j| {
            let prismatic = j.kind == JointType::Prismatic;
            let mut c = JointConvention::identity(&j.name, prismatic);
            c.sign = if rng.random_bool(0.5) { -1.0 } else { 1.0 };
            c.scale = if rng.random_bool(0.5) { 1.0 } else { rng.random_range(0.5..2.0) };
            if rng.random_bool(0.5) {
                c.offset = rng.random_range(-1.0..1.0) * if prismatic { 0.2 } else { 3.0 };
            }
            c.unit = match (rng.random_range(0..3), prismatic) {
                (0, _) => None,
                (1, false) => Some(ColumnUnit::Deg),
                (_, false) => Some(ColumnUnit::Rad),
                (1, true) => Some(ColumnUnit::Mm),
                (_, true) => Some(ColumnUnit::M),
            };
            c
        })
        .collect();
    Conventions::new(model, joints).unwrap()
}

/// Roundings between a model value and its read-back (unit, scale, sign, offset on each way),
/// in units of the larger of the value and the offset: what "bit for bit" cannot beat when the
/// reading's float grid is coarser than the value's (an offset larger than the value, a scale
/// whose product skips floats).
const ROUNDINGS: f64 = 4.0;

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Written in any conventions and units, a program reads back (with the same conventions)
    /// to the model's joint values bit for bit, with its planes, targets and approaches.
    #[test]
    fn program_reads_back_bit_for_bit(seed in any::<u64>(), scara in any::<bool>(), deg in any::<bool>(), mm in any::<bool>()) {
        let model = if scara { scara_rrp().unwrap() } else { robots::puma() };
        let planes = robots::four_planes(if scara { 0.6 } else { 0.8 }, false);
        let touches = touches_on(&model, &planes, 8, seed);
        let conventions = random_conventions(&model, seed);
        let units = ProgramUnits {
            angle: if deg { AngleUnit::Deg } else { AngleUnit::Rad },
            length: if mm { LengthUnit::Mm } else { LengthUnit::M },
        };
        let text = touch_program_to_string(&model, &planes, &touches, units, Some(&conventions), "a test").unwrap();
        let back = touch_program_from_str(&text, "program.csv", &model, &planes_file(&planes), Some(&conventions)).unwrap();
        prop_assert!(back.notes.is_empty(), "{:?}", back.notes);
        prop_assert_eq!(back.targets.len(), touches.len());
        for (k, (t, b)) in touches.iter().zip(&back.targets).enumerate() {
            prop_assert_eq!(b.target, k + 1);
            prop_assert_eq!(b.touch.plane, t.plane);
            prop_assert_eq!(b.touch.approach, t.approach);
            for (j, (got, want)) in b.touch.joints.iter().zip(&t.joints).enumerate() {
                let offset = conventions.joints[j].offset;
                prop_assert!((got - want).abs() <= ROUNDINGS * f64::EPSILON * want.abs().max(offset.abs()),
                    "target {} joint {j}: {got:?} for {want:?}", k + 1);
            }
        }
    }
}

/// Where the float grid allows, the read-back is exact. Measured over these 1 440 values: 1 064
/// exact, 565 of the 616 without an offset (an offset larger than the value puts the sum on a
/// coarser grid than the value's: 61 % exact there); the plain inverse formula, without the
/// search among neighbouring floats, gave 1 060.
#[test]
fn most_values_read_back_bit_for_bit() {
    let (mut exact, mut all, mut exact_without_offset, mut all_without_offset) = (0usize, 0usize, 0usize, 0usize);
    for seed in 0..40 {
        let scara = seed % 2 == 0;
        let model = if scara { scara_rrp().unwrap() } else { robots::puma() };
        let planes = robots::four_planes(if scara { 0.6 } else { 0.8 }, false);
        let touches = touches_on(&model, &planes, 8, seed);
        let conventions = random_conventions(&model, seed);
        let units =
            ProgramUnits { angle: if seed % 4 < 2 { AngleUnit::Deg } else { AngleUnit::Rad }, length: LengthUnit::Mm };
        let text = touch_program_to_string(&model, &planes, &touches, units, Some(&conventions), "").unwrap();
        let back =
            touch_program_from_str(&text, "program.csv", &model, &planes_file(&planes), Some(&conventions)).unwrap();
        for (t, b) in touches.iter().zip(&back.targets) {
            for (j, (got, want)) in b.touch.joints.iter().zip(&t.joints).enumerate() {
                let same = usize::from(got.to_bits() == want.to_bits());
                exact += same;
                all += 1;
                if conventions.joints[j].offset == 0.0 {
                    exact_without_offset += same;
                    all_without_offset += 1;
                }
            }
        }
    }
    println!("bit for bit: {exact} of {all}; without an offset: {exact_without_offset} of {all_without_offset}");
    assert!(exact_without_offset * 100 >= all_without_offset * 90, "{exact_without_offset} of {all_without_offset}");
    assert!(exact * 100 >= all * 70, "{exact} of {all}");
}

/// Without a convention and in radians the file holds the model's values themselves.
#[test]
fn program_without_conventions_holds_the_joints() {
    let model = robots::puma();
    let planes = robots::four_planes(0.8, false);
    let touches = touches_on(&model, &planes, 2, 1);
    let units = ProgramUnits { angle: AngleUnit::Rad, length: LengthUnit::M };
    let text = touch_program_to_string(&model, &planes, &touches, units, None, "").unwrap();
    let row: Vec<&str> = text.lines().nth(2).unwrap().split(',').collect();
    assert_eq!(row[0], "1");
    assert_eq!(row[1], planes[touches[0].plane].name);
    assert_eq!(row[2].parse::<f64>().unwrap(), touches[0].joints[0]);
}

/// A program is a touch log: `calibrate`'s reader takes it without a note about its columns.
#[test]
fn program_reads_as_a_touch_log() {
    let model = robots::puma();
    let planes = robots::four_planes(0.8, false);
    let touches = touches_on(&model, &planes, 4, 2);
    let text = touch_program_to_string(&model, &planes, &touches, ProgramUnits::default(), None, "").unwrap();
    let log = planecal_core::io::logs::touch_log_from_str(&text, "p.csv", &model, Some(&planes_file(&planes))).unwrap();
    assert_eq!(log.touches.len(), 4);
    assert!(log.notes.is_empty(), "{:?}", log.notes);
}

/// Bad program rows are errors naming the line and the column.
#[test]
fn program_errors_name_line_and_column() {
    let model = scara_rrp().unwrap();
    let planes = robots::four_planes(0.6, false);
    let file = planes_file(&planes);
    let head = "# units: angle=deg, length=mm\ntarget,plane,link1,link2,link3,approach_x,approach_y,approach_z\n";
    let cases = [
        (format!("{head}x,floor,1,2,3,0,0,-1\n"), 3, "target"),
        (format!("{head}1,floor,1,2,3,0,0,-2\n"), 3, "approach_x"),
        (format!("{head}1,floor,1,2,3,0,nan,-1\n"), 3, "approach_y"),
        ("# units: angle=deg, length=mm\nplane,link1,link2,link3\nfloor,1,2,3\n".to_string(), 2, "target"),
    ];
    for (text, line, field) in cases {
        match touch_program_from_str(&text, "p.csv", &model, &file, None) {
            Err(Error::Input { line: l, field: f, message, .. }) => {
                assert_eq!((l, f.as_str()), (line, field), "{text:?}: {message}")
            }
            other => panic!("{text:?}: expected an input error, got {other:?}"),
        }
    }
}

/// On the nominal robot, a touch planned on the plate is recorded where it was planned.
#[test]
fn execution_on_the_nominal_robot_touches_at_the_target() {
    let model = robots::puma();
    let planes = robots::four_planes(0.8, false);
    let touches = touches_on(&model, &planes, 8, 3);
    let quiet =
        Execution { noise: JointNoise { intensity: 0.0, ..robots::NOISE }, roughness: 0.0, ..Execution::default() };
    let run = execute(&model, &planes, &touches, &quiet, &mut stream_rng(3, &[1])).unwrap();
    assert_eq!(run.data.n_touches(), 8);
    for (i, t) in touches.iter().enumerate() {
        let (plane, q) = run.data.touch(i);
        assert_eq!(plane, t.plane);
        let gap = q.iter().zip(&t.joints).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(gap < 1e-9, "touch {i}: joints moved {gap:e}");
    }
}

/// On a perturbed robot the recorded contacts lie on the (rough) plates, a few mm from the
/// planned points, and the readings carry the noise.
#[test]
fn execution_on_a_perturbed_robot_touches_the_plates() {
    let model = robots::puma();
    let planes = robots::four_planes(0.8, false);
    let touches = touches_on(&model, &planes, 12, 4);
    let actual = robots::actual_of(&model, 4);
    let execution = Execution::default();
    let run = execute(&actual, &planes, &touches, &execution, &mut stream_rng(4, &[1])).unwrap();
    for (i, t) in touches.iter().enumerate() {
        let contact = run.contacts[i];
        let d = planes[t.plane].plane.signed_distance(&contact);
        assert!(d.abs() <= execution.roughness * (1.0 + 1e-9), "touch {i}: {d:e} m off the plate");
        let tip = planecal_core::tool_pose(&actual, actual.values(), &run.joints[i]).unwrap().translation;
        assert!((tip - contact).norm() < 1e-9, "touch {i}: the tool is not at the contact");
        let noise = run.data.touch(i).1.iter().zip(&run.joints[i]).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(noise > 0.0 && noise <= 3f64.sqrt() * execution.noise.intensity, "touch {i}: noise {noise:e}");
    }
}

/// A target whose approach misses the plate, or meets it beyond the travel, is refused, naming it.
#[test]
fn execution_refuses_a_missed_contact() {
    let model = robots::puma();
    let planes = robots::four_planes(0.8, false);
    let mut touches = touches_on(&model, &planes, 3, 5);
    let (u, _) = planes[touches[1].plane].plane.tangent_basis();
    touches[1].approach = u;
    let err = execute(&model, &planes, &touches, &Execution::default(), &mut stream_rng(5, &[1])).unwrap_err();
    assert!(err.to_string().contains("target 2 on plane"), "{err}");
    let mut far = touches_on(&model, &planes, 3, 5);
    let n = planes[far[2].plane].plane.normal();
    let moved = robots::onto_plane(
        &model,
        &planecal_core::Plane::new(n, planes[far[2].plane].plane.offset() + 0.05).unwrap(),
        &far[2].joints,
    )
    .unwrap();
    far[2].joints = moved;
    let err = execute(&model, &planes, &far, &Execution::default(), &mut stream_rng(5, &[1])).unwrap_err();
    assert!(err.to_string().contains("target 3 on plane") && err.to_string().contains("travel"), "{err}");
}

// ---------------------------------------------------------------------------------------------
// The round trip: plan → program in the controller's conventions → runs on perturbed robots →
// logs → `load_data_with_conventions` + `calibrate` → the accuracy the plan predicted.

/// The controller's conventions of the round trip: degrees, joint 2 turning the other way,
/// joint 3 with its zero 90° off and joint 5 with a gear ratio.
const CONTROLLER_JOINTS: &str = "[joint.link2]\nsign = -1\n[joint.link3]\noffset = 90\n[joint.link5]\nscale = 2.0\n";

/// What a round trip measured: the predicted mean 1σ tool-point error over the task region,
/// and the simulated one over the same configurations (m).
struct RoundTrip {
    predicted: f64,
    simulated: f64,
    seeds: usize,
}

/// Plans the PUMA of the study on set-up I's planes (budget 60 from `pool` candidates per
/// plane), writes the program in [`CONTROLLER_JOINTS`], runs it on `seeds` perturbed robots
/// (the study's 1 mm / 0.1° perturbation, 50 µrad uniform noise, 10 µm roughness), writes each
/// run as a log, reads it back with the conventions and calibrates.
///
/// Like is compared with like: the prediction at a task configuration is the RMS length of the
/// tool-point error over repeated calibrations (√trace of its covariance), so the simulated
/// figure is, at each configuration, the RMS over seeds of the length of the calibrated-minus-
/// actual tool point; both are then averaged over the same configurations.
fn round_trip(pool: usize, task_samples: usize, seeds: usize) -> RoundTrip {
    let scenario = planecal_core::Scenario::from_toml(
        planecal_core::simulate::PAPER_STUDY,
        std::path::Path::new("paper_study.toml"),
    )
    .unwrap();
    let nominal = scenario.model().unwrap();
    let setup = scenario.setups.iter().find(|s| s.name == "I").unwrap();
    let planes: Vec<PlaneEntry> = setup
        .planes
        .iter()
        .map(|p| PlaneEntry { name: p.name.clone(), plane: p.plane(), estimated: p.estimated })
        .collect();
    let mut rng = stream_rng(18, &[1]);
    let task: Vec<Vec<f64>> = (0..task_samples).map(|_| robots::draw_q(&nominal, &mut rng)).collect();
    let options = PlanOptions {
        budget: 60,
        pool,
        restarts: 1,
        task: TaskRegion::Joints(task.clone()),
        sampling: Sampling { roughness: 0.0, ..scenario.sampling() },
        ..PlanOptions::default()
    };
    let plan = planecal_core::plan::plan(&nominal, &planes, &options, &|| ()).unwrap();

    let dir = std::env::temp_dir().join(format!("planecal-plan-roundtrip-{}-{seeds}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let planes_path = dir.join("planes.toml");
    std::fs::write(&planes_path, planes_to_toml_string(&planes, "set-up I")).unwrap();
    let joints_path = dir.join("joints.toml");
    std::fs::write(&joints_path, CONTROLLER_JOINTS).unwrap();
    let conventions = Conventions::load(&joints_path, &nominal).unwrap();
    let units = ProgramUnits::default();
    let program_path = dir.join("program.csv");
    write_touch_program(&program_path, &nominal, &planes, &plan.touches, units, Some(&conventions), "round trip")
        .unwrap();
    let program = read_touch_program(&program_path, &nominal, &planes_file(&planes), Some(&conventions)).unwrap();
    let targets: Vec<Candidate> = program.targets.into_iter().map(|t| t.touch).collect();

    let execution = Execution {
        noise: JointNoise { intensity: options.noise, ..robots::NOISE },
        roughness: options.roughness,
        ..Execution::default()
    };
    let mut squared = vec![0.0; task.len()];
    for seed in 0..seeds as u64 {
        let mut rng = stream_rng(seed, &[18]);
        let actual = perturb(&nominal, &nominal.free_indices(), 1e-3, 0.1f64.to_radians(), &mut rng).unwrap();
        let run = execute(&actual, &planes, &targets, &execution, &mut rng).unwrap();
        let readings: Vec<Candidate> = (0..run.data.n_touches())
            .map(|i| {
                let (plane, q) = run.data.touch(i);
                Candidate { plane, joints: q.to_vec(), approach: targets[i].approach }
            })
            .collect();
        let log = dir.join(format!("run-{seed}.csv"));
        write_touch_program(&log, &nominal, &planes, &readings, units, Some(&conventions), "a simulated run").unwrap();
        let loaded = load_data_with_conventions(&nominal, Some(&planes_path), &[log], &[], Some(&conventions)).unwrap();
        assert!(loaded.notes.is_empty(), "{:?}", loaded.notes);
        let fit = calibrate(&nominal, &loaded.data, &FitOptions::default()).unwrap();
        let calibrated = fit.calibrated_model();
        for (s, q) in squared.iter_mut().zip(&task) {
            let p = tool_pose(calibrated, calibrated.values(), q).unwrap().translation;
            let a = tool_pose(&actual, actual.values(), q).unwrap().translation;
            *s += (p - a).norm_squared();
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
    let simulated = squared.iter().map(|s| (s / seeds as f64).sqrt()).sum::<f64>() / task.len() as f64;
    RoundTrip { predicted: plan.predicted.mean, simulated, seeds }
}

impl RoundTrip {
    fn ratio(&self) -> f64 {
        self.simulated / self.predicted
    }

    fn print(&self) {
        println!(
            "round trip, {} seeds: predicted {:.2} µm, simulated {:.2} µm, ratio {:.3}",
            self.seeds,
            self.predicted * 1e6,
            self.simulated * 1e6,
            self.ratio()
        );
    }
}

/// The round trip in CI: few seeds, so a wider band than 25 %: with 8 seeds the RMS over seeds
/// is itself uncertain by about 1/√(2·8·3) ≈ 14 % (three coordinates per seed), and twice that
/// on top of 25 % keeps a correct pipeline from failing by chance.
#[test]
fn round_trip_agrees_with_the_prediction() {
    let r = round_trip(60, 60, 8);
    r.print();
    assert!((r.ratio() - 1.0).abs() <= 0.55, "simulated / predicted = {:.3}", r.ratio());
}

/// The must-show of issue 18: 40 seeds, within 25 % (`cargo test -p planecal-core --test
/// plan_roundtrip -- --ignored --nocapture`; its output is quoted in docs/benchmarks.md).
#[test]
#[ignore = "6 s in a debug build, beyond the CI budget of a test"]
fn round_trip_agrees_with_the_prediction_over_many_seeds() {
    let r = round_trip(400, 400, 40);
    r.print();
    assert!((r.ratio() - 1.0).abs() <= 0.25, "simulated / predicted = {:.3}", r.ratio());
}

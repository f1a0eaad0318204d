//! Touch programs end to end: written in a controller's joint conventions and read back
//! (bit for bit), executed on a simulated robot, and — the round trip of issue 18 — a plan's
//! program run on perturbed robots and calibrated gives the accuracy the plan predicted.

#[path = "common/robots.rs"]
mod robots;

use nalgebra::Vector3;
use planecal_core::io::conventions::{ColumnUnit, Conventions, JointConvention};
use planecal_core::io::logs::{AngleUnit, LengthUnit, PlanesFile, planes_from_toml_str, planes_to_toml_string};
use planecal_core::io::touch_program::touch_program_from_str;
use planecal_core::io::{ProgramUnits, touch_program_to_string};
use planecal_core::measure::PlaneEntry;
use planecal_core::model::{JointType, Model};
use planecal_core::plan::Candidate;
use planecal_core::simulate::{Execution, JointNoise, execute, stream_rng};
use planecal_core::{Error, scara_rrp};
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

//! Joint conventions (core): the file format, the one formula, where it applies, and bad input
//! naming file, line and key.

use std::path::PathBuf;

use planecal_core::io::conventions::{ColumnUnit, Conventions, JointConvention};
use planecal_core::io::{assemble, load_data, load_data_with_conventions, planes_from_toml_str, touch_log_from_str};
use planecal_core::model::scara_rrp;
use planecal_core::{Error, Model};
use proptest::prelude::*;

/// SCARA RRP: `link1`, `link2` revolute, `link3` prismatic.
fn scara() -> Model {
    scara_rrp().unwrap()
}

fn input(e: Error) -> (usize, String, String) {
    match e {
        Error::Input { line, field, message, .. } => (line, field, message),
        other => panic!("expected an input error, got {other:?}"),
    }
}

#[test]
fn file_keys_and_the_formula() {
    let m = scara();
    let text = "# log conventions\n[joint.link2]\nsign = -1\nscale = 2.0\noffset = 90\nunit = \"deg\"\n\n[joint.link3]\noffset = 5\nunit = \"mm\"\n";
    let c = Conventions::from_toml_str(text, "j.toml", &m).unwrap();
    assert_eq!(c.joints.len(), 2);
    let (l2, l3) = (&c.joints[0], &c.joints[1]);
    assert_eq!((l2.joint.as_str(), l2.line, l2.unit), ("link2", 2, Some(ColumnUnit::Deg)));
    assert_eq!((l3.joint.as_str(), l3.line, l3.prismatic), ("link3", 8, true));
    // q_model = sign·scale·u·q_log + offset, the offset in deg (revolute) / mm (prismatic).
    let declared_rad = 1.0;
    assert!((l2.to_model(10.0, declared_rad) - (-2.0 * 10f64.to_radians() + 90f64.to_radians())).abs() < 1e-15);
    assert!((l3.to_model(100.0, 1.0) - (0.1 + 0.005)).abs() < 1e-15);
    // Without `unit` the column keeps the log's declared unit.
    let plain = Conventions::from_toml_str("[joint.link1]\nsign = -1\n", "j.toml", &m).unwrap();
    assert!((plain.joints[0].to_model(30.0, 1f64.to_radians()) + 30f64.to_radians()).abs() < 1e-15);
}

#[test]
fn conventions_apply_once_when_the_logs_are_loaded() {
    let m = scara();
    let dir = std::env::temp_dir().join(format!("planecal-conventions-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let planes = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/cli/planes.toml");
    let log = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/cli/touches.csv");
    let joints = dir.join("j.toml");
    std::fs::write(&joints, "[joint.link1]\nsign = -1\noffset = 90\n[joint.link3]\nscale = 0.5\n").unwrap();
    let c = Conventions::load(&joints, &m).unwrap();
    let plain = load_data(&m, Some(&planes), std::slice::from_ref(&log), &[]).unwrap();
    let conv = load_data_with_conventions(&m, Some(&planes), &[log], &[], Some(&c)).unwrap();
    for i in 0..plain.data.n_touches() {
        let (a, b) = (plain.data.touch(i).1, conv.data.touch(i).1);
        assert!((b[0] - (-a[0] + 90f64.to_radians())).abs() < 1e-14);
        assert_eq!(b[1], a[1]);
        assert!((b[2] - 0.5 * a[2]).abs() < 1e-15);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_unit_override_is_relative_to_the_declared_unit() {
    // A log declared in rad whose link2 column is really in degrees.
    let m = scara();
    let planes = planes_from_toml_str(
        "units = { length = \"m\" }\n[[plane]]\nname = \"a\"\nnormal = [1, 0, 0]\noffset = -0.5\n",
        "p.toml",
    )
    .unwrap();
    let mut log = touch_log_from_str(
        "# units: angle=rad, length=m\nplane,link1,link2,link3\na,0.5,45,0.1\n",
        "t.csv",
        &m,
        Some(&planes),
    )
    .unwrap();
    let c = Conventions::from_toml_str("[joint.link2]\nunit = \"deg\"\n", "j.toml", &m).unwrap();
    c.apply_to_logs(&m, std::slice::from_mut(&mut log), &mut []);
    let d = assemble(&m, Some(&planes), &[log], &[]).unwrap();
    let q = d.data.touch(0).1;
    assert_eq!(q[0], 0.5);
    assert!((q[1] - 45f64.to_radians()).abs() < 1e-15);
}

#[test]
fn bad_conventions_name_file_line_and_key() {
    let m = scara();
    let cases = [
        ("[joint.elbow]\nsign = -1\n", 1, "joint.elbow", "no joint"),
        ("[joint.link1]\nscale = 0\n", 2, "joint.link1.scale", "non-zero"),
        ("[joint.link1]\nsign = 2\n", 2, "joint.link1.sign", "+1 or -1"),
        ("[joint.link1]\n\nsign = 0.5\n", 3, "joint.link1.sign", "+1 or -1"),
        ("[joint.link1]\nunit = \"grad\"\n", 2, "joint.link1.unit", "unknown unit"),
        ("[joint.link3]\nunit = \"deg\"\n", 2, "joint.link3.unit", "prismatic"),
        ("[joint.link1]\nunit = \"mm\"\n", 2, "joint.link1.unit", "revolute"),
        ("[joint.link1]\nsigne = -1\n", 2, "signe", "unknown field"),
        ("[joint.link1]\nsign = \"minus\"\n", 2, "sign", "invalid type"),
        ("[joint.link1]\nsign = -1\nsign = 1\n", 3, "sign", "duplicate"),
    ];
    for (text, line, key, words) in cases {
        let (l, k, msg) = input(Conventions::from_toml_str(text, "j.toml", &m).unwrap_err());
        assert_eq!((l, k.as_str()), (line, key), "{text:?}: {msg}");
        assert!(msg.contains(words), "{text:?}: {msg}");
    }
    let e = Conventions::from_toml_str("[joint.elbow]\nsign = -1\n", "j.toml", &m).unwrap_err().to_string();
    assert!(e.starts_with("j.toml:1: joint.elbow:") && e.contains("link1, link2, link3"), "{e}");
}

proptest! {
    /// The line a report prints for a convention parses back to the same convention.
    #[test]
    fn printed_declaration_parses_back(joint in 0usize..3, reversed: bool, scale in prop_oneof![Just(1.0), -100.0..100.0f64], offset in prop_oneof![Just(0.0), -360.0..360.0f64], unit: bool) {
        prop_assume!(scale != 0.0);
        let m = scara();
        let name = m.joints()[joint].name.clone();
        let prismatic = joint == 2;
        let unit_factor = if prismatic { 1e-3 } else { 1f64.to_radians() };
        let c = JointConvention {
            sign: if reversed { -1.0 } else { 1.0 },
            scale,
            offset: (offset * 1e9).round() / 1e9 * unit_factor,
            unit: unit.then_some(if prismatic { ColumnUnit::Mm } else { ColumnUnit::Deg }),
            ..JointConvention::identity(&name, prismatic)
        };
        let back = Conventions::from_toml_str(&c.to_string(), "line", &m).unwrap();
        prop_assert_eq!(back.joints.len(), 1);
        let b = &back.joints[0];
        prop_assert_eq!((b.sign, b.scale, b.unit, b.prismatic), (c.sign, c.scale, c.unit, c.prismatic));
        prop_assert!((b.offset - c.offset).abs() <= 1e-12 * c.offset.abs().max(1.0));
        for raw in [-3.0, 0.0, 0.7, 250.0] {
            prop_assert!((b.to_model(raw, 1.0) - c.to_model(raw, 1.0)).abs() <= 1e-12 * (1.0 + c.to_model(raw, 1.0).abs()));
        }
    }
}

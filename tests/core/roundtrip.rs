//! Every writer of planecal-core read back by its reader, over random inputs (proptest): the
//! model file in TOML and in JSON (bit-exact values, free flags, limits), the planes file, and the
//! URDF export (the same forward kinematics). The core has no CSV writer.

use nalgebra::Vector3;
use planecal_core::io::{
    export_urdf, model_from_json_str, model_from_toml_str, model_to_json_string, model_to_toml_string,
    planes_from_toml_str, planes_to_toml_string, urdf_from_str,
};
use planecal_core::kinematics::tool_pose;
use planecal_core::measure::{Plane, PlaneEntry};
use planecal_core::{JointType, Link, Model};
use proptest::prelude::*;

/// A value of any magnitude a model holds (1e-12 … 1e3), either sign, or an exact zero.
fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        1 => Just(0.0),
        8 => (-1.0f64..1.0, -12i32..=3).prop_map(|(m, e)| m * 10f64.powi(e)),
    ]
}

fn triple() -> impl Strategy<Value = [f64; 3]> {
    [value(), value(), value()]
}

/// A joint axis: any direction, any non-negligible length.
fn axis() -> impl Strategy<Value = [f64; 3]> {
    (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0, 0.01f64..10.0).prop_filter_map("a direction", |(x, y, z, s)| {
        let n = (x * x + y * y + z * z).sqrt();
        (n > 0.1).then(|| [x / n * s, y / n * s, z / n * s])
    })
}

fn joint_type() -> impl Strategy<Value = JointType> {
    prop_oneof![Just(JointType::Revolute), Just(JointType::Prismatic), Just(JointType::Fixed)]
}

/// Optional limits: none, both sides, or one side open.
fn limits() -> impl Strategy<Value = Option<(f64, f64)>> {
    prop_oneof![
        Just(None),
        (value(), 0.0f64..5.0).prop_map(|(lo, w)| Some((lo, lo + w))),
        value().prop_map(|lo| Some((lo, f64::INFINITY))),
        value().prop_map(|hi| Some((f64::NEG_INFINITY, hi))),
    ]
}

fn link(k: usize) -> impl Strategy<Value = Link> {
    let name = format!("j{k}");
    prop_oneof![
        (joint_type(), value(), value(), value(), value()).prop_map({
            let name = name.clone();
            move |(j, t, d, a, al)| Link::dh(&name, j, t, d, a, al)
        }),
        (value(), value(), value(), value()).prop_map({
            let name = name.clone();
            move |(t, a, al, b)| Link::hayati(&name, t, a, al, b)
        }),
        (joint_type(), triple(), triple(), axis())
            .prop_map(move |(j, xyz, rpy, ax)| Link::frame(&name, j, xyz, rpy, ax)),
    ]
    .prop_flat_map(|l| (Just(l), limits()))
    .prop_map(|(l, lim)| match lim {
        Some((lo, hi)) if l.joint != JointType::Fixed => l.with_limits(lo, hi),
        _ => l,
    })
}

/// A random model: 1–6 links of every convention, random values (offsets included), a random
/// free set.
fn model() -> impl Strategy<Value = Model> {
    (1usize..=6)
        .prop_flat_map(|n| {
            let links: Vec<_> = (0..n).map(link).collect();
            (
                links,
                [value(), value(), value(), value(), value(), value()],
                [value(), value(), value(), value(), value(), value()],
            )
        })
        .prop_filter_map("a valid model", |(links, base, tool)| Model::new("random arm", base, links, tool).ok())
        .prop_flat_map(|m| {
            let n = m.n_params();
            (Just(m), proptest::collection::vec(value(), n), proptest::collection::vec(any::<bool>(), n))
        })
        .prop_map(|(mut m, values, free)| {
            // Offsets and every other parameter get a random value; the limits stay as built.
            let names: Vec<String> = m.parameters().iter().map(|p| p.name.clone()).collect();
            for ((name, v), f) in names.iter().zip(values).zip(free) {
                m = m.with_value(name, v).unwrap().with_free(&[name.as_str()], f).unwrap();
            }
            m
        })
}

fn same_model(a: &Model, b: &Model) -> Result<(), TestCaseError> {
    prop_assert_eq!(a.name(), b.name());
    prop_assert_eq!(a.parameters(), b.parameters());
    prop_assert_eq!(a.joints(), b.joints());
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    #[test]
    fn model_file_toml_round_trips_exactly(m in model()) {
        let text = model_to_toml_string(&m).unwrap();
        let back = model_from_toml_str(&text, "m.toml").map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        same_model(&m, &back)?;
    }

    #[test]
    fn model_file_json_round_trips_exactly(m in model()) {
        let text = model_to_json_string(&m).unwrap();
        let back = model_from_json_str(&text, "m.json").map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        same_model(&m, &back)?;
    }

    #[test]
    fn planes_file_round_trips(
        planes in proptest::collection::vec(
            ("[a-zA-Z_][a-zA-Z0-9_ é\\\\-]{0,12}", axis(), -1000.0f64..1000.0, any::<bool>()),
            1..6,
        )
    ) {
        let mut entries: Vec<PlaneEntry> = vec![];
        for (name, n, d, estimated) in planes {
            let name = name.trim().to_string();
            if name.is_empty() || entries.iter().any(|e| e.name == name) {
                continue;
            }
            let plane = Plane::new(Vector3::from(n).normalize(), d).unwrap();
            entries.push(PlaneEntry { name, plane, estimated });
        }
        prop_assume!(!entries.is_empty());
        let text = planes_to_toml_string(&entries, "round trip\nof the planes");
        let back = planes_from_toml_str(&text, "p.toml").map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        prop_assert_eq!(back.planes.len(), entries.len());
        for (e, b) in entries.iter().zip(&back.planes) {
            prop_assert_eq!(&e.name, &b.name);
            // Written as known planes: the geometry is the fitted one.
            prop_assert!(!b.estimated);
            let p = b.plane.unwrap();
            prop_assert!((p.normal() - e.plane.normal()).norm() <= 4e-16, "{:?} vs {:?}", p, e.plane);
            prop_assert!((p.offset() - e.plane.offset()).abs() <= 4e-16 * (1.0 + e.plane.offset().abs()));
        }
    }

    #[test]
    fn urdf_export_loads_back_with_the_same_kinematics(
        values in proptest::collection::vec(-0.05f64..0.05, 64),
        q in proptest::collection::vec(-3.0f64..3.0, 3),
    ) {
        let text = include_str!("../../fuzz/corpus/urdf/hand.urdf");
        let mut m = urdf_from_str(text, "h.urdf", "world", "l3", [0.01, 0.02, 0.03]).unwrap();
        let names: Vec<String> = m.parameters().iter().map(|p| p.name.clone()).collect();
        for (name, dv) in names.iter().zip(&values) {
            let v = m.value(name).unwrap();
            m = m.with_value(name, v + dv).unwrap();
        }
        let out = export_urdf(&m, text, "h.urdf", "world", "l3").map_err(|e| TestCaseError::fail(e.to_string()))?;
        let t = [m.value("tool.x").unwrap(), m.value("tool.y").unwrap(), m.value("tool.z").unwrap()];
        let back = urdf_from_str(&out, "o.urdf", "world", "l3", t).unwrap();
        let (a, b) = (tool_pose(&m, m.values(), &q).unwrap().translation, tool_pose(&back, back.values(), &q).unwrap().translation);
        prop_assert!((a - b).norm() < 1e-12, "{a} vs {b}");
        // A second export of the exported file is stable.
        let again = export_urdf(&back, &out, "o.urdf", "world", "l3").unwrap();
        prop_assert_eq!(again.matches("<joint").count(), out.matches("<joint").count());
    }
}

/// Floats that a reader rounding to a neighbour, dropping a sign or flushing to zero would get
/// wrong: the smallest subnormal and a larger one, 1e-300, 0.1 + 0.2 (17 significant digits),
/// −0.0, and f64::MAX (every value compared by its bits).
#[test]
fn model_file_keeps_awkward_floats_bit_for_bit() {
    let awkward = [5e-324, 2.2250738585072e-309, 1e-300, 0.1 + 0.2, -0.0, f64::MAX, -f64::MAX, -0.00020931677588915498];
    let links = vec![
        Link::dh("j1", JointType::Revolute, 0.0, 0.0, 0.0, 0.0),
        Link::dh("j2", JointType::Prismatic, 0.0, 0.0, 0.0, 0.0),
    ];
    let mut m = Model::new("awkward", [0.0; 6], links, [0.0; 6]).unwrap();
    let names: Vec<String> = m.parameters().iter().map(|p| p.name.clone()).collect();
    for (k, name) in names.iter().enumerate() {
        m = m.with_value(name, awkward[k % awkward.len()]).unwrap();
    }
    let bits = |m: &Model| m.parameters().iter().map(|p| (p.name.clone(), p.value.to_bits())).collect::<Vec<_>>();
    let json = model_to_json_string(&m).unwrap();
    let back = model_from_json_str(&json, "m.json").unwrap_or_else(|e| panic!("{e}\n{json}"));
    assert_eq!(bits(&back), bits(&m), "JSON:\n{json}");
    let toml = model_to_toml_string(&m).unwrap();
    let back = model_from_toml_str(&toml, "m.toml").unwrap_or_else(|e| panic!("{e}\n{toml}"));
    assert_eq!(bits(&back), bits(&m), "TOML:\n{toml}");
}

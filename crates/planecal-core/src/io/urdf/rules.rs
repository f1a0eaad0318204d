//! planecal's checks of a URDF's elements against the URDF specification (urdfdom, urdf-rs
//! 0.10), run on the parsed document before urdf-rs reads it, so that every refusal names the
//! element's line, the element and the attribute (urdf-rs reports neither).
//!
//! **What is checked.** What urdfdom and urdf-rs refuse in the elements planecal reads or that
//! every URDF tool reads: a link or joint without a name, a joint without a type or of an unknown
//! type, a `<parent>`/`<child>` without `link`, numbers that do not parse, vectors of the wrong
//! length, required attributes and elements missing ([`RULES`]), an element given twice where the
//! specification allows one, and for `version="1.2"` files the limit and geometry constraints
//! (`upper < lower`, negative effort, velocity, acceleration, deceleration, jerk; non-positive
//! shape sizes). Two cases are stricter than urdf-rs, which lets them through: a vector with a
//! token that is not a number (`xyz="0.3 zero 0 0"` read as `[0.3, 0, 0]`), and NaN anywhere
//! (a `nan` mass or effort included). Elements outside the specification (`<transmission>`,
//! `<gazebo>`, other namespaces) and a `<texture>` (visual only; urdfdom accepts one without a
//! `filename`) are not checked.

use roxmltree::{Node, NodeId};

use crate::io::echo;

/// A located problem: the element, the field (`<limit> upper`) and the message.
pub(crate) type Problem = (NodeId, String, String);

/// The URDF version of a document.
pub(crate) type Version = (u32, u32);

/// How an attribute's value is read.
#[derive(Clone, Copy)]
enum Kind {
    Text,
    Number,
    /// A number that must be positive and finite in URDF ≥ 1.2 (shape sizes).
    Size,
    /// A number that must not be negative in URDF ≥ 1.2 (limit magnitudes).
    Magnitude,
    Vec3,
    /// Three positive finite numbers in URDF ≥ 1.2 (a box).
    Size3,
    Vec4,
}

/// What the URDF specification requires of an element found under `parent`.
struct Rule {
    element: &'static str,
    parent: &'static str,
    required: &'static [(&'static str, Kind)],
    optional: &'static [(&'static str, Kind)],
    /// Child elements that must be there.
    children: &'static [&'static str],
    /// Child elements that may appear at most once.
    once: &'static [&'static str],
}

const fn rule(element: &'static str, parent: &'static str, required: &'static [(&'static str, Kind)]) -> Rule {
    Rule { element, parent, required, optional: &[], children: &[], once: &[] }
}

/// An `<origin>` in a `parent` (an `<origin>` elsewhere, in a `<gazebo>` block say, is not URDF's).
const fn origin(parent: &'static str) -> Rule {
    Rule { optional: &[("xyz", Kind::Vec3), ("rpy", Kind::Vec3)], ..rule("origin", parent, &[]) }
}

/// The elements of the URDF specification (urdfdom, urdf-rs 0.10) and what each must hold.
/// Other elements (`<transmission>`, `<gazebo>`, …) are not URDF's and are not checked.
const RULES: &[Rule] = &[
    Rule { optional: &[("version", Kind::Text)], once: &[], ..rule("robot", "", &[]) },
    Rule { once: &["inertial"], ..rule("link", "robot", &[("name", Kind::Text)]) },
    Rule {
        once: &["origin", "parent", "child", "axis", "limit", "mimic", "calibration", "dynamics", "safety_controller"],
        children: &["parent", "child"],
        ..rule("joint", "robot", &[("name", Kind::Text), ("type", Kind::Text)])
    },
    rule("material", "robot", &[("name", Kind::Text)]),
    origin("joint"),
    origin("inertial"),
    origin("visual"),
    origin("collision"),
    rule("parent", "joint", &[("link", Kind::Text)]),
    rule("child", "joint", &[("link", Kind::Text)]),
    rule("axis", "joint", &[("xyz", Kind::Vec3)]),
    Rule {
        optional: &[
            ("lower", Kind::Number),
            ("upper", Kind::Number),
            ("effort", Kind::Magnitude),
            ("velocity", Kind::Magnitude),
            ("acceleration", Kind::Magnitude),
            ("deceleration", Kind::Magnitude),
            ("jerk", Kind::Magnitude),
        ],
        ..rule("limit", "joint", &[])
    },
    Rule {
        optional: &[("multiplier", Kind::Number), ("offset", Kind::Number)],
        ..rule("mimic", "joint", &[("joint", Kind::Text)])
    },
    Rule { optional: &[("rising", Kind::Number), ("falling", Kind::Number)], ..rule("calibration", "joint", &[]) },
    Rule { optional: &[("damping", Kind::Number), ("friction", Kind::Number)], ..rule("dynamics", "joint", &[]) },
    Rule {
        optional: &[
            ("soft_lower_limit", Kind::Number),
            ("soft_upper_limit", Kind::Number),
            ("k_position", Kind::Number),
        ],
        ..rule("safety_controller", "joint", &[("k_velocity", Kind::Number)])
    },
    Rule { children: &["mass", "inertia"], once: &["origin", "mass", "inertia"], ..rule("inertial", "link", &[]) },
    rule("mass", "inertial", &[("value", Kind::Number)]),
    rule(
        "inertia",
        "inertial",
        &[
            ("ixx", Kind::Number),
            ("ixy", Kind::Number),
            ("ixz", Kind::Number),
            ("iyy", Kind::Number),
            ("iyz", Kind::Number),
            ("izz", Kind::Number),
        ],
    ),
    Rule { children: &["geometry"], once: &["origin", "geometry", "material"], ..rule("visual", "link", &[]) },
    Rule { children: &["geometry"], once: &["origin", "geometry"], ..rule("collision", "link", &[]) },
    rule("geometry", "visual", &[]),
    rule("geometry", "collision", &[]),
    rule("box", "geometry", &[("size", Kind::Size3)]),
    rule("cylinder", "geometry", &[("radius", Kind::Size), ("length", Kind::Size)]),
    rule("capsule", "geometry", &[("radius", Kind::Size), ("length", Kind::Size)]),
    rule("sphere", "geometry", &[("radius", Kind::Size)]),
    Rule { optional: &[("scale", Kind::Vec3)], ..rule("mesh", "geometry", &[("filename", Kind::Text)]) },
    rule("material", "visual", &[("name", Kind::Text)]),
    rule("color", "material", &[("rgba", Kind::Vec4)]),
];

/// The shapes a `<geometry>` holds exactly one of.
const SHAPES: [&str; 5] = ["box", "cylinder", "capsule", "sphere", "mesh"];

/// The URDF version of `version="major.minor"` (1.0 when absent or unreadable, as urdf-rs).
pub(crate) fn version(root: Node) -> Version {
    root.attribute("version")
        .and_then(|v| {
            let (major, minor) = v.trim().split_once('.')?;
            Some((major.parse().ok()?, minor.parse().ok()?))
        })
        .unwrap_or((1, 0))
}

/// The first version whose limit and geometry constraints are checked, and whose omitted
/// limit sides are open.
pub(crate) const V1_2: Version = (1, 2);
/// The first version with `quat_xyzw` origins.
const V1_1: Version = (1, 1);

/// Checks every element of the document whose root is `root` (a `<robot>`), and the type of
/// every top-level joint.
pub(crate) fn check_all(root: Node) -> Result<(), Problem> {
    let version = version(root);
    for el in root.descendants().filter(Node::is_element) {
        check(el, version)?;
    }
    for joint in root.children().filter(|c| c.has_tag_name("joint")) {
        let type_ = joint.attribute("type").unwrap_or_default();
        if !JOINT_TYPES.contains(&type_) {
            return Err((
                joint.id(),
                format!("joint `{}`", echo(joint.attribute("name").unwrap_or_default())),
                format!("unknown joint type `{}` ({})", echo(type_), JOINT_TYPES.join(", ")),
            ));
        }
    }
    Ok(())
}

/// The joint types of the URDF specification.
const JOINT_TYPES: [&str; 7] = ["revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical"];

/// Checks `el` against its [`Rule`] (none for elements outside the specification).
fn check(el: Node, version: Version) -> Result<(), Problem> {
    let tag = el.tag_name().name();
    let parent = el.parent_element().map_or("", |p| p.tag_name().name());
    let Some(rule) = RULES.iter().find(|r| r.element == tag && r.parent == parent) else {
        return Ok(());
    };
    let problem = |field: String, message: String| (el.id(), field, message);
    for &(name, kind) in rule.required {
        if el.attribute(name).is_none() {
            return Err(problem(format!("<{tag}> {name}"), format!("<{tag}> has no `{name}` attribute")));
        }
        value(el, name, kind, version)?;
    }
    for &(name, kind) in rule.optional {
        value(el, name, kind, version)?;
    }
    let kids = || el.children().filter(Node::is_element);
    for child in rule.children {
        if !kids().any(|c| c.has_tag_name(*child)) {
            return Err(problem(format!("<{tag}>"), format!("<{tag}> has no <{child}>")));
        }
    }
    for child in rule.once {
        if let Some(second) = kids().filter(|c| c.has_tag_name(*child)).nth(1) {
            return Err((
                second.id(),
                format!("<{tag}> <{child}>"),
                format!("a second <{child}> in <{tag}>: the URDF specification allows one"),
            ));
        }
    }
    if tag == "geometry" {
        if let Some(other) = kids().find(|c| !SHAPES.contains(&c.tag_name().name())) {
            let other_tag = other.tag_name().name();
            return Err((
                other.id(),
                format!("<{other_tag}>"),
                format!("unknown geometry <{other_tag}>: a <geometry> holds one of {}", SHAPES.join(", ")),
            ));
        }
        if kids().count() != 1 {
            return Err(problem(
                "<geometry>".into(),
                format!("a <geometry> holds exactly one of {}", SHAPES.join(", ")),
            ));
        }
    }
    if tag == "origin" && version >= V1_1 && el.attribute("quat_xyzw").is_some() {
        if el.attribute("rpy").is_some() {
            return Err(problem(
                "<origin> quat_xyzw".into(),
                "both rpy and quat_xyzw are given: use one or the other".into(),
            ));
        }
        numbers::<4>(el, "quat_xyzw")?;
    }
    if tag == "limit"
        && version >= V1_2
        && let (Some(lo), Some(hi)) = (number(el, "lower")?, number(el, "upper")?)
        && hi < lo
    {
        return Err(problem("<limit> upper".into(), format!("upper limit {hi} is below lower limit {lo}")));
    }
    Ok(())
}

/// Reads attribute `name` of `el` as `kind` (absent is fine: required ones are checked first).
fn value(el: Node, name: &str, kind: Kind, version: Version) -> Result<(), Problem> {
    let strict = version >= V1_2;
    let bad = |what: &str| {
        let v = el.attribute(name).unwrap_or_default();
        (el.id(), format!("<{}> {name}", el.tag_name().name()), format!("`{}` {what}", echo(v)))
    };
    match kind {
        Kind::Text => {}
        Kind::Number => {
            number(el, name)?;
        }
        Kind::Magnitude => {
            if number(el, name)?.is_some_and(|v| strict && v < 0.0) {
                return Err(bad("is negative"));
            }
        }
        Kind::Size => {
            if number(el, name)?.is_some_and(|v| strict && !(v.is_finite() && v > 0.0)) {
                return Err(bad("must be positive and finite"));
            }
        }
        Kind::Vec3 => {
            numbers::<3>(el, name)?;
        }
        Kind::Size3 => {
            if numbers::<3>(el, name)?.is_some_and(|v| strict && !v.iter().all(|x| x.is_finite() && *x > 0.0)) {
                return Err(bad("must be positive finite values"));
            }
        }
        Kind::Vec4 => {
            numbers::<4>(el, name)?;
        }
    }
    Ok(())
}

/// Attribute `name` of `el` as one number (`None` when absent).
fn number(el: Node, name: &str) -> Result<Option<f64>, Problem> {
    el.attribute(name)
        .map(|v| {
            parse(v).ok_or_else(|| {
                (el.id(), format!("<{}> {name}", el.tag_name().name()), format!("`{}` is not a number", echo(v)))
            })
        })
        .transpose()
}

/// Attribute `name` of `el` as `N` numbers separated by spaces (`None` when absent).
fn numbers<const N: usize>(el: Node, name: &str) -> Result<Option<[f64; N]>, Problem> {
    let Some(v) = el.attribute(name) else { return Ok(None) };
    let bad = |what: String| (el.id(), format!("<{}> {name}", el.tag_name().name()), format!("`{}` {what}", echo(v)));
    let values = v
        .split_whitespace()
        .map(|t| parse(t).ok_or_else(|| bad(format!("holds `{}`, which is not a number", echo(t)))))
        .collect::<Result<Vec<_>, _>>()?;
    let len = values.len();
    values.try_into().map(Some).map_err(|_| bad(format!("has {len} values, not {N}")))
}

/// A number as urdf-rs reads one (Rust's `f64` syntax, `inf` included), NaN refused.
fn parse(s: &str) -> Option<f64> {
    s.trim().parse::<f64>().ok().filter(|v| !v.is_nan())
}

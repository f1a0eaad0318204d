//! The links and joints of a URDF, read from the scanned elements (`xml_scan`) and checked
//! against the URDF specification, every error at its element's line.
//!
//! **Why not urdf-rs.** urdf-rs parses the text with xml-rs, writes it back out and parses that
//! again with serde-xml-rs: about 80 µs per joint, 1.7 s for a chain of 20 000 joints, all of it
//! in the library (docs/benchmarks.md, "Reading inputs"). Feeding it only the joints still costs
//! the joints' share of that; planecal's own scanner already holds every element with its
//! attributes and byte span, so reading the few values planecal uses from it costs a few µs per
//! joint. urdf-rs also reports no positions, which made every error a guess at the line.
//!
//! **What is checked.** What urdf-rs 0.10 refused is still refused, here with the line, the
//! element and the attribute: a link or joint without a name, a joint without a type or of an
//! unknown type, a `<parent>`/`<child>` without `link`, numbers that do not parse, vectors of
//! the wrong length, required attributes and elements of the specification missing
//! (`RULES`), an element given twice where the specification allows one, and for
//! `version="1.2"` files the limit and geometry constraints (NaN, `upper < lower`, negative
//! effort, velocity, acceleration, deceleration, jerk; non-positive shape sizes). Two cases are
//! stricter than urdf-rs, which dropped them silently: a vector with a token that is not a
//! number (`xyz="0.3 zero 0 0"` read as `[0.3, 0, 0]`), and NaN anywhere.

use super::xml_scan::Element;

/// URDF joint types.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum JointKind {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
    Floating,
    Planar,
    Spherical,
}

impl JointKind {
    fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "revolute" => Self::Revolute,
            "continuous" => Self::Continuous,
            "prismatic" => Self::Prismatic,
            "fixed" => Self::Fixed,
            "floating" => Self::Floating,
            "planar" => Self::Planar,
            "spherical" => Self::Spherical,
            _ => return None,
        })
    }

    pub(crate) fn as_str(self) -> &'static str {
        match self {
            Self::Revolute => "revolute",
            Self::Continuous => "continuous",
            Self::Prismatic => "prismatic",
            Self::Fixed => "fixed",
            Self::Floating => "floating",
            Self::Planar => "planar",
            Self::Spherical => "spherical",
        }
    }
}

/// One `<joint>` with the values planecal uses.
#[derive(Clone, Debug)]
pub(crate) struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub parent: String,
    pub child: String,
    /// `<origin xyz>` (default zero).
    pub xyz: [f64; 3],
    /// `<origin rpy>` (default zero; from `quat_xyzw` in URDF ≥ 1.1).
    pub rpy: [f64; 3],
    /// `<axis xyz>` (default `[1, 0, 0]`, as the specification says).
    pub axis: [f64; 3],
    /// `<limit lower upper>`; an omitted side is 0 before URDF 1.2 and open (∓∞) from 1.2 on.
    pub lower: f64,
    pub upper: f64,
    /// Index of the `<joint>` element in the scan.
    pub element: usize,
}

/// The robot: its name, its link names and its joints, in document order.
#[derive(Clone, Debug)]
pub(crate) struct Robot {
    pub name: String,
    pub links: Vec<String>,
    pub joints: Vec<Joint>,
}

/// A located problem: the element's index, the field (`<limit> upper`) and the message.
pub(crate) type Problem = (usize, String, String);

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
    rule("texture", "material", &[("filename", Kind::Text)]),
];

/// The shapes a `<geometry>` holds exactly one of.
const SHAPES: [&str; 5] = ["box", "cylinder", "capsule", "sphere", "mesh"];

/// The URDF version of `version="major.minor"` (1.0 when absent or unreadable, as urdf-rs).
fn version(root: &Element) -> (u32, u32) {
    root.attr("version")
        .and_then(|v| {
            let (major, minor) = v.trim().split_once('.')?;
            Some((major.parse().ok()?, minor.parse().ok()?))
        })
        .unwrap_or((1, 0))
}

/// The first version whose limit and geometry constraints are checked, and whose omitted
/// limit sides are open.
const V1_2: (u32, u32) = (1, 2);
/// The first version with `quat_xyzw` origins.
const V1_1: (u32, u32) = (1, 1);

/// Reads the robot from the scanned `elements` (the root is `<robot>`; `children` lists each
/// element's children).
pub(crate) fn read(elements: &[Element], children: &[Vec<usize>]) -> Result<Robot, Problem> {
    let root = &elements[0];
    let version = version(root);
    for el in elements {
        check(el, elements, children, version)?;
    }
    let mut links = Vec::new();
    let mut joints = Vec::new();
    for &i in &children[0] {
        let el = &elements[i];
        match el.name.as_str() {
            "link" => links.push(el.attr("name").unwrap_or_default().to_string()),
            "joint" => joints.push(joint(el, elements, children, version)?),
            _ => {}
        }
    }
    Ok(Robot { name: root.attr("name").unwrap_or_default().to_string(), links, joints })
}

/// Checks `el` against its [`Rule`] (none for elements outside the specification).
fn check(el: &Element, elements: &[Element], children: &[Vec<usize>], version: (u32, u32)) -> Result<(), Problem> {
    let parent = el.parent.map_or("", |p| elements[p].name.as_str());
    let Some(rule) = RULES.iter().find(|r| r.element == el.name && r.parent == parent) else {
        return Ok(());
    };
    let problem = |field: String, message: String| (el.index, field, message);
    for &(name, kind) in rule.required {
        if el.attr(name).is_none() {
            return Err(problem(format!("<{}> {name}", el.name), format!("<{}> has no `{name}` attribute", el.name)));
        }
        value(el, name, kind, version)?;
    }
    for &(name, kind) in rule.optional {
        value(el, name, kind, version)?;
    }
    let kids = || children[el.index].iter().map(|&c| &elements[c]);
    for tag in rule.children {
        if !kids().any(|c| c.name == *tag) {
            return Err(problem(format!("<{}>", el.name), format!("<{}> has no <{tag}>", el.name)));
        }
    }
    for tag in rule.once {
        if let Some(second) = kids().filter(|c| c.name == *tag).nth(1) {
            return Err((
                second.index,
                format!("<{}> <{tag}>", el.name),
                format!("a second <{tag}> in <{}>: the URDF specification allows one", el.name),
            ));
        }
    }
    if el.name == "geometry" {
        if let Some(other) = kids().find(|c| !SHAPES.contains(&c.name.as_str())) {
            return Err((
                other.index,
                format!("<{}>", other.name),
                format!("unknown geometry <{}>: a <geometry> holds one of {}", other.name, SHAPES.join(", ")),
            ));
        }
        if kids().count() != 1 {
            return Err(problem(
                "<geometry>".into(),
                format!("a <geometry> holds exactly one of {}", SHAPES.join(", ")),
            ));
        }
    }
    if el.name == "origin" && version >= V1_1 && el.attr("quat_xyzw").is_some() {
        if el.attr("rpy").is_some() {
            return Err(problem(
                "<origin> quat_xyzw".into(),
                "both rpy and quat_xyzw are given: use one or the other".into(),
            ));
        }
        numbers::<4>(el, "quat_xyzw")?;
    }
    if el.name == "limit"
        && version >= V1_2
        && let (Some(lo), Some(hi)) = (number(el, "lower")?, number(el, "upper")?)
        && hi < lo
    {
        return Err(problem("<limit> upper".into(), format!("upper limit {hi} is below lower limit {lo}")));
    }
    Ok(())
}

/// Reads attribute `name` of `el` as `kind` (absent is fine: required ones are checked first).
fn value(el: &Element, name: &str, kind: Kind, version: (u32, u32)) -> Result<(), Problem> {
    let strict = version >= V1_2;
    let bad = |what: &str| {
        let v = el.attr(name).unwrap_or_default();
        (el.index, format!("<{}> {name}", el.name), format!("`{}` {what}", super::echo(v)))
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
fn number(el: &Element, name: &str) -> Result<Option<f64>, Problem> {
    el.attr(name)
        .map(|v| {
            parse(v).ok_or_else(|| {
                (el.index, format!("<{}> {name}", el.name), format!("`{}` is not a number", super::echo(v)))
            })
        })
        .transpose()
}

/// Attribute `name` of `el` as `N` numbers separated by spaces (`None` when absent).
fn numbers<const N: usize>(el: &Element, name: &str) -> Result<Option<[f64; N]>, Problem> {
    let Some(v) = el.attr(name) else { return Ok(None) };
    let bad = |what: String| (el.index, format!("<{}> {name}", el.name), format!("`{}` {what}", super::echo(v)));
    let values = v
        .split_whitespace()
        .map(|t| parse(t).ok_or_else(|| bad(format!("holds `{}`, which is not a number", super::echo(t)))))
        .collect::<Result<Vec<_>, _>>()?;
    let len = values.len();
    values.try_into().map(Some).map_err(|_| bad(format!("has {len} values, not {N}")))
}

/// A number as urdf-rs reads one (Rust's `f64` syntax, `inf` included), NaN refused.
fn parse(s: &str) -> Option<f64> {
    s.trim().parse::<f64>().ok().filter(|v| !v.is_nan())
}

/// The joint of element `el` (already checked).
fn joint(el: &Element, elements: &[Element], children: &[Vec<usize>], version: (u32, u32)) -> Result<Joint, Problem> {
    let name = el.attr("name").unwrap_or_default().to_string();
    let type_ = el.attr("type").unwrap_or_default();
    let kind = JointKind::parse(type_).ok_or_else(|| {
        (
            el.index,
            format!("joint `{}`", super::echo(&name)),
            format!(
                "unknown joint type `{}` (revolute, continuous, prismatic, fixed, floating, planar, spherical)",
                super::echo(type_)
            ),
        )
    })?;
    let child = |tag: &str| children[el.index].iter().map(|&c| &elements[c]).find(|c| c.name == tag);
    let link_of = |tag: &str| child(tag).and_then(|c| c.attr("link")).unwrap_or_default().to_string();
    let origin = child("origin");
    let xyz = origin.map(|o| numbers::<3>(o, "xyz")).transpose()?.flatten().unwrap_or([0.0; 3]);
    let rpy = match origin {
        Some(o) if version >= V1_1 && o.attr("quat_xyzw").is_some() => {
            numbers::<4>(o, "quat_xyzw")?.map_or([0.0; 3], quaternion_rpy)
        }
        Some(o) => numbers::<3>(o, "rpy")?.unwrap_or([0.0; 3]),
        None => [0.0; 3],
    };
    let axis = child("axis").map(|a| numbers::<3>(a, "xyz")).transpose()?.flatten().unwrap_or([1.0, 0.0, 0.0]);
    let open = if version >= V1_2 { f64::INFINITY } else { 0.0 };
    let limit = child("limit");
    let side = |attr: &str, default: f64| -> Result<f64, Problem> {
        Ok(limit.map(|l| number(l, attr)).transpose()?.flatten().unwrap_or(default))
    };
    let (lower, upper) = (side("lower", -open)?, side("upper", open)?);
    Ok(Joint {
        name,
        kind,
        parent: link_of("parent"),
        child: link_of("child"),
        xyz,
        rpy,
        axis,
        lower,
        upper,
        element: el.index,
    })
}

/// `[roll, pitch, yaw]` of the quaternion `[x, y, z, w]` (normalised; the identity when zero).
fn quaternion_rpy([x, y, z, w]: [f64; 4]) -> [f64; 3] {
    let n = (x * x + y * y + z * z + w * w).sqrt();
    if !(n > 0.0 && n.is_finite()) {
        return [0.0; 3];
    }
    let q = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w / n, x / n, y / n, z / n));
    super::urdf::rotation_to_rpy(q.to_rotation_matrix().matrix())
}

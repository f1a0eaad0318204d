//! The length reference (docs/observability.md, "Length reference"): what in the data fixes the
//! robot's size, and — when nothing does (estimated planes on an all-revolute arm, known planes
//! through one point) — the fixes, each with the accuracy it is predicted to give
//! (priced by `plan::predict_fixes`, which sits above this module).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::{LossKind, LostDirection};
use crate::measure::{DataSet, Estimate, GaugeBlock, Plane, PlaneEntry, Problem};

/// Fewest touches the predictions put on a plane or face a fix adds: below this a plane's three
/// unknowns and the lever of its touches are poorly determined, which would misprice the fix.
const MIN_FIX_TOUCHES: usize = 10;
/// Range of a suggested gauge's separation (m): a 50 mm block is the smallest common length
/// standard, a 500 mm bar about the largest that is handled on a bench.
const GAUGE_SEPARATION_RANGE: (f64, f64) = (0.05, 0.5);
/// A suggested separation is rounded to this (m): gauge blocks and bars come in 10 mm steps.
const GAUGE_SEPARATION_STEP: f64 = 0.01;

/// Predicted 1σ tool-point error over the task region (m): at each task configuration the root
/// of the trace of the predicted tool-point covariance (the RMS error length), then its mean and
/// 95th percentile over the configurations.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Accuracy {
    /// Mean over the task configurations (m).
    pub mean: f64,
    /// 95th percentile over the task configurations (m).
    pub p95: f64,
}

impl Accuracy {
    /// The accuracy of a design that leaves some identifiable direction undetermined.
    pub(crate) const UNDETERMINED: Accuracy = Accuracy { mean: f64::INFINITY, p95: f64::INFINITY };
}

/// A gauge block of the data, touched on both faces: a length reference.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GaugeReference {
    /// Name of the block.
    pub name: String,
    /// Names of its two faces.
    pub faces: [String; 2],
    /// Touches on each face.
    pub touches: [usize; 2],
    /// Separation (m).
    pub separation: f64,
    /// Its uncertainty (m, ±), when known.
    pub tolerance: Option<f64>,
    /// `tolerance / separation`: the relative error of the robot's size it leaves (a fit holds
    /// the separation at its nominal value; see docs/theory.md, "Gauge block").
    pub relative_scale_uncertainty: Option<f64>,
}

/// Kind of a fix for a lost scale.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FixKind {
    /// A known plane that does not pass through the centre of the scale (or, with every plane
    /// estimated, known poses for the planes).
    KnownPlane,
    /// A robot length held at a known value.
    KnownLength,
    /// A gauge block touched on both faces.
    GaugeBlock,
}

/// One way to restore the scale, with its predicted effect.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LengthFix {
    /// What it is.
    pub kind: FixKind,
    /// The fix in words.
    pub description: String,
    /// The length to hold ([`FixKind::KnownLength`]).
    pub parameter: Option<String>,
    /// Planes the fix adds (a known plane; a gauge's two faces), with the touches of the
    /// prediction drawn on them.
    pub planes: Vec<PlaneEntry>,
    /// Estimated planes the fix gives known poses to.
    pub make_known: Vec<String>,
    /// The gauge block it adds (its faces are `planes`, indices counted from the data's planes).
    pub gauge: Option<GaugeBlock>,
    /// Touches the prediction adds on each added plane.
    pub touches_per_plane: usize,
    /// Predicted tool-point accuracy with the fix (`plan::predict_fixes`; `None` until predicted or
    /// when the fix cannot be predicted, e.g. its planes are out of reach).
    pub predicted: Option<Accuracy>,
}

/// What fixes the size of the robot in a data set.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LengthReference {
    /// Whether the data lose the scale.
    pub scale_lost: bool,
    /// The references present, in words (empty when the scale is lost).
    pub references: Vec<String>,
    /// The gauge blocks touched on both faces.
    pub gauges: Vec<GaugeReference>,
    /// When the scale is lost: the ways to restore it.
    pub fixes: Vec<LengthFix>,
}

impl LengthReference {
    /// A few lines for people (mm).
    pub fn summary(&self) -> String {
        let mut s = String::new();
        if self.scale_lost {
            s += "length reference: none — the data lose the robot's scale. Fixes:\n";
            for f in &self.fixes {
                let effect = match f.predicted {
                    Some(a) if a.mean.is_finite() => {
                        format!(" → predicted tool-point error {:.3} mm mean, {:.3} mm p95", a.mean * 1e3, a.p95 * 1e3)
                    }
                    Some(_) => " → still undetermined".into(),
                    None => String::new(),
                };
                s += &format!("  - {}{effect}\n", f.description);
            }
        } else {
            for r in &self.references {
                s += &format!("length reference: {r}\n");
            }
        }
        s
    }
}

/// The known, touched planes' common point, when they have exactly one (three or more planes
/// whose normals span space and that meet in it): the centre a lost scale turns about.
fn known_planes_point(data: &DataSet, est: &Estimate) -> Option<Vector3<f64>> {
    let touched = data.touches_per_plane();
    let known: Vec<usize> =
        (0..data.planes().len()).filter(|&s| !data.planes()[s].estimated && touched[s] > 0).collect();
    if known.len() < 3 {
        return None;
    }
    let a = nalgebra::DMatrix::from_fn(known.len(), 3, |i, j| est.planes[known[i]].normal()[j]);
    let b = nalgebra::DVector::from_fn(known.len(), |i, _| -est.planes[known[i]].offset());
    let x = crate::linalg::thin_svd(&a).ok()?.solve(&b, 1e-9);
    ((&a * &x - &b).amax() < 1e-9).then(|| Vector3::new(x[0], x[1], x[2]))
}

/// The length reference of the data behind `problem` at `est`, given the lost directions.
pub(super) fn diagnose(problem: &Problem<'_>, est: &Estimate, lost: &[LostDirection]) -> LengthReference {
    let data = problem.data();
    let touched = data.touches_per_plane();
    let gauges: Vec<GaugeReference> = data
        .gauges()
        .iter()
        .filter(|g| g.faces.iter().all(|&f| touched[f] > 0))
        .map(|g| GaugeReference {
            name: g.name.clone(),
            faces: g.faces.map(|f| data.planes()[f].name.clone()),
            touches: g.faces.map(|f| touched[f]),
            separation: g.separation,
            tolerance: g.tolerance,
            relative_scale_uncertainty: g.tolerance.map(|t| t / g.separation),
        })
        .collect();
    let Some(scale) = lost.iter().find(|l| l.kind == LossKind::Scale) else {
        let mut references: Vec<String> = gauges.iter().map(gauge_words).collect();
        if data.n_points() > 0 {
            references.push(format!("{} point measurement(s): a measured point fixes the size", data.n_points()));
        }
        let known: Vec<&str> = (0..data.planes().len())
            .filter(|&s| !data.planes()[s].estimated && touched[s] > 0)
            .map(|s| data.planes()[s].name.as_str())
            .collect();
        if !known.is_empty() && data.gauges().iter().all(|g| !known.contains(&data.planes()[g.faces[0]].name.as_str()))
        {
            references.push(format!("the known plane(s) {}: they share no point to scale about", known.join(", ")));
        }
        if references.is_empty() {
            references.push("the model itself (a length it holds fixed, or a prismatic joint)".into());
        }
        return LengthReference { scale_lost: false, references, gauges, fixes: vec![] };
    };
    let tips = problem.tool_points(est, 1);
    let per_plane = (data.n_touches() / touched.iter().filter(|&&n| n > 0).count().max(1)).max(MIN_FIX_TOUCHES);
    let mut fixes = vec![known_plane_fix(data, est, &tips, per_plane)];
    // The robot length the scale moves most (the combination is sorted, largest first): the
    // held unknown may be a plane offset, which no data sheet gives.
    let model = problem.model();
    let length = scale.combination.iter().map(|(name, _)| name).find(|name| {
        model.param_index(name).is_ok_and(|i| model.parameters()[i].kind == crate::model::ParamKind::Length)
    });
    if let Some(length) = length {
        fixes.push(LengthFix {
            kind: FixKind::KnownLength,
            description: format!(
                "hold a known length fixed: measure `{length}` (the robot length the scale moves most) and fix it at its measured value"
            ),
            parameter: Some(length.clone()),
            planes: vec![],
            make_known: vec![],
            gauge: None,
            touches_per_plane: 0,
            predicted: None,
        });
    }
    fixes.extend(gauge_fix(data, &tips, per_plane));
    LengthReference { scale_lost: true, references: vec![], gauges, fixes }
}

fn gauge_words(g: &GaugeReference) -> String {
    let tol = match (g.tolerance, g.relative_scale_uncertainty) {
        (Some(t), Some(r)) => format!(" ± {:.4} mm (relative scale uncertainty {r:.1e})", t * 1e3),
        _ => String::new(),
    };
    format!(
        "gauge block `{}`: faces `{}` and `{}` ({} + {} touches), {:.4} mm apart{tol}",
        g.name,
        g.faces[0],
        g.faces[1],
        g.touches[0],
        g.touches[1],
        g.separation * 1e3
    )
}

fn mm(v: &Vector3<f64>) -> String {
    format!("({:.1}, {:.1}, {:.1}) mm", v.x * 1e3, v.y * 1e3, v.z * 1e3)
}

/// The known-plane fix: with known planes through one point, a fourth known plane through the
/// touches' centroid facing away from that point; with every plane estimated, known poses for
/// the touched planes (four planes that do not meet in one point fix the scale).
fn known_plane_fix(data: &DataSet, est: &Estimate, tips: &[Vector3<f64>], per_plane: usize) -> LengthFix {
    let centroid = tips.iter().sum::<Vector3<f64>>() / tips.len().max(1) as f64;
    let mut fix = LengthFix {
        kind: FixKind::KnownPlane,
        description: String::new(),
        parameter: None,
        planes: vec![],
        make_known: vec![],
        gauge: None,
        touches_per_plane: per_plane,
        predicted: None,
    };
    match known_planes_point(data, est) {
        Some(c) => {
            let away = centroid - c;
            // A centroid at the meeting point: any direction off the known normals will do.
            let normal = if away.norm() > 1e-3 { away.normalize() } else { Vector3::new(1.0, 1.0, 1.0).normalize() };
            let plane = Plane::new(normal, -normal.dot(&centroid)).expect("unit normal");
            fix.description = format!(
                "add a fourth known plane that does not pass through {}, where the known planes meet: e.g. normal ({:.3}, {:.3}, {:.3}) through {} ({per_plane} touches)",
                mm(&c),
                normal.x,
                normal.y,
                normal.z,
                mm(&centroid)
            );
            fix.planes = vec![PlaneEntry { name: "fourth_plane".into(), plane, estimated: false }];
        }
        None => {
            let touched = data.touches_per_plane();
            fix.make_known = (0..data.planes().len())
                .filter(|&s| data.planes()[s].estimated && touched[s] > 0)
                .map(|s| data.planes()[s].name.clone())
                .collect();
            fix.description = format!(
                "measure the planes' poses instead of estimating them (known planes: four that do not meet in one point fix the scale): {}",
                fix.make_known.join(", ")
            );
        }
    }
    fix
}

/// The gauge fix: a block centred on the touches' centroid, its faces across the direction in
/// which the tool points spread most, its separation about half that spread.
fn gauge_fix(data: &DataSet, tips: &[Vector3<f64>], per_face: usize) -> Option<LengthFix> {
    if tips.len() < 2 {
        return None;
    }
    let centroid = tips.iter().sum::<Vector3<f64>>() / tips.len() as f64;
    let scatter: nalgebra::Matrix3<f64> = tips.iter().map(|p| (p - centroid) * (p - centroid).transpose()).sum();
    let eig = scatter.symmetric_eigen();
    let k = eig.eigenvalues.imax();
    let axis: Vector3<f64> = eig.eigenvectors.column(k).into_owned();
    let spread = (eig.eigenvalues[k].max(0.0) / tips.len() as f64).sqrt();
    let (lo, hi) = GAUGE_SEPARATION_RANGE;
    let separation = ((spread / GAUGE_SEPARATION_STEP).round() * GAUGE_SEPARATION_STEP).clamp(lo, hi);
    let first_point = centroid + axis * (separation / 2.0);
    let first = Plane::new(axis, -axis.dot(&first_point)).expect("unit axis");
    let n = data.planes().len();
    let gauge = GaugeBlock { name: "gauge".into(), faces: [n, n + 1], separation, tolerance: None };
    Some(LengthFix {
        kind: FixKind::GaugeBlock,
        description: format!(
            "add a gauge block: two parallel faces {:.0} mm apart across ({:.3}, {:.3}, {:.3}), centred at {}, touched {per_face} times each",
            separation * 1e3,
            axis.x,
            axis.y,
            axis.z,
            mm(&centroid)
        ),
        parameter: None,
        planes: vec![
            PlaneEntry { name: "gauge.a".into(), plane: first, estimated: true },
            PlaneEntry { name: "gauge.b".into(), plane: gauge.second_face(&first), estimated: true },
        ],
        make_known: vec![],
        gauge: Some(gauge),
        touches_per_plane: per_face,
        predicted: None,
    })
}

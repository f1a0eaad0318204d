//! `planecal verify`: apply a model to held-out logs. Touches give residuals per plane (an
//! estimated plane is re-fitted through its held-out touches: planarity); points give error
//! norms. `--fit-base` first fits the measurement frame to the robot (free `base.*` only, the
//! robot fixed), as needed for laser-tracker readings in the tracker's own frame.

use std::process::ExitCode;

use clap::Args;
use nalgebra::{Matrix3, Vector3};
use planecal_core::identify::{calibrate, residual_stats, FitOptions, ResidualStats, Termination};
use planecal_core::io::{rotation_to_rpy, rpy_to_rotation, LoadedData};
use planecal_core::measure::{Estimate, Layout, Problem};
use planecal_core::{KinematicModel, Result};
use serde::Serialize;
use serde_json::json;

use crate::model_args::{DataArgs, ModelArgs};
use crate::output;

/// Arguments of `planecal verify`.
#[derive(Args, Debug)]
pub struct VerifyCmd {
    /// The model to verify (robot parameters are never fitted here; --free/--fix are ignored).
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub data: DataArgs,
    /// Fit the rigid transform from the robot's base frame to the measurement frame first
    /// (free `base.*` only, robot fixed; closed-form start, then least squares).
    #[arg(long)]
    pub fit_base: bool,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// List the N largest point errors / touch residuals.
    #[arg(long, default_value_t = 5, value_name = "N")]
    pub worst: usize,
}

/// Statistics of point errors (m).
#[derive(Debug, Serialize)]
pub struct PointStats {
    pub count: usize,
    pub rms: f64,
    pub mean: f64,
    pub median: f64,
    pub max: f64,
    pub max_source: String,
    pub rms_per_axis: [f64; 3],
}

/// The transform fitted by `--fit-base`.
#[derive(Debug, Serialize)]
pub struct BaseFit {
    pub termination: Termination,
    /// `[x, y, z, roll, pitch, yaw]` (m, rad) of the model's base frame in the measurement frame.
    pub base: [f64; 6],
    pub iterations: usize,
}

pub fn run(a: VerifyCmd) -> Result<ExitCode> {
    let (mut model, _) = a.model.load()?;
    model.set_free_only(&[])?;
    let loaded = a.data.load(&model)?;
    let data = &loaded.data;

    let mut base_fit = None;
    if a.fit_base {
        if data.n_points() >= 3 {
            initial_base(&mut model, &loaded)?;
        }
        model.set_free_only(&["base.*"])?;
    }
    let any_estimated = data.planes().iter().zip(data.touches_per_plane()).any(|(p, n)| p.estimated && n > 0);
    let (final_model, planes) = if a.fit_base || any_estimated {
        let cal = calibrate(&model, data, &FitOptions::default())?;
        let m = cal.calibrated_model().clone();
        if a.fit_base {
            let v = |n: &str| m.value(n).expect("base parameters exist");
            base_fit = Some(BaseFit {
                termination: cal.termination.clone(),
                base: [v("base.x"), v("base.y"), v("base.z"), v("base.roll"), v("base.pitch"), v("base.yaw")],
                iterations: cal.iterations,
            });
        }
        (m, cal.planes.clone())
    } else {
        (model.clone(), data.planes().to_vec())
    };

    // Residuals with the final model and planes.
    let mut d2 = data.clone();
    d2.set_planes(planes)?;
    let layout = Layout::new(&d2, vec![]);
    let problem = Problem::new(&final_model, &d2, &layout)?;
    let est = Estimate::initial(&final_model, &d2);
    let mut r = vec![0.0; problem.n_rows()];
    problem.residuals(&est, &mut r);
    let nt = d2.n_touches();
    let plane_stats: Vec<ResidualStats> = residual_stats(&d2, &r).into_iter().filter(|s| s.name != "points" && s.count > 0).collect();
    let point_errors: Vec<Vector3<f64>> = (0..d2.n_points()).map(|i| Vector3::new(r[nt + 3 * i], r[nt + 3 * i + 1], r[nt + 3 * i + 2])).collect();
    let pstats = (!point_errors.is_empty()).then(|| point_stats(&point_errors, &loaded));

    if a.json {
        let touches: Vec<_> = (0..nt)
            .map(|i| json!({ "source": loaded.touch_source(i), "plane": d2.planes()[d2.touch(i).0].name, "residual": r[i] }))
            .collect();
        let points: Vec<_> = point_errors
            .iter()
            .enumerate()
            .map(|(i, e)| json!({ "source": loaded.point_source(i), "error": [e.x, e.y, e.z], "norm": e.norm() }))
            .collect();
        let v = json!({
            "model": final_model.name(),
            "units": "SI (m, rad)",
            "notes": loaded.notes,
            "fit_base": base_fit,
            "planes": d2.planes(),
            "plane_residuals": plane_stats,
            "point_errors": pstats,
            "touches": touches,
            "points": points,
        });
        println!("{}", output::json(&v));
    } else {
        println!("{}", output::model_line(&final_model));
        print!("{}", output::data_lines(&loaded));
        if let Some(b) = &base_fit {
            let status = match &b.termination {
                Termination::Converged(_) => "converged".to_string(),
                other => format!("{other:?}"),
            };
            println!(
                "\nbase frame fitted to the measurements ({status}, {} iterations): x {} mm, y {} mm, z {} mm, roll {:.4} deg, pitch {:.4} deg, yaw {:.4} deg",
                b.iterations,
                output::mm(b.base[0]),
                output::mm(b.base[1]),
                output::mm(b.base[2]),
                b.base[3].to_degrees(),
                b.base[4].to_degrees(),
                b.base[5].to_degrees()
            );
        }
        if !plane_stats.is_empty() {
            println!("\nplane residuals (signed distance; estimated planes re-fitted through these touches), mm:");
            print!("{}", output::residual_table(None, &plane_stats, ""));
            let mut idx: Vec<usize> = (0..nt).collect();
            idx.sort_by(|&i, &j| r[j].abs().total_cmp(&r[i].abs()));
            for &i in idx.iter().take(a.worst) {
                println!("  worst: {} ({}) {} mm", loaded.touch_source(i), d2.planes()[d2.touch(i).0].name, output::mm(r[i]));
            }
        }
        if let Some(s) = &pstats {
            println!("\npoint errors (|measured − model|), mm: {} points", s.count);
            println!(
                "  RMS {}  mean {}  median {}  max {} ({})",
                output::mm(s.rms),
                output::mm(s.mean),
                output::mm(s.median),
                output::mm(s.max),
                s.max_source
            );
            println!("  RMS per axis: x {}  y {}  z {}", output::mm(s.rms_per_axis[0]), output::mm(s.rms_per_axis[1]), output::mm(s.rms_per_axis[2]));
            let mut idx: Vec<usize> = (0..point_errors.len()).collect();
            idx.sort_by(|&i, &j| point_errors[j].norm().total_cmp(&point_errors[i].norm()));
            for &i in idx.iter().take(a.worst) {
                println!("  worst: {} {} mm", loaded.point_source(i), output::mm(point_errors[i].norm()));
            }
        }
    }
    if let Some(b) = &base_fit {
        if !matches!(b.termination, Termination::Converged(_)) {
            eprintln!("planecal: the base-frame fit did not converge to a unique transform: {:?}", b.termination);
            return Ok(ExitCode::from(1));
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn point_stats(e: &[Vector3<f64>], loaded: &LoadedData) -> PointStats {
    let n = e.len() as f64;
    let norms: Vec<f64> = e.iter().map(|v| v.norm()).collect();
    let (imax, max) = norms.iter().copied().enumerate().fold((0, 0.0), |b, (i, x)| if x > b.1 { (i, x) } else { b });
    let mut sorted = norms.clone();
    sorted.sort_by(f64::total_cmp);
    let median = if sorted.len() % 2 == 1 { sorted[sorted.len() / 2] } else { 0.5 * (sorted[sorted.len() / 2 - 1] + sorted[sorted.len() / 2]) };
    let axis = |a: usize| (e.iter().map(|v| v[a] * v[a]).sum::<f64>() / n).sqrt();
    PointStats {
        count: e.len(),
        rms: (norms.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
        mean: norms.iter().sum::<f64>() / n,
        median,
        max,
        max_source: loaded.point_source(imax),
        rms_per_axis: [axis(0), axis(1), axis(2)],
    }
}

/// Closed-form start of the base fit: the rigid transform (Kabsch/Horn) that best maps the
/// model's tool points onto the measured points, composed into the model's base frame.
fn initial_base(model: &mut KinematicModel, loaded: &LoadedData) -> Result<()> {
    let d = &loaded.data;
    let mut p = Vec::with_capacity(d.n_points());
    let mut q = Vec::with_capacity(d.n_points());
    for i in 0..d.n_points() {
        let (joints, target) = d.point(i);
        p.push(model.tool_point(joints)?);
        q.push(target);
    }
    let Some((r, t)) = rigid_fit(&p, &q) else { return Ok(()) };
    let v = |n: &str| model.value(n);
    let rb = rpy_to_rotation([v("base.roll")?, v("base.pitch")?, v("base.yaw")?]);
    let tb = Vector3::new(v("base.x")?, v("base.y")?, v("base.z")?);
    let (r2, t2) = (r * rb, r * tb + t);
    let rpy = rotation_to_rpy(&r2);
    for (n, x) in ["base.x", "base.y", "base.z", "base.roll", "base.pitch", "base.yaw"].iter().zip([t2.x, t2.y, t2.z, rpy[0], rpy[1], rpy[2]]) {
        model.set_value(n, x)?;
    }
    Ok(())
}

/// `q ≈ R p + t` in the least-squares sense; `None` when the points are degenerate.
fn rigid_fit(p: &[Vector3<f64>], q: &[Vector3<f64>]) -> Option<(Matrix3<f64>, Vector3<f64>)> {
    let n = p.len() as f64;
    let cp = p.iter().sum::<Vector3<f64>>() / n;
    let cq = q.iter().sum::<Vector3<f64>>() / n;
    let h: Matrix3<f64> = p.iter().zip(q).map(|(a, b)| (a - cp) * (b - cq).transpose()).sum();
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut s = Matrix3::identity();
    if (vt.transpose() * u.transpose()).determinant() < 0.0 {
        s[(2, 2)] = -1.0;
    }
    let r = vt.transpose() * s * u.transpose();
    let sv = svd.singular_values;
    if !(sv[1] > 1e-12 * sv[0].max(f64::MIN_POSITIVE)) || !r.iter().all(|x| x.is_finite()) {
        return None;
    }
    Some((r, cq - r * cp))
}

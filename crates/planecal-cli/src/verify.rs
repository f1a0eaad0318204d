//! `planecal verify`: apply a model to held-out logs. Touches give residuals per plane (an
//! estimated plane is re-fitted through its held-out touches: planarity); points give error
//! norms. `--fit-base` first fits the measurement frame to the robot (free `base.*` only, the
//! robot fixed), as needed for laser-tracker readings in the tracker's own frame.

use std::process::ExitCode;

use clap::Args;
use nalgebra::Vector3;
use planecal_core::Result;
use planecal_core::identify::{FitOptions, ResidualStats, Termination, calibrate, residual_stats};
use planecal_core::measure::{Estimate, Layout, Problem};
use planecal_core::register::register_base;
use planecal_core::report::{BaseFit, PointStats, VerificationReport, VerifiedPoint, VerifiedTouch};

use crate::model_args::{DataArgs, ModelArgs};
use crate::output::{self, Outputs};
use crate::report_html::ReportHtmlArgs;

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
    #[command(flatten)]
    pub html: ReportHtmlArgs,
}

pub fn run(a: VerifyCmd) -> Result<ExitCode> {
    let inputs = [a.model.inputs(), a.data.inputs()].concat();
    let mut outputs = Outputs::plan(&inputs, &a.html.target().into_iter().collect::<Vec<_>>())?;
    let (model, _) = a.model.load()?;
    let model = model.with_free_only(&[])?;
    let loaded = a.data.load(&model)?;
    let data = &loaded.data;

    let mut base_fit = None;
    let any_estimated = data.planes().iter().zip(data.touches_per_plane()).any(|(p, n)| p.estimated && n > 0);
    let (final_model, planes) = if a.fit_base || any_estimated {
        let cal = if a.fit_base {
            register_base(&model, data, &FitOptions::default())?
        } else {
            calibrate(&model, data, &FitOptions::default())?
        };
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
    let plane_stats: Vec<ResidualStats> =
        residual_stats(&d2, &r).into_iter().filter(|s| s.name != "points" && s.count > 0).collect();
    let point_errors: Vec<Vector3<f64>> =
        (0..d2.n_points()).map(|i| Vector3::new(r[nt + 3 * i], r[nt + 3 * i + 1], r[nt + 3 * i + 2])).collect();
    let pstats = (!point_errors.is_empty()).then(|| PointStats::of(&point_errors, &loaded));

    let full = VerificationReport {
        model: final_model.name().to_string(),
        units: "SI (m, rad)",
        notes: loaded.notes.clone(),
        verdict: VerificationReport::verdict(base_fit.as_ref(), &plane_stats, pstats.as_ref()),
        fit_base: base_fit,
        planes: d2.planes().to_vec(),
        plane_residuals: plane_stats,
        point_errors: pstats,
        touches: (0..nt)
            .map(|i| VerifiedTouch {
                source: loaded.touch_source(i),
                plane: d2.planes()[d2.touch(i).0].name.clone(),
                residual: r[i],
            })
            .collect(),
        points: point_errors
            .iter()
            .enumerate()
            .map(|(i, e)| VerifiedPoint { source: loaded.point_source(i), error: [e.x, e.y, e.z], norm: e.norm() })
            .collect(),
        inputs: a.html.inputs(&inputs)?,
    };
    if let Some(path) = &a.html.report_html {
        outputs.add(path.clone(), full.to_html());
        outputs.write()?;
    }
    let (base_fit, plane_stats, pstats) = (&full.fit_base, &full.plane_residuals, &full.point_errors);
    if a.json {
        println!("{}", output::json(&serde_json::to_value(&full).expect("report types serialise")));
    } else {
        println!("{}", output::model_line(&final_model));
        print!("{}", output::data_lines(&loaded));
        if let Some(b) = &base_fit {
            let status = b.termination.to_string();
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
            print!("{}", output::residual_table(None, plane_stats, ""));
            let mut idx: Vec<usize> = (0..nt).collect();
            idx.sort_by(|&i, &j| r[j].abs().total_cmp(&r[i].abs()));
            for &i in idx.iter().take(a.worst) {
                println!(
                    "  worst: {} ({}) {} mm",
                    loaded.touch_source(i),
                    d2.planes()[d2.touch(i).0].name,
                    output::mm(r[i])
                );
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
            println!(
                "  RMS per axis: x {}  y {}  z {}",
                output::mm(s.rms_per_axis[0]),
                output::mm(s.rms_per_axis[1]),
                output::mm(s.rms_per_axis[2])
            );
            let mut idx: Vec<usize> = (0..point_errors.len()).collect();
            idx.sort_by(|&i, &j| point_errors[j].norm().total_cmp(&point_errors[i].norm()));
            for &i in idx.iter().take(a.worst) {
                println!("  worst: {} {} mm", loaded.point_source(i), output::mm(point_errors[i].norm()));
            }
        }
    }
    if let Some(b) = base_fit.as_ref().filter(|b| !matches!(b.termination, Termination::Converged(_))) {
        eprintln!("planecal: the base-frame fit did not converge to a unique transform: {}", b.termination);
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

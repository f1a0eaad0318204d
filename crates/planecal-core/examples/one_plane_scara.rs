//! The paper's SCARA example: one plane with its normal along x cannot see the prismatic
//! joint's offset; a tilted plane can. Run: `cargo run --release -p planecal-core --example one_plane_scara`.

use nalgebra::Vector3;
use planecal_core::measure::{DataSet, Estimate, Layout, Plane, PlaneEntry, Problem};
use planecal_core::model::scara_rrp;
use planecal_core::observe::{ObserveOptions, analyze};
use planecal_core::simulate::{Sampling, place_touches, stream_rng};

fn report(normal: Vector3<f64>, offset: f64) -> planecal_core::Result<()> {
    let model = scara_rrp()?; // joint offsets link1.theta, link2.theta, link3.d free
    let plane = Plane::new(normal, offset)?;
    let sampling = Sampling { patch: [0.6, 0.6], constrain_axis: false, roughness: 0.0, ..Sampling::default() };
    let touches = place_touches(&model, &plane, 12, &sampling, &mut stream_rng(1, &[]))?;
    let mut data = DataSet::new(model.n_joints(), vec![PlaneEntry { name: "wall".into(), plane, estimated: false }]);
    for q in &touches.joints {
        data.add_touch(0, q)?;
    }
    let layout = Layout::new(&data, model.free_indices());
    let problem = Problem::new(&model, &data, &layout)?;
    let r = analyze(&problem, &Estimate::initial(&model, &data), &ObserveOptions::default())?;
    println!("plane normal {:?}:\n{}", normal.normalize().as_slice(), r.summary());
    Ok(())
}

fn main() -> planecal_core::Result<()> {
    report(Vector3::x(), -0.5)?;
    report(Vector3::new(1.0, 0.0, 1.0), -0.5 / 2f64.sqrt())
}

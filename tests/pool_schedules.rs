//! The analysis hands its side work to rayon's global pool (observe/side.rs): a calibration
//! must end, with the same result to the last bit, whatever that pool looks like. This binary
//! owns its process's global pool: one worker, called from a thread outside it, at a size
//! where the reductions are themselves parallel (more than one group of 1024 readings), so the
//! side job and the caller's parallel passes compete for the only worker. A side job that
//! blocked its worker waiting for the caller's next input deadlocked here.

use std::sync::mpsc;
use std::time::Duration;

use planecal_core::identify::{FitOptions, calibrate};
use planecal_core::measure::{DataSet, Plane, PlaneEntry};
use planecal_core::model::{PumaOptions, puma560};
use planecal_core::simulate::{Sampling, perturb, place_touches, stream_rng};

/// Far above the calibration's few hundred milliseconds in a debug build on one core.
const DEADLINE: Duration = Duration::from_secs(240);

#[test]
fn a_one_worker_global_pool_called_from_outside_finishes_a_parallel_sized_calibration() {
    rayon::ThreadPoolBuilder::new().num_threads(1).build_global().expect("the first use of this binary's pool");
    let nominal = puma560(PumaOptions::default()).unwrap();
    let mut rng = stream_rng(19, &[]);
    let actual = perturb(&nominal, &nominal.free_indices(), 1e-3, 0.1f64.to_radians(), &mut rng).unwrap();
    let planes: Vec<PlaneEntry> = [(0.0, 0.0, 0.0), (0.3, 10.0, 0.0), (0.5, -10.0, 5.0)]
        .iter()
        .enumerate()
        .map(|(i, &(h, ax, ay))| PlaneEntry {
            name: format!("P{i}"),
            plane: Plane::from_height_and_tilts(h, f64::to_radians(ax), f64::to_radians(ay)),
            estimated: i == 2,
        })
        .collect();
    let mut data = DataSet::new(6, planes.clone());
    for (s, entry) in planes.iter().enumerate() {
        for q in place_touches(&actual, &entry.plane, 1000, &Sampling::default(), &mut rng).unwrap().joints {
            data.add_touch(s, &q).unwrap();
        }
    }
    let options = FitOptions::default();
    let (send, receive) = mpsc::channel();
    let (model, set) = (nominal.clone(), data.clone());
    let opts = options.clone();
    // The caller is not a worker of the pool: its parallel passes are injected into the pool.
    std::thread::spawn(move || send.send(format!("{:?}", calibrate(&model, &set, &opts))));
    let outside = receive.recv_timeout(DEADLINE).expect("the calibration ends (no thread waits for ever)");
    assert!(outside.starts_with("Ok("), "{}", &outside[..outside.len().min(300)]);
    // Two workers, the caller one of them: the same bits.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let inside = format!("{:?}", pool.install(|| calibrate(&nominal, &data, &options)));
    assert!(inside == outside, "the result depends on the pool");
}

//! The analysis hands its side work to rayon's global pool (observe/side.rs): a calibration
//! must end, with the same result to the last bit, whatever that pool looks like. This binary
//! owns its process's global pool: one worker, called from a thread outside it, at a size
//! where the reductions are themselves parallel (more than one group of 1024 readings), so the
//! side job and the caller's parallel passes compete for the only worker. A side job that
//! blocked its worker waiting for the caller's next input deadlocked here. Several callers at
//! once share that worker too.

use std::sync::{Once, mpsc};
use std::time::Duration;

use planecal_core::identify::{FitOptions, calibrate};
use planecal_core::measure::{DataSet, Plane, PlaneEntry};
use planecal_core::model::{Model, PumaOptions, puma560};
use planecal_core::simulate::{Sampling, perturb, place_touches, stream_rng};

/// Far above the calibration's few hundred milliseconds in a debug build on one core.
const DEADLINE: Duration = Duration::from_secs(240);

/// This binary's global pool: one worker.
fn one_worker() {
    static POOL: Once = Once::new();
    POOL.call_once(|| {
        rayon::ThreadPoolBuilder::new().num_threads(1).build_global().expect("the first use of the pool")
    });
}

/// Three planes (the last one estimated) touched `per_plane` times by a perturbed PUMA 560.
fn puma_data(per_plane: usize, seed: u64) -> (Model, DataSet) {
    let nominal = puma560(PumaOptions::default()).unwrap();
    let mut rng = stream_rng(seed, &[]);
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
        for q in place_touches(&actual, &entry.plane, per_plane, &Sampling::default(), &mut rng).unwrap().joints {
            data.add_touch(s, &q).unwrap();
        }
    }
    (nominal, data)
}

/// The calibration's outcome to the last bit (Debug prints every f64 exactly).
fn outcome(model: &Model, data: &DataSet) -> String {
    format!("{:?}", calibrate(model, data, &FitOptions::default()))
}

/// `outcome` on a thread of its own (outside the pool), within the deadline.
fn outcome_outside(model: &Model, data: &DataSet) -> String {
    let (send, receive) = mpsc::channel();
    let (model, data) = (model.clone(), data.clone());
    std::thread::spawn(move || send.send(outcome(&model, &data)));
    receive.recv_timeout(DEADLINE).expect("the calibration ends (no thread waits for ever)")
}

#[test]
fn a_one_worker_global_pool_called_from_outside_finishes_a_parallel_sized_calibration() {
    one_worker();
    let (model, data) = puma_data(1000, 19);
    let outside = outcome_outside(&model, &data);
    assert!(outside.starts_with("Ok("), "{}", &outside[..outside.len().min(300)]);
    // Two workers, the caller one of them: the same bits.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    assert!(pool.install(|| outcome(&model, &data)) == outside, "the result depends on the pool");
}

/// Four callers at once on the one worker, small and parallel-sized data mixed: every side job
/// competes with the others' and with the callers' passes.
#[test]
fn callers_at_once_on_one_worker_all_finish_with_their_own_results() {
    one_worker();
    let cases: Vec<(Model, DataSet)> =
        [(40, 3), (1000, 4), (40, 5), (400, 6)].iter().map(|&(n, s)| puma_data(n, s)).collect();
    let alone: Vec<String> = cases.iter().map(|(m, d)| outcome_outside(m, d)).collect();
    for round in 0..3 {
        let together: Vec<mpsc::Receiver<String>> = cases
            .iter()
            .map(|(m, d)| {
                let (send, receive) = mpsc::channel();
                let (m, d) = (m.clone(), d.clone());
                std::thread::spawn(move || send.send(outcome(&m, &d)));
                receive
            })
            .collect();
        for (i, r) in together.iter().enumerate() {
            let got = r.recv_timeout(DEADLINE).expect("every caller finishes");
            assert!(got == alone[i], "round {round}: caller {i}'s result depends on the others");
        }
    }
}

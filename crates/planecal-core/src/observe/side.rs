//! The analysis's side work, beside the caller's chain (reduction, SVD and selection of every
//! column, then the fit or the identifiable set's values): the tool sample at the readings
//! with the scale direction it can express, the yardstick, the lost directions in words and
//! the identifiable set's singular values. A pool job walks them in that order as the caller's
//! inputs arrive; the caller takes each when it needs it, running it itself if the job has not
//! claimed it (crate::handoff says why pieces are claimed rather than spawned one by one).
//!
//! The job waits for an input for [`PATIENCE`] at most, running other rayon work meanwhile
//! (the caller's own parallel passes at large sizes); then it hands over, and the caller
//! spawns a new job when it puts that input. So a pool worker is never held by a caller that
//! is slow or has not started, and no wait can close a cycle: the job waits for the caller
//! only a bounded time, either thread otherwise waits only for a piece the other has claimed,
//! and a piece never waits (nor enters rayon: [`linalg::sequential`]).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use faer::Mat;
use nalgebra::Vector3;

use super::explain::{self, LostDirection, ToolSample};
use super::scale;
use crate::error::Result;
use crate::handoff::Handoff;
use crate::linalg;
use crate::measure::{ColumnKind, Estimate, Problem};

/// How long the job waits for the caller's next input before it hands over: above the longest
/// wait of a calibration of a few hundred touches (the chosen set after the yardstick, ≈ 10 µs
/// on the UR5 at 120 touches), where a hand-over would cost a wake-up (20–40 µs); at large
/// sizes the caller's passes are long and the job helps with them while it waits.
const PATIENCE: Duration = Duration::from_micros(100);
/// How long the job, its pieces done, stays awake for the end of the caller's chain (the fit
/// after the words, ≈ 60 µs at 120 touches on the UR5): rayon puts an idle worker to sleep
/// within tens of microseconds, and the next calibration's job then starts a wake-up late
/// (20–40 µs), after the caller has begun the tool sample itself. Past it the worker is free.
const LINGER: Duration = Duration::from_micros(200);

/// The tool sample and the scale direction it can express (with its centre), if any.
pub(super) type ToolSide = (ToolSample, Option<(Vec<f64>, Vector3<f64>)>);

/// The side's pieces and the caller's inputs to them, each made once by one thread.
#[derive(Default)]
pub(super) struct Side {
    tool: Handoff<ToolSide>,
    /// Input: the column scales (after the reduction of every column).
    scales: Handoff<Vec<f64>>,
    yardstick: Handoff<f64>,
    /// Input: the scaled triangle of every column and the chosen set (after the selection).
    chosen: Handoff<(Mat<f64>, Vec<usize>)>,
    words: Handoff<Result<Vec<LostDirection>>>,
    /// Input: the identifiable columns' scaled triangle (after the hidden-scale check).
    identifiable: Handoff<Mat<f64>>,
    values: Handoff<Result<Vec<f64>>>,
    /// Input: the caller's chain has ended (the job lingers for it, [`LINGER`]).
    caller_done: Handoff<()>,
    /// The job handed over (ran out of patience): the caller's next input spawns a new one.
    handed_over: AtomicBool,
}

/// What the side works on, shared by both threads.
#[derive(Clone, Copy)]
pub(super) struct Inputs<'a> {
    pub(super) problem: &'a Problem<'a>,
    pub(super) est: &'a Estimate,
    pub(super) columns: &'a [String],
    pub(super) kinds: &'a [ColumnKind],
}

/// A value a thread needs and its maker abandoned: only after a panic on the other side.
const GONE: &str = "the side's maker finished it (it gives up a piece only when it panics)";

impl Side {
    /// The pool job: every piece in order, each as soon as its inputs are there and unless the
    /// caller took it. It returns when an input is given up, or hands over when one is late.
    pub(super) fn work(&self, at: Inputs<'_>) {
        let Some((tool, _)) = self.tool.run_or_wait(|| tool_side(at)) else { return };
        let Some(scales) = self.input(&self.scales) else { return };
        let Some(&yardstick) = self.yardstick.run_or_wait(|| yardstick_of(tool, scales)) else { return };
        let Some((r, chosen)) = self.input(&self.chosen) else { return };
        self.words.try_run(|| words(at, tool, yardstick, r, scales, chosen));
        let Some(sub) = self.input(&self.identifiable) else { return };
        self.values.try_run(|| values(sub));
        // Awake until the caller's chain ends: a worker that went to sleep here would take a
        // wake-up to start the next analysis's job (the caller's next call comes soon after).
        self.wait_for(&self.caller_done, LINGER);
    }

    /// An input of the caller's, or `None` when it is given up or late (the job then hands
    /// over, unless the input came meanwhile and the caller has not taken the hand-over).
    fn input<'a, T>(&self, input: &'a Handoff<T>) -> Option<&'a T> {
        if let Some(value) = self.wait_for(input, PATIENCE) {
            return value;
        }
        self.handed_over.store(true, Ordering::SeqCst);
        // Both sides look after writing (sequentially consistent): the caller sees the
        // hand-over or the job sees the input, and one of them takes the rest.
        match input.peek() {
            Some(value) if self.take_over() => value,
            _ => None,
        }
    }

    /// `input` once it is final (`Some(None)`: given up), or `None` after `patience`; other
    /// rayon work runs meanwhile (the caller's parallel passes at large sizes, or anything else
    /// queued).
    fn wait_for<'a, T>(&self, input: &'a Handoff<T>, patience: Duration) -> Option<Option<&'a T>> {
        input.wait_for(patience, || {
            let _ = rayon::yield_now();
        })
    }

    /// Takes back a handed-over job: true for the one thread that does.
    fn take_over(&self) -> bool {
        self.handed_over.compare_exchange(true, false, Ordering::SeqCst, Ordering::SeqCst).is_ok()
    }

    /// Puts one of the caller's inputs, and spawns a new job if the last one handed over.
    fn put<'s, T>(&'s self, input: &Handoff<T>, value: T, at: Inputs<'s>, scope: &rayon::Scope<'s>) {
        input.put(value);
        if self.take_over() {
            scope.spawn(move |_| self.work(at));
        }
    }

    /// The column scales, from the caller.
    pub(super) fn put_scales<'s>(&'s self, scales: Vec<f64>, at: Inputs<'s>, scope: &rayon::Scope<'s>) {
        self.put(&self.scales, scales, at, scope);
    }

    /// The scaled triangle of every column and the chosen set, from the caller.
    pub(super) fn put_chosen<'s>(&'s self, r: Mat<f64>, chosen: Vec<usize>, at: Inputs<'s>, scope: &rayon::Scope<'s>) {
        self.put(&self.chosen, (r, chosen), at, scope);
    }

    /// The identifiable columns' scaled triangle, from the caller.
    pub(super) fn put_identifiable<'s>(&'s self, sub: Mat<f64>, at: Inputs<'s>, scope: &rayon::Scope<'s>) {
        self.put(&self.identifiable, sub, at, scope);
    }

    /// The tool side, for the caller.
    pub(super) fn tool(&self, at: Inputs<'_>) -> &ToolSide {
        self.tool.run_or_wait(|| tool_side(at)).expect(GONE)
    }

    /// Makes sure the identifiable set's singular values, the yardstick and the words are made,
    /// running here what the job has not claimed (after the caller's inputs: the scales, the
    /// chosen set and the identifiable triangle). The values first: the job reaches them last.
    pub(super) fn finish(&self, at: Inputs<'_>) {
        let sub = self.identifiable.wait().expect("the caller put the identifiable triangle");
        self.values.run_or_wait(|| values(sub)).expect(GONE);
        let (tool, _) = self.tool(at);
        let scales = self.scales.wait().expect("the caller put the scales");
        let yardstick = *self.yardstick.run_or_wait(|| yardstick_of(tool, scales)).expect(GONE);
        let (r, chosen) = self.chosen.wait().expect("the caller put the chosen set");
        self.words.run_or_wait(|| words(at, tool, yardstick, r, scales, chosen)).expect(GONE);
        self.caller_done.put(());
    }

    /// The identifiable set's singular values, the yardstick and the words, once
    /// [`Side::finish`] returned and the scope ended.
    pub(super) fn into_results(self) -> (Result<Vec<f64>>, f64, Result<Vec<LostDirection>>) {
        const MADE: &str = "Side::finish made it before the scope ended";
        let values = self.values.into_inner().expect(MADE);
        (values, self.yardstick.into_inner().expect(MADE), self.words.into_inner().expect(MADE))
    }

    /// Gives up every input the caller has not put and every piece nobody claimed: a job
    /// still walking returns at once (the caller leaves early, on an error or a panic).
    fn abandon(&self) {
        self.tool.abandon();
        self.scales.abandon();
        self.yardstick.abandon();
        self.chosen.abandon();
        self.words.abandon();
        self.identifiable.abandon();
        self.values.abandon();
        self.caller_done.abandon();
    }
}

/// Abandons the caller's inputs when the caller's chain ends, however it ends (a no-op once
/// everything is made).
pub(super) struct AbandonOnExit<'a>(pub(super) &'a Side);

impl Drop for AbandonOnExit<'_> {
    fn drop(&mut self) {
        self.0.abandon();
    }
}

// The pieces, each on one thread without rayon (another thread may wait for it).

fn tool_side(at: Inputs<'_>) -> ToolSide {
    linalg::sequential(|| {
        let tool = ToolSample::new(at.problem, at.est);
        let scale = scale::scale_direction(at.problem, at.est, &tool.j3, &tool.tips);
        (tool, scale)
    })
}

fn yardstick_of(tool: &ToolSample, scales: &[f64]) -> f64 {
    linalg::sequential(|| tool.yardstick(scales))
}

fn words(
    at: Inputs<'_>,
    tool: &ToolSample,
    yardstick: f64,
    r: &Mat<f64>,
    scales: &[f64],
    chosen: &[usize],
) -> Result<Vec<LostDirection>> {
    linalg::sequential(|| {
        explain::lost_directions(at.problem, at.est, tool, yardstick, r.as_ref(), scales, chosen, at.columns, at.kinds)
    })
}

fn values(sub: &Mat<f64>) -> Result<Vec<f64>> {
    linalg::sequential(|| if sub.ncols() == 0 { Ok(vec![]) } else { linalg::svd_values(sub.as_ref()) })
}

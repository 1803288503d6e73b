//! Watching the computations the server runs: their progress, shown to the page, and their
//! cancellation when nobody waits for them any more.
//!
//! Every computation runs under an [`Abandon`] observer whose flag is set when its request
//! times out, and a full-resolution AO under a [`Watch`] that also stops when a newer request
//! of the same lane supersedes it (the page's user moved a slider again) and that writes the
//! stage and the fraction done where `GET /api/images/{id}/progress` reads them. The core's
//! long loops check between two directions of the sweep and two rows of rays, so an abandoned
//! or superseded computation gives its slot back within moments instead of running to the end.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use aomap::progress::Observer;
use serde::Serialize;

/// The stage and fraction done of an image's running full-resolution computation.
#[derive(Debug, Clone, Serialize)]
pub(crate) struct Progress {
    /// The lane of the request it runs for.
    pub lane: Option<String>,
    /// The running stage (`"integrate"`, `"horizon"`, `"raytrace"`, …).
    pub stage: &'static str,
    /// The fraction of the stage done, for the stages that report one.
    pub done: Option<f32>,
    /// Seconds since the computation began.
    pub seconds: f64,
    #[serde(skip)]
    pub started: Instant,
    /// The computation it belongs to ([`Watch::id`]).
    #[serde(skip)]
    pub id: u64,
}

/// Set when the request a computation runs for has given up (timed out).
pub(crate) struct Abandon(pub Arc<AtomicBool>);

impl Observer for Abandon {
    fn cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// Sets the flag of an [`Abandon`] when dropped: held by the request that waits for the work.
pub(crate) struct StopOnDrop(pub Arc<AtomicBool>);

impl Drop for StopOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// The observer of one full-resolution computation (see the module documentation).
pub(crate) struct Watch {
    /// The observer that was current (the request's [`Abandon`]).
    pub parent: Option<Arc<dyn Observer>>,
    /// True when a newer request has superseded this one.
    pub stale: Box<dyn Fn() -> bool + Send + Sync>,
    /// Where the progress goes, and the lane it is for.
    pub slot: Arc<Mutex<Option<Progress>>>,
    pub lane: Option<String>,
    /// This computation's number, unique in the process.
    pub id: u64,
}

/// A fresh computation number for [`Watch::id`].
pub(crate) fn next_id() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

impl Watch {
    fn update(&self, f: impl FnOnce(&mut Progress)) {
        let mut slot = self.slot.lock().unwrap_or_else(|e| e.into_inner());
        let fresh = slot.as_ref().is_none_or(|p| p.id != self.id);
        if fresh {
            *slot = Some(Progress {
                lane: self.lane.clone(),
                stage: "prepare",
                done: None,
                seconds: 0.0,
                started: Instant::now(),
                id: self.id,
            });
        }
        if let Some(p) = slot.as_mut() {
            f(p);
            p.seconds = p.started.elapsed().as_secs_f64();
        }
    }

    /// The computation has ended: its progress is no longer shown.
    pub fn finish(&self) {
        let mut slot = self.slot.lock().unwrap_or_else(|e| e.into_inner());
        if slot.as_ref().is_some_and(|p| p.id == self.id) {
            *slot = None;
        }
    }
}

impl Observer for Watch {
    fn stage(&self, name: &'static str) {
        self.update(|p| {
            p.stage = name;
            p.done = None;
        });
    }

    fn progress(&self, done: f32) {
        self.update(|p| p.done = Some(done));
    }

    fn cancelled(&self) -> bool {
        (self.stale)() || self.parent.as_ref().is_some_and(|p| p.cancelled())
    }
}

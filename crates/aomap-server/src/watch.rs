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
    /// The stage it runs, kept here: another computation of the image may have written the
    /// slot since.
    pub stage: Mutex<&'static str>,
}

/// A fresh computation number for [`Watch::id`].
pub(crate) fn next_id() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, Ordering::Relaxed)
}

impl Watch {
    /// A watch of computation `id` for `lane`, writing to `slot`.
    pub fn new(
        parent: Option<Arc<dyn Observer>>,
        stale: Box<dyn Fn() -> bool + Send + Sync>,
        slot: Arc<Mutex<Option<Progress>>>,
        lane: Option<String>,
    ) -> Self {
        Self {
            parent,
            stale,
            slot,
            lane,
            id: next_id(),
            stage: Mutex::new("prepare"),
        }
    }

    /// Writes this computation's stage and `done` to the slot, unless a newer request has
    /// superseded it (it is about to stop; the slot is the newer one's).
    fn update(&self, done: Option<f32>) {
        if (self.stale)() {
            return;
        }
        let stage = *self.stage.lock().unwrap_or_else(|e| e.into_inner());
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
            p.stage = stage;
            p.done = done;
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
        *self.stage.lock().unwrap_or_else(|e| e.into_inner()) = name;
        self.update(None);
    }

    fn progress(&self, done: f32) {
        self.update(Some(done));
    }

    fn cancelled(&self) -> bool {
        (self.stale)() || self.parent.as_ref().is_some_and(|p| p.cancelled())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicBool;

    #[test]
    fn a_superseded_computation_leaves_the_slot_to_the_newer_one() {
        let slot = Arc::new(Mutex::new(None));
        let old_stale = Arc::new(AtomicBool::new(false));
        let flag = old_stale.clone();
        let old = Watch::new(
            None,
            Box::new(move || flag.load(Ordering::Relaxed)),
            slot.clone(),
            Some("page".into()),
        );
        old.stage("raytrace");
        old.progress(0.5);
        let shown = |s: &Arc<Mutex<Option<Progress>>>| {
            let p = s.lock().unwrap().clone().unwrap();
            (p.stage, p.done, p.id)
        };
        assert_eq!(shown(&slot), ("raytrace", Some(0.5), old.id));
        // A newer request arrives: the older one is stale and stops writing.
        old_stale.store(true, Ordering::Relaxed);
        let new = Watch::new(None, Box::new(|| false), slot.clone(), Some("page".into()));
        new.stage("integrate");
        new.stage("raytrace");
        new.progress(0.1);
        old.progress(0.6);
        assert!(old.cancelled());
        assert_eq!(shown(&slot), ("raytrace", Some(0.1), new.id));
        old.finish();
        assert!(
            slot.lock().unwrap().is_some(),
            "the older one does not clear the newer one"
        );
        new.finish();
        assert!(slot.lock().unwrap().is_none());
    }
}

//! Progress of long computations: which stage runs, and how far it is.
//!
//! A front end that shows progress (the CLI's bar, the page, the report's per-stage times)
//! installs an [`Observer`] around a computation with [`observe`]. The library's long loops
//! then tell it what they do: the orchestrating code names the stage ([`stage`]), and the
//! horizon sweep, the ray tracer and the height integration report the fraction of their work
//! done ([`report`], `0.0 ..= 1.0`, non-decreasing within a stage).
//!
//! The observer is scoped to the calling thread, like [`crate::simd::with_level`]: calls made
//! on that thread inside [`observe`] reach it, and the library forwards it to the workers it
//! starts itself. Without an observer every call here is a thread-local read and nothing else,
//! and observing never changes a result. An observer can also ask a computation to stop
//! ([`Observer::cancelled`]): the long loops then end early with
//! [`Error::Cancelled`](crate::Error::Cancelled).

use std::cell::RefCell;
use std::sync::Arc;

/// What a computation tells the front end that watches it.
pub trait Observer: Send + Sync {
    /// A stage named `name` begins (the previous one, if any, has ended).
    fn stage(&self, name: &'static str) {
        let _ = name;
    }
    /// The running stage has done the fraction `done` (`0.0 ..= 1.0`) of its work.
    fn progress(&self, done: f32) {
        let _ = done;
    }
    /// True when the computation should stop: the horizon sweep and the ray tracer then
    /// return [`Error::Cancelled`](crate::Error::Cancelled) at their next check (between two
    /// directions, or two rows of rays), without a result.
    fn cancelled(&self) -> bool {
        false
    }
}

thread_local! {
    /// The observer installed by [`observe`] on this thread, if any.
    static CURRENT: RefCell<Option<Arc<dyn Observer>>> = const { RefCell::new(None) };
}

/// Runs `f` with `observer` told about the library's stages and progress on this thread, then
/// restores the previous observer (also when `f` panics). Calls nest: the innermost observer
/// is the one told.
pub fn observe<R>(observer: Arc<dyn Observer>, f: impl FnOnce() -> R) -> R {
    struct Restore(Option<Arc<dyn Observer>>);
    impl Drop for Restore {
        fn drop(&mut self) {
            let previous = self.0.take();
            CURRENT.with(|c| *c.borrow_mut() = previous);
        }
    }
    let previous = CURRENT.with(|c| c.borrow_mut().replace(observer));
    let _restore = Restore(previous);
    f()
}

/// The observer installed on this thread, if any: to hand to worker threads, or to chain.
pub fn current() -> Option<Arc<dyn Observer>> {
    CURRENT.with(|c| c.borrow().clone())
}

/// Tells this thread's observer that the stage `name` begins.
pub fn stage(name: &'static str) {
    if let Some(o) = current() {
        o.stage(name);
    }
}

/// Tells this thread's observer that the running stage has done `done` of its work.
pub fn report(done: f32) {
    if let Some(o) = current() {
        o.progress(done.clamp(0.0, 1.0));
    }
}

/// True when this thread's observer asks the computation to stop.
pub fn cancelled() -> bool {
    current().is_some_and(|o| o.cancelled())
}

/// Counts finished units of work (rows, directions) from any thread and reports the fraction
/// done to the observer that was current where the counter was made.
pub(crate) struct Counter {
    observer: Option<Arc<dyn Observer>>,
    done: std::sync::atomic::AtomicUsize,
    total: usize,
}

impl Counter {
    /// A counter of `total` units for this thread's observer.
    pub(crate) fn new(total: usize) -> Self {
        Self {
            observer: current(),
            done: 0.into(),
            total: total.max(1),
        }
    }

    /// True when the observer asks the computation to stop.
    pub(crate) fn cancelled(&self) -> bool {
        self.observer.as_ref().is_some_and(|o| o.cancelled())
    }

    /// `units` more are done.
    pub(crate) fn add(&self, units: usize) {
        if let Some(o) = &self.observer {
            let done = self
                .done
                .fetch_add(units, std::sync::atomic::Ordering::Relaxed)
                + units;
            o.progress((done as f32 / self.total as f32).min(1.0));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[derive(Default)]
    struct Log(Mutex<Vec<String>>);

    impl Observer for Log {
        fn stage(&self, name: &'static str) {
            self.0.lock().unwrap().push(name.to_owned());
        }
        fn progress(&self, done: f32) {
            self.0.lock().unwrap().push(format!("{done:.2}"));
        }
    }

    #[test]
    fn observers_nest_restore_and_stay_on_their_thread() {
        let outer = Arc::new(Log::default());
        let inner = Arc::new(Log::default());
        report(0.5); // no observer: nothing happens
        observe(outer.clone(), || {
            stage("a");
            observe(inner.clone(), || {
                stage("b");
                report(2.0);
                std::thread::spawn(|| {
                    assert!(current().is_none());
                    stage("elsewhere");
                })
                .join()
                .unwrap();
            });
            report(0.25);
            let r = std::panic::catch_unwind(|| observe(inner.clone(), || panic!("x")));
            assert!(r.is_err());
            report(0.5);
        });
        assert!(current().is_none());
        assert_eq!(*outer.0.lock().unwrap(), ["a", "0.25", "0.50"]);
        assert_eq!(*inner.0.lock().unwrap(), ["b", "1.00"]);
    }

    /// Cancels once `after` progress reports have arrived.
    struct CancelAfter {
        after: usize,
        seen: std::sync::atomic::AtomicUsize,
    }

    impl Observer for CancelAfter {
        fn progress(&self, _: f32) {
            self.seen.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        }
        fn cancelled(&self) -> bool {
            self.seen.load(std::sync::atomic::Ordering::Relaxed) >= self.after
        }
    }

    #[test]
    fn cancelled_sweeps_and_rays_stop_without_a_result() {
        use crate::horizon::{horizon_ao, HorizonParams};
        use crate::raytrace::{raytrace_ao, RaytraceParams};
        let height = crate::ScalarMap::from_fn(24, 20, |x, y| ((x * y) % 7) as f32).unwrap();
        let normals = crate::normals_from_height(&height, crate::Wrap::Repeat);
        let cancel = |after| {
            Arc::new(CancelAfter {
                after,
                seen: 0.into(),
            })
        };
        let params = HorizonParams::default();
        let r = observe(cancel(3), || horizon_ao(&height, &normals, &params));
        assert_eq!(r, Err(crate::Error::Cancelled));
        let rays = RaytraceParams {
            rays: 4,
            ..RaytraceParams::default()
        };
        let r = observe(cancel(5), || raytrace_ao(&height, &normals, &rays));
        assert_eq!(r, Err(crate::Error::Cancelled));
        // An observer that never cancels changes nothing.
        let watched = observe(cancel(usize::MAX), || {
            horizon_ao(&height, &normals, &params)
        });
        assert_eq!(watched, horizon_ao(&height, &normals, &params));
    }

    #[test]
    fn a_counter_reports_from_workers() {
        use rayon::prelude::*;
        let log = Arc::new(Log::default());
        observe(log.clone(), || {
            let c = Counter::new(8);
            (0..8).into_par_iter().for_each(|_| c.add(1));
        });
        let log = log.0.lock().unwrap();
        assert_eq!(log.len(), 8);
        assert!(log.contains(&"1.00".to_owned()));
    }
}

//! Progress callbacks and Ctrl-C during the long calls.
//!
//! A bake runs with the GIL released, so Python neither sees its progress nor handles Ctrl-C
//! until it returns. [`PyWatch`] is the [`Observer`] the calls run under: it hands each stage
//! and fraction to the caller's `progress(stage, done)` callable (with the GIL, from whichever
//! thread reports). The computation runs on a thread of its own while the calling thread
//! waits for it, running Python's signal handlers every few milliseconds (they run only on the
//! main thread): Ctrl-C raises `KeyboardInterrupt`, and the sweep or the ray tracer stops at
//! its next check. An exception raised by the callback stops the computation the same way and
//! is raised by the call.

use std::sync::{Arc, Mutex};

use aomap::progress::Observer;
use pyo3::prelude::*;

/// See the module documentation.
pub struct PyWatch {
    callback: Option<Py<PyAny>>,
    stage: Mutex<&'static str>,
    error: Mutex<Option<PyErr>>,
}

impl PyWatch {
    /// A watch calling `callback` (when given) with `(stage, done)`.
    pub fn new(callback: Option<Py<PyAny>>) -> Arc<Self> {
        Arc::new(Self {
            callback,
            stage: Mutex::new("prepare"),
            error: Mutex::new(None),
        })
    }

    fn fail(&self, e: PyErr) {
        let mut slot = self.error.lock().unwrap_or_else(|p| p.into_inner());
        if slot.is_none() {
            *slot = Some(e);
        }
    }

    fn failed(&self) -> bool {
        self.error
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .is_some()
    }

    fn call(&self, stage: &'static str, done: Option<f32>) {
        if let Some(cb) = &self.callback {
            if self.failed() {
                return;
            }
            Python::attach(|py| {
                if let Err(e) = cb.call1(py, (stage, done)) {
                    self.fail(e);
                }
            });
        }
    }

    /// Runs `f` under this watch on a thread of its own, without the GIL, while this thread
    /// handles signals; an exception raised by the callback or a `KeyboardInterrupt` replaces
    /// its result.
    pub fn run<T: Send>(
        self: &Arc<Self>,
        py: Python<'_>,
        f: impl FnOnce() -> T + Send,
    ) -> PyResult<T> {
        let watch = self.clone();
        let done = (Mutex::new(false), std::sync::Condvar::new());
        let out = std::thread::scope(|s| {
            let finished = &done;
            let worker = s.spawn(move || {
                // Told even when `f` panics, so that the wait below ends.
                struct Tell<'a>(&'a (Mutex<bool>, std::sync::Condvar));
                impl Drop for Tell<'_> {
                    fn drop(&mut self) {
                        *self.0 .0.lock().unwrap_or_else(|p| p.into_inner()) = true;
                        self.0 .1.notify_all();
                    }
                }
                let _tell = Tell(finished);
                aomap::progress::observe(watch, f)
            });
            loop {
                let over = py.detach(|| {
                    let flag = done.0.lock().unwrap_or_else(|p| p.into_inner());
                    let (flag, _) = done
                        .1
                        .wait_timeout_while(flag, std::time::Duration::from_millis(20), |d| !*d)
                        .unwrap_or_else(|p| p.into_inner());
                    *flag
                });
                if over {
                    break;
                }
                if let Err(e) = py.check_signals() {
                    self.fail(e);
                }
            }
            worker.join()
        });
        let out = out.unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        match self.error.lock().unwrap_or_else(|p| p.into_inner()).take() {
            Some(e) => Err(e),
            None => Ok(out),
        }
    }
}

impl Observer for PyWatch {
    fn stage(&self, name: &'static str) {
        *self.stage.lock().unwrap_or_else(|p| p.into_inner()) = name;
        self.call(name, None);
    }

    fn progress(&self, done: f32) {
        let stage = *self.stage.lock().unwrap_or_else(|p| p.into_inner());
        self.call(stage, Some(done));
    }

    fn cancelled(&self) -> bool {
        self.failed()
    }
}

//! Per-stage times of one file's computation, for the report's `ms.stages`.
//!
//! [`timed`] runs a computation under an [`Observer`] that notes when each named stage
//! ([`aomap::progress::stage`]) begins; a stage lasts until the next one begins or the
//! computation ends. It forwards every stage and progress report to the observer that was
//! current when it started (a front end's bar), so timing and showing progress go together.

use aomap::progress::{self, Observer};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Milliseconds per stage, in the order the stages first ran (a stage that ran several times
/// is summed).
pub type StageTimes = Vec<(&'static str, f64)>;

struct Clock {
    starts: Mutex<Vec<(&'static str, Instant)>>,
    parent: Option<Arc<dyn Observer>>,
}

impl Observer for Clock {
    fn stage(&self, name: &'static str) {
        self.starts
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .push((name, Instant::now()));
        if let Some(p) = &self.parent {
            p.stage(name);
        }
    }

    fn progress(&self, done: f32) {
        if let Some(p) = &self.parent {
            p.progress(done);
        }
    }

    fn cancelled(&self) -> bool {
        self.parent.as_ref().is_some_and(|p| p.cancelled())
    }
}

/// Runs `f` and returns its result with the time of each stage it named. Time before the
/// first named stage counts as `"prepare"`.
pub fn timed<R>(f: impl FnOnce() -> R) -> (R, StageTimes) {
    let clock = Arc::new(Clock {
        starts: Mutex::new(vec![("prepare", Instant::now())]),
        parent: progress::current(),
    });
    let out = progress::observe(clock.clone(), f);
    let end = Instant::now();
    let starts = clock.starts.lock().unwrap_or_else(|e| e.into_inner());
    let mut times: StageTimes = Vec::new();
    for (i, &(name, start)) in starts.iter().enumerate() {
        let stop = starts.get(i + 1).map_or(end, |&(_, t)| t);
        let ms = stop.duration_since(start).as_secs_f64() * 1e3;
        match times.iter_mut().find(|(n, _)| *n == name) {
            Some((_, total)) => *total += ms,
            None => times.push((name, ms)),
        }
    }
    // An empty "prepare" (the computation named its first stage at once) says nothing.
    times.retain(|&(name, ms)| name != "prepare" || ms >= 0.05);
    (out, times)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stages_are_timed_in_order_and_summed() {
        let ((), times) = timed(|| {
            progress::stage("a");
            std::thread::sleep(std::time::Duration::from_millis(5));
            progress::stage("b");
            progress::stage("a");
            std::thread::sleep(std::time::Duration::from_millis(5));
        });
        let names: Vec<&str> = times.iter().map(|t| t.0).collect();
        assert_eq!(names, ["a", "b"]);
        assert!(times[0].1 >= 10.0, "{times:?}");
    }

    #[test]
    fn reports_reach_the_outer_observer() {
        #[derive(Default)]
        struct Seen(Mutex<Vec<String>>);
        impl Observer for Seen {
            fn stage(&self, name: &'static str) {
                self.0.lock().unwrap().push(name.into());
            }
            fn progress(&self, done: f32) {
                self.0.lock().unwrap().push(format!("{done}"));
            }
        }
        let seen = Arc::new(Seen::default());
        progress::observe(seen.clone(), || {
            timed(|| {
                progress::stage("x");
                progress::report(0.5);
            })
        });
        assert_eq!(*seen.0.lock().unwrap(), ["x", "0.5"]);
    }
}

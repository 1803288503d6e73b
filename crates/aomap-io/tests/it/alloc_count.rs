//! A counting global allocator for the test binary: every allocation goes to the system
//! allocator, and the bytes currently held and the peak are tracked, for the whole process and
//! for each thread.
//!
//! The tests of the binary run in parallel, so the process-wide peak moves with whatever the
//! other tests allocate at the same time; [`measure`] asserts on the calling thread's own
//! counts, which only that thread's allocations move. The decoders measured run on the calling
//! thread (none of them starts threads of its own), and the process-wide figure is reported
//! beside it.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// The system allocator, counting.
pub struct Counting;

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Bytes held by the whole process, and the most it has held since [`reset_peak`].
static CURRENT: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // `const` initialisers with no destructor: reading them never allocates, so the allocator
    // may use them.
    /// Bytes allocated by this thread less those it freed (memory freed on another thread
    /// than the one that allocated it can make this negative).
    static THREAD_CURRENT: Cell<isize> = const { Cell::new(0) };
    /// The most `THREAD_CURRENT` has been since the last [`measure`] began.
    static THREAD_PEAK: Cell<isize> = const { Cell::new(0) };
}

fn grew(bytes: usize) {
    let now = CURRENT.fetch_add(bytes, Ordering::Relaxed) + bytes;
    PEAK.fetch_max(now, Ordering::Relaxed);
    // `try_with`: the thread's slots may already be gone while it shuts down.
    let _ = THREAD_CURRENT.try_with(|c| {
        let now = c.get().saturating_add(bytes as isize);
        c.set(now);
        let _ = THREAD_PEAK.try_with(|p| p.set(p.get().max(now)));
    });
}

fn shrank(bytes: usize) {
    CURRENT.fetch_sub(bytes, Ordering::Relaxed);
    let _ = THREAD_CURRENT.try_with(|c| c.set(c.get().saturating_sub(bytes as isize)));
}

// SAFETY: every method forwards to `System` with the caller's arguments unchanged, so the
// `GlobalAlloc` contract `System` upholds is upheld here; the counting around the calls
// touches only atomics and `const`-initialised thread-locals, which never allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's guarantees for `layout` are passed on to `System` unchanged.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            grew(layout.size());
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as for `alloc`.
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            grew(layout.size());
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by this allocator, that is by `System`, with `layout`.
        unsafe { System.dealloc(ptr, layout) };
        shrank(layout.size());
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: `ptr` was allocated by `System` with `layout`, and the caller guarantees
        // `new_size` is valid for it.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            // Counted as the new block allocated before the old one is freed: the most the
            // move can hold at once.
            grew(new_size);
            shrank(layout.size());
        }
        p
    }
}

/// How much running a closure raised the bytes held above the level before it.
#[derive(Debug, Clone, Copy)]
pub struct Peak {
    /// On the calling thread: what the assertions use.
    pub thread: usize,
    /// In the whole process, other tests' allocations included (an upper bound).
    pub process: usize,
}

/// One [`measure`] at a time, so that none resets the process-wide peak during another.
static MEASURING: Mutex<()> = Mutex::new(());

/// Runs `f` and returns its result with the peak increase of the bytes held while it ran.
pub fn measure<T>(f: impl FnOnce() -> T) -> (T, Peak) {
    let _one_at_a_time = MEASURING.lock().unwrap_or_else(|e| e.into_inner());
    let thread_before = THREAD_CURRENT.with(Cell::get);
    THREAD_PEAK.with(|p| p.set(thread_before));
    let process_before = CURRENT.load(Ordering::Relaxed);
    PEAK.store(process_before, Ordering::Relaxed);
    let out = f();
    let thread_peak = THREAD_PEAK.with(Cell::get);
    let process_peak = PEAK.load(Ordering::Relaxed);
    let peak = Peak {
        thread: thread_peak.saturating_sub(thread_before).max(0) as usize,
        process: process_peak.saturating_sub(process_before),
    };
    (out, peak)
}

#[test]
fn counting_sees_a_large_allocation() {
    let (len, peak) = measure(|| {
        let v = vec![1u8; 100 << 20];
        std::hint::black_box(&v).len()
    });
    assert_eq!(len, 100 << 20);
    assert!(peak.thread >= 100 << 20, "{peak:?}");
    assert!(peak.process >= 100 << 20, "{peak:?}");
    // Freed again: a second measurement of nothing sees (almost) nothing on this thread.
    let ((), peak) = measure(|| ());
    assert!(peak.thread < 1 << 10, "{peak:?}");
}

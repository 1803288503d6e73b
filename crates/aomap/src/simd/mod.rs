//! The crate's unsafe code, fenced in: the CPU-specific kernels behind safe functions, the one
//! run-time choice between them, and the few raw-memory operations. Everything outside this
//! module is safe code (`#![deny(unsafe_code)]` at the crate root).
//!
//! ## Levels
//! [`SimdLevel`] names the instruction sets the kernels are written for:
//!
//! * [`SimdLevel::Scalar`]: portable code only (what the compiler makes of it for the build
//!   target), on every CPU.
//! * [`SimdLevel::Avx2`]: x86-64 with AVX2 and FMA: the AVX2 kernels of the hull sweep, of
//!   the window search and of the strip layout's runs, the portable code compiled for AVX2 and
//!   FMA (the differential rows, the blur, the ray tracer's rows, among others).
//! * [`SimdLevel::Avx512`]: x86-64 with AVX-512 F and VL (and AVX2, FMA): the AVX-512 kernels.
//!
//! Every level computes the same results, bit for bit: the kernels perform the same IEEE
//! operations in the same order (the tests run every level the CPU has and compare them).
//!
//! ## Which level runs
//! Each entry point of the library reads [`current`] once, on the calling thread, and hands the
//! level down to its kernels (on whatever threads they run):
//!
//! * inside [`with_level`] on this thread, the level given there;
//! * otherwise [`detected`]: the best level the CPU supports, or the one the environment
//!   variable [`ENV_VAR`] (`AOMAP_SIMD`) asks for, read once per process. Its values are
//!   `scalar`, `avx2` and `avx512` (ASCII case and surrounding white space ignored). A level the
//!   CPU lacks falls back to the best level below it that the CPU has, so an instruction the
//!   CPU does not support never runs. An unset, empty or unknown value is ignored: the best
//!   level.
//!
//! Third-party code dispatches on its own: the FFTs of [`crate::height`] (`rustfft`) pick
//! their kernels themselves, whatever the level.
//!
//! ## Soundness
//! A kernel of an instruction set runs only with a *token* of its level (the crate-private
//! trait `Vector`): `Portable` for the portable code, and `Avx2Token`, `Avx512Token`, which
//! only this module creates, in `Isa::run`, from an `Isa` whose level was checked against the
//! CPU when it was made. A function taking a token may therefore use that level's
//! instructions. The submodules (crate-private):
//!
//! * `runs`: runs of sixteen values of the horizon's strip layout (interpolated reads, plain
//!   reads and writes).
//! * `hull`: the AVX2 and AVX-512 kernels of the horizon's convex-hull sweep.
//! * `search`: the AVX2 and AVX-512 kernels of the horizon's direct search of a short window.
//! * `planes`: planes the line groups of one direction write in parallel, each texel by the
//!   one task whose line stands for it (checked on every write).
//! * `pages`: huge-page advice for large planes (and [`HugePageAlloc`], the front ends' global
//!   allocator that gives it to every large block), cache prefetch hints.

pub(crate) mod hull;
pub(crate) mod pages;
pub(crate) mod planes;
pub(crate) mod runs;
pub(crate) mod search;

pub(crate) use crate::horizon::sweep::LANES;
pub use pages::HugePageAlloc;

// The vector kernels hold a run of LANES values in one AVX-512 register (two AVX2 ones).
const _: () = assert!(LANES == 16);

use std::cell::Cell;
use std::fmt;
use std::str::FromStr;
use std::sync::OnceLock;

/// The environment variable that lowers the detected level (see [the module docs](self)).
pub const ENV_VAR: &str = "AOMAP_SIMD";

/// An instruction-set level of the kernels, in increasing order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SimdLevel {
    /// Portable code only.
    Scalar,
    /// x86-64 with AVX2 and FMA.
    Avx2,
    /// x86-64 with AVX-512 F and VL, AVX2 and FMA.
    Avx512,
}

impl SimdLevel {
    /// Every level, lowest first.
    pub const ALL: [SimdLevel; 3] = [SimdLevel::Scalar, SimdLevel::Avx2, SimdLevel::Avx512];

    /// The lowercase name, as [`ENV_VAR`] takes it.
    pub fn name(self) -> &'static str {
        match self {
            SimdLevel::Scalar => "scalar",
            SimdLevel::Avx2 => "avx2",
            SimdLevel::Avx512 => "avx512",
        }
    }

    /// Whether this CPU can run the level.
    pub fn is_supported(self) -> bool {
        match self {
            SimdLevel::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx2 => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx512 => {
                SimdLevel::Avx2.is_supported()
                    && std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512vl")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The highest level at most `self` that this CPU supports ([`SimdLevel::Scalar`] at
    /// worst).
    pub fn supported_at_most(self) -> SimdLevel {
        Self::ALL
            .into_iter()
            .rev()
            .find(|l| *l <= self && l.is_supported())
            .unwrap_or(SimdLevel::Scalar)
    }

    /// The best level this CPU supports.
    pub fn best_supported() -> SimdLevel {
        SimdLevel::Avx512.supported_at_most()
    }
}

impl fmt::Display for SimdLevel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Parses a [`SimdLevel::name`] (ASCII case and surrounding white space ignored).
impl FromStr for SimdLevel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim();
        Self::ALL
            .into_iter()
            .find(|l| l.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| format!("unknown SIMD level '{s}' (expected scalar, avx2 or avx512)"))
    }
}

/// The level asked for by a value of [`ENV_VAR`], lowered to what the CPU supports; the best
/// level for no value or one that is not a level's name.
fn level_for(value: Option<&str>) -> SimdLevel {
    match value.and_then(|v| v.parse::<SimdLevel>().ok()) {
        Some(level) => level.supported_at_most(),
        None => SimdLevel::best_supported(),
    }
}

/// The level of this process: the best the CPU supports, lowered by [`ENV_VAR`] (see [the
/// module docs](self)). Detected on the first call, then cached.
pub fn detected() -> SimdLevel {
    static LEVEL: OnceLock<SimdLevel> = OnceLock::new();
    *LEVEL.get_or_init(|| level_for(std::env::var(ENV_VAR).ok().as_deref()))
}

thread_local! {
    /// The level set by [`with_level`] on this thread, if any.
    static OVERRIDE: Cell<Option<SimdLevel>> = const { Cell::new(None) };
}

/// The level a call of the library made on this thread now uses: the one of the innermost
/// [`with_level`], else [`detected`].
pub fn current() -> SimdLevel {
    OVERRIDE.with(Cell::get).unwrap_or_else(detected)
}

/// Runs `f` with the library's calls on this thread using `level` (lowered to what the CPU
/// supports, [`SimdLevel::supported_at_most`]; [`ENV_VAR`] does not apply), then restores the
/// previous level, also when `f` panics. Calls nest. Only calls made on this thread are
/// affected: every entry point reads the level on its calling thread and hands it to the
/// threads it uses itself, so tests on parallel threads can each run their own level.
pub fn with_level<R>(level: SimdLevel, f: impl FnOnce() -> R) -> R {
    struct Restore(Option<SimdLevel>);
    impl Drop for Restore {
        fn drop(&mut self) {
            OVERRIDE.with(|o| o.set(self.0));
        }
    }
    let _restore = Restore(OVERRIDE.with(|o| o.replace(Some(level.supported_at_most()))));
    f()
}

/// A level this CPU supports, chosen once at an entry point and passed to the kernels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Isa {
    /// Supported by the CPU: [`Isa::new`] checks it.
    level: SimdLevel,
}

impl Isa {
    /// `level`, lowered to what the CPU supports.
    pub(crate) fn new(level: SimdLevel) -> Self {
        Self {
            level: level.supported_at_most(),
        }
    }

    /// The level of this thread now ([`current`]).
    pub(crate) fn current() -> Self {
        Self::new(current())
    }

    /// The level.
    #[cfg_attr(not(test), allow(dead_code))]
    pub(crate) fn level(self) -> SimdLevel {
        self.level
    }

    /// Runs `kernel` with the token of this level, compiled for its instruction set.
    #[inline]
    pub(crate) fn run<K: Kernel>(self, kernel: K) -> K::Output {
        match self.level {
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx512 => {
                // SAFETY: `Isa::new` checked that the CPU supports AVX-512 F and VL, AVX2 and
                // FMA, all that `on_avx512` enables.
                unsafe { on_avx512(kernel) }
            }
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx2 => {
                // SAFETY: `Isa::new` checked that the CPU supports AVX2 and FMA, all that
                // `on_avx2` enables.
                unsafe { on_avx2(kernel) }
            }
            _ => kernel.run(Portable),
        }
    }
}

/// Code generic over the level: [`Isa::run`] compiles [`Kernel::run`] once per level, with
/// that level's instruction set enabled. Implementations mark `run` `#[inline(always)]` (and
/// the functions it calls, as far as they should be compiled for the level) so that it is
/// compiled inside the enabling function.
pub(crate) trait Kernel {
    type Output;
    fn run<V: Vector>(self, v: V) -> Self::Output;
}

mod sealed {
    /// Only this module's tokens are [`super::Vector`]s.
    pub trait Sealed {}
}

/// A token of a level: holding one proves the CPU supports [`Vector::LEVEL`].
pub(crate) trait Vector: Copy + Send + Sync + sealed::Sealed {
    const LEVEL: SimdLevel;
}

/// The portable token, for every CPU.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Portable;

/// The AVX2 (and FMA) token; made only by [`Isa::run`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Avx2Token(());

/// The AVX-512 token; made only by [`Isa::run`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct Avx512Token(());

impl sealed::Sealed for Portable {}
impl sealed::Sealed for Avx2Token {}
impl sealed::Sealed for Avx512Token {}
impl Vector for Portable {
    const LEVEL: SimdLevel = SimdLevel::Scalar;
}
impl Vector for Avx2Token {
    const LEVEL: SimdLevel = SimdLevel::Avx2;
}
impl Vector for Avx512Token {
    const LEVEL: SimdLevel = SimdLevel::Avx512;
}

/// `kernel` compiled for AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn on_avx2<K: Kernel>(kernel: K) -> K::Output {
    kernel.run(Avx2Token(()))
}

/// `kernel` compiled for AVX-512 F and VL (and AVX2, FMA).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
fn on_avx512<K: Kernel>(kernel: K) -> K::Output {
    kernel.run(Avx512Token(()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for l in SimdLevel::ALL {
            assert_eq!(l.name().parse::<SimdLevel>(), Ok(l));
            assert_eq!(format!(" {} ", l.name().to_uppercase()).parse(), Ok(l));
        }
        assert!("sse2".parse::<SimdLevel>().is_err());
        assert!("".parse::<SimdLevel>().is_err());
    }

    #[test]
    fn requests_fall_back_to_what_the_cpu_has() {
        let best = SimdLevel::best_supported();
        assert!(best.is_supported() && SimdLevel::Scalar.is_supported());
        assert_eq!(level_for(None), best);
        assert_eq!(level_for(Some("")), best);
        assert_eq!(level_for(Some("neon")), best);
        assert_eq!(level_for(Some("scalar")), SimdLevel::Scalar);
        for l in SimdLevel::ALL {
            let got = level_for(Some(l.name()));
            assert!(got <= l && got.is_supported());
            assert_eq!(got == l, l.is_supported());
        }
    }

    #[test]
    fn with_level_nests_and_restores() {
        let outer = current();
        with_level(SimdLevel::Scalar, || {
            assert_eq!(current(), SimdLevel::Scalar);
            with_level(SimdLevel::Avx512, || {
                assert_eq!(current(), SimdLevel::Avx512.supported_at_most());
                assert_eq!(Isa::current().level(), current());
            });
            assert_eq!(current(), SimdLevel::Scalar);
            // Other threads keep their own level.
            std::thread::spawn(move || assert_eq!(current(), detected()))
                .join()
                .unwrap();
        });
        assert_eq!(current(), outer);
        let caught = std::panic::catch_unwind(|| {
            with_level(SimdLevel::Scalar, || panic!("inside"));
        });
        assert!(caught.is_err());
        assert_eq!(current(), outer);
    }
}

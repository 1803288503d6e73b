//! The *decide* phase: what is decided per map before a method runs (the green-channel
//! convention and the wrap, when the settings say `auto`), with the evidence, as small values
//! a front end can keep and reuse for the same map.

use aomap::{Convention, PackedNormals, Wrap};
use serde::Serialize;

use crate::settings::{ConventionSetting, WrapSetting};

/// A convention decided from a map's normals.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ConventionDecision {
    /// The convention used.
    pub convention: &'static str,
    /// The detector's answer before any fallback.
    pub detected: &'static str,
    /// Signed integrability score in [−1, 1] (positive = OpenGL).
    pub score: f32,
    /// `|score|`.
    pub confidence: f32,
    /// True when the evidence was weak and OpenGL was used as the fallback.
    pub fallback: bool,
}

/// The tiling evidence of one axis, as reported.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AxisDecision {
    /// True when the opposite borders continue each other.
    pub tiles: bool,
    /// The seam score (below 2.5 tiles; `null` in JSON when there was no evidence).
    pub score: f32,
    /// True when the score was too close to the threshold (or missing) to act on.
    pub weak: bool,
}

impl From<&aomap::detect::AxisTiling> for AxisDecision {
    fn from(a: &aomap::detect::AxisTiling) -> Self {
        Self {
            tiles: a.tiles,
            score: a.score,
            weak: a.weak,
        }
    }
}

/// A wrap decided from a map's normals.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WrapDecision {
    /// The wrap used.
    pub wrap: &'static str,
    /// What the per-axis answers alone give (`repeat` when both axes tile), before any fallback.
    pub detected: &'static str,
    /// Across the left and right borders.
    pub horizontal: AxisDecision,
    /// Across the top and bottom borders.
    pub vertical: AxisDecision,
    /// True when an axis was weak and `repeat` was used as the fallback.
    pub fallback: bool,
}

/// Resolves the settings' wrap for `normals`: a fixed one is returned as is; `auto` runs the
/// tiling detector, uses `clamp` when an axis confidently does not tile and `repeat` otherwise
/// (flagged as a fallback when an axis was weak).
pub fn resolve_wrap<R: aomap::NormalRows + ?Sized>(
    setting: WrapSetting,
    normals: &R,
) -> (Wrap, Option<WrapDecision>) {
    if let Some(w) = setting.fixed() {
        return (w, None);
    }
    aomap::progress::stage("wrap");
    let e = aomap::detect::detect_tiling(normals);
    let detected = if e.tiles() { Wrap::Repeat } else { Wrap::Clamp };
    let decision = WrapDecision {
        wrap: e.wrap.name(),
        detected: detected.name(),
        horizontal: (&e.horizontal).into(),
        vertical: (&e.vertical).into(),
        fallback: e.is_weak(),
    };
    (e.wrap, Some(decision))
}

/// Resolves the settings' convention for `normals` (decoded with any convention): a fixed one
/// is applied as is; `auto` runs the detector and falls back to OpenGL on weak evidence.
pub fn resolve_convention(
    setting: ConventionSetting,
    normals: PackedNormals,
) -> (PackedNormals, Option<ConventionDecision>) {
    let (used, decision) = decide_convention(setting, &normals);
    (normals.with_convention(used), decision)
}

/// The convention [`resolve_convention`] would apply to `normals`, and its decision for
/// `auto`, without touching the map.
pub fn decide_convention(
    setting: ConventionSetting,
    normals: &PackedNormals,
) -> (Convention, Option<ConventionDecision>) {
    if let Some(c) = setting.fixed() {
        return (c, None);
    }
    let e = aomap::detect::detect_convention(normals, normals.convention());
    let fallback = e.is_weak();
    let used = if fallback {
        Convention::OpenGl
    } else {
        e.convention
    };
    let decision = ConventionDecision {
        convention: used.name(),
        detected: e.convention.name(),
        score: e.score,
        confidence: e.confidence,
        fallback,
    };
    (used, Some(decision))
}

/// The decisions made for one map: the convention its normals are read in and the wrap the
/// method runs with, each with the evidence when it was decided automatically.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decisions {
    /// The convention the normals are read in.
    pub convention: Convention,
    /// The convention decision, when `convention = "auto"` and the result depends on it.
    pub convention_decision: Option<ConventionDecision>,
    /// The wrap the method runs with.
    pub wrap: Wrap,
    /// The wrap decision, when `wrap = "auto"`.
    pub wrap_decision: Option<WrapDecision>,
}

/// The automatic decisions of one map, made on first use and kept: a front end that runs many
/// settings on the same map (the page) decides once. Decisions depend on the map only.
#[derive(Debug, Default)]
pub struct DecisionCache {
    convention: std::sync::OnceLock<(Convention, ConventionDecision)>,
    wrap: std::sync::OnceLock<(Wrap, WrapDecision)>,
}

/// The convention `normals` (read with the settings' read options) are used in: as decoded when
/// the results do not depend on it ([`Settings::convention_matters`](crate::Settings::convention_matters)),
/// else the fixed one, else `auto`'s decision (made once per `cache`).
pub fn convention_for(
    settings: &crate::Settings,
    extras: crate::Extras,
    normals: &PackedNormals,
    cache: &DecisionCache,
) -> (Convention, Option<ConventionDecision>) {
    if !settings.convention_matters(extras) {
        return (normals.convention(), None);
    }
    if let Some(c) = settings.convention.fixed() {
        return (c, None);
    }
    let (c, d) = *cache.convention.get_or_init(|| {
        aomap::progress::stage("convention");
        let (c, d) = decide_convention(settings.convention, normals);
        (c, d.expect("auto always decides"))
    });
    (c, Some(d))
}

/// Decides what `settings` leave to each map, for `normals` read with
/// [`Settings::read_options`](crate::Settings::read_options): a fixed convention or wrap is
/// used as is; `auto` is decided (once per `cache`) on the map. The convention is decided only
/// when the results depend on it ([`Settings::convention_matters`](crate::Settings::convention_matters)),
/// else the map is read as decoded.
pub fn decide(
    settings: &crate::Settings,
    extras: crate::Extras,
    normals: &PackedNormals,
    cache: &DecisionCache,
) -> Decisions {
    let (convention, convention_decision) = convention_for(settings, extras, normals, cache);
    let (wrap, wrap_decision) = match settings.wrap.fixed() {
        Some(w) => (w, None),
        None => {
            let (w, d) = *cache.wrap.get_or_init(|| {
                let (w, d) = resolve_wrap(settings.wrap, normals);
                (w, d.expect("auto always decides"))
            });
            (w, Some(d))
        }
    };
    Decisions {
        convention,
        convention_decision,
        wrap,
        wrap_decision,
    }
}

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

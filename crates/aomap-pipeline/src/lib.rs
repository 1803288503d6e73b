//! # aomap-pipeline — the settings and the AO pipeline
//!
//! One place that turns a [`Settings`] value (a preset) and a decoded normal map into the AO
//! map, so every front end — the `aomap` command, the web server — produces byte-identical
//! results from the same preset.
//!
//! * [`Settings`] — every knob of a run, with defaults; read and written as TOML presets.
//! * [`compute_ao`] — runs the chosen [`Method`], then the post-processing.
//! * [`encode_ao`], [`write_ao`] — the output encoding the settings ask for.
//! * [`PipelineError`] — everything that can go wrong, one line each.
//!
//! A preset lists any subset of the settings; the rest keep their defaults:
//!
//! ```toml
//! method = "differential"
//! step = 1.0
//! strength = 1.0
//! wrap = "repeat"        # repeat | clamp | auto (tiling detected per map)
//! convention = "auto"    # auto | opengl | directx
//! radius = 32.0          # horizon, raytrace, combined: occluder distance in texels
//! directions = 16        # horizon, combined
//! rays = 256             # raytrace
//! height_scale = 1.0     # horizon, raytrace, combined: multiplies the integrated heights
//! min_nz = 0.05          # height integration: lower bound of the normals' z
//! mix = 0.5              # combined: weight of the differential term against the horizon
//!
//! [post]
//! black = 0.0
//! white = 1.0
//! gamma = 1.0
//! invert = false
//!
//! [output]
//! bits = 8               # 8 | 16
//! compression = "fast"   # fast | default | best
//! suffix = "_ao"
//! max_pixels = 1073741824
//! dds_format = "auto"    # auto (BC4 at 8 bits, R16 at 16) | bc4 | r8 | r16
//! pack_channel = "r"     # r | g | b | a: the channel --pack-into writes
//! ```
//!
//! ```
//! use aomap_pipeline::{Settings, Method};
//! let s = Settings::from_toml("strength = 4.0\n[post]\ngamma = 2.2").unwrap();
//! assert_eq!(s.method, Method::Differential);
//! assert_eq!(s.strength, 4.0);
//! assert_eq!(s.post.gamma, 2.2);
//! assert_eq!(s.step, 1.0);
//! assert_eq!(Settings::from_toml(&s.to_toml()).unwrap(), s);
//! ```

use std::fmt;
use std::path::Path;
use std::str::FromStr;

use aomap::combined::{combined_from_parts, combined_height, CombinedParams};
use aomap::coverage::Coverage;
use aomap::differential::{differential_ao, DifferentialParams};
use aomap::height::{integrate_normals, HeightParams};
use aomap::horizon::{horizon_ao, horizon_ao_with_bent_normals, HorizonParams};
use aomap::post::PostProcess;
use aomap::raytrace::{raytrace_ao, RaytraceParams};
use aomap::{Convention, NormalMap, PackedNormals, ScalarMap, Wrap};
use aomap_io::{OutputFormat, ReadOptions, WriteOptions};
use serde::{Deserialize, Serialize};

pub mod evidence;
pub mod files;
pub mod naming;

/// Everything that can go wrong while reading settings or computing an AO map.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// The preset text is not valid TOML or does not describe [`Settings`] (unknown key, wrong
    /// type, unknown method...). The message names the line.
    #[error("invalid preset: {0}")]
    Preset(String),
    /// A setting is out of range (e.g. `step = 0`, `white <= black`).
    #[error("{0}")]
    InvalidSetting(String),
    /// Reading, decoding, encoding or writing a file failed; the message names the file.
    #[error(transparent)]
    Io(#[from] aomap_io::IoError),
    /// The AO method refused its input.
    #[error("{0}")]
    Compute(#[source] aomap::Error),
    /// A file found by a scan (not named by the user) is not a normal map by its contents:
    /// a single-channel image, or texels that are not unit vectors facing out of the surface
    /// (see [`evidence`]).
    #[error("{}: not a normal map: {reason}", path.display())]
    NotANormalMap {
        path: std::path::PathBuf,
        reason: String,
    },
}

/// The AO method.
///
/// In presets and on the command line a method is its lowercase name. Methods other than
/// `differential` will take parameters of their own in a preset table named after the method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Li's differential method: fast, local, driven by the normals' slope differences over
    /// `step` texels, scaled by `strength`.
    #[default]
    Differential,
    /// Height integrated from the normals, then exact-horizon, cosine-weighted AO over
    /// `directions` slices within `radius` texels: physically based.
    Horizon,
    /// Height integrated from the normals, then `rays` cosine-weighted rays per texel marched
    /// against it within `radius`: the slow, bake-grade reference.
    Raytrace,
    /// The differential, horizon and cavity terms fused (weight `mix` on the differential
    /// term against the horizon term).
    Combined,
}

/// `Display` as the setting's `name()`, and `FromStr` that finds the name (any case) in
/// `ALL`; the error lists the names.
macro_rules! named_setting {
    ($t:ty, $what:literal) => {
        impl fmt::Display for $t {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.name())
            }
        }

        impl FromStr for $t {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                parse_named(s, Self::ALL, Self::name, $what)
            }
        }
    };
}

/// The value of `all` named `s` (any case), or an error that lists the names:
/// "unknown `what` 's' (expected a, b or c)".
fn parse_named<T: Copy>(
    s: &str,
    all: &[T],
    name: fn(T) -> &'static str,
    what: &str,
) -> Result<T, String> {
    all.iter()
        .copied()
        .find(|&v| name(v).eq_ignore_ascii_case(s))
        .ok_or_else(|| {
            let names: Vec<&str> = all.iter().map(|&v| name(v)).collect();
            let (last, rest) = names.split_last().expect("a setting has values");
            let expected = if rest.is_empty() {
                last.to_string()
            } else {
                format!("{} or {last}", rest.join(", "))
            };
            format!("unknown {what} '{s}' (expected {expected})")
        })
}

impl Method {
    /// Every method, in the order they are listed to users.
    pub const ALL: &'static [Method] = &[
        Method::Differential,
        Method::Horizon,
        Method::Raytrace,
        Method::Combined,
    ];

    /// The lowercase name used on the command line and in presets.
    pub fn name(self) -> &'static str {
        match self {
            Method::Differential => "differential",
            Method::Horizon => "horizon",
            Method::Raytrace => "raytrace",
            Method::Combined => "combined",
        }
    }
}

named_setting!(Method, "method");

/// Bits per channel of integer outputs (8 or 16; EXR outputs are always 32-bit float).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(try_from = "u8", into = "u8")]
pub enum Bits {
    /// 8 bits: what most engines import.
    #[default]
    Eight,
    /// 16 bits: no banding under strong levels or gamma in later editing.
    Sixteen,
}

impl Bits {
    /// The number of bits, 8 or 16.
    pub fn count(self) -> u8 {
        match self {
            Bits::Eight => 8,
            Bits::Sixteen => 16,
        }
    }
}

impl TryFrom<u8> for Bits {
    type Error = String;
    fn try_from(v: u8) -> Result<Self, Self::Error> {
        match v {
            8 => Ok(Bits::Eight),
            16 => Ok(Bits::Sixteen),
            other => Err(format!("unsupported bit depth {other} (expected 8 or 16)")),
        }
    }
}

impl From<Bits> for u8 {
    fn from(b: Bits) -> u8 {
        b.count()
    }
}

impl From<Bits> for aomap_io::BitDepth {
    fn from(b: Bits) -> Self {
        match b {
            Bits::Eight => aomap_io::BitDepth::Eight,
            Bits::Sixteen => aomap_io::BitDepth::Sixteen,
        }
    }
}

/// PNG compression effort: `fast` is many times quicker for slightly larger files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Compression {
    #[default]
    Fast,
    Default,
    Best,
}

impl Compression {
    /// Every level, fastest first.
    pub const ALL: &'static [Compression] =
        &[Compression::Fast, Compression::Default, Compression::Best];

    /// The lowercase name used on the command line and in presets.
    pub fn name(self) -> &'static str {
        match self {
            Compression::Fast => "fast",
            Compression::Default => "default",
            Compression::Best => "best",
        }
    }
}

named_setting!(Compression, "compression");

impl From<Compression> for aomap_io::Compression {
    fn from(c: Compression) -> Self {
        match c {
            Compression::Fast => aomap_io::Compression::Fast,
            Compression::Default => aomap_io::Compression::Default,
            Compression::Best => aomap_io::Compression::Best,
        }
    }
}

/// Levels and invert applied to the AO after the method (see [`aomap::post`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PostSettings {
    /// AO value mapped to black (0); raising it deepens the occlusion.
    pub black: f64,
    /// AO value mapped to white (1); lowering it brightens open areas to full white.
    pub white: f64,
    /// Mid-tone gamma: above 1 brightens, below 1 darkens.
    pub gamma: f64,
    /// Output `1 − AO` (a cavity mask, white where occluded).
    pub invert: bool,
    /// Value written where the normal map has no data (pure black, zero or non-finite
    /// vectors, or outside `--mask`), in [0, 1], after the levels and invert.
    pub fill: f64,
}

impl Default for PostSettings {
    fn default() -> Self {
        Self {
            black: 0.0,
            white: 1.0,
            gamma: 1.0,
            invert: false,
            fill: 1.0,
        }
    }
}

impl PostSettings {
    /// The core library's post-processing with these settings.
    pub fn post_process(&self) -> PostProcess {
        PostProcess {
            black: self.black as f32,
            white: self.white as f32,
            gamma: self.gamma as f32,
            invert: self.invert,
        }
    }
}

/// The green-channel convention setting: a fixed [`Convention`] or `auto`, decided per map by
/// [`aomap::detect::detect_convention`] (falling back to OpenGL when the evidence is weak).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum ConventionSetting {
    /// Detected from each map's normals.
    #[default]
    #[serde(rename = "auto")]
    Auto,
    /// Green up (OpenGL, Blender, Unity).
    #[serde(rename = "opengl", alias = "gl")]
    OpenGl,
    /// Green down (DirectX, Unreal).
    #[serde(rename = "directx", alias = "dx")]
    DirectX,
}

impl ConventionSetting {
    /// The fixed convention, `None` for `auto`.
    pub fn fixed(self) -> Option<Convention> {
        match self {
            ConventionSetting::Auto => None,
            ConventionSetting::OpenGl => Some(Convention::OpenGl),
            ConventionSetting::DirectX => Some(Convention::DirectX),
        }
    }

    /// The lowercase name used on the command line and in presets.
    pub fn name(self) -> &'static str {
        match self {
            ConventionSetting::Auto => "auto",
            ConventionSetting::OpenGl => "opengl",
            ConventionSetting::DirectX => "directx",
        }
    }
}

impl From<Convention> for ConventionSetting {
    fn from(c: Convention) -> Self {
        match c {
            Convention::OpenGl => ConventionSetting::OpenGl,
            Convention::DirectX => ConventionSetting::DirectX,
        }
    }
}

impl fmt::Display for ConventionSetting {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ConventionSetting {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.eq_ignore_ascii_case("auto") {
            return Ok(ConventionSetting::Auto);
        }
        s.parse::<Convention>()
            .map(ConventionSetting::from)
            .map_err(|_| format!("unknown convention '{s}' (expected auto, opengl or directx)"))
    }
}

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

/// The wrap setting: a fixed [`Wrap`] or `auto`, decided per map by
/// [`aomap::detect::detect_tiling`] (falling back to `repeat` when the evidence is weak).
///
/// The default is `repeat`: `auto` is not reliable enough to be the default (see
/// `docs/detection.md`, which has its confusion tables).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum WrapSetting {
    /// Detected from each map's normals.
    #[serde(rename = "auto")]
    Auto,
    /// The texture tiles: samples beyond a border come from the opposite one.
    #[default]
    #[serde(rename = "repeat")]
    Repeat,
    /// Samples beyond a border repeat the edge texel.
    #[serde(rename = "clamp")]
    Clamp,
}

impl WrapSetting {
    /// Every value, as listed to users.
    pub const ALL: &'static [WrapSetting] =
        &[WrapSetting::Repeat, WrapSetting::Clamp, WrapSetting::Auto];

    /// The fixed wrap, `None` for `auto`.
    pub fn fixed(self) -> Option<Wrap> {
        match self {
            WrapSetting::Auto => None,
            WrapSetting::Repeat => Some(Wrap::Repeat),
            WrapSetting::Clamp => Some(Wrap::Clamp),
        }
    }

    /// The lowercase name used on the command line and in presets.
    pub fn name(self) -> &'static str {
        match self {
            WrapSetting::Auto => "auto",
            WrapSetting::Repeat => "repeat",
            WrapSetting::Clamp => "clamp",
        }
    }
}

impl From<Wrap> for WrapSetting {
    fn from(w: Wrap) -> Self {
        match w {
            Wrap::Repeat => WrapSetting::Repeat,
            Wrap::Clamp => WrapSetting::Clamp,
        }
    }
}

named_setting!(WrapSetting, "wrap");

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

/// Encoding of DDS outputs: `auto` is BC4 for 8-bit output and R16 for `bits = 16`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DdsFormatSetting {
    /// BC4 at 8 bits, R16 at 16 bits.
    #[default]
    Auto,
    /// Block-compressed one channel (BC4_UNORM), with mips.
    Bc4,
    /// Uncompressed 8-bit (R8_UNORM), with mips.
    R8,
    /// Uncompressed 16-bit (R16_UNORM), with mips.
    R16,
}

impl DdsFormatSetting {
    /// Every value, as listed to users.
    pub const ALL: &'static [DdsFormatSetting] = &[
        DdsFormatSetting::Auto,
        DdsFormatSetting::Bc4,
        DdsFormatSetting::R8,
        DdsFormatSetting::R16,
    ];

    /// The lowercase name used on the command line and in presets.
    pub fn name(self) -> &'static str {
        match self {
            DdsFormatSetting::Auto => "auto",
            DdsFormatSetting::Bc4 => "bc4",
            DdsFormatSetting::R8 => "r8",
            DdsFormatSetting::R16 => "r16",
        }
    }

    /// The explicit format, `None` for `auto`.
    pub fn format(self) -> Option<aomap_io::DdsFormat> {
        match self {
            DdsFormatSetting::Auto => None,
            DdsFormatSetting::Bc4 => Some(aomap_io::DdsFormat::Bc4),
            DdsFormatSetting::R8 => Some(aomap_io::DdsFormat::R8),
            DdsFormatSetting::R16 => Some(aomap_io::DdsFormat::R16),
        }
    }
}

named_setting!(DdsFormatSetting, "DDS format");

/// How outputs are encoded and named.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputSettings {
    /// Bits per channel of PNG/TIFF/TGA outputs.
    pub bits: Bits,
    /// PNG compression effort.
    pub compression: Compression,
    /// Appended to the input's name (after removing a normal-map suffix such as `_normal`) to
    /// name the output: `Bricks_normal.png` → `Bricks_ao.png`.
    pub suffix: String,
    /// Inputs with more texels than this are refused before they are decoded.
    pub max_pixels: u64,
    /// Encoding of `.dds` outputs.
    pub dds_format: DdsFormatSetting,
    /// The channel (r, g, b or a) the AO goes into when packed into another texture.
    #[serde(with = "by_name")]
    pub pack_channel: aomap_io::Channel,
}

impl Default for OutputSettings {
    fn default() -> Self {
        Self {
            bits: Bits::Eight,
            compression: Compression::Fast,
            suffix: "_ao".to_owned(),
            max_pixels: aomap_io::DEFAULT_MAX_PIXELS,
            dds_format: DdsFormatSetting::Auto,
            pack_channel: aomap_io::Channel::R,
        }
    }
}

/// Every setting of an AO run. The default is the recommended starting point.
///
/// Floats are kept as `f64` so presets print the values people typed (`0.1`, not
/// `0.10000000149011612`); they are converted to the core's `f32` the same way everywhere.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Settings {
    /// The AO method.
    pub method: Method,
    /// Sampling distance in texels (> 0): larger steps pick up broader shapes.
    pub step: f64,
    /// Scale of the slopes against the step: higher gives darker, more contrasted AO.
    pub strength: f64,
    /// Addressing beyond the borders: `repeat` for tiling textures, `clamp` for the others,
    /// `auto` to detect it per map ([`resolve_wrap`]).
    pub wrap: WrapSetting,
    /// Green-channel convention of the inputs: `auto` (detected per map), `opengl` (green up)
    /// or `directx` (green down).
    pub convention: ConventionSetting,
    /// Largest distance, in texels, at which an occluder counts (horizon, raytrace, combined).
    pub radius: f64,
    /// Number of slice directions over a half turn (horizon, combined).
    pub directions: u32,
    /// Rays per texel (raytrace).
    pub rays: u32,
    /// Multiplier of the heights integrated from the normals (1 = consistent with the normals).
    pub height_scale: f64,
    /// Lower bound of the normals' z when integrating heights (caps the slope of broken texels).
    pub min_nz: f64,
    /// Weight of the differential term in the combined method, 0..=1.
    pub mix: f64,
    /// Levels and invert applied to the result.
    pub post: PostSettings,
    /// Encoding and naming of outputs.
    pub output: OutputSettings,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            method: Method::Differential,
            step: 1.0,
            strength: 1.0,
            wrap: WrapSetting::Repeat,
            convention: ConventionSetting::Auto,
            radius: 32.0,
            directions: 16,
            rays: 256,
            height_scale: 1.0,
            min_nz: 0.05,
            mix: 0.5,
            post: PostSettings::default(),
            output: OutputSettings::default(),
        }
    }
}

impl Settings {
    /// Parses a TOML preset. Missing keys keep their defaults; unknown keys are errors (a typo
    /// must not silently fall back to a default). The result is validated.
    pub fn from_toml(text: &str) -> Result<Settings, PipelineError> {
        let settings: Settings = toml::from_str(text).map_err(|e| {
            let message = e.message().trim_end().to_owned();
            match e.span() {
                Some(span) => {
                    let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
                    PipelineError::Preset(format!("line {line}: {message}"))
                }
                None => PipelineError::Preset(message),
            }
        })?;
        settings.validate()?;
        Ok(settings)
    }

    /// Reads and parses the TOML preset at `path`; errors name the file.
    pub fn from_toml_file(path: &Path) -> Result<Settings, PipelineError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| PipelineError::Preset(format!("{}: cannot read: {e}", path.display())))?;
        Settings::from_toml(&text).map_err(|e| match e {
            PipelineError::Preset(m) => PipelineError::Preset(format!("{}: {m}", path.display())),
            PipelineError::InvalidSetting(m) => {
                PipelineError::InvalidSetting(format!("{}: {m}", path.display()))
            }
            other => other,
        })
    }

    /// The settings as a complete TOML preset (every key, with its value).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("settings always serialise to TOML")
    }

    /// Checks every value, whichever method is chosen (a preset or a command line must not hold
    /// a value that only fails once the method changes): `step > 0`, `strength ≥ 0`,
    /// `radius > 0` (`inf` allowed, except by raytrace), `directions` in 1..=4096, `rays ≥ 1`, `height_scale ≥ 0`,
    /// `min_nz` in (0, 1], `mix` in [0, 1], finite `black < white`, `gamma > 0`, `fill` in [0, 1],
    /// `max_pixels > 0`, and a suffix that is a plain file-name fragment. Messages show the
    /// values as given (`invalid mix = 1.5: must be between 0 and 1`).
    pub fn validate(&self) -> Result<(), PipelineError> {
        fn check(ok: bool, name: &str, value: f64, reason: &str) -> Result<(), PipelineError> {
            if ok {
                Ok(())
            } else {
                Err(PipelineError::InvalidSetting(format!(
                    "invalid {name} = {value}: {reason}"
                )))
            }
        }
        let finite = |name: &str, v: f64| check(v.is_finite(), name, v, "must be a finite number");
        finite("step", self.step)?;
        check(
            self.step > 0.0,
            "step",
            self.step,
            "must be greater than zero",
        )?;
        finite("strength", self.strength)?;
        check(
            self.strength >= 0.0,
            "strength",
            self.strength,
            "must be zero or more",
        )?;
        check(
            self.radius > 0.0,
            "radius",
            self.radius,
            "must be greater than zero (inf for no limit)",
        )?;
        check(
            (1..=4096).contains(&self.directions),
            "directions",
            self.directions.into(),
            "must be between 1 and 4096",
        )?;
        check(
            self.rays >= 1,
            "rays",
            self.rays.into(),
            "must be at least 1",
        )?;
        finite("height_scale", self.height_scale)?;
        check(
            self.height_scale >= 0.0,
            "height_scale",
            self.height_scale,
            "must be zero or more",
        )?;
        check(
            self.min_nz > 0.0 && self.min_nz <= 1.0,
            "min_nz",
            self.min_nz,
            "must be in (0, 1]",
        )?;
        check(
            (0.0..=1.0).contains(&self.mix),
            "mix",
            self.mix,
            "must be between 0 and 1",
        )?;
        let post = &self.post;
        finite("black point", post.black)?;
        finite("white point", post.white)?;
        check(
            post.white > post.black,
            "white point",
            post.white,
            "must be greater than the black point",
        )?;
        finite("gamma", post.gamma)?;
        check(
            post.gamma > 0.0,
            "gamma",
            post.gamma,
            "must be greater than zero",
        )?;
        check(
            (0.0..=1.0).contains(&post.fill),
            "fill",
            post.fill,
            "must be between 0 and 1",
        )?;
        // Rays are marched step by step: an unlimited radius is the one value that depends on
        // the method.
        check(
            self.method != Method::Raytrace || self.radius.is_finite(),
            "radius",
            self.radius,
            "the raytrace method needs a finite radius",
        )?;
        // The core's own checks, on the values converted to f32, as a backstop.
        let invalid = |e: aomap::Error| PipelineError::InvalidSetting(e.to_string());
        self.combined_params().validate().map_err(invalid)?;
        if self.method == Method::Raytrace {
            self.raytrace_params().validate().map_err(invalid)?;
        }
        self.post.post_process().validate().map_err(invalid)?;
        if self.output.max_pixels == 0 {
            return Err(PipelineError::InvalidSetting(
                "invalid max_pixels = 0: must be greater than zero".to_owned(),
            ));
        }
        let suffix = &self.output.suffix;
        if suffix.contains(['/', '\\', '\0']) {
            return Err(PipelineError::InvalidSetting(format!(
                "invalid suffix '{suffix}': must not contain path separators"
            )));
        }
        Ok(())
    }

    /// The settings with the wrap fixed to `wrap` (what [`compute`] runs with once `auto` is
    /// resolved for a map).
    pub fn with_wrap(&self, wrap: Wrap) -> Settings {
        Settings {
            wrap: wrap.into(),
            ..self.clone()
        }
    }

    /// The fixed wrap; `auto`, which is decided per map ([`resolve_wrap`]), reads as its
    /// fallback `repeat` here.
    pub fn fixed_wrap(&self) -> Wrap {
        self.wrap.fixed().unwrap_or(Wrap::Repeat)
    }

    /// Parameters of the differential method (with [`Settings::fixed_wrap`]).
    pub fn differential_params(&self) -> DifferentialParams {
        DifferentialParams {
            step: self.step as f32,
            strength: self.strength as f32,
            wrap: self.fixed_wrap(),
        }
    }

    /// Parameters of the height integration (horizon, raytrace, combined, `aomap height`), with
    /// [`Settings::fixed_wrap`].
    pub fn height_params(&self) -> HeightParams {
        HeightParams {
            min_nz: self.min_nz as f32,
            height_scale: self.height_scale as f32,
            wrap: self.fixed_wrap(),
        }
    }

    /// Parameters of the horizon method.
    pub fn horizon_params(&self) -> HorizonParams {
        HorizonParams {
            directions: self.directions,
            radius: self.radius as f32,
            wrap: self.fixed_wrap(),
        }
    }

    /// Parameters of the ray-traced reference.
    pub fn raytrace_params(&self) -> RaytraceParams {
        RaytraceParams {
            rays: self.rays,
            radius: self.radius as f32,
            wrap: self.fixed_wrap(),
            ..RaytraceParams::default()
        }
    }

    /// Parameters of the combined method.
    pub fn combined_params(&self) -> CombinedParams {
        CombinedParams {
            differential: self.differential_params(),
            height: self.height_params(),
            horizon: self.horizon_params(),
            mix: self.mix as f32,
        }
    }

    /// True when the results depend on the green-channel convention: the height-based methods
    /// and the height and bent-normal outputs do; the differential AO alone does not (flipping
    /// y flips both slope differences it squares).
    pub fn convention_matters(&self, extras: Extras) -> bool {
        self.uses_height() || extras.height || extras.bent_normals
    }

    /// True when the method works from a height field integrated from the normals.
    pub fn uses_height(&self) -> bool {
        self.method != Method::Differential
    }

    /// How inputs are decoded (`auto` reads as OpenGL; [`resolve_convention`] then decides).
    pub fn read_options(&self) -> ReadOptions {
        ReadOptions {
            convention: self.convention.fixed().unwrap_or_default(),
            max_pixels: self.output.max_pixels,
        }
    }

    /// How outputs are encoded; `overwrite` allows replacing an existing file.
    pub fn write_options(&self, overwrite: bool) -> WriteOptions {
        WriteOptions {
            bits: self.output.bits.into(),
            compression: self.output.compression.into(),
            overwrite,
            dds: self.output.dds_format.format(),
        }
    }
}

/// Extra maps a run can produce from the same pass as the AO.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Extras {
    /// Keep the height field integrated from the normals (in texels).
    pub height: bool,
    /// Compute the bent normals (horizon and combined methods only).
    pub bent_normals: bool,
}

/// The results of one run.
#[derive(Debug, Clone)]
pub struct Outputs {
    /// The post-processed AO map.
    pub ao: ScalarMap,
    /// The integrated height field, when asked for.
    pub height: Option<ScalarMap>,
    /// The bent normals (OpenGL frame), when asked for.
    pub bent_normals: Option<NormalMap>,
    /// The wrap decision, when `wrap = "auto"`.
    pub wrap: Option<WrapDecision>,
    /// Texels without data (see [`compute_covered`]), given the fill value.
    pub no_data: usize,
}

/// Computes the AO map of `normals`: the chosen method, then the post-processing.
/// The settings are validated first; `wrap = "auto"` is resolved on `normals`.
pub fn compute_ao(
    settings: &Settings,
    normals: &PackedNormals,
) -> Result<ScalarMap, PipelineError> {
    Ok(compute(settings, normals, Extras::default())?.ao)
}

/// Computes the AO map and the requested extra maps; `wrap = "auto"` is resolved on `normals`
/// first ([`resolve_wrap`]) and its decision returned. Texels without data are handled as
/// [`compute_covered`] says.
pub fn compute<N: NormalSource>(
    settings: &Settings,
    normals: &N,
    extras: Extras,
) -> Result<Outputs, PipelineError> {
    compute_covered(settings, normals, None, extras)
}

/// [`compute`] with an optional validity `mask` (white = valid, the normal map's size).
///
/// Texels without data ([`aomap::coverage`]: pure black, zero-length or non-finite vectors,
/// and those the mask marks) are computed as flat normals, so the valid region's AO is what it
/// would be with flat texels there, and get the settings' `post.fill` value in the AO after the
/// post-processing. A map with no such texel runs unchanged.
pub fn compute_covered<N: NormalSource>(
    settings: &Settings,
    normals: &N,
    mask: Option<&ScalarMap>,
    extras: Extras,
) -> Result<Outputs, PipelineError> {
    settings.validate()?;
    let mut coverage = Coverage::of_normals(normals);
    if let Some(mask) = mask {
        mask_fits(mask, normals.width(), normals.height())
            .map_err(PipelineError::InvalidSetting)?;
        coverage = coverage
            .intersect(&Coverage::from_mask(mask))
            .map_err(PipelineError::Compute)?;
    }
    if coverage.is_complete() {
        return compute_complete(settings, normals, extras);
    }
    let mut planes = normals.planes().into_owned();
    coverage
        .flatten(&mut planes)
        .map_err(PipelineError::Compute)?;
    let mut out = compute_complete(settings, &planes, extras)?;
    coverage
        .fill(&mut out.ao, settings.post.fill as f32)
        .map_err(PipelineError::Compute)?;
    out.no_data = coverage.missing();
    Ok(out)
}

/// Checks that a validity mask has the normal map's size; the error is the sentence to report.
fn mask_fits(mask: &ScalarMap, width: usize, height: usize) -> Result<(), String> {
    if (mask.width(), mask.height()) == (width, height) {
        return Ok(());
    }
    Err(format!(
        "the mask is {}x{} but the normal map is {width}x{height}: they must have the same size",
        mask.width(),
        mask.height()
    ))
}

/// A normal map the pipeline takes: packed texels as read from a file, or decoded planes.
pub trait NormalSource: aomap::NormalRows {
    /// The normals as planes: a copy for packed data, a borrow for planes.
    fn planes(&self) -> std::borrow::Cow<'_, NormalMap>;
}

impl NormalSource for PackedNormals {
    fn planes(&self) -> std::borrow::Cow<'_, NormalMap> {
        std::borrow::Cow::Owned(self.to_normal_map())
    }
}

impl NormalSource for NormalMap {
    fn planes(&self) -> std::borrow::Cow<'_, NormalMap> {
        std::borrow::Cow::Borrowed(self)
    }
}

/// The method and post-processing on a map whose every texel holds data.
fn compute_complete<N: NormalSource>(
    settings: &Settings,
    normals: &N,
    extras: Extras,
) -> Result<Outputs, PipelineError> {
    let (wrap, wrap_decision) = resolve_wrap(settings.wrap, normals);
    let settings = &settings.with_wrap(wrap);
    let err = PipelineError::Compute;
    if extras.bent_normals && !matches!(settings.method, Method::Horizon | Method::Combined) {
        return Err(PipelineError::InvalidSetting(format!(
            "bent normals come from the horizon sweep: use --method horizon or combined, not {}",
            settings.method
        )));
    }
    let mut height_out = None;
    let mut bent_out = None;
    let mut ao = if settings.method == Method::Differential && !extras.height {
        differential_ao(normals, &settings.differential_params()).map_err(err)?
    } else {
        let planes = normals.planes();
        let planes: &NormalMap = planes.as_ref();
        // The plain integration: what horizon and raytrace sweep and `--height-out` writes
        // (the combined method integrates its own smoothed, deepened height).
        let height =
            if matches!(settings.method, Method::Horizon | Method::Raytrace) || extras.height {
                Some(integrate_normals(planes, &settings.height_params()).map_err(err)?)
            } else {
                None
            };
        let plain = || height.as_ref().expect("integrated for this method");
        let horizon = |height: &ScalarMap,
                       want_bent: bool|
         -> Result<(ScalarMap, Option<NormalMap>), PipelineError> {
            if want_bent {
                let (ao, bent) =
                    horizon_ao_with_bent_normals(height, planes, &settings.horizon_params())
                        .map_err(err)?;
                Ok((ao, Some(bent)))
            } else {
                Ok((
                    horizon_ao(height, planes, &settings.horizon_params()).map_err(err)?,
                    None,
                ))
            }
        };
        let ao = match settings.method {
            Method::Differential => {
                differential_ao(planes, &settings.differential_params()).map_err(err)?
            }
            Method::Horizon => {
                let (ao, bent) = horizon(plain(), extras.bent_normals)?;
                bent_out = bent;
                ao
            }
            Method::Raytrace => {
                raytrace_ao(plain(), planes, &settings.raytrace_params()).map_err(err)?
            }
            Method::Combined => {
                // The horizon and cavity terms see the deepened height of the smoothed
                // normals (see `aomap::combined`); `--height-out` still gets the plain
                // integration.
                let params = settings.combined_params();
                let smooth_height = combined_height(planes, &params).map_err(err)?;
                let (hor, bent) = horizon(&smooth_height, extras.bent_normals)?;
                bent_out = bent;
                combined_from_parts(planes, &smooth_height, &hor, &params).map_err(err)?
            }
        };
        if extras.height {
            height_out = height;
        }
        ao
    };
    settings.post.post_process().apply(&mut ao).map_err(err)?;
    Ok(Outputs {
        ao,
        height: height_out,
        bent_normals: bent_out,
        wrap: wrap_decision,
        no_data: 0,
    })
}

/// Integrates the height field of `normals` with the settings' wrap (`auto` resolved on
/// `normals`), `min_nz` and `height_scale` (texel units, mean zero).
pub fn compute_height(
    settings: &Settings,
    normals: &PackedNormals,
) -> Result<ScalarMap, PipelineError> {
    Ok(compute_height_report(settings, normals)?.0)
}

/// [`compute_height`] with the wrap decision, when `wrap = "auto"`.
pub fn compute_height_report(
    settings: &Settings,
    normals: &PackedNormals,
) -> Result<(ScalarMap, Option<WrapDecision>), PipelineError> {
    let invalid = |e: aomap::Error| PipelineError::InvalidSetting(e.to_string());
    settings.height_params().validate().map_err(invalid)?;
    let (wrap, decision) = resolve_wrap(settings.wrap, normals);
    // Texels without data integrate as flat, as in every AO method (see [`compute_covered`]).
    let mut planes = normals.to_normal_map();
    Coverage::of_normals(normals)
        .flatten(&mut planes)
        .map_err(PipelineError::Compute)?;
    let height = integrate_normals(&planes, &settings.with_wrap(wrap).height_params())
        .map_err(PipelineError::Compute)?;
    Ok((height, decision))
}

/// Encodes an AO map in `format` with the settings' bit depth and compression.
pub fn encode_ao(
    settings: &Settings,
    ao: &ScalarMap,
    format: OutputFormat,
) -> Result<Vec<u8>, PipelineError> {
    Ok(aomap_io::encode_scalar_map(
        ao,
        format,
        &settings.write_options(false),
    )?)
}

/// Writes an AO map to `path` (format from the extension) atomically, with the settings' bit
/// depth and compression. An existing file is replaced only when `overwrite` is set.
pub fn write_ao(
    settings: &Settings,
    ao: &ScalarMap,
    path: &Path,
    overwrite: bool,
) -> Result<(), PipelineError> {
    Ok(aomap_io::write_scalar_map(
        ao,
        path,
        &settings.write_options(overwrite),
    )?)
}

/// Where a run writes its results.
#[derive(Debug, Clone, Default)]
pub struct OutputPaths {
    /// The AO map (format from the extension).
    pub ao: std::path::PathBuf,
    /// The integrated height field: EXR in texels, other formats normalised to [0, 1] at 16 bits.
    pub height: Option<std::path::PathBuf>,
    /// The bent normals, encoded in the settings' convention.
    pub bent_normals: Option<std::path::PathBuf>,
    /// Pack the AO into `output.pack_channel` of this texture (created when missing) instead of
    /// writing `ao`; see [`aomap_io::pack_into`].
    pub pack_into: Option<std::path::PathBuf>,
    /// A validity mask read with the input (white = valid, same size): texels outside it are
    /// treated as having no data ([`compute_covered`]).
    pub mask: Option<std::path::PathBuf>,
}

/// Reads the normal map at `input`, computes its AO and writes it to `output`.
pub fn process_file(
    settings: &Settings,
    input: &Path,
    output: &Path,
    overwrite: bool,
) -> Result<(), PipelineError> {
    let paths = OutputPaths {
        ao: output.to_path_buf(),
        ..Default::default()
    };
    process_file_with_extras(settings, input, &paths, overwrite)
}

/// What one file's run did: the decisions made automatically, the size and the time spent.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct RunReport {
    /// Width of the input in texels (0 when it could not be read).
    pub width: usize,
    /// Height of the input in texels.
    pub height: usize,
    /// The convention decision, when `convention = "auto"`.
    pub convention: Option<ConventionDecision>,
    /// The wrap decision, when `wrap = "auto"`.
    pub wrap: Option<WrapDecision>,
    /// Texels without data, given `post.fill` instead of an AO ([`compute_covered`]).
    pub no_data: usize,
    /// Milliseconds spent reading and decoding the input.
    pub read_ms: f64,
    /// Milliseconds spent computing (detection, method, post-processing).
    pub compute_ms: f64,
    /// Milliseconds spent encoding and writing the outputs.
    pub write_ms: f64,
}

/// Reads the normal map at `input`, computes its AO (and the extra maps `paths` asks for) and
/// writes them.
pub fn process_file_with_extras(
    settings: &Settings,
    input: &Path,
    paths: &OutputPaths,
    overwrite: bool,
) -> Result<(), PipelineError> {
    let mut report = RunReport::default();
    process_file_report(settings, input, paths, overwrite, &mut report)
}

/// [`process_file_with_extras`], filling `report` as it goes (so a failure still reports the
/// stages that ran).
///
/// Every output is checked before the input is read (formats, folders, existing files) and the
/// packing target's header against the input's size before any computation; the outputs are
/// then encoded in memory and written all or none ([`files::write_all_or_none`]).
pub fn process_file_report(
    settings: &Settings,
    input: &Path,
    paths: &OutputPaths,
    overwrite: bool,
    report: &mut RunReport,
) -> Result<(), PipelineError> {
    process_file_checked(settings, input, paths, overwrite, false, report)
}

/// [`process_file_report`]; with `check_content`, an input that does not look like a normal
/// map (a single-channel image, or texels failing [`evidence::NormalMapEvidence::is_normal_map`])
/// is refused with [`PipelineError::NotANormalMap`] before any computation. For files a directory
/// scan found, whose name said nothing.
pub fn process_file_checked(
    settings: &Settings,
    input: &Path,
    paths: &OutputPaths,
    overwrite: bool,
    check_content: bool,
    report: &mut RunReport,
) -> Result<(), PipelineError> {
    let ms = |t: std::time::Instant| t.elapsed().as_secs_f64() * 1e3;
    settings.validate()?;
    check_output_formats(settings, paths)?;
    check_output_files(paths, overwrite)?;
    let t = std::time::Instant::now();
    let normals = read_input(settings, input, check_content)?;
    report.read_ms = ms(t);
    report.width = normals.width();
    report.height = normals.height();
    check_output_sizes(settings, paths, normals.width(), normals.height())?;
    let mask = match &paths.mask {
        Some(path) => {
            let mask = aomap_io::read_mask(path, &settings.read_options())?;
            mask_fits(&mask, normals.width(), normals.height())
                .map_err(|m| PipelineError::InvalidSetting(format!("{}: {m}", path.display())))?;
            Some(mask)
        }
        None => None,
    };
    let t = std::time::Instant::now();
    let extras = Extras {
        height: paths.height.is_some(),
        bent_normals: paths.bent_normals.is_some(),
    };
    // The differential AO is the same in either convention: detect only when it matters.
    let normals = if settings.convention_matters(extras) {
        let (normals, decision) = resolve_convention(settings.convention, normals);
        report.convention = decision;
        normals
    } else {
        normals
    };
    let convention = normals.convention();
    let out = compute_covered(settings, &normals, mask.as_ref(), extras)?;
    report.wrap = out.wrap;
    report.no_data = out.no_data;
    drop(normals);
    report.compute_ms = ms(t);
    let t = std::time::Instant::now();
    let mut pending = Vec::with_capacity(3);
    match &paths.pack_into {
        Some(target) => {
            let (bytes, created) = aomap_io::encode_pack(
                &out.ao,
                target,
                settings.output.pack_channel,
                settings.output.bits.into(),
            )?;
            pending.push(files::PendingFile {
                path: target.clone(),
                bytes,
                replace: !created,
            });
        }
        None => pending.push(files::PendingFile {
            path: paths.ao.clone(),
            bytes: encode_ao_for(settings, &out.ao, &paths.ao)?,
            replace: overwrite,
        }),
    }
    if let (Some(path), Some(height)) = (&paths.height, &out.height) {
        pending.push(files::PendingFile {
            path: path.clone(),
            bytes: encode_height(settings, height, path)?,
            replace: overwrite,
        });
    }
    if let (Some(path), Some(bent)) = (&paths.bent_normals, &out.bent_normals) {
        let format = OutputFormat::from_path(path)?;
        let bytes = aomap_io::encode_normal_map(
            bent,
            convention,
            format,
            &settings.write_options(overwrite),
        )
        .map_err(|e| e.with_path(path))?;
        pending.push(files::PendingFile {
            path: path.clone(),
            bytes,
            replace: overwrite,
        });
    }
    files::write_all_or_none(&pending)?;
    report.write_ms = ms(t);
    Ok(())
}

/// Reads the normal map at `input`; with `check_content`, refuses what does not look like one.
fn read_input(
    settings: &Settings,
    input: &Path,
    check_content: bool,
) -> Result<PackedNormals, PipelineError> {
    let not_normal = |reason: String| PipelineError::NotANormalMap {
        path: input.to_path_buf(),
        reason,
    };
    match aomap_io::read_packed_normals(input, &settings.read_options()) {
        Err(e) if check_content && matches!(e.kind(), aomap_io::IoErrorKind::SingleChannel) => Err(
            not_normal("single-channel image (a height or grey map)".to_owned()),
        ),
        Err(e) => Err(e.into()),
        Ok(normals) => {
            if check_content {
                let e = evidence::normal_map_evidence(&normals);
                if !e.is_normal_map() {
                    return Err(not_normal(e.describe()));
                }
            }
            Ok(normals)
        }
    }
}

/// `aomap height` for one file: reads the normal map at `input` (refusing what does not look
/// like one with `check_content`), integrates its height field with the settings' convention
/// (`auto` detected), wrap, `min_nz` and `height_scale`, and writes it to `output`
/// ([`encode_height`]). The output is checked before the input is read.
pub fn process_height_report(
    settings: &Settings,
    input: &Path,
    output: &Path,
    overwrite: bool,
    check_content: bool,
    report: &mut RunReport,
) -> Result<(), PipelineError> {
    let ms = |t: std::time::Instant| t.elapsed().as_secs_f64() * 1e3;
    settings.validate()?;
    check_output_format(settings, OutputKind::Height, output)?;
    aomap_io::check_destination(output, overwrite)?;
    let t = std::time::Instant::now();
    let normals = read_input(settings, input, check_content)?;
    report.read_ms = ms(t);
    report.width = normals.width();
    report.height = normals.height();
    let paths = OutputPaths {
        ao: output.to_path_buf(),
        ..Default::default()
    };
    check_output_sizes(settings, &paths, normals.width(), normals.height())?;
    let t = std::time::Instant::now();
    let (normals, decision) = resolve_convention(settings.convention, normals);
    report.convention = decision;
    let (height, wrap) = compute_height_report(settings, &normals)?;
    report.wrap = wrap;
    drop(normals);
    report.compute_ms = ms(t);
    let t = std::time::Instant::now();
    files::write_all_or_none(&[files::PendingFile {
        path: output.to_path_buf(),
        bytes: encode_height(settings, &height, output)?,
        replace: overwrite,
    }])?;
    report.write_ms = ms(t);
    Ok(())
}

/// The kind of file an output path receives, for [`check_output_format`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    /// The AO map.
    Ao,
    /// The integrated height field.
    Height,
    /// The bent normals.
    BentNormals,
}

/// The format of an output path, refusing what its encoder would refuse with these settings:
/// an unknown extension, 16-bit TGA for the AO and the bent normals, DDS bent normals. Only the
/// path and the settings are looked at.
pub fn check_output_format(
    settings: &Settings,
    kind: OutputKind,
    path: &Path,
) -> Result<OutputFormat, PipelineError> {
    let format = OutputFormat::from_path(path)?;
    let refuse = |detail: &str| {
        Err(PipelineError::Io(aomap_io::IoError::new(
            path,
            aomap_io::IoErrorKind::UnsupportedOutput(detail.to_owned()),
        )))
    };
    let sixteen = settings.output.bits == Bits::Sixteen;
    match (kind, format) {
        (OutputKind::Ao, OutputFormat::Tga) if sixteen => {
            refuse("TGA has no 16-bit greyscale; use PNG or TIFF for 16-bit output")
        }
        (OutputKind::BentNormals, OutputFormat::Dds) => {
            refuse("normal maps are not written as DDS; use PNG, TIFF, TGA or EXR")
        }
        (OutputKind::BentNormals, OutputFormat::Tga) if sixteen => {
            refuse("TGA is written 8-bit only; use PNG or TIFF for 16-bit output")
        }
        _ => Ok(format),
    }
}

/// Checks everything about `paths` that the arguments alone tell: every output's format
/// ([`check_output_format`]), the extension of a packing target that does not exist yet, and
/// that bent normals come from a method that computes them.
pub fn check_output_formats(settings: &Settings, paths: &OutputPaths) -> Result<(), PipelineError> {
    match &paths.pack_into {
        Some(target) => {
            if std::fs::symlink_metadata(target).is_err() {
                let format = OutputFormat::from_path(target)?;
                if format == OutputFormat::Exr {
                    return Err(PipelineError::Io(aomap_io::IoError::new(
                        target,
                        aomap_io::IoErrorKind::UnsupportedOutput(
                            "packing creates PNG, TGA, TIFF or DDS files, not OpenEXR".to_owned(),
                        ),
                    )));
                }
            }
        }
        None => {
            check_output_format(settings, OutputKind::Ao, &paths.ao)?;
        }
    }
    if let Some(path) = &paths.height {
        check_output_format(settings, OutputKind::Height, path)?;
    }
    if let Some(path) = &paths.bent_normals {
        if !matches!(settings.method, Method::Horizon | Method::Combined) {
            return Err(PipelineError::InvalidSetting(format!(
                "bent normals come from the horizon sweep: use --method horizon or combined, \
                 not {}",
                settings.method
            )));
        }
        check_output_format(settings, OutputKind::BentNormals, path)?;
    }
    Ok(())
}

/// Checks that every output of `paths` can be written: its folder exists and, without
/// `overwrite`, it does not exist yet (a packing target is modified in place by design).
pub fn check_output_files(paths: &OutputPaths, overwrite: bool) -> Result<(), PipelineError> {
    if paths.pack_into.is_none() {
        aomap_io::check_destination(&paths.ao, overwrite)?;
    }
    for path in [&paths.height, &paths.bent_normals].into_iter().flatten() {
        aomap_io::check_destination(path, overwrite)?;
    }
    if let Some(target) = &paths.pack_into {
        let exists = std::fs::symlink_metadata(target).is_ok();
        aomap_io::check_destination(target, exists)?;
    }
    Ok(())
}

/// Checks the outputs against the input's size, before any computation: the packing target's
/// header (format, size, channel) and the formats' size limits.
pub fn check_output_sizes(
    settings: &Settings,
    paths: &OutputPaths,
    width: usize,
    height: usize,
) -> Result<(), PipelineError> {
    if let Some(target) = &paths.pack_into {
        aomap_io::check_pack_target(target, settings.output.pack_channel, width, height)?;
    }
    let ao = paths.pack_into.is_none().then_some(&paths.ao);
    for path in [ao, paths.height.as_ref(), paths.bent_normals.as_ref()]
        .into_iter()
        .flatten()
    {
        if OutputFormat::from_path(path)? == OutputFormat::Tga && width.max(height) > 65535 {
            return Err(PipelineError::Io(aomap_io::IoError::new(
                path,
                aomap_io::IoErrorKind::UnsupportedOutput(format!(
                    "{width}x{height} is too large for TGA (at most 65535 texels a side)"
                )),
            )));
        }
    }
    Ok(())
}

/// Encodes an AO map for `path` (format from the extension); errors name `path`.
fn encode_ao_for(
    settings: &Settings,
    ao: &ScalarMap,
    path: &Path,
) -> Result<Vec<u8>, PipelineError> {
    let format = OutputFormat::from_path(path)?;
    aomap_io::encode_scalar_map(ao, format, &settings.write_options(false))
        .map_err(|e| PipelineError::Io(e.with_path(path)))
}

/// Encodes a height field for `path`: raw texels to EXR, `(h − min)/(max − min)` at 16 bits to
/// the integer formats (8 bits for TGA, which has no 16-bit grey). Errors name `path`.
pub fn encode_height(
    settings: &Settings,
    height: &ScalarMap,
    path: &Path,
) -> Result<Vec<u8>, PipelineError> {
    let format = OutputFormat::from_path(path)?;
    let mut opts = settings.write_options(false);
    let bytes = if format == OutputFormat::Exr {
        aomap_io::encode_scalar_map(height, format, &opts)
    } else {
        opts.bits = if format == OutputFormat::Tga {
            aomap_io::BitDepth::Eight
        } else {
            aomap_io::BitDepth::Sixteen
        };
        aomap_io::encode_scalar_map(&height.normalized(), format, &opts)
    };
    bytes.map_err(|e| PipelineError::Io(e.with_path(path)))
}

/// Writes a height field (see [`encode_height`]) atomically; an existing file is replaced only
/// when `overwrite` is set.
pub fn write_height(
    settings: &Settings,
    height: &ScalarMap,
    path: &Path,
    overwrite: bool,
) -> Result<(), PipelineError> {
    aomap_io::check_destination(path, overwrite)?;
    let bytes = encode_height(settings, height, path)?;
    Ok(files::write_all_or_none(&[files::PendingFile {
        path: path.to_path_buf(),
        bytes,
        replace: overwrite,
    }])?)
}

/// Serde through the types' `name()`/`FromStr`: `"r"`, `"g"`...
mod by_name {
    use serde::{de::Error, Deserialize, Deserializer, Serializer};
    use std::fmt::Display;
    use std::str::FromStr;

    pub fn serialize<T: Display, S: Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(v)
    }

    pub fn deserialize<'de, T, D>(d: D) -> Result<T, D::Error>
    where
        T: FromStr<Err = String>,
        D: Deserializer<'de>,
    {
        let s = String::deserialize(d)?;
        s.parse().map_err(D::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aomap::PackedData;

    #[test]
    fn setting_names_parse_in_any_case_and_errors_list_them() {
        assert_eq!("Horizon".parse::<Method>(), Ok(Method::Horizon));
        assert_eq!("BC4".parse::<DdsFormatSetting>(), Ok(DdsFormatSetting::Bc4));
        for w in WrapSetting::ALL {
            assert_eq!(w.to_string().parse::<WrapSetting>(), Ok(*w));
        }
        assert_eq!(
            "voodoo".parse::<Method>().unwrap_err(),
            "unknown method 'voodoo' (expected differential, horizon, raytrace or combined)"
        );
        assert_eq!(
            "zip".parse::<Compression>().unwrap_err(),
            "unknown compression 'zip' (expected fast, default or best)"
        );
    }

    #[test]
    fn defaults_match_the_documented_values() {
        let s = Settings::default();
        assert_eq!(s.method, Method::Differential);
        assert_eq!((s.step, s.strength), (1.0, 1.0));
        assert_eq!(s.wrap, WrapSetting::Repeat);
        assert_eq!(s.convention, ConventionSetting::Auto);
        assert_eq!(s.post, PostSettings::default());
        assert_eq!(s.output.bits, Bits::Eight);
        assert_eq!(s.output.compression, Compression::Fast);
        assert_eq!(s.output.suffix, "_ao");
        assert_eq!(s.output.max_pixels, 1 << 30);
        s.validate().unwrap();
    }

    #[test]
    fn empty_preset_is_the_default() {
        assert_eq!(Settings::from_toml("").unwrap(), Settings::default());
    }

    #[test]
    fn toml_round_trips() {
        let s = Settings {
            step: 2.5,
            strength: 0.1,
            wrap: WrapSetting::Clamp,
            convention: ConventionSetting::DirectX,
            post: PostSettings {
                black: 0.1,
                white: 0.9,
                gamma: 2.2,
                invert: true,
                fill: 0.5,
            },
            output: OutputSettings {
                bits: Bits::Sixteen,
                compression: Compression::Best,
                suffix: "_occlusion".into(),
                max_pixels: 12345,
                dds_format: DdsFormatSetting::R8,
                pack_channel: aomap_io::Channel::G,
            },
            ..Settings::default()
        };
        let text = s.to_toml();
        assert!(text.contains("strength = 0.1\n"), "{text}");
        assert!(text.contains("bits = 16\n"), "{text}");
        assert!(text.contains("wrap = \"clamp\"\n"), "{text}");
        assert_eq!(Settings::from_toml(&text).unwrap(), s);
        assert_eq!(
            Settings::from_toml(&Settings::default().to_toml()).unwrap(),
            Settings::default()
        );
    }

    #[test]
    fn every_convention_round_trips() {
        for c in [
            ConventionSetting::Auto,
            ConventionSetting::OpenGl,
            ConventionSetting::DirectX,
        ] {
            let s = Settings {
                convention: c,
                ..Settings::default()
            };
            let text = s.to_toml();
            assert!(text.contains(&format!("convention = \"{c}\"\n")), "{text}");
            assert_eq!(Settings::from_toml(&text).unwrap(), s);
        }
        assert_eq!(
            Settings::from_toml("convention = \"gl\"")
                .unwrap()
                .convention,
            ConventionSetting::OpenGl
        );
    }

    #[test]
    fn every_wrap_round_trips() {
        for w in WrapSetting::ALL.iter().copied() {
            let s = Settings {
                wrap: w,
                ..Settings::default()
            };
            let text = s.to_toml();
            assert!(text.contains(&format!("wrap = \"{w}\"\n")), "{text}");
            assert_eq!(Settings::from_toml(&text).unwrap(), s);
            assert_eq!(w.name().to_uppercase().parse::<WrapSetting>(), Ok(w));
        }
        assert_eq!(
            Settings::from_toml("wrap = \"auto\"").unwrap().wrap,
            WrapSetting::Auto
        );
        assert!("mirror".parse::<WrapSetting>().is_err());
    }

    /// A tileable synthetic map (`crop = None`) or a window cut out of it, 8-bit.
    fn synthetic(crop: Option<(usize, usize)>) -> PackedNormals {
        use aomap::synth::{generate, normals_from_height, Kind};
        let map = normals_from_height(&generate(Kind::Rock, 160, 128, 4), Wrap::Repeat);
        let (w, h) = crop.unwrap_or((160, 128));
        let map = match crop {
            Some(_) => NormalMap::from_fn(w, h, |x, y| map.get(x + 13, y + 7)).unwrap(),
            None => map,
        };
        PackedNormals::new(
            w,
            h,
            3,
            PackedData::U8(map.to_rgb8(Convention::OpenGl)),
            Convention::OpenGl,
        )
        .unwrap()
    }

    #[test]
    fn auto_wrap_repeats_tiles_and_clamps_crops() {
        let (w, d) = resolve_wrap(WrapSetting::Auto, &synthetic(None));
        let d = d.unwrap();
        assert_eq!(
            (w, d.wrap, d.fallback),
            (Wrap::Repeat, "repeat", false),
            "{d:?}"
        );
        assert!(d.horizontal.tiles && d.vertical.tiles);
        let (w, d) = resolve_wrap(WrapSetting::Auto, &synthetic(Some((110, 100))));
        let d = d.unwrap();
        assert_eq!(
            (w, d.wrap, d.detected),
            (Wrap::Clamp, "clamp", "clamp"),
            "{d:?}"
        );
        assert_eq!(
            resolve_wrap(WrapSetting::Clamp, &synthetic(None)),
            (Wrap::Clamp, None)
        );
        // A flat map has no evidence: repeat, flagged as the fallback.
        let flat = NormalMap::flat(32, 32).unwrap();
        let (w, d) = resolve_wrap(WrapSetting::Auto, &flat);
        assert_eq!((w, d.unwrap().fallback), (Wrap::Repeat, true));
    }

    #[test]
    fn compute_runs_with_the_resolved_wrap() {
        let crop = synthetic(Some((110, 100)));
        for method in Method::ALL.iter().copied() {
            let auto = Settings {
                method,
                wrap: WrapSetting::Auto,
                rays: 16,
                directions: 4,
                radius: 8.0,
                ..Settings::default()
            };
            let out = compute(&auto, &crop, Extras::default()).unwrap();
            assert_eq!(out.wrap.unwrap().wrap, "clamp", "{method}");
            let clamp = compute_ao(&auto.with_wrap(Wrap::Clamp), &crop).unwrap();
            assert_eq!(out.ao, clamp, "{method}");
            let repeat = compute_ao(&auto.with_wrap(Wrap::Repeat), &crop).unwrap();
            assert_ne!(out.ao, repeat, "{method}");
        }
        let auto = Settings {
            wrap: WrapSetting::Auto,
            ..Settings::default()
        };
        let (height, d) = compute_height_report(&auto, &crop).unwrap();
        assert_eq!(d.unwrap().wrap, "clamp");
        assert_eq!(
            height,
            compute_height(&auto.with_wrap(Wrap::Clamp), &crop).unwrap()
        );
    }

    #[test]
    fn auto_convention_detects_a_directx_map() {
        use aomap::synth::{generate, normals_from_height, Kind};
        let map = normals_from_height(&generate(Kind::Cobbles, 64, 48, 1), Wrap::Repeat);
        let packed = |c: Convention| {
            PackedNormals::new(
                64,
                48,
                3,
                PackedData::U8(map.to_rgb8(c)),
                Convention::OpenGl,
            )
            .unwrap()
        };
        let (normals, dx) = (packed(Convention::OpenGl), packed(Convention::DirectX));
        let (_, d) = resolve_convention(ConventionSetting::Auto, normals);
        assert_eq!(d.unwrap().convention, "opengl");
        let (resolved, d) = resolve_convention(ConventionSetting::Auto, dx);
        let d = d.unwrap();
        assert_eq!((d.convention, d.fallback), ("directx", false), "{d:?}");
        assert_eq!(resolved.convention(), Convention::DirectX);
        let (fixed, d) = resolve_convention(ConventionSetting::OpenGl, resolved);
        assert!(d.is_none());
        assert_eq!(fixed.convention(), Convention::OpenGl);
    }

    #[test]
    fn partial_tables_keep_defaults() {
        let s = Settings::from_toml("[output]\nbits = 16\n").unwrap();
        assert_eq!(s.output.bits, Bits::Sixteen);
        assert_eq!(s.output.suffix, "_ao");
        assert_eq!(s.step, 1.0);
    }

    #[test]
    fn unknown_keys_are_rejected_with_the_line() {
        let e = Settings::from_toml("step = 2.0\nstrenght = 3.0\n").unwrap_err();
        let msg = e.to_string();
        assert!(matches!(e, PipelineError::Preset(_)));
        assert!(msg.contains("line 2"), "{msg}");
        assert!(msg.contains("strenght"), "{msg}");
        assert!(!msg.contains('\n'), "{msg}");
        let e = Settings::from_toml("[post]\nblack = 0.1\nshadows = 1\n").unwrap_err();
        assert!(e.to_string().contains("shadows"), "{e}");
    }

    #[test]
    fn bad_values_are_rejected() {
        for text in [
            "method = \"horizonx\"",
            "wrap = \"mirror\"",
            "convention = \"up\"",
            "[output]\nbits = 12",
            "[output]\ncompression = \"max\"",
            "step = \"one\"",
        ] {
            assert!(
                matches!(Settings::from_toml(text), Err(PipelineError::Preset(_))),
                "{text}"
            );
        }
        for text in [
            "step = 0.0",
            "step = -1.0",
            "[post]\nwhite = 0.0",
            "[post]\ngamma = 0.0",
            "[output]\nmax_pixels = 0",
            "[output]\nsuffix = \"a/b\"",
        ] {
            assert!(
                matches!(
                    Settings::from_toml(text),
                    Err(PipelineError::InvalidSetting(_))
                ),
                "{text}"
            );
        }
    }

    #[test]
    fn every_setting_is_checked_whatever_the_method() {
        for text in [
            "mix = 1.5",
            "strength = -1.0",
            "radius = -3.0",
            "directions = 0",
            "rays = 0",
            "min_nz = 0.0",
            "height_scale = -1.0",
            "method = \"horizon\"\nstep = -1.0",
            "method = \"raytrace\"\nmix = -0.5",
        ] {
            assert!(
                matches!(
                    Settings::from_toml(text),
                    Err(PipelineError::InvalidSetting(_))
                ),
                "{text}"
            );
        }
        for text in [
            "strength = 0.0",
            "height_scale = 0.0",
            "radius = inf",
            "mix = 1.0",
        ] {
            Settings::from_toml(text).unwrap_or_else(|e| panic!("{text}: {e}"));
        }
    }

    #[test]
    fn messages_show_the_values_as_given() {
        let e = Settings::from_toml("[post]\nblack = 0.3\nwhite = 0.2").unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid white point = 0.2: must be greater than the black point"
        );
        let e = Settings::from_toml("mix = 1.1").unwrap_err();
        assert_eq!(e.to_string(), "invalid mix = 1.1: must be between 0 and 1");
        let e = Settings::from_toml("step = -0.1").unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid step = -0.1: must be greater than zero"
        );
    }

    #[test]
    fn names_parse_case_insensitively() {
        assert_eq!("Differential".parse::<Method>(), Ok(Method::Differential));
        assert_eq!("BEST".parse::<Compression>(), Ok(Compression::Best));
        assert!("x".parse::<Method>().is_err());
    }

    fn bumpy(w: usize, h: usize) -> PackedNormals {
        let mut rgb = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                let nx = (x as f32 * 0.9).sin() * 0.5;
                let ny = (y as f32 * 0.7).cos() * 0.4;
                let nz = (1.0 - nx * nx - ny * ny).sqrt();
                for c in [nx, ny, nz] {
                    rgb.push(((c * 0.5 + 0.5) * 255.0).round() as u8);
                }
            }
        }
        PackedNormals::new(w, h, 3, PackedData::U8(rgb), Convention::OpenGl).unwrap()
    }

    #[test]
    fn compute_ao_is_the_method_then_post() {
        let normals = bumpy(9, 7);
        let mut s = Settings {
            strength: 3.0,
            ..Settings::default()
        };
        let plain = compute_ao(&s, &normals).unwrap();
        let direct = differential_ao(&normals.to_normal_map(), &s.differential_params()).unwrap();
        assert_eq!(plain, direct);
        assert!(plain.data().iter().any(|&v| v < 0.999));

        s.post.invert = true;
        s.post.gamma = 2.0;
        let post = compute_ao(&s, &normals).unwrap();
        let mut expected = direct.clone();
        s.post.post_process().apply(&mut expected).unwrap();
        assert_eq!(post, expected);
    }

    #[test]
    fn compute_ao_validates() {
        let s = Settings {
            step: 0.0,
            ..Settings::default()
        };
        assert!(matches!(
            compute_ao(&s, &bumpy(2, 2)),
            Err(PipelineError::InvalidSetting(_))
        ));
    }
}

//! Every setting of a run, each declared once.
//!
//! The declarations below are the schema: [`Settings`] and its tables, their defaults, and one
//! [`Spec`] per setting ([`Settings::specs`]) that the command line, the TOML presets, the JSON
//! report, the page's controls and the README's table are made from. Validation happens once,
//! when settings are read ([`Settings::from_toml`], [`Settings::apply`]) and again in
//! [`Settings::validate`], which every entry point of the pipeline calls.
//!
//! Floats are `f64` so presets print the values people typed (`0.1`, not
//! `0.10000000149011612`); they become the core's `f32` in [`params`](self#method-parameters).

mod docs;
mod params;
mod schema;
mod value;

use std::path::Path;

use aomap::{Convention, Wrap};
use aomap_io::{BitDepth, Channel, Compression, DdsFormat};

pub use docs::markdown_table;
pub(crate) use schema::settings_table;
pub use schema::{Check, Group, Meta, Page, Spec, Uses};
pub use value::{or_list, HeightSource, Kind, Named, OrAuto, SettingValue, Value};

use crate::{Method, PipelineError};
use Method::{Combined, Differential, Horizon, Raytrace};

const HEIGHT_METHODS: &[Method] = &[Horizon, Raytrace, Combined];

settings_table! {
    /// Every setting of an AO run. The default is the recommended starting point.
    pub struct Settings at () {
        /// The AO method.
        method: Method = Method::Combined, Meta {
            help: "AO method: differential, horizon, raytrace or combined.",
            value_name: "M",
            page: None,
            ..Meta::DEFAULT
        };
        /// Sampling distance of the differential term, in texels.
        step: f64 = 1.0, Meta {
            help: "Sampling distance in texels of the differential term: larger steps catch \
                   broader shapes, smaller ones fine detail.",
            details: "Fractional steps interpolate.",
            value_name: "S",
            group: Group::Differential,
            check: Check::Positive,
            uses: Uses::Only(&[Differential, Combined]),
            texels: true,
            page: Page::slider("Step", 0.1, 16.0, 0.05),
            ..Meta::DEFAULT
        };
        /// Scale of the slope differences against the step.
        strength: f64 = 1.0, Meta {
            help: "Depth of the differential occlusion: higher gives darker, more contrasted AO.",
            details: "1024 reproduces the paper's listing on a 1024² map.",
            value_name: "K",
            group: Group::Differential,
            check: Check::NonNegative,
            uses: Uses::Only(&[Differential, Combined]),
            // The slope differences are measured against the step, itself in texels: a proxy
            // downscaled by f needs strength / f for the same shading.
            texels: true,
            page: Page::slider("Strength", 0.0, 16.0, 0.05),
            ..Meta::DEFAULT
        };
        /// Addressing beyond the borders: `repeat`, `clamp` or `auto` (decided per map).
        wrap: OrAuto<Wrap> = OrAuto::Fixed(Wrap::Repeat), Meta {
            help: "Samples beyond the borders: repeat for tiling textures, clamp for the others, \
                   auto to detect per map whether it tiles.",
            details: "Auto uses repeat with a warning when unclear; it misses some crops \
                      (see docs/detection.md).",
            value_name: "MODE",
            page: Page::control("Wrap"),
            height_command: true,
            ..Meta::DEFAULT
        };
        /// Green-channel convention of the inputs: `auto` (decided per map), `opengl` or
        /// `directx`.
        convention: OrAuto<Convention> = OrAuto::Auto, Meta {
            help: "Green channel of the inputs: auto (detected per map), opengl (green up: \
                   Blender, Unity) or directx (green down: Unreal); the wrong one turns bumps \
                   into dents.",
            details: "Auto decides from the normals' integrability, OpenGL with a warning when \
                      unclear. The differential AO alone is the same either way.",
            value_name: "C",
            page: Page::control("Convention"),
            height_command: true,
            ..Meta::DEFAULT
        };
        /// Largest distance at which an occluder counts, in texels (`inf`: no limit).
        radius: f64 = 32.0, Meta {
            help: "Largest distance in texels at which an occluder counts; inf for no limit.",
            value_name: "TEXELS",
            group: Group::Height,
            check: Check::PositiveOrInf,
            uses: Uses::Only(HEIGHT_METHODS),
            texels: true,
            page: Page::slider("Radius", 1.0, 256.0, 0.5),
            ..Meta::DEFAULT
        };
        /// Slice directions over a half turn.
        directions: u32 = 16, Meta {
            help: "Slice directions over a half turn: more is smoother and slower; with few, a tall, narrow detail casts a star of rays.",
            value_name: "N",
            group: Group::Height,
            check: Check::Between(1, 4096),
            uses: Uses::Only(&[Horizon, Combined]),
            page: Page::slider("Directions", 1.0, 64.0, 1.0),
            ..Meta::DEFAULT
        };
        /// Rays per texel of the ray-traced reference.
        rays: u32 = 256, Meta {
            help: "Cosine-weighted rays traced per texel: more is smoother and slower.",
            details: "At 256 rays a 4K map takes minutes.",
            value_name: "N",
            group: Group::Height,
            check: Check::AtLeast(1),
            uses: Uses::Only(&[Raytrace]),
            page: Page::slider("Rays", 1.0, 1024.0, 1.0),
            ..Meta::DEFAULT
        };
        /// Multiplier of the heights integrated from the normals.
        height_scale: f64 = 1.0, Meta {
            help: "Multiplier of the heights integrated from the normals (1 matches them); above \
                   1 deepens the relief.",
            value_name: "F",
            group: Group::Height,
            check: Check::NonNegative,
            uses: Uses::Only(HEIGHT_METHODS),
            page: Page::slider("Height scale", 0.0, 8.0, 0.05),
            height_command: true,
            ..Meta::DEFAULT
        };
        /// Lower bound of the normals' z in the height integration.
        min_nz: f64 = 0.05, Meta {
            help: "Lower bound of the normals' z when heights are integrated: caps the slope of \
                   steep or broken texels.",
            value_name: "Z",
            group: Group::Height,
            check: Check::OpenUnit,
            uses: Uses::Only(HEIGHT_METHODS),
            page: Page::slider("Min normal z", 0.01, 0.5, 0.01),
            height_command: true,
            ..Meta::DEFAULT
        };
        /// Weight of the differential term in the combined method.
        mix: f64 = 0.5, Meta {
            help: "Weight of the differential term against the horizon term.",
            value_name: "W",
            group: Group::Height,
            check: Check::Unit,
            uses: Uses::Only(&[Combined]),
            page: Page::slider("Mix", 0.0, 1.0, 0.01),
            ..Meta::DEFAULT
        };
        /// The height map the height-based methods use instead of integrating the normals.
        height_map: HeightSource = HeightSource::Auto, Meta {
            help: "A height (displacement) map of the same surface, used by horizon, raytrace and \
                   combined instead of the height integrated from the normals: FILE, auto (a \
                   file next to the normal map named like it with _height, _disp, \
                   _displacement, _bump or _depth) or none.",
            details: "Any readable format and bit depth, resampled to the normal map's size; its \
                      depth is fitted to the normals (see --height-depth). The differential \
                      method ignores it.",
            flag: Some("height"),
            value_name: "FILE|auto|none",
            group: Group::Height,
            uses: Uses::Only(HEIGHT_METHODS),
            page: None,
            ..Meta::DEFAULT
        };
        /// Texels of relief per unit of the height map's values, or `auto`.
        height_depth: OrAuto<f64> = OrAuto::Auto, Meta {
            help: "Texels of relief per unit of --height's values (negative when white is deep); \
                   auto fits it to the normals by robust least squares between the height \
                   map's gradient and the normals' slopes.",
            details: "Auto falls back to integrating the normals, with a warning, when the fit's \
                      correlation is below 0.3 (the maps do not describe the same surface). \
                      --height-scale multiplies the result.",
            value_name: "D|auto",
            group: Group::Height,
            uses: Uses::Only(HEIGHT_METHODS),
            page: None,
            ..Meta::DEFAULT
        };
    }
    tables {
        /// Levels and invert applied to the result.
        post: PostSettings,
        /// Encoding and naming of outputs.
        output: OutputSettings,
    }
}

settings_table! {
    /// Levels, invert and the no-data fill, applied to the AO after the method (see
    /// [`aomap::post`]).
    pub struct PostSettings at (post) {
        /// AO value mapped to black (0).
        black: f64 = 0.0, Meta {
            help: "AO value mapped to black: raising it deepens the occlusion.",
            details: "The levels are t = clamp((v − black)/(white − black)), out = t^(1/gamma).",
            name: Some("black point"),
            group: Group::Levels,
            check: Check::Finite,
            page: Page::slider("Black point", 0.0, 0.99, 0.01),
            ..Meta::DEFAULT
        };
        /// AO value mapped to white (1).
        white: f64 = 1.0, Meta {
            help: "AO value mapped to white: lowering it brightens open areas to full white.",
            name: Some("white point"),
            group: Group::Levels,
            check: Check::Finite,
            page: Page::slider("White point", 0.01, 1.0, 0.01),
            ..Meta::DEFAULT
        };
        /// Mid-tone gamma.
        gamma: f64 = 1.0, Meta {
            help: "Mid-tone gamma: above 1 brightens, below 1 darkens.",
            value_name: "G",
            group: Group::Levels,
            check: Check::Positive,
            page: Page::slider("Gamma", 0.1, 4.0, 0.01),
            ..Meta::DEFAULT
        };
        /// Output `1 − AO`.
        invert: bool = false, Meta {
            help: "Output 1 − AO: a cavity mask, white where occluded.",
            details: "--invert=false turns off a preset's invert.",
            value_name: "BOOL",
            group: Group::Levels,
            page: Page::control("Invert"),
            ..Meta::DEFAULT
        };
        /// The AO of texels without data, after the levels and invert.
        fill: f64 = 1.0, Meta {
            help: "AO written where the normal map has no data (pure black, zero or non-finite \
                   vectors, or outside --mask), after levels and invert.",
            group: Group::Levels,
            check: Check::Unit,
            page: Page::slider("No-data fill", 0.0, 1.0, 0.01),
            ..Meta::DEFAULT
        };
    }
}

settings_table! {
    /// How outputs are encoded and named.
    pub struct OutputSettings at (output) {
        /// Bits per channel of PNG, TIFF and DDS (`auto`) outputs.
        bits: BitDepth = BitDepth::Eight, Meta {
            help: "Bits per channel of PNG and TIFF outputs (TGA is 8-bit only; DDS picks R16): \
                   16 avoids banding under later editing.",
            value_name: "8|16",
            group: Group::Output,
            ..Meta::DEFAULT
        };
        /// PNG and OpenEXR compression effort.
        compression: Compression = Compression::Fast, Meta {
            help: "PNG and EXR compression effort: fast is far quicker for slightly larger files.",
            value_name: "LEVEL",
            group: Group::Output,
            height_command: true,
            ..Meta::DEFAULT
        };
        /// Appended to the input's stem, after removing a normal-map suffix, to name the output.
        suffix: String = "_ao".to_owned(), Meta {
            help: "Appended to the input's name (after removing _normal, _nrm...) to name the \
                   output.",
            value_name: "TEXT",
            group: Group::Output,
            ..Meta::DEFAULT
        };
        /// Inputs with more texels are refused before they are decoded.
        max_pixels: u64 = aomap_io::DEFAULT_MAX_PIXELS, Meta {
            help: "Refuse inputs with more texels than N, before decoding them.",
            value_name: "N",
            group: Group::Output,
            check: Check::AtLeast(1),
            height_command: true,
            ..Meta::DEFAULT
        };
        /// Encoding of `.dds` outputs: `auto` is BC4 at 8 bits and R16 at 16.
        dds_format: OrAuto<DdsFormat> = OrAuto::Auto, Meta {
            help: "Encoding of .dds outputs, all with a full mip chain: bc4 (block-compressed), \
                   r8 or r16; auto is bc4 at 8 bits and r16 at 16.",
            value_name: "F",
            group: Group::Output,
            height_command: true,
            ..Meta::DEFAULT
        };
        /// The channel the AO goes into when packed into another texture.
        pack_channel: Channel = Channel::R, Meta {
            help: "The channel --pack-into writes: r (glTF ORM occlusion), g, b or a.",
            flag: Some("channel"),
            value_name: "r|g|b|a",
            group: Group::Output,
            ..Meta::DEFAULT
        };
    }
}

/// The wrap setting: a fixed [`Wrap`] or `auto`.
pub type WrapSetting = OrAuto<Wrap>;
/// The convention setting: a fixed [`Convention`] or `auto`.
pub type ConventionSetting = OrAuto<Convention>;
/// The DDS encoding setting: a fixed [`DdsFormat`] or `auto` (by bit depth).
pub type DdsFormatSetting = OrAuto<DdsFormat>;

impl Settings {
    /// Every setting's spec, in the order they are listed: the top-level settings, then the
    /// `post` and `output` tables.
    pub fn specs() -> impl Iterator<Item = &'static Spec> {
        Settings::SPECS
            .iter()
            .chain(PostSettings::SPECS)
            .chain(OutputSettings::SPECS)
    }

    /// The spec of the setting at the dotted `key`.
    pub fn spec(key: &str) -> Option<&'static Spec> {
        Settings::specs().find(|s| s.key == key)
    }

    /// Sets the setting at `key` to `value`, checking it ([`Spec::set`]); the error is the
    /// sentence to show.
    pub fn apply(&mut self, key: &str, value: &Value) -> Result<(), PipelineError> {
        let spec = Settings::spec(key)
            .ok_or_else(|| PipelineError::InvalidSetting(format!("unknown setting '{key}'")))?;
        spec.set(self, value).map_err(PipelineError::InvalidSetting)
    }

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
    /// a value that only fails once the method changes): each setting's [`Check`], then what
    /// involves two settings or the text of one: `white > black` and a suffix that is a plain
    /// file-name fragment. Messages show the values as given
    /// (`invalid mix = 1.5: must be between 0 and 1`).
    pub fn validate(&self) -> Result<(), PipelineError> {
        for spec in Settings::specs() {
            spec.check(&spec.get(self))
                .map_err(PipelineError::InvalidSetting)?;
        }
        let post = &self.post;
        if post.white <= post.black {
            return Err(PipelineError::InvalidSetting(format!(
                "invalid white point = {}: must be greater than the black point",
                post.white
            )));
        }
        let suffix = &self.output.suffix;
        if suffix.contains(['/', '\\', '\0']) {
            return Err(PipelineError::InvalidSetting(format!(
                "invalid suffix '{suffix}': must not contain path separators"
            )));
        }
        // The core's own checks, on the values converted to f32, as a backstop.
        let invalid = |e: aomap::Error| PipelineError::InvalidSetting(e.to_string());
        self.combined_params().validate().map_err(invalid)?;
        self.raytrace_params().validate().map_err(invalid)?;
        self.post.post_process().validate().map_err(invalid)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests;

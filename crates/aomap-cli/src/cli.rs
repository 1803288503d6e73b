//! The command line: arguments, and how they resolve into [`Settings`].

use std::path::PathBuf;

use aomap_pipeline::{
    Bits, Compression, ConventionSetting, DdsFormatSetting, Method, PipelineError, Settings,
    WrapSetting,
};
use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Args, Parser, Subcommand};

const ABOUT: &str = "Bake ambient-occlusion (AO) maps from tangent-space normal maps.";

const AFTER_HELP: &str = "\
Examples:
  aomap Bricks_normal.png                  writes Bricks_ao.png next to the input
  aomap textures/ -r --out-dir ao/         every image under textures/, outputs in ao/
  aomap 'maps/*_nrm.tga' --strength 4      a quoted glob pattern; stronger, darker AO
  aomap rock_n.png -o rock_ao.exr          choose the output format by extension
  aomap --method horizon --radius 64 rock_n.png   physically based AO from the integrated height
  aomap --method combined Planks_nrm.jpg   local detail and large-scale occlusion together
  aomap height rock_n.png -o rock_h.exr    the height field reconstructed from the normals
  aomap --convention directx --bits 16 Wall_NormalDX.png
  aomap preset --strength 2 > studio.toml  save settings as a preset...
  aomap --preset studio.toml textures/     ...and use them (flags still win over it)

Outputs are named after the input, with a normal-map suffix (_normal, _nrm, _nor, _n,
_NormalGL, _NormalDX, _nor_gl, _nor_dx, any case) replaced by --suffix, as PNG. Existing
files are never replaced without --overwrite; --skip-existing skips them instead (to resume
a batch). A run writes all of a file's outputs or none of them.

Directory and pattern scans take only the normal maps: a name with a normal-map suffix is one;
a name ending with another map's suffix (_ao, _height, _disp, _rough, _metal, _orm, _arm,
_albedo, _basecolor, _color, _diff, _spec, _gloss, _opacity, _mask, _emission, _cavity,
_curvature, _bump..., or --suffix) is skipped; any other image is read and taken when its
texels look like a normal map (unit vectors, mean z above 0.5). Skipped files are counted in
the summary and listed with -v. A file named on the command line is always processed.

Which methods read which setting: --step and --strength: differential, combined;
--radius: horizon, raytrace, combined; --directions: horizon, combined; --rays: raytrace;
--height-scale and --min-nz: horizon, raytrace, combined (and `aomap height`); --mix:
combined. Every value is checked whatever the method.

Exit status: 0 when every file was written, 1 when any failed (the others are still
written), 2 for usage errors.";

/// The `aomap` command.
#[derive(Debug, Parser)]
#[command(
    name = "aomap",
    version,
    about = ABOUT,
    after_help = AFTER_HELP,
    args_conflicts_with_subcommands = true,
    subcommand_negates_reqs = true
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,

    #[command(flatten)]
    pub run: RunArgs,
}

/// Subcommands. Without one, `aomap` bakes AO from its inputs.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print the default settings as a TOML preset, or, with flags or --preset, the resolved
    /// settings.
    Preset(PresetArgs),
    /// Reconstruct the height field from normal maps (least-squares integration): EXR keeps
    /// heights in texels, PNG/TIFF/DDS store them normalised to [0, 1] at 16 bits (TGA at 8),
    /// white = high. Inputs, outputs and reports work as for the AO.
    Height(HeightArgs),
    /// Start the local web page: drop a normal map, tune the AO by eye with a lit 3D preview,
    /// download the AO and the settings as a preset for batches.
    Serve(ServeArgs),
}

/// Arguments of `aomap serve`.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// TCP port (0 picks a free one).
    #[arg(long, default_value_t = 8080)]
    pub port: u16,

    /// Address to listen on; the default accepts connections from this machine only.
    #[arg(long, default_value = "127.0.0.1")]
    pub bind: std::net::IpAddr,

    /// Open the page in the default browser.
    #[arg(long)]
    pub open: bool,

    /// Largest accepted upload, in MiB.
    #[arg(long, value_name = "MIB", default_value_t = 256)]
    pub max_upload: usize,

    /// Largest accepted image, in texels (width × height), checked before decoding.
    #[arg(long, value_name = "N", default_value_t = 8192 * 8192)]
    pub max_pixels: u64,

    /// Computations running at once [default: number of cores].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub jobs: Option<u32>,
}

/// Arguments of `aomap height`.
#[derive(Debug, Args)]
pub struct HeightArgs {
    #[command(flatten)]
    pub batch: BatchArgs,

    #[command(flatten)]
    pub settings: HeightSettingsArgs,
}

/// Inputs, outputs and reporting: what the AO run and `aomap height` share.
#[derive(Debug, Args)]
pub struct BatchArgs {
    /// Normal maps: files, directories (their normal maps) or quoted glob patterns.
    #[arg(value_name = "INPUT", required = true)]
    pub inputs: Vec<PathBuf>,

    /// Output file (one input only); its extension picks the format: png, tif/tiff, tga, exr,
    /// dds [default: next to the input, named after it: <stem>_ao.png, or <stem>_height.png for
    /// `aomap height`].
    #[arg(short, long, value_name = "PATH", conflicts_with = "out_dir")]
    pub output: Option<PathBuf>,

    /// Write the outputs in DIR (created when missing) instead of next to each input; inputs
    /// found in subfolders of a scanned directory go to the same subfolders of DIR.
    #[arg(long, value_name = "DIR")]
    pub out_dir: Option<PathBuf>,

    /// Replace existing output files (otherwise they are left untouched and reported).
    #[arg(long)]
    pub overwrite: bool,

    /// Skip the inputs whose outputs all exist already (counted in the summary, not failures):
    /// the way to resume an interrupted batch.
    #[arg(long, conflicts_with = "overwrite")]
    pub skip_existing: bool,

    /// Descend into subdirectories of directory inputs.
    #[arg(short, long)]
    pub recursive: bool,

    /// In directory and pattern scans, take only the files whose name matches GLOB (any case;
    /// matched against the file name, or the whole path when GLOB has a '/'). Repeatable.
    #[arg(long, value_name = "GLOB")]
    pub include: Vec<String>,

    /// In directory and pattern scans, leave out the files whose name matches GLOB (as for
    /// --include). Repeatable.
    #[arg(long, value_name = "GLOB")]
    pub exclude: Vec<String>,

    /// Files processed at once [default: number of cores].
    #[arg(
        short,
        long,
        value_name = "N",
        allow_negative_numbers = true,
        value_parser = clap::value_parser!(u32).range(1..)
    )]
    pub jobs: Option<u32>,

    /// No progress bar and no summary line; errors are still printed.
    #[arg(short, long)]
    pub quiet: bool,

    /// Print the decisions made automatically (convention, wrap) for each file and the files
    /// a scan skipped, on stderr.
    #[arg(short, long)]
    pub verbose: bool,

    /// Print one JSON object per file on stdout (input, output, settings, decisions, size,
    /// milliseconds per stage, error); see docs/pipeline.md.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of the AO run.
#[derive(Debug, Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub batch: BatchArgs,

    /// Write the AO into one channel (--channel) of this texture instead of a file of its own
    /// (one input only). An existing PNG, TGA, TIFF or uncompressed DDS is modified in place,
    /// atomically, keeping its other channels bit-exact (no --overwrite needed); a missing one is
    /// created as RGBA with glTF ORM defaults (R = 1, G = 1, B = 0, A = 1). JPEG is refused.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["output", "out_dir", "skip_existing"], help_heading = "Extra outputs")]
    pub pack_into: Option<PathBuf>,

    /// Validity mask, the normal map's size (white = valid): texels outside it are treated as
    /// having no data, like pure-black texels (computed as flat, given --fill). Used for every
    /// input of a batch.
    #[arg(long, value_name = "FILE", help_heading = "Inputs")]
    pub mask: Option<PathBuf>,

    /// Also write the height field integrated from the normals (one input only; EXR in texels,
    /// PNG/TIFF normalised at 16 bits).
    #[arg(long, value_name = "PATH", help_heading = "Extra outputs")]
    pub height_out: Option<PathBuf>,

    /// Also write the bent normals (the mean unoccluded direction) from the horizon sweep, in
    /// the input's convention (one input only; --method horizon or combined).
    #[arg(long, value_name = "PATH", help_heading = "Extra outputs")]
    pub bent_normals_out: Option<PathBuf>,

    #[command(flatten)]
    pub settings: SettingsArgs,
}

/// The settings `aomap height` reads: the integration's, and how files are read and written.
#[derive(Debug, Clone, Default, Args)]
pub struct HeightSettingsArgs {
    /// Read settings from a TOML preset (see `aomap preset`; only the keys below are used);
    /// flags given here win over it.
    #[arg(long, value_name = "FILE.toml")]
    pub preset: Option<PathBuf>,

    /// Samples beyond the borders: `repeat` for tiling textures, `clamp` for the others,
    /// `auto` to detect per map whether it tiles [default: repeat].
    #[arg(long, value_name = "MODE", value_parser = wrap_parser(), help_heading = "Height")]
    pub wrap: Option<WrapSetting>,

    /// Green channel of the inputs: `auto` (detected per map), `opengl` (green up) or
    /// `directx` (green down); the wrong one turns bumps into dents [default: auto].
    #[arg(long, value_name = "C", value_parser = convention_parser(), help_heading = "Height")]
    pub convention: Option<ConventionSetting>,

    /// Multiplier of the integrated heights, zero or more [default: 1].
    #[arg(
        long,
        value_name = "F",
        allow_negative_numbers = true,
        help_heading = "Height"
    )]
    pub height_scale: Option<f64>,

    /// Lower bound of the normals' z, in (0, 1]; caps the slope of steep or broken texels
    /// [default: 0.05].
    #[arg(
        long,
        value_name = "Z",
        allow_negative_numbers = true,
        help_heading = "Height"
    )]
    pub min_nz: Option<f64>,

    /// PNG compression effort [default: fast].
    #[arg(long, value_name = "LEVEL", value_parser = compression_parser(), help_heading = "Output")]
    pub compression: Option<Compression>,

    /// Encoding of .dds outputs: `r16` (auto), `r8` or `bc4` [default: auto].
    #[arg(long, value_name = "F", value_parser = dds_format_parser(), help_heading = "Output")]
    pub dds_format: Option<DdsFormatSetting>,

    /// Refuse inputs with more texels than N, before decoding them [default: 1073741824].
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..), help_heading = "Output")]
    pub max_pixels: Option<u64>,
}

impl HeightSettingsArgs {
    /// The settings: the defaults, overridden by the preset, overridden by the flags.
    pub fn resolve(&self) -> Result<Settings, PipelineError> {
        let mut s = match &self.preset {
            Some(path) => Settings::from_toml_file(path)?,
            None => Settings::default(),
        };
        if let Some(w) = self.wrap {
            s.wrap = w;
        }
        if let Some(c) = self.convention {
            s.convention = c;
        }
        if let Some(v) = self.height_scale {
            s.height_scale = v;
        }
        if let Some(v) = self.min_nz {
            s.min_nz = v;
        }
        if let Some(c) = self.compression {
            s.output.compression = c;
        }
        if let Some(f) = self.dds_format {
            s.output.dds_format = f;
        }
        if let Some(n) = self.max_pixels {
            s.output.max_pixels = n;
        }
        s.validate()?;
        Ok(s)
    }
}

/// Arguments of `aomap preset`.
#[derive(Debug, Args)]
pub struct PresetArgs {
    #[command(flatten)]
    pub settings: SettingsArgs,
}

fn method_parser() -> impl TypedValueParser<Value = Method> {
    PossibleValuesParser::new(Method::ALL.iter().map(|m| m.name()))
        .map(|s| s.parse::<Method>().expect("listed names parse"))
}

fn wrap_parser() -> impl TypedValueParser<Value = WrapSetting> {
    PossibleValuesParser::new(WrapSetting::ALL.iter().map(|w| w.name()))
        .map(|s| s.parse::<WrapSetting>().expect("listed"))
}

fn convention_parser() -> impl TypedValueParser<Value = ConventionSetting> {
    PossibleValuesParser::new(["auto", "opengl", "directx"])
        .map(|s| s.parse::<ConventionSetting>().expect("listed"))
}

fn bits_parser() -> impl TypedValueParser<Value = Bits> {
    PossibleValuesParser::new(["8", "16"]).map(
        |s| {
            if s == "8" {
                Bits::Eight
            } else {
                Bits::Sixteen
            }
        },
    )
}

fn dds_format_parser() -> impl TypedValueParser<Value = DdsFormatSetting> {
    PossibleValuesParser::new(DdsFormatSetting::ALL.iter().map(|c| c.name()))
        .map(|s| s.parse::<DdsFormatSetting>().expect("listed"))
}

fn channel_parser() -> impl TypedValueParser<Value = aomap_io::Channel> {
    PossibleValuesParser::new(["r", "g", "b", "a"])
        .map(|s| s.parse::<aomap_io::Channel>().expect("listed"))
}

/// A count of at least 1; negative numbers get the range message, not a parse error.
fn count(s: &str) -> Result<u32, String> {
    let v: i64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a whole number"))?;
    if v < 1 {
        return Err("must be at least 1".to_owned());
    }
    u32::try_from(v).map_err(|_| format!("{v} is too large"))
}

fn compression_parser() -> impl TypedValueParser<Value = Compression> {
    PossibleValuesParser::new(Compression::ALL.iter().map(|c| c.name()))
        .map(|s| s.parse::<Compression>().expect("listed"))
}

/// Every setting, each optional: given ones override the preset, which overrides the defaults.
#[derive(Debug, Clone, Default, Args)]
pub struct SettingsArgs {
    /// Read settings from a TOML preset (see `aomap preset`); flags given here win over it.
    #[arg(long, value_name = "FILE.toml")]
    pub preset: Option<PathBuf>,

    /// AO method: differential, horizon, raytrace or combined [default: differential].
    #[arg(long, value_name = "M", value_parser = method_parser(), help_heading = "AO (every method)")]
    pub method: Option<Method>,

    /// Samples beyond the borders: `repeat` for tiling textures (seamless AO), `clamp` for
    /// the others, `auto` to detect per map whether it tiles (repeat with a warning when
    /// unclear; it misses some crops, see docs/detection.md) [default: repeat].
    #[arg(long, value_name = "MODE", value_parser = wrap_parser(), help_heading = "AO (every method)")]
    pub wrap: Option<WrapSetting>,

    /// Green channel of the inputs: `auto` (detected per map from the normals' integrability;
    /// OpenGL with a warning when unclear), `opengl` (green up: Blender, Unity) or `directx`
    /// (green down: Unreal, Substance DX); the wrong one turns bumps into dents. The
    /// differential AO alone is the same either way [default: auto].
    #[arg(long, value_name = "C", value_parser = convention_parser(), help_heading = "AO (every method)")]
    pub convention: Option<ConventionSetting>,

    /// Differential, combined: sampling distance in texels (> 0); larger steps catch broader
    /// shapes, smaller ones fine detail [default: 1.0].
    #[arg(
        long,
        value_name = "S",
        allow_negative_numbers = true,
        help_heading = "Differential and combined"
    )]
    pub step: Option<f64>,

    /// Differential, combined: depth of the occlusion (≥ 0); higher gives darker, more
    /// contrasted AO [default: 1.0].
    #[arg(
        long,
        value_name = "K",
        allow_negative_numbers = true,
        help_heading = "Differential and combined"
    )]
    pub strength: Option<f64>,

    /// Horizon, raytrace, combined: largest distance in texels at which an occluder counts
    /// (> 0); `inf` for no limit [default: 32].
    #[arg(
        long,
        value_name = "TEXELS",
        allow_negative_numbers = true,
        help_heading = "Height-based methods"
    )]
    pub radius: Option<f64>,

    /// Horizon, combined: slice directions over a half turn (1 to 4096); more is smoother and
    /// slower [default: 16].
    #[arg(
        long,
        value_name = "N",
        allow_negative_numbers = true,
        value_parser = count,
        help_heading = "Height-based methods"
    )]
    pub directions: Option<u32>,

    /// Raytrace: rays per texel (≥ 1) [default: 256].
    #[arg(
        long,
        value_name = "N",
        allow_negative_numbers = true,
        value_parser = count,
        help_heading = "Height-based methods"
    )]
    pub rays: Option<u32>,

    /// Horizon, raytrace, combined: multiplier of the heights integrated from the normals
    /// (≥ 0); above 1 deepens the relief [default: 1].
    #[arg(
        long,
        value_name = "F",
        allow_negative_numbers = true,
        help_heading = "Height-based methods"
    )]
    pub height_scale: Option<f64>,

    /// Horizon, raytrace, combined: lower bound of the normals' z when integrating heights, in
    /// (0, 1]; caps the slope of steep or broken texels [default: 0.05].
    #[arg(
        long,
        value_name = "Z",
        allow_negative_numbers = true,
        help_heading = "Height-based methods"
    )]
    pub min_nz: Option<f64>,

    /// Combined: weight of the differential term against the horizon term, 0 to 1
    /// [default: 0.5].
    #[arg(
        long,
        value_name = "W",
        allow_negative_numbers = true,
        help_heading = "Height-based methods"
    )]
    pub mix: Option<f64>,

    /// AO value mapped to black; raising it deepens the shadows [default: 0].
    #[arg(
        long,
        value_name = "V",
        allow_negative_numbers = true,
        help_heading = "Levels"
    )]
    pub black: Option<f64>,

    /// AO value mapped to white; lowering it opens up the light areas [default: 1].
    #[arg(
        long,
        value_name = "V",
        allow_negative_numbers = true,
        help_heading = "Levels"
    )]
    pub white: Option<f64>,

    /// Mid-tone gamma (> 0); above 1 brightens, below 1 darkens [default: 1].
    #[arg(
        long,
        value_name = "G",
        allow_negative_numbers = true,
        help_heading = "Levels"
    )]
    pub gamma: Option<f64>,

    /// AO written where the normal map has no data (pure black, zero or non-finite vectors, or
    /// outside --mask), in [0, 1], after levels and invert; all methods [default: 1].
    #[arg(
        long,
        value_name = "V",
        allow_negative_numbers = true,
        help_heading = "Levels"
    )]
    pub fill: Option<f64>,

    /// Output 1 − AO: white where occluded (a cavity mask). `--invert=false` turns off a
    /// preset's invert.
    #[arg(
        long,
        value_name = "BOOL",
        num_args = 0..=1,
        require_equals = true,
        default_missing_value = "true",
        help_heading = "Levels"
    )]
    pub invert: Option<bool>,

    /// Bits per channel of PNG/TIFF outputs (TGA is 8-bit only; DDS picks R16); 16 avoids
    /// banding under later editing [default: 8].
    #[arg(long, value_name = "8|16", value_parser = bits_parser(), help_heading = "Output")]
    pub bits: Option<Bits>,

    /// PNG compression effort: `fast` is far quicker for slightly larger files
    /// [default: fast].
    #[arg(long, value_name = "LEVEL", value_parser = compression_parser(), help_heading = "Output")]
    pub compression: Option<Compression>,

    /// Encoding of .dds outputs (all with a full mip chain): `bc4` (block-compressed), `r8` or
    /// `r16` (uncompressed); `auto` is bc4 at 8 bits and r16 with --bits 16 [default: auto].
    #[arg(long, value_name = "F", value_parser = dds_format_parser(), help_heading = "Output")]
    pub dds_format: Option<DdsFormatSetting>,

    /// The channel --pack-into writes: r (glTF ORM occlusion), g, b or a [default: r].
    #[arg(long, value_name = "r|g|b|a", value_parser = channel_parser(), help_heading = "Output")]
    pub channel: Option<aomap_io::Channel>,

    /// Appended to the input's name (after removing _normal, _nrm...) to name the output
    /// [default: _ao].
    #[arg(
        long,
        value_name = "TEXT",
        allow_hyphen_values = true,
        help_heading = "Output"
    )]
    pub suffix: Option<String>,

    /// Refuse inputs with more texels than N, before decoding them [default: 1073741824].
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = clap::value_parser!(u64).range(1..), help_heading = "Output")]
    pub max_pixels: Option<u64>,
}

impl SettingsArgs {
    /// The settings: the defaults, overridden by the preset file, overridden by the flags
    /// given on the command line. The result is validated.
    pub fn resolve(&self) -> Result<Settings, PipelineError> {
        let mut s = match &self.preset {
            Some(path) => Settings::from_toml_file(path)?,
            None => Settings::default(),
        };
        let set = |dst: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *dst = v;
            }
        };
        if let Some(m) = self.method {
            s.method = m;
        }
        set(&mut s.step, self.step);
        set(&mut s.strength, self.strength);
        if let Some(w) = self.wrap {
            s.wrap = w;
        }
        if let Some(c) = self.convention {
            s.convention = c;
        }
        set(&mut s.radius, self.radius);
        if let Some(n) = self.directions {
            s.directions = n;
        }
        if let Some(n) = self.rays {
            s.rays = n;
        }
        set(&mut s.height_scale, self.height_scale);
        set(&mut s.min_nz, self.min_nz);
        set(&mut s.mix, self.mix);
        set(&mut s.post.black, self.black);
        set(&mut s.post.white, self.white);
        set(&mut s.post.gamma, self.gamma);
        set(&mut s.post.fill, self.fill);
        if let Some(invert) = self.invert {
            s.post.invert = invert;
        }
        if let Some(b) = self.bits {
            s.output.bits = b;
        }
        if let Some(c) = self.compression {
            s.output.compression = c;
        }
        if let Some(f) = self.dds_format {
            s.output.dds_format = f;
        }
        if let Some(c) = self.channel {
            s.output.pack_channel = c;
        }
        if let Some(suffix) = &self.suffix {
            s.output.suffix.clone_from(suffix);
        }
        if let Some(n) = self.max_pixels {
            s.output.max_pixels = n;
        }
        s.validate()?;
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn command_is_well_formed() {
        Cli::command().debug_assert();
    }

    #[test]
    fn flags_override_defaults() {
        let cli = Cli::try_parse_from([
            "aomap", "--step", "2", "--wrap", "clamp", "--bits", "16", "--invert", "--suffix",
            "-occ", "x.png",
        ])
        .unwrap();
        let s = cli.run.settings.resolve().unwrap();
        assert_eq!(s.step, 2.0);
        assert_eq!(s.wrap, WrapSetting::Clamp);
        assert_eq!(s.output.bits, Bits::Sixteen);
        assert!(s.post.invert);
        assert_eq!(s.output.suffix, "-occ");
        assert_eq!(s.strength, 1.0);
    }

    #[test]
    fn invert_takes_an_optional_value() {
        let parse = |args: &[&str]| {
            let cli = Cli::try_parse_from(args).unwrap();
            cli.run.settings.resolve().unwrap().post.invert
        };
        assert!(!parse(&["aomap", "x.png"]));
        assert!(parse(&["aomap", "--invert", "x.png"]));
        assert!(parse(&["aomap", "x.png", "--invert"]));
        assert!(parse(&["aomap", "--invert=true", "x.png"]));
        assert!(!parse(&["aomap", "--invert=false", "x.png"]));
    }

    #[test]
    fn a_file_input_is_not_a_subcommand_and_preset_is() {
        let cli = Cli::try_parse_from(["aomap", "a.png", "b.png"]).unwrap();
        assert!(cli.command.is_none());
        assert_eq!(cli.run.batch.inputs.len(), 2);
        let cli = Cli::try_parse_from(["aomap", "preset", "--strength", "3"]).unwrap();
        match cli.command {
            Some(Command::Preset(p)) => assert_eq!(p.settings.strength, Some(3.0)),
            other => panic!("{other:?}"),
        }
    }
}

//! The command line: arguments, and how they resolve into [`Settings`].

use std::path::PathBuf;

use aomap_pipeline::settings::{Kind, Uses};
use aomap_pipeline::{PipelineError, Settings, Spec, Value};
use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::Args;
use clap::{Arg, ArgAction, ArgMatches, FromArgMatches, Parser, Subcommand};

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

Each setting's help says which methods read it; every value is checked whatever the method.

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
    #[cfg(feature = "serve")]
    Serve(ServeArgs),
}

/// Arguments of `aomap serve`.
#[cfg(feature = "serve")]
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

    /// Memory for uploaded images and what is derived from them, in MiB; the least recently
    /// used images are dropped beyond it.
    #[arg(long, value_name = "MIB", default_value_t = 2048,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub max_memory: u64,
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

/// Arguments of `aomap preset`.
#[derive(Debug, Args)]
pub struct PresetArgs {
    #[command(flatten)]
    pub settings: SettingsArgs,
}

/// The settings `aomap height` reads: the integration's, and how files are read and written
/// (the settings whose declaration says `height_command`).
#[derive(Debug, Clone, Default)]
pub struct HeightSettingsArgs(SettingsArgs);

impl HeightSettingsArgs {
    /// The settings: the defaults, overridden by the preset, overridden by the flags.
    pub fn resolve(&self) -> Result<Settings, PipelineError> {
        self.0.resolve()
    }
}

/// Every setting of the schema ([`Settings::specs`]) as an optional flag: given ones override
/// the preset, which overrides the defaults.
#[derive(Debug, Clone, Default)]
pub struct SettingsArgs {
    /// The `--preset` file.
    pub preset: Option<PathBuf>,
    /// The settings given on the command line, in schema order, as parsed (checked on resolve).
    pub given: Vec<(&'static Spec, Value)>,
}

impl SettingsArgs {
    /// The settings: the defaults, overridden by the preset file, overridden by the flags
    /// given on the command line. The result is validated.
    pub fn resolve(&self) -> Result<Settings, PipelineError> {
        let mut s = match &self.preset {
            Some(path) => Settings::from_toml_file(path)?,
            None => Settings::default(),
        };
        for (spec, value) in &self.given {
            s.apply(spec.key, value)?;
        }
        s.validate()?;
        Ok(s)
    }

    /// The value given for `key`, if any.
    #[cfg(test)]
    pub fn get(&self, key: &str) -> Option<&Value> {
        self.given
            .iter()
            .find(|(spec, _)| spec.key == key)
            .map(|(_, v)| v)
    }
}

const PRESET_HELP: &str =
    "Read settings from a TOML preset (see `aomap preset`); flags given here win over it.";

/// The flag of one setting, from its declaration: help with the default and the methods that
/// read it, the value's parser, its help section.
fn setting_arg(spec: &'static Spec) -> Arg {
    let default = match spec.default_value() {
        Value::Text(t) if t.is_empty() => "none".to_owned(),
        v => v.to_string(),
    };
    let mut help = spec.help_text();
    if let Uses::Only(methods) = spec.meta.uses {
        let names: Vec<&str> = methods.iter().map(|m| m.name()).collect();
        help = format!(
            "{}: {}",
            capitalised(&names.join(", ")),
            decapitalised(&help)
        );
    }
    help = format!("{help} [default: {default}]");
    let parse = move |text: &str| spec.parse(text);
    let mut arg = Arg::new(spec.key)
        .long(spec.flag())
        .value_name(spec.meta.value_name)
        .help(help)
        .help_heading(spec.meta.group.heading())
        .action(ArgAction::Set)
        .allow_negative_numbers(true);
    arg = match spec.kind {
        Kind::Choice => {
            let choices = spec.choices();
            arg.value_parser(
                PossibleValuesParser::new(choices)
                    .map(move |t| spec.parse(&t).expect("choices parse as text")),
            )
        }
        Kind::Bool => arg
            .value_parser(parse)
            .num_args(0..=1)
            .require_equals(true)
            .default_missing_value("true"),
        Kind::Text => arg.value_parser(parse).allow_hyphen_values(true),
        Kind::Float | Kind::Int => arg.value_parser(parse),
    };
    arg
}

/// `s` with a lowercase first letter, unless it starts an acronym ("AO").
fn decapitalised(s: &str) -> String {
    let mut c = s.chars();
    match (c.next(), c.next()) {
        (Some(first), Some(second)) if second.is_lowercase() => first
            .to_lowercase()
            .chain(std::iter::once(second))
            .chain(c)
            .collect(),
        _ => s.to_owned(),
    }
}

fn capitalised(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(first) => first.to_uppercase().chain(c).collect(),
        None => String::new(),
    }
}

/// Adds `--preset` and the flags of the settings `keep` selects.
fn augment(cmd: clap::Command, keep: fn(&Spec) -> bool) -> clap::Command {
    let preset = Arg::new("preset")
        .long("preset")
        .value_name("FILE.toml")
        .help(PRESET_HELP)
        .value_parser(clap::value_parser!(PathBuf));
    cmd.arg(preset)
        .args(Settings::specs().filter(|s| keep(s)).map(setting_arg))
}

/// The preset and the settings given, of those `keep` selects.
fn collect(m: &ArgMatches, keep: fn(&Spec) -> bool) -> SettingsArgs {
    SettingsArgs {
        preset: m.get_one::<PathBuf>("preset").cloned(),
        given: Settings::specs()
            .filter(|s| keep(s))
            .filter_map(|spec| m.get_one::<Value>(spec.key).map(|v| (spec, v.clone())))
            .collect(),
    }
}

fn every(_: &Spec) -> bool {
    true
}

fn height_command(spec: &Spec) -> bool {
    spec.meta.height_command
}

/// `clap::Args` for a settings-args type whose flags are the specs `keep` selects.
macro_rules! schema_args {
    ($t:ty, $keep:expr, $wrap:expr) => {
        impl FromArgMatches for $t {
            fn from_arg_matches(m: &ArgMatches) -> Result<Self, clap::Error> {
                Ok($wrap(collect(m, $keep)))
            }
            fn update_from_arg_matches(&mut self, m: &ArgMatches) -> Result<(), clap::Error> {
                *self = Self::from_arg_matches(m)?;
                Ok(())
            }
        }

        impl clap::Args for $t {
            fn augment_args(cmd: clap::Command) -> clap::Command {
                augment(cmd, $keep)
            }
            fn augment_args_for_update(cmd: clap::Command) -> clap::Command {
                augment(cmd, $keep)
            }
        }
    };
}

schema_args!(SettingsArgs, every, std::convert::identity);
schema_args!(HeightSettingsArgs, height_command, HeightSettingsArgs);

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
        assert_eq!(s.wrap, aomap_pipeline::OrAuto::Fixed(aomap::Wrap::Clamp));
        assert_eq!(s.output.bits, aomap_io::BitDepth::Sixteen);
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
            Some(Command::Preset(p)) => {
                assert_eq!(p.settings.get("strength"), Some(&Value::Float(3.0)))
            }
            other => panic!("{other:?}"),
        }
    }
}

//! # aomap-pipeline — the settings and the AO pipeline
//!
//! The one orchestrator between a normal map and its AO, so every front end (the `aomap`
//! command, the web server, the evaluation harness, the benchmarks) produces byte-identical
//! results from the same settings. It works in phases a front end can call one by one:
//!
//! * [`settings`] — every setting, declared once ([`Settings`], [`Spec`]): flags, presets,
//!   JSON, the page's controls and validation all come from those declarations.
//! * [`decide`] — per map: the green-channel convention and the wrap, with their evidence.
//! * [`run`] — the chosen [`Method`] and the post-processing ([`compute`], [`compute_ao`]).
//! * [`outputs`], [`files`], [`naming`] — encoding, all-or-none writes, output names.
//! * [`process`] — one file through every phase, with its [`RunReport`]; [`batch`] — many
//!   files as jobs, with their outcomes and JSON reports.
//! * [`PipelineError`] — everything that can go wrong, one line each.
//!
//! A preset lists any subset of the settings; the rest keep their defaults (`aomap preset`
//! prints every key with its default, and `docs/pipeline.md` describes them):
//!
//! ```
//! use aomap_pipeline::{Settings, Method};
//! let s = Settings::from_toml("strength = 4.0\n[post]\ngamma = 2.2").unwrap();
//! assert_eq!(s.method, Method::Combined);
//! assert_eq!(s.strength, 4.0);
//! assert_eq!(s.post.gamma, 2.2);
//! assert_eq!(s.step, 1.0);
//! assert_eq!(Settings::from_toml(&s.to_toml()).unwrap(), s);
//! ```

mod error;
mod method;

pub mod batch;
pub mod decide;
pub mod evidence;
pub mod files;
pub mod height_map;
pub mod naming;
pub mod outputs;
pub mod process;
pub mod run;
pub mod settings;
pub mod stages;

pub use decide::{
    decide_convention, resolve_convention, resolve_wrap, AxisDecision, ConventionDecision,
    WrapDecision,
};
pub use error::PipelineError;
pub use method::Method;
pub use outputs::{
    check_output_files, check_output_format, check_output_formats, check_output_sizes, encode_ao,
    encode_height, write_ao, write_height, OutputKind, OutputPaths,
};
pub use process::{
    bake_normals, height_of_normals, process_file, process_file_checked, process_file_report,
    process_file_with_extras, process_height_report, Baked, RunReport,
};
pub use run::{
    compute, compute_ao, compute_covered, compute_height, compute_height_report,
    compute_with_height, Extras, NormalSource, Outputs,
};
pub use settings::{
    ConventionSetting, DdsFormatSetting, OrAuto, OutputSettings, PostSettings, Settings, Spec,
    Value, WrapSetting,
};

//! Everything that can go wrong in the pipeline, one sentence each.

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

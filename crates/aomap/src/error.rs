//! Typed errors of the core library.

/// Everything the core library can refuse.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The image has no texels (zero width or height).
    #[error("the image is empty ({width}x{height})")]
    EmptyImage { width: usize, height: usize },

    /// A buffer does not hold `width * height * channels` values.
    #[error("buffer holds {actual} values, expected {expected} for the given size and channels")]
    BufferSize { expected: usize, actual: usize },

    /// A single-channel image was given where a normal map is expected.
    #[error("single-channel image: this looks like a height or grey map, not a normal map")]
    SingleChannel,

    /// Any other channel count that cannot be a normal map.
    #[error("{0} channels per texel cannot be a normal map (expected 2, 3 or 4)")]
    UnsupportedChannels(usize),

    /// Two maps that must have the same size do not (`found` against the `expected` one).
    #[error(
        "the maps differ in size: {}x{} against {}x{}",
        found.0,
        found.1,
        expected.0,
        expected.1
    )]
    SizeMismatch {
        expected: (usize, usize),
        found: (usize, usize),
    },

    /// A parameter is outside its valid range.
    #[error("invalid {name} = {value}: {reason}")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        reason: &'static str,
    },

    /// The observer of the computation asked it to stop ([`crate::progress::Observer::cancelled`]).
    #[error("the computation was cancelled")]
    Cancelled,
}

/// `Result` with the core library's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

/// Checks that `value` is finite and strictly positive.
pub(crate) fn require_positive(name: &'static str, value: f64) -> Result<()> {
    if !value.is_finite() {
        return Err(Error::InvalidParameter {
            name,
            value,
            reason: "must be a finite number",
        });
    }
    if value <= 0.0 {
        return Err(Error::InvalidParameter {
            name,
            value,
            reason: "must be greater than zero",
        });
    }
    Ok(())
}

/// Checks that `value` is finite.
pub(crate) fn require_finite(name: &'static str, value: f64) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name,
            value,
            reason: "must be a finite number",
        })
    }
}

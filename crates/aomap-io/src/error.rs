//! The error type of the crate: the file concerned and the reason.
//!
//! The format modules report an [`IoErrorKind`] alone; the layer that knows which file it is
//! working on (reading, writing, packing) pairs it with the path. The messages name no front
//! end's options: a command line or a web page adds its own hints where it shows them.

use std::fmt;
use std::io;
use std::path::{Path, PathBuf};

/// Every failure of this crate: the file concerned and the reason. `Display` gives one line,
/// `PATH: reason`.
#[derive(Debug)]
pub struct IoError {
    path: PathBuf,
    kind: IoErrorKind,
}

/// Why an [`IoError`] happened.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoErrorKind {
    /// The input file does not exist.
    #[error("no such file")]
    NotFound,
    /// The input exists but cannot be read (permissions, a directory, an I/O error).
    #[error("cannot read: {0}")]
    Unreadable(#[source] io::Error),
    /// The contents are not those of any known image format.
    #[error("not an image (unrecognised file contents)")]
    NotAnImage,
    /// The file is truncated or its data is invalid; the detail says how.
    #[error("truncated or corrupt image: {0}")]
    Corrupt(String),
    /// A recognised format, or a feature of one, that is not read; the detail says which.
    #[error("unsupported image format: {0}")]
    UnsupportedFormat(String),
    /// A grey image (height, AO, roughness), not a normal map.
    #[error("single-channel image: this looks like a height or grey map, not a normal map")]
    SingleChannel,
    /// The header claims more texels than the pixel budget allows.
    #[error("too many pixels: {width}x{height} exceeds the limit of {max} texels")]
    TooManyPixels { width: u64, height: u64, max: u64 },
    /// The output exists and replacing it was not asked for.
    #[error("output exists")]
    OutputExists,
    /// The output's folder does not exist.
    #[error("output directory does not exist")]
    OutputDirMissing,
    /// The output cannot be written (permissions, a full disk, a folder in the way).
    #[error("cannot write: {0}")]
    OutputNotWritable(#[source] io::Error),
    /// The output's format cannot hold this data, or the packing target is unsuitable; the
    /// detail says why.
    #[error("unsupported output: {0}")]
    UnsupportedOutput(String),
    /// The decoded data is refused by the core library.
    #[error("{0}")]
    Invalid(#[source] aomap::Error),
}

impl IoError {
    /// The error `kind` about the file at `path`.
    pub fn new(path: impl Into<PathBuf>, kind: IoErrorKind) -> Self {
        Self {
            path: path.into(),
            kind,
        }
    }

    /// The file the error is about.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Why it happened.
    pub fn kind(&self) -> &IoErrorKind {
        &self.kind
    }

    /// The reason, taken out of the error.
    pub fn into_kind(self) -> IoErrorKind {
        self.kind
    }

    /// The same error about another file (encoders report errors before a path is known).
    pub fn with_path(mut self, path: &Path) -> Self {
        self.path = path.to_path_buf();
        self
    }
}

impl fmt::Display for IoError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.kind)
    }
}

impl std::error::Error for IoError {
    /// The underlying I/O or core-library error, when there is one.
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        std::error::Error::source(&self.kind)
    }
}

impl IoErrorKind {
    /// The reason for an I/O error met while reading: running out of data, or data a decoder
    /// rejects through `std::io`, is a truncated or corrupt file; anything else is the file
    /// being unreadable.
    pub(crate) fn reading(error: io::Error) -> Self {
        match error.kind() {
            io::ErrorKind::UnexpectedEof => {
                IoErrorKind::Corrupt("unexpected end of file (truncated)".to_string())
            }
            io::ErrorKind::InvalidData | io::ErrorKind::InvalidInput | io::ErrorKind::Other => {
                IoErrorKind::Corrupt(error.to_string())
            }
            _ => IoErrorKind::Unreadable(error),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::error::Error;

    #[test]
    fn one_line_with_the_path() {
        let e = IoError::new("a/b.png", IoErrorKind::OutputExists);
        assert_eq!(e.to_string(), "a/b.png: output exists");
        assert_eq!(e.path(), Path::new("a/b.png"));
        let e = e.with_path(Path::new("c.png"));
        assert_eq!(e.to_string(), "c.png: output exists");
        let e = IoError::new(
            "big.png",
            IoErrorKind::TooManyPixels {
                width: 5,
                height: 4,
                max: 16,
            },
        );
        assert_eq!(
            e.to_string(),
            "big.png: too many pixels: 5x4 exceeds the limit of 16 texels"
        );
    }

    #[test]
    fn the_source_is_the_underlying_error() {
        let e = IoError::new(
            "x.png",
            IoErrorKind::Unreadable(io::Error::other("permission denied")),
        );
        assert_eq!(e.to_string(), "x.png: cannot read: permission denied");
        assert_eq!(e.source().unwrap().to_string(), "permission denied");
        assert!(IoError::new("x.png", IoErrorKind::NotFound)
            .source()
            .is_none());
    }

    #[test]
    fn reading_errors() {
        let eof = io::Error::from(io::ErrorKind::UnexpectedEof);
        assert!(matches!(IoErrorKind::reading(eof), IoErrorKind::Corrupt(_)));
        let denied = io::Error::from(io::ErrorKind::PermissionDenied);
        assert!(matches!(
            IoErrorKind::reading(denied),
            IoErrorKind::Unreadable(_)
        ));
    }
}

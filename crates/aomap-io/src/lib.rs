//! # aomap-io — image formats for aomap
//!
//! Reads tangent-space normal maps (PNG 8/16-bit, JPEG, TGA, TIFF 8/16/32f, BMP, WebP, OpenEXR,
//! DDS uncompressed/BC1/BC2/BC3/DXT5nm/BC5/BC7) into [`aomap::NormalMap`] and writes
//! [`aomap::ScalarMap`]s (AO, height) as PNG 8/16-bit, TIFF 8/16, TGA 8, single-channel OpenEXR
//! or DDS (BC4, R8, R16 with mips); see [`dds`] for the DDS rules. Writes are atomic (temporary file renamed into
//! place) and never replace an existing file unless asked.
//!
//! API contract (used by the CLI and, later, the web server):
//!
//! * [`ReadOptions`], [`read_normal_map`], [`decode_normal_map`], [`read_packed_normals`],
//!   [`decode_packed_normals`]
//! * [`OutputFormat`], [`BitDepth`], [`Compression`], [`WriteOptions`]
//! * [`encode_scalar_map`], [`write_scalar_map`], [`encode_normal_map`], [`write_normal_map`]
//! * [`is_supported_input`], [`INPUT_EXTENSIONS`]
//! * [`pack_into`], [`encode_pack`], [`check_pack_target`], [`Channel`]: the AO into one channel
//!   of an RGB(A) texture
//! * [`IoError`]: every failure names the file and the reason.
//!
//! ## Reading
//!
//! * The format comes from the file's contents, never its extension (TGA, which has no magic
//!   number, is recognised by a plausible header).
//! * Samples are kept as stored: 8-bit as `u8`, 16-bit as `u16`, float as `f32`, with no sRGB
//!   decoding (normal maps are linear data). [`read_packed_normals`] keeps that compact buffer;
//!   [`read_normal_map`] unpacks it into `f32` planes.
//! * RGB and RGBA are normal maps (alpha ignored). Two channels (grey + alpha images, OpenEXR
//!   files with only R and G) are RG normal maps with `z = sqrt(max(0, 1 − x² − y²))`.
//!   Single-channel images, and RGB images whose channels are equal in every texel, are grey
//!   maps and are refused with [`IoError::SingleChannel`].
//! * Float data with any negative component is taken as signed `[−1, 1]`, otherwise as encoded
//!   like integer data (`n = 2c − 1`).
//! * The header's dimensions are checked against [`ReadOptions::max_pixels`] before the pixel
//!   buffer is allocated, and decoder allocations are capped in proportion to that budget.
//! * A truncated file is refused with [`IoError::Corrupt`]. For JPEG, whose decoder fills a cut
//!   image with grey and succeeds, this means the data must reach the end-of-image marker
//!   (bytes after it are ignored; a file lacking only that marker is refused too, see the
//!   `jpeg` module).
//!
//! ## Writing
//!
//! Encoding happens in memory; the bytes go to a temporary file in the destination directory
//! that is then renamed over the destination, so readers never see a partial file and a failed
//! write leaves nothing behind.

use std::path::{Path, PathBuf};

use aomap::Convention;

pub mod dds;
mod detect;
mod exr_read;
mod jpeg;
mod mask;
mod pack;
mod read;
mod tga;
mod write;

pub use dds::{encode_bc4_block, DdsFormat};
pub use mask::read_mask;
pub use pack::{check_pack_target, encode_pack, pack_into, Channel, NEW_FILE_DEFAULTS};
pub use read::{decode_normal_map, decode_packed_normals, read_normal_map, read_packed_normals};
pub use write::{
    check_destination, encode_normal_map, encode_scalar_map, stage_file, write_normal_map,
    write_scalar_map, EXR_SCALAR_CHANNEL,
};

/// Default pixel budget: inputs whose header claims more texels are refused before decoding.
pub const DEFAULT_MAX_PIXELS: u64 = 1 << 30;

/// File extensions (lowercase) recognised as normal-map inputs when scanning directories.
pub const INPUT_EXTENSIONS: &[&str] = &[
    "png", "jpg", "jpeg", "tga", "tif", "tiff", "bmp", "webp", "exr", "dds",
];

/// Every failure of this crate. `Display` gives one line naming the file and the reason.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    #[error("{}: no such file", path.display())]
    NotFound { path: PathBuf },
    #[error("{}: cannot read: {source}", path.display())]
    Unreadable {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: not an image (unrecognised file contents)", path.display())]
    NotAnImage { path: PathBuf },
    #[error("{}: truncated or corrupt image: {detail}", path.display())]
    Corrupt { path: PathBuf, detail: String },
    #[error("{}: unsupported image format: {detail}", path.display())]
    UnsupportedFormat { path: PathBuf, detail: String },
    #[error("{}: single-channel image: this looks like a height or grey map, not a normal map", path.display())]
    SingleChannel { path: PathBuf },
    #[error("{}: too many pixels: {width}x{height} exceeds the limit of {max} (see --max-pixels)", path.display())]
    TooManyPixels {
        path: PathBuf,
        width: u64,
        height: u64,
        max: u64,
    },
    #[error("{}: output exists (use --overwrite to replace it)", path.display())]
    OutputExists { path: PathBuf },
    #[error("{}: output directory does not exist", path.display())]
    OutputDirMissing { path: PathBuf },
    #[error("{}: cannot write: {source}", path.display())]
    OutputNotWritable {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: unsupported output: {detail}", path.display())]
    UnsupportedOutput { path: PathBuf, detail: String },
    #[error("{}: {source}", path.display())]
    Invalid {
        path: PathBuf,
        #[source]
        source: aomap::Error,
    },
}

impl IoError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            IoError::NotFound { path }
            | IoError::Unreadable { path, .. }
            | IoError::NotAnImage { path }
            | IoError::Corrupt { path, .. }
            | IoError::UnsupportedFormat { path, .. }
            | IoError::SingleChannel { path }
            | IoError::TooManyPixels { path, .. }
            | IoError::OutputExists { path }
            | IoError::OutputDirMissing { path }
            | IoError::OutputNotWritable { path, .. }
            | IoError::UnsupportedOutput { path, .. }
            | IoError::Invalid { path, .. } => path,
        }
    }

    /// The same error about another file (encoders report errors before a path is known).
    pub fn with_path(mut self, new: &Path) -> Self {
        match &mut self {
            IoError::NotFound { path }
            | IoError::Unreadable { path, .. }
            | IoError::NotAnImage { path }
            | IoError::Corrupt { path, .. }
            | IoError::UnsupportedFormat { path, .. }
            | IoError::SingleChannel { path }
            | IoError::TooManyPixels { path, .. }
            | IoError::OutputExists { path }
            | IoError::OutputDirMissing { path }
            | IoError::OutputNotWritable { path, .. }
            | IoError::UnsupportedOutput { path, .. }
            | IoError::Invalid { path, .. } => *path = new.to_path_buf(),
        }
        self
    }
}

/// How inputs are decoded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReadOptions {
    /// Green-channel convention of the input (DirectX maps have y negated on load).
    pub convention: Convention,
    /// Refuse inputs whose header claims more than this many texels, before allocating.
    pub max_pixels: u64,
}

impl Default for ReadOptions {
    fn default() -> Self {
        Self {
            convention: Convention::OpenGl,
            max_pixels: DEFAULT_MAX_PIXELS,
        }
    }
}

/// Output container, chosen from the output path's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputFormat {
    Png,
    Tiff,
    Tga,
    Exr,
    /// DirectDraw Surface with a full mip chain, BC4 or uncompressed R8/R16 ([`DdsFormat`]).
    Dds,
}

/// Bits per channel of integer outputs (EXR is always 32-bit float).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum BitDepth {
    #[default]
    Eight,
    Sixteen,
}

/// PNG (deflate) compression effort. Only PNG outputs are affected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Compression {
    /// The PNG encoder's fast mode (a deflate implementation tuned for PNG rows): 10–50× faster
    /// than the default zlib level for files only ~5% larger. AO maps are written often and
    /// read rarely, so this is the default.
    #[default]
    Fast,
    /// A balanced zlib level.
    Default,
    /// The highest zlib level: slowest, smallest files.
    Best,
}

/// How outputs are encoded and written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WriteOptions {
    pub bits: BitDepth,
    pub compression: Compression,
    /// Replace an existing output file.
    pub overwrite: bool,
    /// Encoding of DDS outputs; `None` picks BC4 for 8-bit and R16 for 16-bit output.
    pub dds: Option<DdsFormat>,
}

impl WriteOptions {
    /// The DDS encoding these options ask for.
    pub fn dds_format(&self) -> DdsFormat {
        self.dds.unwrap_or(match self.bits {
            BitDepth::Eight => DdsFormat::Bc4,
            BitDepth::Sixteen => DdsFormat::R16,
        })
    }
}

/// True when `path` has one of [`INPUT_EXTENSIONS`] (case-insensitive).
pub fn is_supported_input(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .map(|e| INPUT_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
        .unwrap_or(false)
}

//! One module per image format, each with its decoder and its encoder.
//!
//! Decoders produce, and encoders consume, the crate's raw image (interleaved samples of the
//! file's own type, rows from the top); they report failures as an [`IoErrorKind`] alone, and
//! the reading and writing layers above (which know the file) add the path. The formats know
//! nothing of the layers above; [`tga`] and [`jpeg`] decode through [`raster`].
//!
//! * [`png`]: PNG input, the common case inflated and unfiltered on two threads, the rest
//!   through [`raster`];
//! * [`raster`]: what the `image` crate reads and writes (PNG, TIFF, BMP, WebP; TGA and JPEG
//!   decoding), and packing into PNG, TGA and TIFF files;
//! * [`tga`]: TGA output with packets that stay within rows, and packing that keeps the header;
//! * [`jpeg`]: JPEG input, refused when truncated;
//! * [`exr`]: OpenEXR input (RG or RGB channels, layers) and single-channel or RGB output;
//! * [`dds`]: DirectDraw Surface input (uncompressed, BC1–BC7) and BC4/R8/R16 output with mips.

use aomap::ScalarMap;

use crate::error::IoErrorKind;
use crate::options::Channel;

pub mod dds;
pub mod exr;
pub mod jpeg;
pub mod png;
pub mod raster;
pub mod tga;

/// What an existing file offers for packing, from its header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Packable {
    pub(crate) width: usize,
    pub(crate) height: usize,
    /// The number of channels the file has (for messages).
    pub(crate) count: usize,
    /// Which of R, G, B, A can be written.
    pub(crate) channels: [bool; 4],
}

/// The refusal of a packing target of `w` × `h` for an AO map of `ao_w` × `ao_h`.
pub(crate) fn size_mismatch(w: usize, h: usize, ao_w: usize, ao_h: usize) -> IoErrorKind {
    IoErrorKind::UnsupportedOutput(format!(
        "is {w}x{h} but the AO map is {ao_w}x{ao_h}: packing needs equal sizes"
    ))
}

/// Refuses a packing target whose size is not that of `ao`.
pub(crate) fn check_size(w: usize, h: usize, ao: &ScalarMap) -> Result<(), IoErrorKind> {
    if (w, h) == (ao.width(), ao.height()) {
        Ok(())
    } else {
        Err(size_mismatch(w, h, ao.width(), ao.height()))
    }
}

/// The refusal of a packing target without the requested channel.
pub(crate) fn no_channel(channel: Channel, channels: usize) -> IoErrorKind {
    IoErrorKind::UnsupportedOutput(format!(
        "has {channels} channels, no '{channel}' channel to pack into"
    ))
}

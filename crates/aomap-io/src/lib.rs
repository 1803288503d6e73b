//! # aomap-io — image formats for aomap
//!
//! Reads tangent-space normal maps (PNG 8/16-bit, JPEG, TGA, TIFF 8/16/32f, BMP, WebP, OpenEXR,
//! DDS uncompressed/BC1/BC2/BC3/DXT5nm/BC5/BC7) into [`aomap::NormalMap`] and writes
//! [`aomap::ScalarMap`]s (AO, height) as PNG 8/16-bit, TIFF 8/16, TGA 8, single-channel OpenEXR
//! or DDS (BC4, R8, R16 with mips); see [`formats::dds`] for the DDS rules. Writes are atomic
//! (temporary file renamed into place) and never replace an existing file unless asked.
//!
//! API contract (used by the CLI and, later, the web server):
//!
//! * [`ReadOptions`], [`read_normal_map`], [`decode_normal_map`], [`read_packed_normals`],
//!   [`decode_packed_normals`]
//! * [`OutputFormat`], [`BitDepth`], [`Compression`], [`DdsFormat`], [`WriteOptions`]
//! * [`encode_scalar_map`], [`write_scalar_map`], [`encode_normal_map`], [`write_normal_map`]
//! * [`is_supported_input`], [`INPUT_EXTENSIONS`]
//! * [`pack_into`], [`encode_pack`], [`check_pack_target`], [`Channel`]: the AO into one channel
//!   of an RGB(A) texture
//! * [`IoError`]: every failure names the file ([`IoError::path`]) and the reason
//!   ([`IoError::kind`], an [`IoErrorKind`]). The messages name no front end's options; a
//!   command line or a server adds its own hints.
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
//!   maps and are refused with [`IoErrorKind::SingleChannel`].
//! * Float data with any finite negative component is taken as signed `[−1, 1]`, otherwise as
//!   encoded like integer data (`n = 2c − 1`). NaN and ±∞ components decode as 0 (and do not
//!   count for that choice); a texel left with no direction is treated as facing straight out
//!   of the surface by the AO methods.
//! * The header's dimensions are checked against [`ReadOptions::max_pixels`] before the pixel
//!   buffer is allocated, and decoder allocations are capped in proportion to that budget.
//! * PNG, the format most normal maps come in, is decoded on two threads when it is the usual
//!   kind (8- or 16-bit RGB, RGBA or grey + alpha, not interlaced): one inflates the data, the
//!   other reverses the row filters ([`formats::png`]); other PNGs, and the other formats,
//!   decode on the calling thread.
//! * A truncated file is refused with [`IoErrorKind::Corrupt`]. For JPEG, whose decoder fills a cut
//!   image with grey and succeeds, this means the data must reach the end-of-image marker
//!   (bytes after it are ignored; a file lacking only that marker is refused too, see the
//!   [`formats::jpeg`] module).
//!
//! ## Writing
//!
//! Encoding happens in memory; the bytes go to a temporary file in the destination directory
//! that is then renamed over the destination, so readers never see a partial file and a failed
//! write leaves nothing behind.
//!
//! ## Layout
//!
//! Dependencies run one way, from the entry points down:
//!
//! * `read` (sniffing, with `detect`, and dispatch to a decoder), `write` (the output format and
//!   dispatch to an encoder), `pack` (channel packing) and `mask` (validity masks);
//! * `files`: opening inputs, and the atomic writes;
//! * [`formats`]: one module per format, each with its decoder and its encoder;
//! * `raw`: the decoded image every decoder produces and every encoder consumes; `options` and
//!   `error`: the settings and the error type.

mod detect;
mod error;
mod files;
pub mod formats;
mod mask;
mod options;
mod pack;
mod raw;
mod read;
mod write;

pub use error::{IoError, IoErrorKind};
pub use files::{check_destination, remove_stale_temporaries, stage_file};
pub use formats::dds::encode_bc4_block;
pub use formats::exr::EXR_SCALAR_CHANNEL;
pub use mask::{decode_grey_map, decode_mask_bytes, read_height_map, read_mask};
pub use options::{
    BitDepth, Channel, Compression, DdsFormat, ReadOptions, WriteOptions, DEFAULT_MAX_PIXELS,
};
pub use pack::{check_pack_target, encode_pack, pack_into, NEW_FILE_DEFAULTS};
pub use read::{
    decode_normal_map, decode_packed_normals, is_supported_input, read_normal_map,
    read_packed_normals, INPUT_EXTENSIONS,
};
pub use write::{
    encode_normal_map, encode_scalar_map, write_normal_map, write_scalar_map, OutputFormat,
};

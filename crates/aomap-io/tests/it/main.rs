//! The format tests, one binary: reading every supported format, writing and round trips
//! through independent decoders, DDS, channel packing, error reports, hostile inputs and headers
//! claiming enormous sizes (with a counting allocator measuring what decoding them takes), and
//! the inputs the fuzz targets found.

mod alloc_count;
mod common;
mod dds;
mod errors;
mod fuzz_finds;
mod huge_headers;
mod odd_inputs;
mod pack;
mod png_input;
mod read_formats;
mod robustness;
mod write_formats;

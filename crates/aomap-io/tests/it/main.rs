//! The format tests, one binary: reading every supported format, writing and round trips
//! through independent decoders, DDS, channel packing, error reports and hostile inputs.

mod common;
mod dds;
mod errors;
mod pack;
mod read_formats;
mod robustness;
mod write_formats;

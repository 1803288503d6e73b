//! DDS: an input that starts with `DDS ` as it is; any other as a small surface whose header
//! (every BC variant, the uncompressed formats) is built from its first bytes (`aomap_fuzz::dds`).
//! Decoded as `decode` checks it (normal map and height map).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| aomap_fuzz::check_decode(&aomap_fuzz::dds(data)));

//! OpenEXR: any bytes after the magic number (added when missing), to the decoders as
//! `decode` checks them (normal map and height map).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| aomap_fuzz::check_decode(&aomap_fuzz::exr(data)));

//! TIFF (8/16-bit and float, either byte order): any bytes after a TIFF header (added when
//! missing), to the decoders as `decode` checks them (normal map and height map).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| aomap_fuzz::check_decode(&aomap_fuzz::tiff(data)));

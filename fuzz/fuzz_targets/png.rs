//! PNG: any bytes after the signature (added when missing), every chunk's CRC made right, to
//! the decoders as `decode` checks them (normal map and height map).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| aomap_fuzz::check_decode(&aomap_fuzz::png(data)));

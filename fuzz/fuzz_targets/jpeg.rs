//! JPEG: any bytes after the start-of-image marker (added when missing), to the decoders as
//! `decode` checks them (normal map and height map).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| aomap_fuzz::check_decode(&aomap_fuzz::jpeg(data)));

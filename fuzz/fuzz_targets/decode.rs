//! Every image decoder behind the format sniffer (PNG, JPEG, TGA, TIFF incl. float, BMP, WebP,
//! OpenEXR, DDS with every BC variant), as a normal map and as a height map: no panic, no
//! allocation beyond the pixel budget, and a decoded map of the size the budget allows.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| aomap_fuzz::check_decode(data));

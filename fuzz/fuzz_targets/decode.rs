//! Every image decoder behind the format sniffer (PNG, JPEG, TGA, TIFF incl. float, BMP, WebP,
//! OpenEXR, DDS with every BC variant), as a normal map and as a height map: no panic, no
//! allocation beyond the pixel budget, and a decoded map of the size the budget allows.
#![no_main]

use std::path::Path;

use aomap_io::ReadOptions;
use libfuzzer_sys::fuzz_target;

/// A budget small enough that a header claiming more is refused before allocation.
const MAX_PIXELS: u64 = 1 << 20;

fuzz_target!(|data: &[u8]| {
    let opts = ReadOptions {
        max_pixels: MAX_PIXELS,
        ..Default::default()
    };
    if let Ok(map) = aomap_io::decode_packed_normals(data, Path::new("fuzz"), &opts) {
        assert!((map.width() * map.height()) as u64 <= MAX_PIXELS);
        let planes = map.to_normal_map();
        assert!(planes
            .x()
            .iter()
            .chain(planes.y())
            .chain(planes.z())
            .all(|v| v.is_finite()));
    }
    if let Ok(map) = aomap_io::decode_grey_map(data, Path::new("fuzz"), &opts) {
        assert!((map.width() * map.height()) as u64 <= MAX_PIXELS);
    }
});

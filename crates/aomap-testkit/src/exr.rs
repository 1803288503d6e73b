//! An OpenEXR reader independent of the one under test (the `exr` crate's own API).

use std::path::Path;

/// Reads a single-channel EXR: (width, height, channel names, values).
pub fn read_exr_scalar(path: &Path) -> (usize, usize, Vec<String>, Vec<f32>) {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .unwrap();
    let layer = image.layer_data;
    let names = layer
        .channel_data
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    let values = layer.channel_data.list[0]
        .sample_data
        .values_as_f32()
        .collect();
    (layer.size.width(), layer.size.height(), names, values)
}

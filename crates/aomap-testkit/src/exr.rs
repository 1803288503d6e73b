//! An OpenEXR reader independent of the one under test (the `exr` crate's own API).

use std::path::Path;

/// One OpenEXR file's first layer as the `exr` crate decodes it: its size and, per channel in
/// the file's order, the name and the sample bits (`f32` bits; half floats widened to their 16
/// bits, integer samples as they are), so that NaN payloads and signed zeros compare too.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ExrTexels {
    pub width: usize,
    pub height: usize,
    pub channels: Vec<(String, Vec<u32>)>,
}

impl ExrTexels {
    /// The channel `name`'s samples as `f32` (meaningful for 32-bit float channels only).
    pub fn f32(&self, name: &str) -> Option<Vec<f32>> {
        let (_, bits) = self.channels.iter().find(|(n, _)| n == name)?;
        Some(bits.iter().map(|&b| f32::from_bits(b)).collect())
    }

    /// The channels' names, in the file's order.
    pub fn names(&self) -> Vec<String> {
        self.channels.iter().map(|(n, _)| n.clone()).collect()
    }
}

/// Decodes the first layer of the OpenEXR file in `bytes`.
pub fn decode_exr(bytes: &[u8]) -> Result<ExrTexels, String> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_buffered(std::io::Cursor::new(bytes))
        .map_err(|e| e.to_string())?;
    let layer = image.layer_data;
    let channels = layer
        .channel_data
        .list
        .iter()
        .map(|c| {
            let bits = match &c.sample_data {
                FlatSamples::F16(v) => v.iter().map(|h| u32::from(h.to_bits())).collect(),
                FlatSamples::F32(v) => v.iter().map(|f| f.to_bits()).collect(),
                FlatSamples::U32(v) => v.clone(),
            };
            (c.name.to_string(), bits)
        })
        .collect();
    Ok(ExrTexels {
        width: layer.size.width(),
        height: layer.size.height(),
        channels,
    })
}

/// Reads the first layer of the OpenEXR file at `path`.
pub fn read_exr(path: &Path) -> Result<ExrTexels, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    decode_exr(&bytes).map_err(|e| format!("{}: {e}", path.display()))
}

/// Reads an EXR of `f32` channels: (width, height, channel names, the first channel's values).
pub fn read_exr_scalar(path: &Path) -> (usize, usize, Vec<String>, Vec<f32>) {
    let texels = read_exr(path).unwrap();
    let names = texels.names();
    let values = texels.f32(&names[0]).unwrap();
    (texels.width, texels.height, names, values)
}

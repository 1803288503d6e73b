//! A deliberately naive, strict TGA reader, written from the Truevision TGA 2.0 specification
//! for the tests alone.
//!
//! It checks the TGA files aomap writes without going through the `image` crate, which aomap
//! reads TGA with and which accepts run-length packets that cross scan lines. This reader
//! refuses them, as the specification requires and as strict readers such as Pillow do. It
//! reads only true-colour and grey images of 8, 16, 24 or 32 bits, raw or run-length encoded,
//! and makes no attempt at speed.

/// A decoded TGA file.
#[derive(Debug)]
pub struct StrictTga {
    pub width: usize,
    pub height: usize,
    /// 1 (grey), 2 (grey + alpha), 3 (RGB) or 4 (RGBA).
    pub channels: usize,
    /// Rows from the top, texels from the left, channels in R, G, B, A (or grey, alpha) order.
    pub pixels: Vec<u8>,
    pub image_type: u8,
    pub depth: u8,
    pub descriptor: u8,
    pub id: Vec<u8>,
    /// Where the pixel data ends in the file.
    pub data_end: usize,
}

/// Decodes `bytes`, refusing anything the specification does not allow.
pub fn read_strict_tga(bytes: &[u8]) -> Result<StrictTga, String> {
    if bytes.len() < 18 {
        return Err("shorter than the 18-byte header".into());
    }
    let id_length = bytes[0] as usize;
    let colour_map_type = bytes[1];
    let image_type = bytes[2];
    let map_length = u16::from_le_bytes([bytes[5], bytes[6]]) as usize;
    let map_entry_bits = bytes[7] as usize;
    let width = u16::from_le_bytes([bytes[12], bytes[13]]) as usize;
    let height = u16::from_le_bytes([bytes[14], bytes[15]]) as usize;
    let depth = bytes[16];
    let descriptor = bytes[17];
    if descriptor & 0xC0 != 0 {
        return Err("descriptor bits 6-7 must be zero".into());
    }
    let grey = match image_type {
        2 | 10 => false,
        3 | 11 => true,
        other => return Err(format!("image type {other} is not read here")),
    };
    let channels = match (grey, depth) {
        (true, 8) => 1,
        (true, 16) => 2,
        (false, 24) => 3,
        (false, 32) => 4,
        _ => return Err(format!("depth {depth} for image type {image_type}")),
    };
    let alpha_bits = descriptor & 0x0F;
    let expected_alpha = if channels & 1 == 0 { 8 } else { 0 };
    if alpha_bits != expected_alpha && !(channels == 4 && alpha_bits == 0) {
        return Err(format!("{alpha_bits} alpha bits for {depth}-bit texels"));
    }
    let map_bytes = match colour_map_type {
        0 => 0,
        1 => map_length * map_entry_bits.div_ceil(8),
        other => return Err(format!("colour map type {other}")),
    };
    let mut pos = 18 + id_length + map_bytes;
    let id = bytes
        .get(18..18 + id_length)
        .ok_or("image ID runs past the end")?
        .to_vec();
    let bpp = channels;
    let row_len = width * bpp;
    // Texels in file order: each row decoded on its own, so no packet can cross a row.
    let mut file_rows = Vec::with_capacity(row_len * height);
    for row in 0..height {
        if image_type < 8 {
            let data = bytes
                .get(pos..pos + row_len)
                .ok_or(format!("raw data ends in row {row}"))?;
            file_rows.extend_from_slice(data);
            pos += row_len;
            continue;
        }
        let mut left = width;
        while left > 0 {
            let head = *bytes.get(pos).ok_or(format!("packets end in row {row}"))?;
            pos += 1;
            let count = (head & 0x7F) as usize + 1;
            if count > left {
                return Err(format!(
                    "a packet of {count} texels crosses the end of row {row} ({left} left)"
                ));
            }
            if head & 0x80 != 0 {
                let texel = bytes
                    .get(pos..pos + bpp)
                    .ok_or(format!("run packet cut in row {row}"))?;
                for _ in 0..count {
                    file_rows.extend_from_slice(texel);
                }
                pos += bpp;
            } else {
                let data = bytes
                    .get(pos..pos + count * bpp)
                    .ok_or(format!("raw packet cut in row {row}"))?;
                file_rows.extend_from_slice(data);
                pos += count * bpp;
            }
            left -= count;
        }
    }
    let top_down = descriptor & 0x20 != 0;
    let right_to_left = descriptor & 0x10 != 0;
    let mut pixels = vec![0u8; row_len * height];
    for y in 0..height {
        let fy = if top_down { y } else { height - 1 - y };
        for x in 0..width {
            let fx = if right_to_left { width - 1 - x } else { x };
            let src = &file_rows[(fy * width + fx) * bpp..][..bpp];
            let dst = &mut pixels[(y * width + x) * bpp..][..bpp];
            dst.copy_from_slice(src);
            if !grey {
                dst.swap(0, 2); // stored B, G, R(, A)
            }
        }
    }
    Ok(StrictTga {
        width,
        height,
        channels,
        pixels,
        image_type,
        depth,
        descriptor,
        id,
        data_end: pos,
    })
}

//! Recognising an image format from the first bytes of a file.
//!
//! The extension is never trusted: a `.png` that holds JPEG data is decoded as JPEG, and a file
//! without a recognisable signature is "not an image" whatever its name.

use std::io::{self, Read, Seek, SeekFrom};

use image::ImageFormat;

/// How many leading bytes the signatures below need (TGA's header is the longest: 18 bytes).
const HEAD_LEN: usize = 32;

/// What the first bytes of a file say it is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Detected {
    /// A format this crate decodes.
    Supported(ImageFormat),
    /// A recognised image format this crate does not decode (GIF, ICO, HDR, ...).
    Unsupported(ImageFormat),
    /// No known signature.
    Unknown,
}

/// Formats read as normal maps (each by its module in [`crate::formats`]; DDS is recognised by
/// its `DDS ` magic).
const SUPPORTED: &[ImageFormat] = &[
    ImageFormat::Png,
    ImageFormat::Jpeg,
    ImageFormat::Tga,
    ImageFormat::Tiff,
    ImageFormat::Bmp,
    ImageFormat::WebP,
    ImageFormat::OpenExr,
    ImageFormat::Dds,
];

/// The conventional name of a format, for messages: "PNG", "JPEG", "TGA", "TIFF", "BMP",
/// "WebP", "OpenEXR", "DDS", and for the others the upper-cased first extension ("GIF", "ICO").
pub(crate) fn format_name(format: ImageFormat) -> String {
    match format {
        ImageFormat::OpenExr => "OpenEXR".to_string(),
        ImageFormat::WebP => "WebP".to_string(),
        // Its first extension is "jpg".
        ImageFormat::Jpeg => "JPEG".to_string(),
        other => other
            .extensions_str()
            .first()
            .map(|e| e.to_ascii_uppercase())
            .unwrap_or_else(|| format!("{other:?}")),
    }
}

/// Classifies `head`, the first bytes of a file (fewer if the file is shorter).
pub(crate) fn detect(head: &[u8]) -> Detected {
    match image::guess_format(head) {
        Ok(format) if SUPPORTED.contains(&format) => Detected::Supported(format),
        Ok(format) => Detected::Unsupported(format),
        Err(_) if looks_like_tga(head) => Detected::Supported(ImageFormat::Tga),
        Err(_) => Detected::Unknown,
    }
}

/// Reads the first bytes of `reader` and classifies them, leaving the reader where it was.
pub(crate) fn detect_reader<R: Read + Seek>(reader: &mut R) -> io::Result<Detected> {
    let start = reader.stream_position()?;
    let mut head = [0u8; HEAD_LEN];
    let mut len = 0;
    while len < HEAD_LEN {
        match reader.read(&mut head[len..]) {
            Ok(0) => break,
            Ok(n) => len += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    reader.seek(SeekFrom::Start(start))?;
    Ok(detect(&head[..len]))
}

/// TGA has no magic number, so its 18-byte header is checked for plausibility instead: a
/// colour-map flag of 0 or 1, a known image type (colour-mapped, true-colour or grey, raw or
/// RLE), a colour-map entry size that exists when a map is present, non-zero dimensions and a
/// standard pixel depth. Random or text data passes these checks with a probability of about
/// one in a hundred thousand, and anything that passes still has to decode.
fn looks_like_tga(head: &[u8]) -> bool {
    if head.len() < 18 {
        return false;
    }
    let colour_map_type = head[1];
    let image_type = head[2];
    let map_entry_bits = head[7];
    let width = u16::from_le_bytes([head[12], head[13]]);
    let height = u16::from_le_bytes([head[14], head[15]]);
    let depth = head[16];
    let descriptor = head[17];
    let known_type = matches!(image_type, 1 | 2 | 3 | 9 | 10 | 11);
    let map_ok = match colour_map_type {
        0 => !matches!(image_type, 1 | 9),
        1 => matches!(map_entry_bits, 15 | 16 | 24 | 32),
        _ => false,
    };
    known_type
        && map_ok
        && width > 0
        && height > 0
        && matches!(depth, 8 | 15 | 16 | 24 | 32)
        // Bits 6–7 (the obsolete interleaving flag) are zero in every writer still in use.
        && descriptor & 0xC0 == 0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tga_header(image_type: u8, depth: u8) -> Vec<u8> {
        let mut h = vec![0u8; 18];
        h[2] = image_type;
        h[12..14].copy_from_slice(&4u16.to_le_bytes());
        h[14..16].copy_from_slice(&3u16.to_le_bytes());
        h[16] = depth;
        h
    }

    #[test]
    fn signatures() {
        assert_eq!(
            detect(b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR"),
            Detected::Supported(ImageFormat::Png)
        );
        assert_eq!(
            detect(b"\xff\xd8\xff\xe0"),
            Detected::Supported(ImageFormat::Jpeg)
        );
        assert_eq!(
            detect(b"v/1\x01\x02\0\0\0"),
            Detected::Supported(ImageFormat::OpenExr)
        );
        assert_eq!(
            detect(b"GIF89a\x01\0\x01\0"),
            Detected::Unsupported(ImageFormat::Gif)
        );
        assert_eq!(
            detect(b"DDS |\0\0\0\x07\x10\0\0"),
            Detected::Supported(ImageFormat::Dds)
        );
        assert_eq!(detect(b"hello, world"), Detected::Unknown);
        assert_eq!(detect(b""), Detected::Unknown);
    }

    #[test]
    fn tga_headers() {
        assert_eq!(
            detect(&tga_header(2, 24)),
            Detected::Supported(ImageFormat::Tga)
        );
        assert_eq!(
            detect(&tga_header(10, 32)),
            Detected::Supported(ImageFormat::Tga)
        );
        assert_eq!(detect(&tga_header(2, 7)), Detected::Unknown);
        assert_eq!(detect(&tga_header(4, 24)), Detected::Unknown);
        // Colour-mapped without a colour map (an image-ID length keeps it from looking like ICO).
        let mut h = tga_header(1, 8);
        h[0] = 3;
        assert_eq!(detect(&h), Detected::Unknown);
        h[1] = 1;
        h[7] = 24;
        assert_eq!(detect(&h), Detected::Supported(ImageFormat::Tga));
        assert_eq!(
            detect(b"This is a plain text file, not an image at all."),
            Detected::Unknown
        );
    }

    #[test]
    fn names() {
        assert_eq!(format_name(ImageFormat::Gif), "GIF");
        let supported: Vec<String> = SUPPORTED.iter().map(|&f| format_name(f)).collect();
        assert_eq!(
            supported,
            ["PNG", "JPEG", "TGA", "TIFF", "BMP", "WebP", "OpenEXR", "DDS"]
        );
    }
}

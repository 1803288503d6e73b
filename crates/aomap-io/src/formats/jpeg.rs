//! JPEG input: decoded by the `image` crate ([`super::raster`]) once the file is known to be
//! complete. (JPEG is never written: AO maps are not stored lossy.)
//!
//! The JPEG decoder is lenient by design: when the entropy-coded data runs out it fills the rest
//! of the image with mid-grey and reports success, as browsers do. For a normal map that is
//! silent damage (a grey normal is not a valid normal, and the AO computed from it is wrong), so
//! the file's structure is checked first: its marker segments are walked from the start-of-image
//! marker to the end-of-image (EOI) marker, skipping each segment by its length and each scan's
//! entropy-coded data up to the marker that ends it. A file whose bytes run out before an EOI is
//! truncated.
//!
//! * Anything after the EOI (trailing padding, appended junk, a second image) is ignored, as
//!   decoders do.
//! * Stray bytes between segments and `0xFF` fill bytes before a marker are skipped, as the
//!   decoder does.
//! * A file that lacks only its EOI is refused too. Its scan data may be complete, but nothing in
//!   the file tells it apart from one cut at the end of a scan (for a progressive JPEG, one that
//!   lost its later refinement scans) without decoding every block; every conforming encoder
//!   writes the marker, and a file without it has almost always been cut short.

use std::io::{BufRead, Cursor};

use image::ImageFormat;

use super::raster;
use crate::error::IoErrorKind;
use crate::raw::RawImage;

/// Marker codes (the byte after `0xFF`).
const SOI: u8 = 0xD8;
const EOI: u8 = 0xD9;
const SOS: u8 = 0xDA;
const TEM: u8 = 0x01;

/// Why a JPEG is incomplete, as the detail of [`IoErrorKind::Corrupt`].
pub(crate) const TRUNCATED: &str =
    "the file is cut short: the JPEG data ends before the image is complete \
     (no end-of-image marker)";

/// Decodes a JPEG after checking that the file is complete.
///
/// The decoder fills a truncated image with grey and succeeds, so the structure is checked
/// first ([`check_complete`]). The decoder reads the whole file into memory anyway; reading it
/// here first costs one more copy of the compressed data.
pub(crate) fn decode<R: BufRead>(mut reader: R, max_pixels: u64) -> Result<RawImage, IoErrorKind> {
    let mut bytes = Vec::new();
    reader
        .read_to_end(&mut bytes)
        .map_err(IoErrorKind::reading)?;
    check_complete(&bytes).map_err(|reason| IoErrorKind::Corrupt(reason.to_string()))?;
    raster::decode(Cursor::new(bytes.as_slice()), ImageFormat::Jpeg, max_pixels)
}

/// Markers that stand alone, without a length field: SOI, EOI, RST0–RST7 and TEM.
fn is_standalone(marker: u8) -> bool {
    matches!(marker, SOI | EOI | TEM | 0xD0..=0xD7)
}

/// Checks that `bytes`, a file starting with the JPEG signature, reaches its end-of-image
/// marker. `Err` holds the reason, for [`IoErrorKind::Corrupt`].
pub(crate) fn check_complete(bytes: &[u8]) -> Result<(), &'static str> {
    if bytes.len() < 2 || bytes[0] != 0xFF || bytes[1] != SOI {
        return Err("not a JPEG file (no start-of-image marker)");
    }
    let mut pos = 2;
    loop {
        // The next marker: skip stray bytes, then the 0xFF fill bytes that may precede it.
        while pos < bytes.len() && bytes[pos] != 0xFF {
            pos += 1;
        }
        while pos < bytes.len() && bytes[pos] == 0xFF {
            pos += 1;
        }
        let Some(&marker) = bytes.get(pos) else {
            return Err(TRUNCATED);
        };
        pos += 1;
        if marker == EOI {
            return Ok(());
        }
        if marker == 0x00 || is_standalone(marker) {
            // 0xFF00 outside scan data is a stray byte pair; the others carry no segment.
            continue;
        }
        let length = match bytes.get(pos..pos + 2) {
            Some(l) => usize::from(u16::from_be_bytes([l[0], l[1]])),
            None => return Err(TRUNCATED),
        };
        if length < 2 {
            return Err("corrupt JPEG data: a marker segment has an invalid length");
        }
        pos += length;
        if pos > bytes.len() {
            return Err(TRUNCATED);
        }
        if marker == SOS {
            pos = end_of_scan(bytes, pos).ok_or(TRUNCATED)?;
        }
    }
}

/// The position of the marker that ends the entropy-coded data starting at `pos`, or `None`
/// when the data runs to the end of the file. Inside scan data `0xFF00` is a stuffed `0xFF`
/// byte and `0xFFD0`–`0xFFD7` are restart markers, which belong to the scan.
fn end_of_scan(bytes: &[u8], mut pos: usize) -> Option<usize> {
    loop {
        let ff = pos + bytes.get(pos..)?.iter().position(|&b| b == 0xFF)?;
        match *bytes.get(ff + 1)? {
            0x00 | 0xD0..=0xD7 => pos = ff + 2,
            _ => return Some(ff),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SOI, an APP0-like segment, SOS with a 3-byte header, scan data, and what follows.
    fn file(scan: &[u8], tail: &[u8]) -> Vec<u8> {
        let mut f = vec![0xFF, SOI, 0xFF, 0xE0, 0x00, 0x04, b'J', b'F'];
        f.extend_from_slice(&[0xFF, SOS, 0x00, 0x03, 0x01]);
        f.extend_from_slice(scan);
        f.extend_from_slice(tail);
        f
    }

    #[test]
    fn complete_files() {
        assert_eq!(check_complete(&file(&[1, 2, 3], &[0xFF, EOI])), Ok(()));
        // Stuffed bytes and restart markers stay inside the scan; fill bytes precede the EOI.
        let scan = [1, 0xFF, 0x00, 2, 0xFF, 0xD3, 4, 0xFF, 0xFF];
        assert_eq!(check_complete(&file(&scan, &[0xFF, EOI])), Ok(()));
        // A second scan (progressive), then trailing junk after the EOI.
        let mut tail = vec![0xFF, SOS, 0x00, 0x03, 0x02, 9, 9, 0xFF, EOI];
        tail.extend_from_slice(b"junk\xff");
        assert_eq!(check_complete(&file(&[1], &tail)), Ok(()));
        // An EOI-looking pair inside a segment's payload does not end the file early.
        let f = [0xFF, SOI, 0xFF, 0xFE, 0x00, 0x04, 0xFF, EOI, 0xFF, EOI];
        assert_eq!(check_complete(&f), Ok(()));
    }

    #[test]
    fn truncated_files() {
        let whole = file(&[1, 0xFF, 0x00, 2, 0xFF, 0xD0, 3], &[0xFF, EOI]);
        for cut in 0..whole.len() {
            assert!(check_complete(&whole[..cut]).is_err(), "cut at {cut}");
        }
        // A segment whose length runs past the end of the file.
        assert_eq!(
            check_complete(&[0xFF, SOI, 0xFF, 0xE1, 0x10, 0x00, 1, 2]),
            Err(TRUNCATED)
        );
        assert!(check_complete(&[0xFF, SOI, 0xFF, 0xE1, 0x00, 0x01, 0xFF, EOI]).is_err());
    }
}

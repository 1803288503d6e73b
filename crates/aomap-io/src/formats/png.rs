//! PNG input. The common case, a non-interlaced 8- or 16-bit RGB, RGBA or grey-alpha image (how
//! normal maps are saved), is decoded on two threads; everything else goes to [`raster`].
//!
//! A PNG's image data is one zlib stream over the rows, each row a filter type byte and the
//! row's bytes filtered against the row above (ISO/IEC 15948, §9–10). Inflating the stream and
//! reversing the filters each take about half of a single-threaded decode. Here they overlap:
//!
//! * the calling thread reads the IDAT chunks, checks their CRCs, inflates them (`fdeflate`)
//!   into a small window and copies each whole row to its place in the image;
//! * another of rayon's workers, when one is free, reverses each row's filter in place as it
//!   arrives, against the row above, already reversed (and puts 16-bit samples in the
//!   machine's byte order once the row below has used them).
//!
//! The rows are handed over as disjoint mutable slices of the image through a channel, so the
//! two threads never share a byte.
//!
//! What this module does not handle it leaves to [`raster`] (the `image` crate), so that those
//! files decode, or are refused, exactly as before:
//! * palettes (`PLTE` before the data of an indexed image) and transparency (`tRNS`, which the
//!   `image` crate expands into an alpha channel);
//! * interlacing, bit depths below 8, grey without alpha (refused as single-channel there);
//! * a header chunk with a bad CRC, an unknown critical chunk, or anything else unexpected
//!   before the image data.
//!
//! Once the image data is reached, its failures are refused here: a bad CRC, an invalid or
//! truncated zlib stream, too few rows, an unknown filter type. As in the `png` crate's
//! defaults, the zlib stream's own checksum (Adler-32) is not checked (every chunk's CRC is),
//! and data after the last row is ignored.

use std::io::{BufRead, Seek, SeekFrom};
use std::sync::mpsc;

use aomap::PackedData;
use image::ImageFormat;

use super::raster;
use crate::error::IoErrorKind;
use crate::raw::{check_pixels, RawImage};

/// The eight bytes every PNG file starts with.
const SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', b'\r', b'\n', 0x1a, b'\n'];

/// The longest back-reference of a zlib stream: the window keeps at least this much of what
/// was inflated before.
const LOOKBACK: usize = 32 * 1024;

/// Room the window has for each call of the inflater beyond the look-back and one row:
/// small enough to stay in the second-level cache, large enough that the calls are few.
const INFLATE_ROOM: usize = 256 * 1024;

/// Compressed bytes staged for the inflater at a time.
const INPUT_BUFFER: usize = 64 * 1024;

/// Decodes a PNG file: the common case on two threads (see the module documentation), every
/// other PNG with [`raster::decode`].
pub(crate) fn decode<R: BufRead + Seek + Send>(
    mut reader: R,
    max_pixels: u64,
) -> Result<RawImage, IoErrorKind> {
    let start = reader.stream_position().map_err(IoErrorKind::reading)?;
    match Header::read(&mut reader) {
        Some(header) => {
            // Checked before the image is allocated; the other PNGs are checked, palette and
            // all, by `raster::decode` (`raster::check_png`).
            check_pixels(header.width as u64, header.height as u64, max_pixels)?;
            decode_rows(reader, &header)
        }
        None => {
            reader
                .seek(SeekFrom::Start(start))
                .map_err(IoErrorKind::reading)?;
            raster::decode(reader, ImageFormat::Png, max_pixels)
        }
    }
}

/// What the chunks before the image data say, for an image this module decodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Header {
    width: usize,
    height: usize,
    /// 2 (grey-alpha), 3 (RGB) or 4 (RGBA).
    channels: usize,
    /// Bytes per sample: 1 or 2.
    depth: usize,
    /// The length of the first IDAT chunk, whose header the reader has just passed.
    first_idat: u32,
}

impl Header {
    /// Reads the signature, the IHDR chunk and every chunk up to the first IDAT's header.
    /// `None` for anything this module leaves to the `image` crate.
    fn read<R: BufRead>(r: &mut R) -> Option<Header> {
        let mut signature = [0u8; 8];
        r.read_exact(&mut signature).ok()?;
        if signature != SIGNATURE {
            return None;
        }
        let (len, kind) = chunk_header(r)?;
        if &kind != b"IHDR" || len != 13 {
            return None;
        }
        let mut ihdr = [0u8; 13];
        r.read_exact(&mut ihdr).ok()?;
        let mut crc = crc32fast::Hasher::new();
        crc.update(&kind);
        crc.update(&ihdr);
        if read_u32(r)? != crc.finalize() {
            return None;
        }
        let be = |i: usize| u32::from_be_bytes([ihdr[i], ihdr[i + 1], ihdr[i + 2], ihdr[i + 3]]);
        let (width, height) = (be(0), be(4));
        let [depth, colour, compression, filter, interlace] = [8, 9, 10, 11, 12].map(|i| ihdr[i]);
        let channels = match colour {
            4 => 2,
            2 => 3,
            6 => 4,
            _ => return None,
        };
        let depth = match depth {
            8 => 1,
            16 => 2,
            _ => return None,
        };
        let valid_size = |n: u32| n > 0 && n <= i32::MAX as u32;
        if !(valid_size(width) && valid_size(height))
            || (compression, filter, interlace) != (0, 0, 0)
        {
            return None;
        }
        loop {
            let (len, kind) = chunk_header(r)?;
            if len > i32::MAX as u32 {
                return None;
            }
            if &kind == b"IDAT" {
                return Some(Header {
                    width: width as usize,
                    height: height as usize,
                    channels,
                    depth,
                    first_idat: len,
                });
            }
            // Critical chunks other than IDAT (a palette, or one unknown) and transparency are
            // the `image` crate's to handle.
            if kind[0].is_ascii_uppercase() || &kind == b"tRNS" {
                return None;
            }
            let mut crc = crc32fast::Hasher::new();
            crc.update(&kind);
            let mut left = len as usize;
            while left > 0 {
                let buf = r.fill_buf().ok()?;
                if buf.is_empty() {
                    return None;
                }
                let n = buf.len().min(left);
                crc.update(&buf[..n]);
                r.consume(n);
                left -= n;
            }
            if read_u32(r)? != crc.finalize() {
                return None;
            }
        }
    }

    /// Bytes of one row, without its filter type byte.
    fn row_bytes(&self) -> Option<usize> {
        self.width.checked_mul(self.channels * self.depth)
    }
}

/// A chunk's length and type.
fn chunk_header<R: BufRead>(r: &mut R) -> Option<(u32, [u8; 4])> {
    let len = read_u32(r)?;
    let mut kind = [0u8; 4];
    r.read_exact(&mut kind).ok()?;
    Some((len, kind))
}

fn read_u32<R: BufRead>(r: &mut R) -> Option<u32> {
    let mut b = [0u8; 4];
    r.read_exact(&mut b).ok()?;
    Some(u32::from_be_bytes(b))
}

fn corrupt(detail: impl Into<String>) -> IoErrorKind {
    IoErrorKind::Corrupt(detail.into())
}

/// Decodes the image data of `header`'s image, the reader just past the first IDAT chunk's
/// header: inflated on this thread, the filters reversed on another when one is free.
fn decode_rows<R: BufRead + Send>(reader: R, header: &Header) -> Result<RawImage, IoErrorKind> {
    let too_large = || corrupt("the PNG image is too large to address");
    let row_bytes = header.row_bytes().ok_or_else(too_large)?;
    let total = row_bytes.checked_mul(header.height).ok_or_else(too_large)?;
    let mut data = if header.depth == 1 {
        PackedData::U8(vec![0u8; total])
    } else {
        PackedData::U16(vec![0u16; total / 2])
    };
    let bytes: &mut [u8] = match &mut data {
        PackedData::U8(v) => v,
        PackedData::U16(v) => bytemuck::cast_slice_mut(v),
        PackedData::F32(_) => unreachable!("PNG samples are integers"),
    };
    let bpp = header.channels * header.depth;
    let (first, height) = (header.first_idat, header.height);
    let (tx, rx) = mpsc::channel();
    let rows = bytes.chunks_exact_mut(row_bytes);
    // The inflater runs on this thread; the unfiltering, which only ever waits for rows the
    // inflater is already producing, on another of rayon's workers when one is free (else
    // here, after the inflater: the rows queue up, nothing waits for them).
    let ((), unfiltered) = rayon::join(
        move || {
            if let Err(e) = inflate_rows(reader, first, row_bytes, rows, &tx) {
                // The receiver may have stopped already; then nobody needs the reason.
                let _ = tx.send(Err(e));
            }
        },
        move || unfilter_rows(&rx, height, bpp, header.depth == 2),
    );
    unfiltered?;
    Ok(RawImage {
        width: header.width,
        height: header.height,
        channels: header.channels,
        data,
    })
}

/// Reverses the filters of the `height` rows arriving through `rx`, each against the one
/// before, and with `wide` (16-bit samples) turns each row's samples, once the row below no
/// longer needs them as stored, from the file's order (most significant byte first) into the
/// machine's; then waits for the inflater's end, which may still report a broken file.
fn unfilter_rows(
    rx: &mpsc::Receiver<Result<FilteredRow<'_>, IoErrorKind>>,
    height: usize,
    bpp: usize,
    wide: bool,
) -> Result<(), IoErrorKind> {
    let native = |row: &mut [u8]| {
        if wide {
            for s in row.chunks_exact_mut(2) {
                let v = u16::from_be_bytes([s[0], s[1]]);
                s.copy_from_slice(&v.to_ne_bytes());
            }
        }
    };
    let mut above: Option<&mut [u8]> = None;
    for y in 0..height {
        let (filter, row) = match rx.recv() {
            Ok(Ok(row)) => row,
            Ok(Err(e)) => return Err(e),
            Err(_) => return Err(corrupt("the PNG image data ends early")),
        };
        unfilter(filter, bpp, above.as_deref(), row).map_err(|f| {
            corrupt(format!(
                "row {} of {height} of the PNG has the unknown filter type {f}",
                y + 1
            ))
        })?;
        if let Some(done) = above.replace(row) {
            native(done);
        }
    }
    if let Some(last) = above {
        native(last);
    }
    // After the last row the inflater reads the rest of the image data and ends, or tells why
    // the file is broken there.
    match rx.recv() {
        Ok(Err(e)) => Err(e),
        _ => Ok(()),
    }
}

/// The bytes of the image data: the contents of the IDAT chunks in a row, each chunk's CRC
/// checked at its end. The stream ends at the first chunk after them.
struct ImageData<R> {
    r: R,
    /// Bytes of the current chunk not yet read.
    left: usize,
    crc: crc32fast::Hasher,
    ended: bool,
}

impl<R: BufRead> ImageData<R> {
    fn new(r: R, first: u32) -> Self {
        let mut crc = crc32fast::Hasher::new();
        crc.update(b"IDAT");
        Self {
            r,
            left: first as usize,
            crc,
            ended: false,
        }
    }

    /// Reads up to `buf.len()` bytes of image data; 0 at its end.
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, IoErrorKind> {
        let truncated = || corrupt("the PNG file ends inside its image data");
        while self.left == 0 {
            if self.ended {
                return Ok(0);
            }
            self.check_crc()?;
            // The next chunk: more image data, or its end (a file may end without IEND).
            let mut head = [0u8; 8];
            if self.r.read_exact(&mut head).is_err() {
                self.ended = true;
                return Ok(0);
            }
            if &head[4..] != b"IDAT" {
                self.ended = true;
                return Ok(0);
            }
            self.left = u32::from_be_bytes([head[0], head[1], head[2], head[3]]) as usize;
            self.crc.update(b"IDAT");
        }
        let avail = self.r.fill_buf().map_err(IoErrorKind::reading)?;
        if avail.is_empty() {
            return Err(truncated());
        }
        let n = avail.len().min(self.left).min(buf.len());
        buf[..n].copy_from_slice(&avail[..n]);
        self.crc.update(&avail[..n]);
        self.r.consume(n);
        self.left -= n;
        Ok(n)
    }

    /// Reads the current chunk's CRC and compares it with its bytes'.
    fn check_crc(&mut self) -> Result<(), IoErrorKind> {
        let mut word = [0u8; 4];
        self.r
            .read_exact(&mut word)
            .map_err(|_| corrupt("the PNG file ends inside its image data"))?;
        if u32::from_be_bytes(word) != std::mem::take(&mut self.crc).finalize() {
            return Err(corrupt("an IDAT chunk of the PNG fails its CRC check"));
        }
        Ok(())
    }

    /// The more telling reason for `failure`, which the data read so far caused: the current
    /// chunk failing its CRC (a damaged byte upsets the inflater before the chunk's end is
    /// reached), or ending early, if it does.
    fn explain(mut self, failure: IoErrorKind) -> IoErrorKind {
        let mut rest = [0u8; 4096];
        while self.left > 0 {
            if self.read(&mut rest).is_err() {
                return failure;
            }
        }
        self.check_crc().err().unwrap_or(failure)
    }
}

/// A row's filter type and its bytes in the image, still filtered.
type FilteredRow<'a> = (u8, &'a mut [u8]);

/// Inflates the image data into a window and copies each whole row into the next of `rows`,
/// sending it with its filter type; after the last row reads the rest of the image data, and
/// stops early when the receiver is gone.
fn inflate_rows<'a, R: BufRead>(
    reader: R,
    first: u32,
    row_bytes: usize,
    mut rows: impl ExactSizeIterator<Item = &'a mut [u8]>,
    tx: &mpsc::Sender<Result<FilteredRow<'a>, IoErrorKind>>,
) -> Result<(), IoErrorKind> {
    let stride = row_bytes + 1;
    let height = rows.len();
    let mut input = ImageData::new(reader, first);
    let mut inflater = fdeflate::Decompressor::new();
    inflater.ignore_adler32();
    let mut staged = vec![0u8; INPUT_BUFFER];
    let (mut lo, mut hi) = (0usize, 0usize);
    let mut window = vec![0u8; LOOKBACK + stride + INFLATE_ROOM];
    // `window[..filled]` is inflated; rows from `start` on are not yet handed out.
    let (mut start, mut filled) = (0usize, 0usize);
    let (mut ended, mut stalled) = (false, false);
    loop {
        // Input is staged when it runs low, or when the inflater made no progress with what
        // it had (a symbol may straddle the staged bytes' end).
        if (hi - lo < INPUT_BUFFER / 2 || stalled) && !ended {
            if stalled && lo == 0 && hi == INPUT_BUFFER {
                return Err(corrupt("the PNG image data is not a valid zlib stream"));
            }
            staged.copy_within(lo..hi, 0);
            (lo, hi) = (0, hi - lo);
            let n = input.read(&mut staged[hi..])?;
            ended = n == 0;
            hi += n;
        }
        if window.len() - filled < INFLATE_ROOM {
            let keep = start.min(filled.saturating_sub(LOOKBACK));
            window.copy_within(keep..filled, 0);
            start -= keep;
            filled -= keep;
        }
        let (used, made) = match inflater.read(&staged[lo..hi], &mut window, filled, ended) {
            Ok(progress) => progress,
            Err(e) => {
                let failure = corrupt(format!(
                    "the PNG image data is not a valid zlib stream ({e:?})"
                ));
                return Err(input.explain(failure));
            }
        };
        lo += used;
        filled += made;
        while filled - start >= stride {
            let Some(row) = rows.next() else {
                break;
            };
            row.copy_from_slice(&window[start + 1..start + stride]);
            if tx.send(Ok((window[start], row))).is_err() {
                return Ok(());
            }
            start += stride;
        }
        if rows.len() == 0 {
            // The rest of the image data (the zlib checksum, any excess) is not needed, but a
            // file cut inside it is cut all the same: it is read to its end, CRCs checked.
            while input.read(&mut staged)? > 0 {}
            return Ok(());
        }
        if inflater.is_done() || (ended && used == 0 && made == 0) {
            return Err(corrupt(format!(
                "the PNG image data ends after {} of its {height} rows",
                height - rows.len()
            )));
        }
        stalled = used == 0 && made == 0;
    }
}

/// Reverses the filter `filter` of one row, `bpp` bytes per pixel, in place, against the row
/// `above` (already reversed; `None` for the first row, which is filtered against zeros).
/// The unknown filter type is the error.
fn unfilter(filter: u8, bpp: usize, above: Option<&[u8]>, row: &mut [u8]) -> Result<(), u8> {
    if filter > 4 {
        return Err(filter);
    }
    match bpp {
        2 => unfilter_as::<2>(filter, above, row),
        3 => unfilter_as::<3>(filter, above, row),
        4 => unfilter_as::<4>(filter, above, row),
        6 => unfilter_as::<6>(filter, above, row),
        8 => unfilter_as::<8>(filter, above, row),
        _ => unreachable!("2, 3, 4, 6 or 8 bytes per pixel"),
    }
    Ok(())
}

/// [`unfilter`] for `BPP` bytes per pixel, `filter` at most 4: with `a` the byte one pixel to
/// the left and `b` the byte above (0 beyond the row and above the first row), None adds 0,
/// Sub `a`, Up `b`, Average `⌊(a + b)/2⌋` and Paeth [`paeth_predictor`].
fn unfilter_as<const BPP: usize>(filter: u8, above: Option<&[u8]>, row: &mut [u8]) {
    match (filter, above) {
        (0, _) | (2, None) => {}
        (2, Some(b)) => row
            .iter_mut()
            .zip(b)
            .for_each(|(x, &b)| *x = x.wrapping_add(b)),
        (1, _) | (4, None) => each_pixel::<BPP>(row, None, |a, _, _| a),
        (3, None) => each_pixel::<BPP>(row, None, |a, _, _| a >> 1),
        (3, Some(b)) => {
            each_pixel::<BPP>(row, Some(b), |a, b, _| ((a as u16 + b as u16) >> 1) as u8)
        }
        (4, Some(b)) => each_pixel::<BPP>(row, Some(b), |a, b, c| {
            paeth_predictor(a as i16, b as i16, c as i16) as u8
        }),
        _ => unreachable!("filter types above 4 are refused before"),
    }
}

/// Adds `predict(a, b, c)` to each byte of `row` (`a` the decoded byte to the left, `b` the
/// byte above, `c` above-left), a pixel of `BPP` bytes at a time, so the
/// `BPP` chains from pixel to pixel run side by side.
#[inline(always)]
fn each_pixel<const BPP: usize>(
    row: &mut [u8],
    above: Option<&[u8]>,
    predict: impl Fn(u8, u8, u8) -> u8,
) {
    let mut a = [0u8; BPP];
    let mut c = [0u8; BPP];
    let zeros = [0u8; BPP];
    let mut above = above.map(|b| b.chunks_exact(BPP));
    for x in row.chunks_exact_mut(BPP) {
        let b: &[u8] = match above.as_mut() {
            Some(it) => it.next().expect("the row above is as long"),
            None => &zeros,
        };
        let mut out = [0u8; BPP];
        for j in 0..BPP {
            out[j] = x[j].wrapping_add(predict(a[j], b[j], c[j]));
        }
        x.copy_from_slice(&out);
        a = out;
        c.copy_from_slice(b);
    }
}

/// The Paeth predictor in the form of the stb_image decoder (S. Barrett, public domain), which
/// gives the same byte as the specification's comparisons for every `a`, `b`, `c` (a test
/// checks all 2²⁴): with `t = 3c − (a + b)`, `lo = min(a, b)`, `hi = max(a, b)`, it is `hi`
/// where `t ≤ lo`, else `lo` where `hi ≤ t`, else `c`. Its dependence on `a`, the byte just
/// decoded, is one sum, a minimum, a maximum and two comparisons, with no branches, which
/// shortens the chain from byte to byte that bounds the filter's speed.
#[inline(always)]
fn paeth_predictor(a: i16, b: i16, c: i16) -> i16 {
    let t = 3 * c - (a + b);
    let (lo, hi) = (a.min(b), a.max(b));
    if t <= lo {
        hi
    } else if hi <= t {
        lo
    } else {
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The filters' predictors as the PNG specification writes them (§9.2, §9.4), one byte at a
    /// time: the reference the unfiltering above is checked against.
    fn naive_unfilter(filter: u8, bpp: usize, above: &[u8], row: &mut [u8]) {
        for i in 0..row.len() {
            let a = if i >= bpp { row[i - bpp] as i32 } else { 0 };
            let b = above[i] as i32;
            let c = if i >= bpp { above[i - bpp] as i32 } else { 0 };
            let predicted = match filter {
                0 => 0,
                1 => a,
                2 => b,
                3 => (a + b) / 2,
                4 => {
                    let p = a + b - c;
                    let (pa, pb, pc) = ((p - a).abs(), (p - b).abs(), (p - c).abs());
                    if pa <= pb && pa <= pc {
                        a
                    } else if pb <= pc {
                        b
                    } else {
                        c
                    }
                }
                _ => unreachable!(),
            };
            row[i] = row[i].wrapping_add(predicted as u8);
        }
    }

    #[test]
    fn every_filter_matches_the_specification() {
        let mut seed = 7u32;
        let mut byte = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 24) as u8
        };
        for bpp in [2, 3, 4, 6, 8] {
            for len in [bpp, 5 * bpp, 64 * bpp] {
                for filter in 0..5 {
                    for first_row in [false, true] {
                        let above: Vec<u8> = if first_row {
                            vec![0; len]
                        } else {
                            (0..len).map(|_| byte()).collect()
                        };
                        let row: Vec<u8> = (0..len).map(|_| byte()).collect();
                        let mut want = row.clone();
                        naive_unfilter(filter, bpp, &above, &mut want);
                        let mut got = row.clone();
                        let above = (!first_row).then_some(&above[..]);
                        unfilter(filter, bpp, above, &mut got).unwrap();
                        assert_eq!(got, want, "filter {filter}, {bpp} bytes, first {first_row}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_paeth_predictor_is_the_specifications_on_every_triple() {
        for a in 0..256i32 {
            for b in 0..256i32 {
                for c in 0..256i32 {
                    let p = a + b - c;
                    let (pa, pb, pc) = ((p - a).abs(), (p - b).abs(), (p - c).abs());
                    let want = if pa <= pb && pa <= pc {
                        a
                    } else if pb <= pc {
                        b
                    } else {
                        c
                    };
                    assert_eq!(
                        paeth_predictor(a as i16, b as i16, c as i16) as i32,
                        want,
                        "a {a}, b {b}, c {c}"
                    );
                }
            }
        }
    }

    #[test]
    fn an_unknown_filter_type_is_the_error() {
        let mut row = [1u8; 6];
        assert_eq!(unfilter(5, 3, None, &mut row), Err(5));
        assert_eq!(unfilter(255, 3, Some(&[0; 6]), &mut row), Err(255));
    }
}

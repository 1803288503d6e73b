//! Float normal maps holding NaN, ±∞ and zero vectors, through the command with every method:
//! the AO is written, and every texel of it (read back with the `exr` crate) is finite and in
//! [0, 1]. The CMYK JPEG is read as its RGB colours.

use std::io::Cursor;
use std::path::Path;

use crate::common::*;

const W: usize = 24;
const H: usize = 20;

/// A bumpy signed float map (RGB, `n` stored as is) with rows and single texels of NaN, +∞,
/// −∞ and (0, 0, 0), and single non-finite components.
fn poisoned() -> Vec<f32> {
    let mut data = Vec::with_capacity(W * H * 3);
    for y in 0..H {
        for x in 0..W {
            let nx = (x as f32 * 0.9).sin() * 0.5;
            let ny = (y as f32 * 0.6).cos() * 0.45;
            data.extend([nx, ny, (1.0 - nx * nx - ny * ny).sqrt()]);
        }
    }
    let mut set = |x: usize, y: usize, v: [f32; 3]| {
        let i = (y * W + x) * 3;
        data[i..i + 3].copy_from_slice(&v);
    };
    for x in 0..W {
        set(x, 2, [f32::NAN; 3]);
        set(x, 6, [f32::INFINITY; 3]);
        set(x, 10, [f32::NEG_INFINITY; 3]);
        set(x, 14, [0.0; 3]);
    }
    set(0, 0, [f32::NAN; 3]);
    set(W - 1, H - 1, [f32::INFINITY; 3]);
    set(5, 17, [0.0; 3]);
    set(7, 4, [f32::NAN, 0.2, 0.9]);
    set(9, 8, [0.1, f32::INFINITY, 0.9]);
    set(11, 12, [0.3, 0.1, f32::NEG_INFINITY]);
    data
}

/// `rgb` as an OpenEXR file with 32-bit float `R`, `G`, `B` channels.
fn exr_rgb(rgb: &[f32]) -> Vec<u8> {
    use ::exr::prelude::*;
    let channel = |name: &str, k: usize| {
        AnyChannel::new(
            name,
            FlatSamples::F32(rgb.chunks_exact(3).map(|p| p[k]).collect()),
        )
    };
    let channels = AnyChannels::sort(SmallVec::from_vec(vec![
        channel("R", 0),
        channel("G", 1),
        channel("B", 2),
    ]));
    let layer = Layer::new(
        (W, H),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        channels,
    );
    let mut out = Cursor::new(Vec::new());
    Image::from_layer(layer)
        .write()
        .to_buffered(&mut out)
        .unwrap();
    out.into_inner()
}

/// `rgb` as a 32-bit float RGB TIFF.
fn tiff_rgb(rgb: &[f32]) -> Vec<u8> {
    let img: image::Rgb32FImage =
        image::ImageBuffer::from_raw(W as u32, H as u32, rgb.to_vec()).unwrap();
    let mut out = Vec::new();
    img.write_to(&mut Cursor::new(&mut out), image::ImageFormat::Tiff)
        .unwrap();
    out
}

/// Runs `aomap input -o out.exr --method method` and returns the AO read back.
fn ao_of(input: &Path, method: &str) -> Vec<f32> {
    let out = input.with_file_name(format!("ao_{method}.exr"));
    let run = aomap()
        .arg(input)
        .arg("-o")
        .arg(&out)
        .args(["--method", method, "--overwrite"])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{method}: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    let (w, h, names, values) = read_exr_scalar(&out);
    assert_eq!((w, h, names), (W, H, vec!["Y".to_owned()]));
    values
}

#[test]
fn non_finite_and_zero_normals_never_make_nan_ao() {
    let dir = tempfile::tempdir().unwrap();
    let data = poisoned();
    for (name, bytes) in [("n.exr", exr_rgb(&data)), ("n.tif", tiff_rgb(&data))] {
        let input = put(dir.path(), name, &bytes);
        for method in ["differential", "horizon", "raytrace", "combined"] {
            let ao = ao_of(&input, method);
            let bad: Vec<(usize, f32)> = ao
                .iter()
                .copied()
                .enumerate()
                .filter(|(_, v)| !(v.is_finite() && (0.0..=1.0).contains(v)))
                .take(5)
                .collect();
            assert!(bad.is_empty(), "{name}, {method}: texels {bad:?}");
            // Not a degenerate answer: the bumps still shade.
            let (lo, hi) = ao
                .iter()
                .fold((1.0f32, 0.0f32), |(lo, hi), &v| (lo.min(v), hi.max(v)));
            assert!(hi - lo > 0.01, "{name}, {method}: flat AO {lo}..{hi}");
        }
    }
}

#[test]
fn a_minus_infinity_texel_reads_as_a_zero_vector_in_a_unit_encoded_map() {
    // Encoded in [0, 1] like integer data: one −∞ texel gives the same AO as the same texel at
    // (0.5, 0.5, 0.5), the encoded zero vector, instead of turning the map signed.
    let dir = tempfile::tempdir().unwrap();
    let unit: Vec<f32> = poisoned()
        .iter()
        .map(|&c| if c.is_finite() { (c + 1.0) * 0.5 } else { 0.5 })
        .collect();
    let mut minus_inf = unit.clone();
    minus_inf[..3].copy_from_slice(&[f32::NEG_INFINITY; 3]);
    let mut zero = unit;
    zero[..3].copy_from_slice(&[0.5; 3]);
    let a = put(dir.path(), "a.exr", &exr_rgb(&minus_inf));
    let b = put(dir.path(), "b.exr", &exr_rgb(&zero));
    for method in ["differential", "horizon"] {
        assert_eq!(ao_of(&a, method), ao_of(&b, method), "{method}");
    }
}

//! Contact sheets: per material, one PNG with the normal map, the baked AO, each method's AO with
//! its scores, and the error of the best one, so that methods can be compared by eye.
//!
//! Every AO comes from [`bake_normals`] (the code `aomap` runs) with the defaults and the
//! material's measured convention; "combined + height" adds the material's own height map
//! where it ships one (`--height auto`). Scores are Pearson r and the mean absolute error
//! against the baked AO, at full resolution; the panels are scaled down for viewing.

mod font;

use std::path::{Path, PathBuf};

use aomap::ScalarMap;
use aomap_pipeline::height_map::{find_sibling, Origin, RawHeight};
use aomap_pipeline::settings::HeightSource;
use aomap_pipeline::{bake_normals, Extras, Method, Settings};
use image::imageops::FilterType;
use image::{GrayImage, Rgb, RgbImage};

use crate::metrics::{mae, pearson};
use crate::real::Material;
use font::{draw_text, text_width};

/// Height of every panel, pixels.
const PANEL: u32 = 256;
/// Font scale of the captions (5 × 7 glyphs, so 12 pixels per character at 2).
const SCALE: u32 = 2;
/// Pixels between panels and around the sheet.
const GAP: u32 = 8;
/// The error panel shows `|AO − baked| × ERROR_GAIN` (white = an error of 1/ERROR_GAIN or more).
const ERROR_GAIN: f32 = 4.0;

/// One panel: an image and up to two caption lines.
struct Panel {
    image: RgbImage,
    lines: [String; 2],
}

/// Writes one sheet per material into `out` (created if missing), named `<material>.png`, and
/// prints each file's name.
pub fn write_all(materials: &[Material], out: &Path) -> Result<(), String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    for m in materials {
        let path = out.join(format!("{}.png", m.name));
        sheet(m)?
            .save(&path)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// The sheet of one material.
fn sheet(m: &Material) -> Result<RgbImage, String> {
    let base = Settings {
        height_map: HeightSource::None,
        ..crate::real::material_settings(m)
    };
    let (normals, baked) = crate::real::load_packed(m, &base)?;
    let height = match find_sibling(&m.normal_path) {
        Some(path) => Some(RawHeight {
            map: aomap_io::read_height_map(&path, &base.read_options())
                .map_err(|e| e.to_string())?,
            origin: Origin::Found(PathBuf::from(&path)),
        }),
        None => None,
    };
    let mut runs: Vec<(&str, Method, Option<&RawHeight>)> = vec![
        ("differential", Method::Differential, None),
        ("horizon", Method::Horizon, None),
        ("combined", Method::Combined, None),
    ];
    if let Some(h) = &height {
        runs.push(("combined+height", Method::Combined, Some(h)));
    }
    let mut scored = Vec::new();
    for (label, method, h) in runs {
        let settings = Settings {
            method,
            ..base.clone()
        };
        let ao = bake_normals(
            &settings,
            normals.clone(),
            None,
            h.map(std::borrow::Cow::Borrowed),
            Extras::default(),
        )
        .map_err(|e| format!("{}: {e}", m.name))?
        .outputs
        .ao;
        let r = pearson(ao.data(), baked.data());
        let e = mae(ao.data(), baked.data());
        scored.push((label, ao, r, e));
    }
    let normal_image = image::open(&m.normal_path)
        .map_err(|e| format!("{}: {e}", m.normal_path.display()))?
        .to_rgb8();
    let mut panels = vec![
        Panel {
            image: fit(&normal_image),
            lines: ["normal map".into(), String::new()],
        },
        Panel {
            image: fit(&grey(&baked)),
            lines: ["baked ao".into(), format!("mean {:.3}", baked.mean())],
        },
    ];
    for (label, ao, r, e) in &scored {
        panels.push(Panel {
            image: fit(&grey(ao)),
            lines: [label.to_string(), format!("r {r:.3} mae {e:.3}")],
        });
    }
    let (best_label, best, _, _) = scored
        .iter()
        .max_by(|a, b| a.2.total_cmp(&b.2))
        .expect("at least one method");
    let error = ScalarMap::from_vec(
        baked.width(),
        baked.height(),
        best.data()
            .iter()
            .zip(baked.data())
            .map(|(a, b)| ((a - b).abs() * ERROR_GAIN).min(1.0))
            .collect(),
    )
    .map_err(|e| e.to_string())?;
    panels.push(Panel {
        image: fit(&grey(&error)),
        lines: [format!("|error| x{ERROR_GAIN}"), format!("of {best_label}")],
    });
    Ok(compose(&m.name, &panels))
}

/// A scalar map in [0, 1] as an RGB image (grey).
fn grey(map: &ScalarMap) -> RgbImage {
    let luma = GrayImage::from_raw(map.width() as u32, map.height() as u32, map.to_u8())
        .expect("one byte per texel");
    image::DynamicImage::ImageLuma8(luma).to_rgb8()
}

/// `img` scaled to the panel height, keeping its aspect.
fn fit(img: &RgbImage) -> RgbImage {
    let w = (img.width() as u64 * PANEL as u64 / img.height().max(1) as u64).max(1) as u32;
    image::imageops::resize(img, w, PANEL, FilterType::Triangle)
}

/// The panels side by side under a title, each with its caption lines above it.
fn compose(title: &str, panels: &[Panel]) -> RgbImage {
    let line = 7 * SCALE + 6;
    let caption = 2 * line;
    let top = GAP + line + GAP;
    let width = GAP + panels.iter().map(|p| p.image.width() + GAP).sum::<u32>();
    let height = top + caption + PANEL + GAP;
    let (bg, fg, dim) = (
        Rgb([24, 24, 28]),
        Rgb([235, 235, 235]),
        Rgb([170, 170, 180]),
    );
    let mut canvas = RgbImage::from_pixel(width, height, bg);
    draw_text(&mut canvas, GAP, GAP, title, SCALE, fg);
    let mut x = GAP;
    for p in panels {
        for (i, text) in p.lines.iter().enumerate() {
            // A caption wider than its panel is cut at the panel's edge.
            let room = (p.image.width() / (6 * SCALE)) as usize;
            let text: String = text.chars().take(room).collect();
            debug_assert!(text_width(&text, SCALE) <= p.image.width());
            let colour = if i == 0 { fg } else { dim };
            draw_text(&mut canvas, x, top + i as u32 * line, &text, SCALE, colour);
        }
        image::imageops::replace(&mut canvas, &p.image, x as i64, (top + caption) as i64);
        x += p.image.width() + GAP;
    }
    canvas
}

//! A height map given beside the normal map (`--height FILE|auto`): finding it by its name,
//! bringing it to the normal map's size, and its depth in texels ([`aomap::depth`]).
//!
//! The height-based methods then sweep `height_scale · depth · (H − mean H)` instead of the
//! height integrated from the normals: a height map holds what a normal map cannot, the depth
//! of steps and gaps.

use std::borrow::Cow;
use std::path::{Path, PathBuf};

use aomap::depth::{calibrated, fit_depth, resample, DepthFit};
use aomap::{NormalRows, ScalarMap};
use serde::Serialize;

use crate::naming::{strip_normal_suffix, strip_resolution};
use crate::settings::{HeightSource, OrAuto};
use crate::{PipelineError, Settings};

/// The words that name a height map in the big material libraries (`Rock_height.png`,
/// `Bricks_Displacement.png`, `castle_disp_1k.png`), in order of preference.
pub const HEIGHT_WORDS: &[&str] = &[
    "height",
    "heightmap",
    "displacement",
    "disp",
    "depth",
    "bump",
];

/// Below this correlation between the height map's gradient and the normals', the two maps are
/// taken not to describe the same surface.
pub const MIN_FIT_R: f32 = 0.3;

/// Image extensions a height map can have, in order of preference (precision first).
const EXTENSIONS: &[&str] = &[
    "exr", "tif", "tiff", "png", "tga", "bmp", "webp", "jpg", "jpeg",
];

/// The height map next to `normal_map` that `--height auto` takes: a file in the same folder
/// whose name is the normal map's without its normal-map suffix (and resolution tag), then `_`
/// and one of [`HEIGHT_WORDS`] (any case, any resolution tag). `normal.png` pairs with
/// `height.png`. Of several, the first word of the list wins, then the more precise format.
pub fn find_sibling(normal_map: &Path) -> Option<PathBuf> {
    let stem = normal_map.file_stem()?.to_string_lossy().into_owned();
    let bare = strip_resolution(&stem);
    let base = strip_normal_suffix(bare);
    // A map named just `normal` (or `nrm`...) pairs with one named just `height`.
    let base =
        if base == bare && crate::naming::name_hint(bare) == crate::naming::NameHint::NormalMap {
            ""
        } else {
            base
        };
    let dir = match normal_map.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut best: Option<(usize, usize, PathBuf)> = None;
    for entry in std::fs::read_dir(dir).ok()?.flatten() {
        let path = entry.path();
        if !path.is_file() || path == normal_map {
            continue;
        }
        let Some(ext) = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
        else {
            continue;
        };
        let Some(ext_rank) = EXTENSIONS.iter().position(|e| *e == ext) else {
            continue;
        };
        let Some(other) = path.file_stem().map(|s| s.to_string_lossy().into_owned()) else {
            continue;
        };
        let other = strip_resolution(&other);
        let word = HEIGHT_WORDS.iter().position(|w| {
            if base.is_empty() {
                other.eq_ignore_ascii_case(w)
            } else {
                other.len() == base.len() + 1 + w.len()
                    && other.is_char_boundary(base.len())
                    && other[..base.len()].eq_ignore_ascii_case(base)
                    && matches!(other.as_bytes()[base.len()], b'_' | b'-' | b' ')
                    && other[base.len() + 1..].eq_ignore_ascii_case(w)
            }
        });
        if let Some(word) = word {
            let candidate = (word, ext_rank, path);
            if best
                .as_ref()
                .is_none_or(|b| (candidate.0, candidate.1) < (b.0, b.1))
            {
                best = Some(candidate);
            }
        }
    }
    best.map(|(_, _, p)| p)
}

/// Where a height map came from.
#[derive(Debug, Clone, PartialEq)]
pub enum Origin {
    /// Named with `--height FILE`.
    Given(PathBuf),
    /// Found by `--height auto`.
    Found(PathBuf),
    /// Handed over in memory (an array).
    Memory,
}

/// What was done with a height map, for `-v`, the JSON report and the page.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HeightMapReport {
    /// The file, when it came from one.
    pub path: Option<String>,
    /// `given` (`--height FILE`), `auto` (found next to the normal map) or `memory`.
    pub found: &'static str,
    /// The height map's own size, `[width, height]`.
    pub size: [usize; 2],
    /// True when it was resampled to the normal map's size.
    pub resampled: bool,
    /// The depth used, in texels per unit of the map's values (negative when white is deep),
    /// before `height_scale`; the fitted one when not used.
    pub depth: f32,
    /// True when the depth was fitted (`--height-depth auto`).
    pub fitted: bool,
    /// The fit's correlation between the height map's gradient and the normals' slopes.
    pub r: f32,
    /// True when the methods used the height map; false when they integrated the normals.
    pub used: bool,
    /// What to tell the user: why the map was not used, or that the fit was poor.
    pub note: Option<String>,
}

/// A height map read or handed over, before it is fitted.
#[derive(Debug, Clone)]
pub struct RawHeight {
    /// The values, any size and units.
    pub map: ScalarMap,
    /// Where they came from.
    pub origin: Origin,
}

impl RawHeight {
    /// How messages name the map: its file, or "the height map" for one given in memory.
    pub fn name(&self) -> String {
        match &self.origin {
            Origin::Given(p) | Origin::Found(p) => p.display().to_string(),
            Origin::Memory => "the height map".to_owned(),
        }
    }
}

/// Locates and reads the settings' height map for the normal map at `input` (`Ok(None)` for
/// `none`, and for `auto` when no sibling exists: the note says so).
pub fn read_for(
    settings: &Settings,
    input: &Path,
) -> Result<(Option<RawHeight>, Option<String>), PipelineError> {
    let origin = match &settings.height_map {
        HeightSource::None => return Ok((None, None)),
        HeightSource::File(path) => Origin::Given(path.clone()),
        HeightSource::Auto => match find_sibling(input) {
            Some(path) => Origin::Found(path),
            None => {
                return Ok((
                    None,
                    Some(format!(
                        "no height map next to {} (a name with _height, _disp, _displacement, \
                         _bump or _depth): integrating the normals",
                        input.display()
                    )),
                ))
            }
        },
    };
    let path = match &origin {
        Origin::Given(p) | Origin::Found(p) => p.clone(),
        Origin::Memory => unreachable!("files only"),
    };
    match aomap_io::read_height_map(&path, &settings.read_options()) {
        Ok(map) => Ok((Some(RawHeight { map, origin }), None)),
        // A file the user named must be read; one `auto` found only beside the normal map
        // must not stop the run (auto is the default).
        Err(e) if matches!(origin, Origin::Found(_)) => {
            Ok((None, Some(format!("{e}: {FALLBACK}"))))
        }
        Err(e) => Err(e.into()),
    }
}

/// The end of every note saying a height map found by `auto` is not used.
pub const FALLBACK: &str = "integrating the normals instead";

/// Checks that a height map of `hw × hh` can be resampled to a normal map of `nw × nh`: the
/// same aspect ratio within 1% (a 2K height beside a 4K normal map is common). The error is
/// the sentence to report, naming the height map as `name`.
pub fn aspect_fits(
    name: &str,
    (hw, hh): (usize, usize),
    (nw, nh): (usize, usize),
) -> Result<(), String> {
    let differs = ((hw as f64 / hh as f64) / (nw as f64 / nh as f64) - 1.0).abs() > 0.01;
    if differs {
        return Err(format!(
            "{name}: the height map is {hw}x{hh} and the normal map {nw}x{nh}: their aspect \
             ratios differ, so one cannot be resampled to the other"
        ));
    }
    Ok(())
}

/// The wrap a height map is resampled and fitted with: the settings' fixed wrap, or for `auto`
/// (decided later, on the normals) clamped borders, which read no texel across a seam.
pub fn fit_wrap(settings: &Settings) -> aomap::Wrap {
    settings.wrap.fixed().unwrap_or(aomap::Wrap::Clamp)
}

/// Brings `raw` to the size of `normals` (bilinear, refused when the aspect ratios differ),
/// fits its depth against them and returns the height in texels for the methods
/// (`height_scale · depth · (H − mean)`), or `None` when the fit says the maps do not match and
/// the depth was left to `auto`. Both address the borders with the normals' wrap.
///
/// A `raw` map given by value is used in place (no copy when it has the normals' size already):
/// a file run hands its map over, so that the raw values are not held beside the height the
/// methods sweep.
pub fn prepare<N: NormalRows + ?Sized>(
    settings: &Settings,
    raw: Cow<'_, RawHeight>,
    normals: &N,
) -> Result<(Option<ScalarMap>, HeightMapReport), PipelineError> {
    let (nw, nh) = (normals.width(), normals.height());
    let wrap = normals.wrap();
    let (hw, hh) = (raw.map.width(), raw.map.height());
    let name = raw.name();
    aspect_fits(&name, (hw, hh), (nw, nh)).map_err(PipelineError::InvalidSetting)?;
    let resampled = (hw, hh) != (nw, nh);
    let path = match &raw.origin {
        Origin::Given(p) | Origin::Found(p) => Some(p.display().to_string()),
        Origin::Memory => None,
    };
    let found = match raw.origin {
        Origin::Given(_) => "given",
        Origin::Found(_) => "auto",
        Origin::Memory => "memory",
    };
    let map = match raw {
        Cow::Owned(raw) if !resampled => raw.map,
        raw => resample(&raw.map, nw, nh, wrap).map_err(PipelineError::Compute)?,
    };
    let fit: DepthFit =
        fit_depth(&map, normals, settings.min_nz as f32).map_err(PipelineError::Compute)?;
    let (depth, fitted) = match settings.height_depth {
        OrAuto::Fixed(d) => (d as f32, false),
        OrAuto::Auto => (fit.scale, true),
    };
    let poor = fit.r < MIN_FIT_R;
    let used = !(poor && fitted);
    let note = poor.then(|| {
        let consequence = if used {
            "using it with the given depth"
        } else {
            "integrating the normals instead"
        };
        format!(
            "{name} does not match the normal map (fit r = {:.2} < {MIN_FIT_R}: another \
             surface, or a blurred mask): {consequence}",
            fit.r
        )
    });
    let report = HeightMapReport {
        path,
        found,
        size: [hw, hh],
        resampled,
        depth,
        fitted,
        r: fit.r,
        used,
        note,
    };
    let height = used.then(|| calibrated(map, depth * settings.height_scale as f32));
    Ok((height, report))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn siblings_pair_by_the_libraries_names() {
        let dir = tempfile::tempdir().unwrap();
        let touch = |name: &str| {
            let p = dir.path().join(name);
            std::fs::write(&p, b"x").unwrap();
            p
        };
        let n = touch("Bricks076C_1K-PNG_NormalGL.png");
        touch("Bricks076C_1K-PNG_Color.png");
        assert_eq!(find_sibling(&n), None);
        let jpg = touch("Bricks076C_1K-PNG_Displacement.jpg");
        assert_eq!(find_sibling(&n), Some(jpg));
        let png = touch("Bricks076C_1K-PNG_Displacement.png");
        assert_eq!(find_sibling(&n), Some(png), "the more precise format wins");
        let h = touch("bricks076c_1k-png_height.tif");
        assert_eq!(find_sibling(&n), Some(h), "height wins over displacement");

        let ph = touch("castle_brick_02_red_nor_gl_1k.png");
        touch("castle_brick_02_red_diff_1k.jpg");
        let disp = touch("castle_brick_02_red_disp_2k.png");
        assert_eq!(find_sibling(&ph), Some(disp));

        let plain = touch("normal.jpg");
        assert_eq!(find_sibling(&plain), None);
        let height = touch("height.png");
        assert_eq!(find_sibling(&plain), Some(height));
        touch("notes_height.txt");
        let other = touch("Wall_n.png");
        assert_eq!(
            find_sibling(&other),
            None,
            "text files and other stems are not heights"
        );
    }
}

//! What a texture's file name says: the normal-map suffix that output names replace, and
//! whether a name marks a normal map, another map of a material set, or nothing.
//!
//! The command line and the web page both name their outputs with [`strip_normal_suffix`], so
//! `Bricks_NormalGL.png` gives `Bricks_ao.png` in either.

/// Name endings that mark a file as a normal map, longest first so `_nor_gl` wins over `_n`.
/// Matched case-insensitively.
pub const NORMAL_SUFFIXES: &[&str] = &[
    "_normaldx",
    "_normalgl",
    "_normal",
    "_nor_dx",
    "_nor_gl",
    "_nrm",
    "_nor",
    "_n",
];

/// Name endings of the other maps of a material set (and of aomap's own outputs), which are
/// not normal maps. Matched case-insensitively, as `_<word>` at the end of the name or as the
/// whole name.
pub const OTHER_MAP_WORDS: &[&str] = &[
    "ao",
    "ambientocclusion",
    "occlusion",
    "height",
    "disp",
    "displacement",
    "rough",
    "roughness",
    "metal",
    "metallic",
    "metalness",
    "orm",
    "arm",
    "albedo",
    "basecolor",
    "base_color",
    "color",
    "colour",
    "diff",
    "diffuse",
    "col",
    "spec",
    "specular",
    "gloss",
    "glossiness",
    "opacity",
    "alpha",
    "mask",
    "emission",
    "emissive",
    "cavity",
    "curvature",
    "bump",
    "bent",
    "bentnormals",
    "bent_normals",
];

/// The output file name for the input file `input` (a name or a path): its stem without the
/// normal-map suffix, then `suffix`, then `.ext`. `Bricks_NormalGL.jpg`, `_ao`, `png` →
/// `Bricks_ao.png`. Every front end names outputs with this.
pub fn output_name(input: &str, suffix: &str, ext: &str) -> String {
    let stem = std::path::Path::new(input)
        .file_stem()
        .map(|s| s.to_string_lossy())
        .unwrap_or_default();
    format!("{}{suffix}.{ext}", strip_normal_suffix(&stem))
}

/// The default output path for `input`: next to it, or in `out_dir` when given (in its
/// subfolder `subdir`, which mirrors where a directory scan found the input), named by
/// [`output_name`] with a `.png` extension.
pub fn default_output(
    input: &std::path::Path,
    out_dir: Option<&std::path::Path>,
    subdir: &std::path::Path,
    suffix: &str,
) -> std::path::PathBuf {
    let name = output_name(&input.to_string_lossy(), suffix, "png");
    match out_dir {
        Some(dir) => dir.join(subdir).join(name),
        None => input.with_file_name(name),
    }
}

/// A key identifying the file `path` names, whether or not it exists yet: the canonical path
/// when it exists, else the canonical parent joined with the file name, else the absolute path.
/// Two paths with the same key are the same file (`./a.png` and `a.png`, symlinks...).
pub fn identity(path: &std::path::Path) -> std::path::PathBuf {
    if let Ok(p) = path.canonicalize() {
        return p;
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => std::path::Path::new("."),
    };
    if let (Ok(dir), Some(name)) = (parent.canonicalize(), path.file_name()) {
        return dir.join(name);
    }
    std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf())
}

/// `stem` without its normal-map suffix (see [`NORMAL_SUFFIXES`]); unchanged when it has none
/// or when nothing would be left.
pub fn strip_normal_suffix(stem: &str) -> &str {
    for suffix in NORMAL_SUFFIXES {
        if stem.len() > suffix.len() {
            let cut = stem.len() - suffix.len();
            if stem.is_char_boundary(cut) && stem[cut..].eq_ignore_ascii_case(suffix) {
                return &stem[..cut];
            }
        }
    }
    stem
}

/// What a file name says about the map it holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NameHint {
    /// The name ends with a normal-map suffix (or is one: `normal.png`).
    NormalMap,
    /// The name ends with another map's word (or is one: `ao.png`), given here.
    OtherMap(&'static str),
    /// The name says nothing; only the contents can tell.
    Unknown,
}

/// `stem` without a trailing resolution tag such as `_1k`, `_2K` or `_2048` (as in Poly Haven's
/// `brick_nor_gl_1k`); unchanged when it has none.
pub(crate) fn strip_resolution(stem: &str) -> &str {
    let Some(i) = stem.rfind('_') else {
        return stem;
    };
    let tag = &stem[i + 1..];
    let digits = tag.trim_end_matches(['k', 'K']);
    let is_k = digits.len() + 1 == tag.len() && !digits.is_empty();
    let is_px = digits.len() == tag.len() && (3..=5).contains(&digits.len());
    if i > 0 && digits.bytes().all(|b| b.is_ascii_digit()) && (is_k || is_px) {
        &stem[..i]
    } else {
        stem
    }
}

/// True when `stem` ends with `_<word>` or is `word`, in any case.
fn ends_with_word(stem: &str, word: &str) -> bool {
    if stem.eq_ignore_ascii_case(word) {
        return true;
    }
    let n = word.len() + 1;
    stem.len() > n
        && stem.is_char_boundary(stem.len() - n)
        && stem.as_bytes()[stem.len() - n] == b'_'
        && stem[stem.len() - word.len()..].eq_ignore_ascii_case(word)
}

/// What the file stem `stem` says (see [`NameHint`]). A trailing resolution tag (`_1k`,
/// `_2048`) is ignored.
pub fn name_hint(stem: &str) -> NameHint {
    let stem = strip_resolution(stem);
    if NORMAL_SUFFIXES
        .iter()
        .any(|s| ends_with_word(stem, &s[1..]))
    {
        return NameHint::NormalMap;
    }
    match OTHER_MAP_WORDS.iter().find(|w| ends_with_word(stem, w)) {
        Some(w) => NameHint::OtherMap(w),
        None => NameHint::Unknown,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_outputs_go_next_to_the_input_or_into_the_folder() {
        use std::path::Path;
        assert_eq!(
            output_name("tex/Bricks_NormalGL.jpg", "_ao", "png"),
            "Bricks_ao.png"
        );
        assert_eq!(output_name("Stone.tga", "_occ", "png"), "Stone_occ.png");
        assert_eq!(output_name("a.b_n.tif", "_ao", "png"), "a.b_ao.png");
        assert_eq!(
            default_output(Path::new("tex/Bricks_nrm.png"), None, Path::new(""), "_ao"),
            Path::new("tex/Bricks_ao.png")
        );
        assert_eq!(
            default_output(Path::new("Bricks_nrm.png"), None, Path::new(""), "_ao"),
            Path::new("Bricks_ao.png")
        );
        assert_eq!(
            default_output(
                Path::new("tex/Bricks_nrm.png"),
                Some(Path::new("out")),
                Path::new(""),
                "_ao"
            ),
            Path::new("out/Bricks_ao.png")
        );
        assert_eq!(
            default_output(
                Path::new("tex/a/Bricks_nrm.png"),
                Some(Path::new("out")),
                Path::new("a"),
                "_ao"
            ),
            Path::new("out/a/Bricks_ao.png")
        );
    }

    #[test]
    fn identity_resolves_relative_and_missing_paths() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("a.png");
        std::fs::write(&file, b"x").unwrap();
        let via_dot = dir.path().join(".").join("a.png");
        assert_eq!(identity(&file), identity(&via_dot));
        let missing = dir.path().join("missing.png");
        let missing_dot = dir.path().join(".").join("missing.png");
        assert_eq!(identity(&missing), identity(&missing_dot));
        assert_ne!(identity(&missing), identity(&file));
    }

    #[test]
    fn strips_each_normal_suffix_in_any_case() {
        for (stem, expected) in [
            ("Bricks_normal", "Bricks"),
            ("Bricks_Normal", "Bricks"),
            ("Bricks_NORMAL", "Bricks"),
            ("Bricks_nrm", "Bricks"),
            ("Bricks_nor", "Bricks"),
            ("Bricks_n", "Bricks"),
            ("Bricks_N", "Bricks"),
            ("Bricks_NormalGL", "Bricks"),
            ("Bricks_NormalDX", "Bricks"),
            ("Bricks_nor_gl", "Bricks"),
            ("Bricks_nor_dx", "Bricks"),
            ("Bricks_NOR_GL", "Bricks"),
            ("Rock_NRM", "Rock"),
        ] {
            assert_eq!(strip_normal_suffix(stem), expected, "{stem}");
        }
    }

    #[test]
    fn suffixes_are_listed_longest_first_in_lowercase() {
        assert!(NORMAL_SUFFIXES
            .windows(2)
            .all(|pair| pair[0].len() >= pair[1].len()));
        assert!(NORMAL_SUFFIXES.iter().all(|s| *s == s.to_ascii_lowercase()));
        assert!(OTHER_MAP_WORDS.iter().all(|s| *s == s.to_ascii_lowercase()));
    }

    #[test]
    fn longest_suffix_wins() {
        assert_eq!(strip_normal_suffix("rock_nor_gl"), "rock");
        assert_eq!(strip_normal_suffix("rock_normalgl"), "rock");
        assert_eq!(strip_normal_suffix("rock_n_normal"), "rock_n");
    }

    #[test]
    fn other_stems_are_kept() {
        for stem in [
            "Bricks",
            "Bricks_albedo",
            "normal",
            "Bricks-normal",
            "Bricks_normals",
            "Bricks_gl",
            "_normal",
            "_n",
            "brickn",
            "",
            "mur_é",
            "ééé",
        ] {
            assert_eq!(strip_normal_suffix(stem), stem, "{stem}");
        }
        assert_eq!(strip_normal_suffix("é_n"), "é");
    }

    #[test]
    fn names_tell_normal_maps_from_the_other_maps() {
        for stem in [
            "Bricks_NormalGL",
            "wall_NormalDX",
            "rock_n",
            "normal",
            "Normal",
            "castle_brick_nor_gl_1k",
            "Rocks_Hexagons_002_normal",
            "metal_nrm_2048",
        ] {
            assert_eq!(name_hint(stem), NameHint::NormalMap, "{stem}");
        }
        for (stem, word) in [
            ("Rock_ao", "ao"),
            ("ao", "ao"),
            ("height", "height"),
            ("Rock_height", "height"),
            ("castle_brick_arm_1k", "arm"),
            ("Bricks075B_1K_AmbientOcclusion", "ambientocclusion"),
            ("Bricks_Roughness", "roughness"),
            ("tile_ORM", "orm"),
            ("x_BaseColor", "basecolor"),
            ("wood_diff_4k", "diff"),
        ] {
            assert_eq!(name_hint(stem), NameHint::OtherMap(word), "{stem}");
        }
        for stem in [
            "ao_packed_source",
            "plain",
            "Bricks_1K",
            "Rocks_Hexagons_002",
            "brickn",
            "ranormal",
            "x_1k",
            "",
        ] {
            assert_eq!(name_hint(stem), NameHint::Unknown, "{stem}");
        }
    }
}

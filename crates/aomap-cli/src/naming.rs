//! Output names: `Bricks_NormalGL.jpg` → `Bricks_ao.png`.

use std::path::{Path, PathBuf};

/// The default output file name for `input`: its stem without the normal-map suffix, then
/// `suffix`, then `.png`.
pub fn output_file_name(input: &Path, suffix: &str) -> String {
    aomap_pipeline::naming::output_name(&input.to_string_lossy(), suffix, "png")
}

/// The default output path for `input`: next to it, or in `out_dir` when given (in its
/// subfolder `subdir`, which mirrors where a directory scan found the input).
pub fn default_output(
    input: &Path,
    out_dir: Option<&Path>,
    subdir: &Path,
    suffix: &str,
) -> PathBuf {
    let name = output_file_name(input, suffix);
    match out_dir {
        Some(dir) => dir.join(subdir).join(name),
        None => input.with_file_name(name),
    }
}

/// A key identifying the file `path` names, whether or not it exists yet: the canonical path
/// when it exists, else the canonical parent joined with the file name, else the absolute path.
/// Two paths with the same key are the same file (`./a.png` and `a.png`, symlinks...).
pub fn identity(path: &Path) -> PathBuf {
    if let Ok(p) = path.canonicalize() {
        return p;
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    if let (Ok(dir), Some(name)) = (parent.canonicalize(), path.file_name()) {
        return dir.join(name);
    }
    std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_names() {
        assert_eq!(
            output_file_name(Path::new("tex/Bricks_NormalGL.jpg"), "_ao"),
            "Bricks_ao.png"
        );
        assert_eq!(
            output_file_name(Path::new("Stone.tga"), "_occ"),
            "Stone_occ.png"
        );
        assert_eq!(
            output_file_name(Path::new("a.b_n.tif"), "_ao"),
            "a.b_ao.png"
        );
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
}

//! Expansion of the command line's inputs (files, directories, glob patterns) into files.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

/// An input argument that cannot be expanded: a usage error.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    #[error("{pattern}: invalid pattern: {reason}")]
    BadPattern { pattern: String, reason: String },
    #[error("{0}: the pattern matches no image file")]
    NoMatch(String),
    #[error("{}: no image files in this directory{}", dir.display(), if *recursive { "" } else { " (use -r to descend into subdirectories)" })]
    EmptyDir { dir: PathBuf, recursive: bool },
    #[error("{}: cannot list directory: {source}", dir.display())]
    Unlistable {
        dir: PathBuf,
        source: std::io::Error,
    },
}

/// How inputs are expanded.
pub struct Expand<'a> {
    /// Descend into subdirectories of directory inputs.
    pub recursive: bool,
    /// When scanning directories and patterns, skip images whose stem ends with this (outputs of
    /// an earlier run, which must not become inputs of the next one). Empty: skip nothing.
    pub output_suffix: &'a str,
}

/// True when `arg` contains glob metacharacters.
fn is_pattern(arg: &str) -> bool {
    arg.contains(['*', '?', '['])
}

impl Expand<'_> {
    /// Expands every argument, in order, dropping repeats of the same file.
    ///
    /// * an existing file is taken as is (whatever its extension: reading it tells);
    /// * an existing directory contributes its image files (by extension), sorted by name,
    ///   and with `recursive` those of its subdirectories;
    /// * an argument with `*`, `?` or `[` that is not an existing path is a glob pattern whose
    ///   matching image files (and directories, scanned as above) are taken;
    /// * anything else is kept as is, so reading it reports the missing file.
    ///
    /// Each file comes with the folder it was found in relative to the directory argument (or
    /// the directory a pattern matched) that was scanned: empty for files given directly, for
    /// pattern matches and for the scanned directory's own files; `b/c` for `dir/b/c/x.png`
    /// found with `-r` under `dir`. `--out-dir` mirrors it.
    pub fn expand(&self, args: &[PathBuf]) -> Result<Vec<(PathBuf, PathBuf)>, InputError> {
        let mut seen = HashSet::new();
        let mut out = Vec::new();
        let mut push = |p: PathBuf, root: Option<&Path>, out: &mut Vec<(PathBuf, PathBuf)>| {
            if seen.insert(crate::naming::identity(&p)) {
                let sub = root
                    .and_then(|r| p.parent()?.strip_prefix(r).ok())
                    .map(Path::to_path_buf)
                    .unwrap_or_default();
                out.push((p, sub));
            }
        };
        for arg in args {
            if arg.is_dir() {
                let files = self.scan_dir(arg)?;
                if files.is_empty() {
                    return Err(InputError::EmptyDir {
                        dir: arg.clone(),
                        recursive: self.recursive,
                    });
                }
                files.into_iter().for_each(|f| push(f, Some(arg), &mut out));
            } else if arg.exists() {
                push(arg.clone(), None, &mut out);
            } else if is_pattern(&arg.to_string_lossy()) {
                let pattern = arg.to_string_lossy().into_owned();
                let matches = glob::glob(&pattern).map_err(|e| InputError::BadPattern {
                    pattern: pattern.clone(),
                    reason: e.msg.to_owned(),
                })?;
                let mut found = Vec::new();
                for path in matches.flatten() {
                    if path.is_dir() {
                        let files = self.scan_dir(&path)?;
                        found.extend(files.into_iter().map(|f| (f, Some(path.clone()))));
                    } else if self.is_candidate(&path) {
                        found.push((path, None));
                    }
                }
                if found.is_empty() {
                    return Err(InputError::NoMatch(pattern));
                }
                for (f, root) in found {
                    push(f, root.as_deref(), &mut out);
                }
            } else {
                push(arg.clone(), None, &mut out);
            }
        }
        Ok(out)
    }

    /// An image file found by scanning: a supported extension and not an earlier output.
    fn is_candidate(&self, path: &Path) -> bool {
        if !path.is_file() || !aomap_io::is_supported_input(path) {
            return false;
        }
        if self.output_suffix.is_empty() {
            return true;
        }
        let stem = path.file_stem().unwrap_or_default().to_string_lossy();
        !stem.ends_with(self.output_suffix)
    }

    fn scan_dir(&self, dir: &Path) -> Result<Vec<PathBuf>, InputError> {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
            .and_then(|rd| rd.map(|e| e.map(|e| e.path())).collect())
            .map_err(|source| InputError::Unlistable {
                dir: dir.to_path_buf(),
                source,
            })?;
        entries.sort();
        let mut files = Vec::new();
        let mut subdirs = Vec::new();
        for path in entries {
            if path.is_dir() {
                subdirs.push(path);
            } else if self.is_candidate(&path) {
                files.push(path);
            }
        }
        if self.recursive {
            for sub in subdirs {
                files.extend(self.scan_dir(&sub)?);
            }
        }
        Ok(files)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;

    fn touch(p: &Path) {
        fs::create_dir_all(p.parent().unwrap()).unwrap();
        fs::write(p, b"").unwrap();
    }

    #[test]
    fn subfolders_are_reported_relative_to_the_scanned_directory() {
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path();
        touch(&d.join("a_n.png"));
        touch(&d.join("x/b_n.png"));
        touch(&d.join("x/y/c_n.png"));
        let deep = Expand {
            recursive: true,
            output_suffix: "_ao",
        };
        let found = deep
            .expand(&[d.to_path_buf(), d.join("x/b_n.png")])
            .unwrap();
        let subs: Vec<_> = found.iter().map(|(_, s)| s.clone()).collect();
        assert_eq!(
            subs,
            vec![PathBuf::new(), PathBuf::from("x"), PathBuf::from("x/y")]
        );
        let direct = deep.expand(&[d.join("x/y/c_n.png")]).unwrap();
        assert_eq!(direct[0].1, PathBuf::new());
    }

    /// The files [`Expand::expand`] finds, without their subfolders.
    fn files(e: &Expand, args: &[PathBuf]) -> Vec<PathBuf> {
        e.expand(args)
            .unwrap()
            .into_iter()
            .map(|(f, _)| f)
            .collect()
    }

    #[test]
    fn directories_patterns_and_files() {
        let t = tempfile::tempdir().unwrap();
        let d = t.path();
        for f in ["b_n.png", "a_n.jpg", "notes.txt", "a_ao.png", "sub/c_n.tga"] {
            touch(&d.join(f));
        }
        let flat = Expand {
            recursive: false,
            output_suffix: "_ao",
        };
        let deep = Expand {
            recursive: true,
            output_suffix: "_ao",
        };
        assert_eq!(
            files(&flat, &[d.to_path_buf()]),
            vec![d.join("a_n.jpg"), d.join("b_n.png")]
        );
        assert_eq!(
            files(&deep, &[d.to_path_buf()]),
            vec![d.join("a_n.jpg"), d.join("b_n.png"), d.join("sub/c_n.tga")]
        );
        let pattern = d.join("*.png");
        assert_eq!(files(&flat, &[pattern]), vec![d.join("b_n.png")]);
        // Explicit files are taken whatever they are; repeats are dropped.
        let explicit = vec![
            d.join("notes.txt"),
            d.join("a_ao.png"),
            d.join("./notes.txt"),
        ];
        assert_eq!(
            files(&flat, &explicit),
            vec![d.join("notes.txt"), d.join("a_ao.png")]
        );
        // Missing files are passed through for the reader to report.
        assert_eq!(
            files(&flat, &[d.join("missing.png")]),
            vec![d.join("missing.png")]
        );
        assert!(matches!(
            flat.expand(&[d.join("*.exr")]),
            Err(InputError::NoMatch(_))
        ));
        fs::create_dir(d.join("empty")).unwrap();
        assert!(matches!(
            flat.expand(&[d.join("empty")]),
            Err(InputError::EmptyDir { .. })
        ));
    }
}

//! Expansion of the command line's inputs (files, directories, glob patterns) into files.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use aomap_pipeline::naming::NameHint;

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

pub use aomap_pipeline::batch::Input;

/// What the arguments expand to: the files to process, and the files a scan left out with
/// the reason.
#[derive(Debug, Default)]
pub struct Expanded {
    pub inputs: Vec<Input>,
    pub skipped: Vec<(PathBuf, String)>,
}

/// How inputs are expanded.
pub struct Expand<'a> {
    /// Descend into subdirectories of directory inputs.
    pub recursive: bool,
    /// When scanning directories and patterns, skip images whose stem ends with this (outputs of
    /// an earlier run, which must not become inputs of the next one). Empty: skip nothing.
    pub output_suffix: &'a str,
    /// When scanning, take only files matching one of these (all when empty)...
    pub include: Vec<glob::Pattern>,
    /// ...and none of these.
    pub exclude: Vec<glob::Pattern>,
}

/// Parses `--include`/`--exclude` patterns.
pub fn patterns(args: &[String]) -> Result<Vec<glob::Pattern>, InputError> {
    args.iter()
        .map(|p| {
            glob::Pattern::new(p).map_err(|e| InputError::BadPattern {
                pattern: p.clone(),
                reason: e.msg.to_owned(),
            })
        })
        .collect()
}

/// True when `arg` contains glob metacharacters.
fn is_pattern(arg: &str) -> bool {
    arg.contains(['*', '?', '['])
}

/// True when `pattern` matches `path`: its file name, or the whole path when the pattern has a
/// `/`; any case.
fn matches(pattern: &glob::Pattern, path: &Path) -> bool {
    let options = glob::MatchOptions {
        case_sensitive: false,
        ..Default::default()
    };
    if pattern.as_str().contains('/') {
        pattern.matches_path_with(path, options)
    } else {
        path.file_name()
            .is_some_and(|n| pattern.matches_with(&n.to_string_lossy(), options))
    }
}

impl Expand<'_> {
    /// Expands every argument, in order, dropping repeats of the same file.
    ///
    /// * an existing file is taken as is (whatever its extension or name: reading it tells);
    /// * an existing directory contributes its image files (by extension), sorted by name,
    ///   and with `recursive` those of its subdirectories;
    /// * an argument with `*`, `?` or `[` that is not an existing path is a glob pattern whose
    ///   matching image files (and directories, scanned as above) are taken;
    /// * anything else is kept as is, so reading it reports the missing file.
    ///
    /// Files found by a scan (directories and patterns) then go through `--include` and
    /// `--exclude` and their names ([`aomap_pipeline::naming::name_hint`]): earlier outputs and
    /// other maps of a material set are skipped, normal maps taken, and the others taken with
    /// [`Input::check_content`].
    ///
    /// Each file comes with the folder it was found in relative to the directory argument (or
    /// the directory a pattern matched) that was scanned: empty for files given directly, for
    /// pattern matches and for the scanned directory's own files; `b/c` for `dir/b/c/x.png`
    /// found with `-r` under `dir`. `--out-dir` mirrors it.
    pub fn expand(&self, args: &[PathBuf]) -> Result<Expanded, InputError> {
        // Files taken, and files a scan skipped (a file named explicitly later is still taken).
        let mut seen = HashSet::new();
        let mut skipped_ids = HashSet::new();
        let mut out = Expanded::default();
        for arg in args {
            let found: Vec<(PathBuf, Option<PathBuf>)> = if arg.is_dir() {
                let files = self.scan_dir(arg)?;
                if files.is_empty() {
                    return Err(InputError::EmptyDir {
                        dir: arg.clone(),
                        recursive: self.recursive,
                    });
                }
                files.into_iter().map(|f| (f, Some(arg.clone()))).collect()
            } else if !arg.exists() && is_pattern(&arg.to_string_lossy()) {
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
                    } else if is_image_file(&path) {
                        // Pattern matches have no subfolder: the root is their own folder.
                        let root = path.parent().map(Path::to_path_buf).unwrap_or_default();
                        found.push((path, Some(root)));
                    }
                }
                if found.is_empty() {
                    return Err(InputError::NoMatch(pattern));
                }
                found
            } else {
                // A file named explicitly (or a missing one, for the reader to report).
                if seen.insert(aomap_pipeline::naming::identity(arg)) {
                    out.inputs.push(Input {
                        path: arg.clone(),
                        subdir: PathBuf::new(),
                        check_content: false,
                    });
                }
                continue;
            };
            for (path, root) in found {
                let id = aomap_pipeline::naming::identity(&path);
                if seen.contains(&id) {
                    continue;
                }
                match self.classify(&path) {
                    Err(reason) => {
                        if skipped_ids.insert(id) {
                            out.skipped.push((path, reason));
                        }
                    }
                    Ok(check_content) => {
                        seen.insert(id);
                        let subdir = root
                            .as_deref()
                            .and_then(|r| path.parent()?.strip_prefix(r).ok())
                            .map(Path::to_path_buf)
                            .unwrap_or_default();
                        out.inputs.push(Input {
                            path,
                            subdir,
                            check_content,
                        });
                    }
                }
            }
        }
        out.skipped
            .retain(|(p, _)| !seen.contains(&aomap_pipeline::naming::identity(p)));
        Ok(out)
    }

    /// Whether a scanned file is taken: `Ok(check_content)`, or the reason it is skipped.
    fn classify(&self, path: &Path) -> Result<bool, String> {
        if let Some(p) = self.exclude.iter().find(|p| matches(p, path)) {
            return Err(format!("excluded by --exclude {}", p.as_str()));
        }
        if !self.include.is_empty() && !self.include.iter().any(|p| matches(p, path)) {
            return Err("not matched by --include".to_owned());
        }
        let stem = path.file_stem().unwrap_or_default().to_string_lossy();
        if !self.output_suffix.is_empty() && stem.ends_with(self.output_suffix) {
            return Err(format!(
                "an output of an earlier run (the name ends with {})",
                self.output_suffix
            ));
        }
        match aomap_pipeline::naming::name_hint(&stem) {
            NameHint::NormalMap => Ok(false),
            NameHint::OtherMap(word) => Err(format!("not a normal map (the name says '{word}')")),
            NameHint::Unknown => Ok(true),
        }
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
            } else if is_image_file(&path) {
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

/// A file with an image extension aomap reads.
fn is_image_file(path: &Path) -> bool {
    path.is_file() && aomap_io::is_supported_input(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;

    fn touch(p: &Path) {
        fs::create_dir_all(p.parent().unwrap()).unwrap();
        fs::write(p, b"").unwrap();
    }

    fn expand(recursive: bool) -> Expand<'static> {
        Expand {
            recursive,
            output_suffix: "_ao",
            include: Vec::new(),
            exclude: Vec::new(),
        }
    }

    #[test]
    fn subfolders_are_reported_relative_to_the_scanned_directory() {
        let tmp = tempfile::tempdir().unwrap();
        let d = tmp.path();
        touch(&d.join("a_n.png"));
        touch(&d.join("x/b_n.png"));
        touch(&d.join("x/y/c_n.png"));
        let deep = expand(true);
        let found = deep
            .expand(&[d.to_path_buf(), d.join("x/b_n.png")])
            .unwrap();
        let subs: Vec<_> = found.inputs.iter().map(|i| i.subdir.clone()).collect();
        assert_eq!(
            subs,
            vec![PathBuf::new(), PathBuf::from("x"), PathBuf::from("x/y")]
        );
        let direct = deep.expand(&[d.join("x/y/c_n.png")]).unwrap();
        assert_eq!(direct.inputs[0].subdir, PathBuf::new());
    }

    /// The files [`Expand::expand`] takes.
    fn files(e: &Expand, args: &[PathBuf]) -> Vec<PathBuf> {
        e.expand(args)
            .unwrap()
            .inputs
            .into_iter()
            .map(|i| i.path)
            .collect()
    }

    #[test]
    fn directories_patterns_and_files() {
        let t = tempfile::tempdir().unwrap();
        let d = t.path();
        for f in ["b_n.png", "a_n.jpg", "notes.txt", "a_ao.png", "sub/c_n.tga"] {
            touch(&d.join(f));
        }
        let (flat, deep) = (expand(false), expand(true));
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

    #[test]
    fn scans_take_normal_maps_by_name_and_leave_the_rest_to_the_contents() {
        let t = tempfile::tempdir().unwrap();
        let d = t.path();
        for f in [
            "Rock_normal.png",
            "Rock_height.png",
            "Rock_ao.png",
            "Rock_ORM.png",
            "normal.jpg",
            "ao.jpg",
            "ao_packed_source.jpg",
        ] {
            touch(&d.join(f));
        }
        let found = expand(false).expand(&[d.to_path_buf()]).unwrap();
        let taken: Vec<(String, bool)> = found
            .inputs
            .iter()
            .map(|i| {
                let name = i.path.file_name().unwrap().to_string_lossy().into_owned();
                (name, i.check_content)
            })
            .collect();
        assert_eq!(
            taken,
            vec![
                ("Rock_normal.png".to_owned(), false),
                ("ao_packed_source.jpg".to_owned(), true),
                ("normal.jpg".to_owned(), false),
            ]
        );
        let skipped: Vec<String> = found
            .skipped
            .iter()
            .map(|(p, _)| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            skipped,
            vec!["Rock_ORM.png", "Rock_ao.png", "Rock_height.png", "ao.jpg"]
        );
    }

    #[test]
    fn include_and_exclude_filter_scans_only() {
        let t = tempfile::tempdir().unwrap();
        let d = t.path();
        for f in ["a_n.png", "b_n.png", "c_n.tga", "sub/d_n.png"] {
            touch(&d.join(f));
        }
        let e = Expand {
            include: patterns(&["*.PNG".to_owned()]).unwrap(),
            exclude: patterns(&["b_*".to_owned(), "*/sub/*".to_owned()]).unwrap(),
            ..expand(true)
        };
        let found = e.expand(&[d.to_path_buf(), d.join("c_n.tga")]).unwrap();
        let names: Vec<_> = found.inputs.iter().map(|i| i.path.clone()).collect();
        assert_eq!(names, vec![d.join("a_n.png"), d.join("c_n.tga")]);
        assert_eq!(found.skipped.len(), 2, "{:?}", found.skipped);
        assert!(patterns(&["[".to_owned()]).is_err());
    }
}

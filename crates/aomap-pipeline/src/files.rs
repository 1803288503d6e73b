//! Writing the outputs of one run all or none.
//!
//! A run can produce several files (the AO, the height, the bent normals). They are encoded in
//! memory first; [`write_all_or_none`] then checks every destination, writes every file to a
//! temporary file next to its destination and only then renames them into place. If anything
//! fails before the renames nothing is left behind; if a rename fails, the files this run had
//! already created are removed again (a file that replaced an existing one with `overwrite`
//! cannot be restored and stays).

use std::fs;
use std::io;
use std::path::PathBuf;

use aomap_io::{check_destination, stage_file, IoError, IoErrorKind};

/// One encoded output and where it goes.
#[derive(Debug, Clone)]
pub struct PendingFile {
    /// The destination.
    pub path: PathBuf,
    /// The complete file contents.
    pub bytes: Vec<u8>,
    /// Replace the destination when it exists (otherwise an existing file is an error).
    pub replace: bool,
}

/// Files written to temporary files next to their destinations, not yet in place.
pub struct Staged {
    files: Vec<(tempfile::NamedTempFile, PathBuf, bool)>,
}

/// Checks every destination, then writes every file to a temporary file in its destination's
/// folder. On any failure the temporary files already written are removed.
pub fn stage(files: &[PendingFile]) -> Result<Staged, IoError> {
    for f in files {
        check_destination(&f.path, f.replace)?;
    }
    let mut staged = Vec::with_capacity(files.len());
    for f in files {
        // On error the files staged so far are dropped, which deletes them.
        staged.push((stage_file(&f.path, &f.bytes)?, f.path.clone(), f.replace));
    }
    Ok(Staged { files: staged })
}

impl Staged {
    /// Renames every staged file into place. When one fails, the files placed before it that
    /// did not exist before are removed, and the remaining temporary files are deleted.
    pub fn place(self) -> Result<(), IoError> {
        let mut created: Vec<PathBuf> = Vec::new();
        for (tmp, path, replace) in self.files {
            let existed = fs::symlink_metadata(&path).is_ok();
            let persisted = if replace {
                tmp.persist(&path)
            } else {
                tmp.persist_noclobber(&path)
            };
            if let Err(e) = persisted {
                // `e.file` is dropped with `e`, deleting its temporary file; the ones not yet
                // reached are dropped with the iterator.
                for p in &created {
                    let _ = fs::remove_file(p);
                }
                let kind = if !replace && e.error.kind() == io::ErrorKind::AlreadyExists {
                    IoErrorKind::OutputExists
                } else {
                    IoErrorKind::OutputNotWritable(e.error)
                };
                return Err(IoError::new(path, kind));
            }
            if !existed {
                created.push(path);
            }
        }
        Ok(())
    }
}

/// [`stage`] then [`Staged::place`]: every file of `files` is written, or none is (see the
/// module documentation for the one exception).
pub fn write_all_or_none(files: &[PendingFile]) -> Result<(), IoError> {
    stage(files)?.place()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn pending(path: PathBuf, bytes: &[u8], replace: bool) -> PendingFile {
        PendingFile {
            path,
            bytes: bytes.to_vec(),
            replace,
        }
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn all_files_are_written() {
        let t = tempfile::tempdir().unwrap();
        let (a, b) = (t.path().join("a.png"), t.path().join("b.exr"));
        write_all_or_none(&[
            pending(a.clone(), b"A", false),
            pending(b.clone(), b"B", false),
        ])
        .unwrap();
        assert_eq!(fs::read(&a).unwrap(), b"A");
        assert_eq!(fs::read(&b).unwrap(), b"B");
        assert_eq!(names(t.path()), vec!["a.png", "b.exr"]);
    }

    #[test]
    fn a_bad_destination_writes_nothing() {
        let t = tempfile::tempdir().unwrap();
        let a = t.path().join("a.png");
        let exists = t.path().join("b.png");
        fs::write(&exists, b"old").unwrap();
        let e = write_all_or_none(&[
            pending(a.clone(), b"A", false),
            pending(exists, b"B", false),
        ])
        .unwrap_err();
        assert!(matches!(e.kind(), IoErrorKind::OutputExists), "{e}");
        let missing = t.path().join("nodir/c.png");
        let e = write_all_or_none(&[
            pending(a.clone(), b"A", false),
            pending(missing, b"C", false),
        ])
        .unwrap_err();
        assert!(matches!(e.kind(), IoErrorKind::OutputDirMissing), "{e}");
        assert_eq!(names(t.path()), vec!["b.png"]);
    }

    #[test]
    fn a_failed_rename_removes_the_files_this_run_created() {
        let t = tempfile::tempdir().unwrap();
        let (a, b) = (t.path().join("a.png"), t.path().join("b.png"));
        let staged = stage(&[
            pending(a.clone(), b"A", false),
            pending(b.clone(), b"B", true),
        ])
        .unwrap();
        // Something takes the second destination between the checks and the renames.
        fs::create_dir(&b).unwrap();
        fs::write(b.join("keep"), b"x").unwrap();
        assert!(staged.place().is_err());
        assert!(!a.exists());
        assert_eq!(names(t.path()), vec!["b.png"]);
        assert_eq!(names(&b), vec!["keep"]);
    }
}

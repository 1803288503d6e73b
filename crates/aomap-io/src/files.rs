//! Files: opening inputs, and writing outputs atomically.
//!
//! Encoding happens in memory; the bytes go to a temporary file in the destination directory
//! that is then renamed over the destination, so readers never see a partial file and a failed
//! write leaves nothing behind. [`check_destination`] and [`stage_file`] are the two halves
//! before the rename, shared with writers of several files at once.

use std::fs::{self, File};
use std::io::{self, Write};
use std::path::Path;

use crate::error::{IoError, IoErrorKind};

/// Opens an input file, telling a missing file from one that cannot be read.
pub(crate) fn open_input(path: &Path) -> Result<File, IoError> {
    let unreadable = |e| IoError::new(path, IoErrorKind::Unreadable(e));
    let file = File::open(path).map_err(|e| {
        if e.kind() == io::ErrorKind::NotFound {
            IoError::new(path, IoErrorKind::NotFound)
        } else {
            unreadable(e)
        }
    })?;
    // Opening a directory succeeds on Unix; reading it would fail with a less clear message.
    match file.metadata() {
        Ok(meta) if meta.is_dir() => Err(unreadable(io::Error::other("is a directory"))),
        Ok(_) => Ok(file),
        Err(e) => Err(unreadable(e)),
    }
}

/// The contents of the file at `path`, `None` when it does not exist.
pub(crate) fn read_if_exists(path: &Path) -> Result<Option<Vec<u8>>, IoError> {
    match fs::read(path) {
        Ok(b) => Ok(Some(b)),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(IoError::new(path, IoErrorKind::Unreadable(e))),
    }
}

/// The folder a file at `path` goes into (`.` for a bare file name).
fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Checks that a file can be written at `path`: its folder exists, and the path is free (or,
/// with `replace`, holds a file rather than a folder). Nothing is written.
pub fn check_destination(path: &Path, replace: bool) -> Result<(), IoError> {
    let error = |kind| IoError::new(path, kind);
    let not_writable = |source| error(IoErrorKind::OutputNotWritable(source));
    let dir = parent_dir(path);
    match fs::metadata(dir) {
        Ok(meta) if meta.is_dir() => {}
        Ok(_) => {
            return Err(not_writable(io::Error::other(format!(
                "{} is not a directory",
                dir.display()
            ))))
        }
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            return Err(error(IoErrorKind::OutputDirMissing))
        }
        Err(e) => return Err(not_writable(e)),
    }
    match fs::symlink_metadata(path) {
        Ok(_) if !replace => Err(error(IoErrorKind::OutputExists)),
        Ok(meta) if meta.is_dir() => {
            Err(not_writable(io::Error::other("a directory is in the way")))
        }
        _ => Ok(()),
    }
}

/// The start of the name of aomap's temporary files.
const TEMP_PREFIX: &str = ".aomap-";
/// The end of the name of aomap's temporary files.
const TEMP_SUFFIX: &str = ".tmp";

/// Removes the temporary files that runs of aomap killed before they finished left in `dir`
/// (`.aomap-<pid>-<random>.tmp`, whose process no longer exists), and returns how many. Files of
/// running processes, names of any other form and unreadable folders are left alone. Knowing
/// whether a process exists needs `/proc` (Linux); elsewhere nothing is removed.
pub fn remove_stale_temporaries(dir: &Path) -> usize {
    let Ok(entries) = fs::read_dir(dir) else {
        return 0;
    };
    let proc = Path::new("/proc/self");
    if !proc.exists() {
        return 0;
    }
    let mut removed = 0;
    for entry in entries.flatten() {
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let Some(rest) = name
            .strip_prefix(TEMP_PREFIX)
            .and_then(|r| r.strip_suffix(TEMP_SUFFIX))
        else {
            continue;
        };
        let Some(pid) = rest.split('-').next().and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        let alive = pid == std::process::id() || Path::new("/proc").join(pid.to_string()).exists();
        if !alive
            && entry.file_type().is_ok_and(|t| t.is_file())
            && fs::remove_file(entry.path()).is_ok()
        {
            removed += 1;
        }
    }
    removed
}

/// Writes `bytes` to a new temporary file in `path`'s folder, synced to disk, to be renamed onto
/// `path` (dropping it deletes it). It gets the mode an ordinary new file gets (0666 less the
/// umask) rather than the owner-only mode of temporary files.
pub fn stage_file(path: &Path, bytes: &[u8]) -> Result<tempfile::NamedTempFile, IoError> {
    let not_writable = |source| IoError::new(path, IoErrorKind::OutputNotWritable(source));
    let mut builder = tempfile::Builder::new();
    // `.aomap-<pid>-<random>.tmp`: the process id tells a later run whether the writer is gone
    // ([`remove_stale_temporaries`]).
    let prefix = format!("{TEMP_PREFIX}{}-", std::process::id());
    builder.prefix(&prefix).suffix(TEMP_SUFFIX);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder.tempfile_in(parent_dir(path)).map_err(|e| {
        if e.kind() == io::ErrorKind::NotFound {
            IoError::new(path, IoErrorKind::OutputDirMissing)
        } else {
            not_writable(e)
        }
    })?;
    // On error `tmp` is dropped here, which deletes the temporary file.
    tmp.write_all(bytes).map_err(not_writable)?;
    tmp.as_file().sync_all().map_err(not_writable)?;
    Ok(tmp)
}

/// Writes `bytes` to `path` through a temporary file in the same directory, renamed into place.
///
/// Readers of `path` see either the old file or the complete new one, never a partial write.
/// Without `overwrite` an existing file is never touched: it is checked up front, and the final
/// rename refuses to replace a file that appeared in the meantime. On any failure the temporary
/// file is removed.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8], overwrite: bool) -> Result<(), IoError> {
    check_destination(path, overwrite)?;
    let tmp = stage_file(path, bytes)?;
    let persisted = if overwrite {
        tmp.persist(path)
    } else {
        tmp.persist_noclobber(path)
    };
    persisted.map(|_| ()).map_err(|e| {
        // `e.file` is dropped with `e`, deleting the temporary file.
        let kind = if !overwrite && e.error.kind() == io::ErrorKind::AlreadyExists {
            IoErrorKind::OutputExists
        } else {
            IoErrorKind::OutputNotWritable(e.error)
        };
        IoError::new(path, kind)
    })
}

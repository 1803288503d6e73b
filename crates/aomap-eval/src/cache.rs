//! A disk cache of computed maps for the evaluation runs (the horizon term of ten 1K maps takes
//! about a minute per variant). Maps are stored as raw little-endian `f32` with a two-word size
//! header under a key that names the material and every parameter; delete the folder after
//! changing an AO method.

use std::path::{Path, PathBuf};

use aomap::ScalarMap;

/// A folder of cached maps; `None` disables caching.
pub struct Cache {
    dir: Option<PathBuf>,
}

impl Cache {
    /// A cache in `dir` (created on first store), or no cache.
    pub fn new(dir: Option<&Path>) -> Self {
        Self {
            dir: dir.map(Path::to_path_buf),
        }
    }

    /// The cached map of `key`, or `compute()`'s result (stored for next time).
    pub fn get_or(
        &self,
        key: &str,
        compute: impl FnOnce() -> Result<ScalarMap, String>,
    ) -> Result<ScalarMap, String> {
        let Some(dir) = &self.dir else {
            return compute();
        };
        let path = dir.join(format!("{}.f32", sanitize(key)));
        if let Some(m) = read(&path) {
            return Ok(m);
        }
        let m = compute()?;
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let mut bytes = Vec::with_capacity(8 + 4 * m.data().len());
        bytes.extend((m.width() as u32).to_le_bytes());
        bytes.extend((m.height() as u32).to_le_bytes());
        for v in m.data() {
            bytes.extend(v.to_le_bytes());
        }
        std::fs::write(&path, bytes).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(m)
    }
}

fn sanitize(key: &str) -> String {
    key.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

fn read(path: &Path) -> Option<ScalarMap> {
    let bytes = std::fs::read(path).ok()?;
    let word = |i: usize| -> Option<usize> {
        Some(u32::from_le_bytes(bytes.get(i..i + 4)?.try_into().ok()?) as usize)
    };
    let (w, h) = (word(0)?, word(4)?);
    if bytes.len() != 8 + 4 * w * h {
        return None;
    }
    let data = bytes[8..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().expect("four bytes")))
        .collect();
    ScalarMap::from_vec(w, h, data).ok()
}

//! Scores against the baked AO of real materials.
//!
//! A materials folder holds one sub-folder per material with `normal.*` (the tangent-space
//! normal map), `ao.*` (AO baked from the real geometry, 1 = unoccluded) and an `index.tsv`
//! whose `convention` column gives the measured green-channel convention (`OpenGL(Y+)` or
//! `DirectX(Y-)`). Baked AO contains occlusion no normal map encodes (deep gaps, vertical steps),
//! so no method reaches r = 1 there; the table shows where each idea works and where it fails.

use std::path::{Path, PathBuf};

use aomap::{Convention, NormalMap, PackedNormals, ScalarMap};

/// One material of the set.
pub struct Material {
    pub name: String,
    pub normal_path: PathBuf,
    pub ao_path: PathBuf,
    pub convention: Convention,
}

/// Reads the normal map of every material listed in `dir` (decoded as `convention`, or as the
/// material's own measured convention when `None`) and hands it to `score`. Errors (the
/// listing, a file) are printed, one line each; the result is false when any occurred or any
/// `score` returned false.
pub fn score_material_normals(
    dir: &Path,
    convention: Option<Convention>,
    mut score: impl FnMut(&Material, &aomap::PackedNormals) -> bool,
) -> bool {
    let materials = match list_materials(dir) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("{}: {e}", dir.display());
            return false;
        }
    };
    let mut all_ok = true;
    for m in &materials {
        let opts = aomap_io::ReadOptions {
            convention: convention.unwrap_or(m.convention),
            ..Default::default()
        };
        match aomap_io::read_packed_normals(&m.normal_path, &opts) {
            Ok(packed) => all_ok &= score(m, &packed),
            Err(e) => {
                eprintln!("{e}");
                all_ok = false;
            }
        }
    }
    all_ok
}

/// Reads `index.tsv` and locates every material's files.
pub fn list_materials(dir: &Path) -> Result<Vec<Material>, String> {
    let index = dir.join("index.tsv");
    let text = std::fs::read_to_string(&index).map_err(|e| format!("{}: {e}", index.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split('\t').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or(format!("{}: no '{name}' column", index.display()))
    };
    let (name_col, conv_col) = (col("name")?, col("convention")?);
    let mut out = Vec::new();
    for line in lines.filter(|l| !l.trim().is_empty()) {
        let fields: Vec<&str> = line.split('\t').collect();
        let name = fields
            .get(name_col)
            .ok_or("short line in index.tsv")?
            .to_string();
        let convention = if fields
            .get(conv_col)
            .is_some_and(|c| c.starts_with("DirectX"))
        {
            Convention::DirectX
        } else {
            Convention::OpenGl
        };
        let folder = dir.join(&name);
        let find = |stem: &str| -> Result<PathBuf, String> {
            std::fs::read_dir(&folder)
                .map_err(|e| format!("{}: {e}", folder.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .find(|p| p.file_stem().is_some_and(|s| s == stem))
                .ok_or(format!("{}: no {stem}.* file", folder.display()))
        };
        out.push(Material {
            normal_path: find("normal")?,
            ao_path: find("ao")?,
            name,
            convention,
        });
    }
    Ok(out)
}

/// Loads a material's normal map (as its convention says) and its baked AO in [0, 1].
pub fn load(m: &Material) -> Result<(NormalMap, ScalarMap), String> {
    let opts = aomap_io::ReadOptions {
        convention: m.convention,
        ..Default::default()
    };
    let normals = aomap_io::read_normal_map(&m.normal_path, &opts).map_err(|e| e.to_string())?;
    let ao = baked_ao(m, normals.width(), normals.height())?;
    Ok((normals, ao))
}

/// The settings of a material in the default table: the defaults, with the convention fixed to
/// the material's measured one.
pub fn material_settings(m: &Material) -> aomap_pipeline::Settings {
    aomap_pipeline::Settings {
        convention: aomap_pipeline::OrAuto::Fixed(m.convention),
        ..Default::default()
    }
}

/// Loads a material's normal map as the tool reads it (packed, decoded with `settings`'
/// [read options](aomap_pipeline::Settings::read_options)) and its baked AO in [0, 1].
pub fn load_packed(
    m: &Material,
    settings: &aomap_pipeline::Settings,
) -> Result<(PackedNormals, ScalarMap), String> {
    let normals = aomap_io::read_packed_normals(&m.normal_path, &settings.read_options())
        .map_err(|e| e.to_string())?;
    let ao = baked_ao(m, normals.width(), normals.height())?;
    Ok((normals, ao))
}

/// A material's baked AO, checked to be `width × height`.
fn baked_ao(m: &Material, width: usize, height: usize) -> Result<ScalarMap, String> {
    let ao = read_grey(&m.ao_path)?;
    if (ao.width(), ao.height()) != (width, height) {
        return Err(format!("{}: AO and normal map sizes differ", m.name));
    }
    Ok(ao)
}

/// Reads any image as grey values in [0, 1] (luminance of colour images).
pub fn read_grey(path: &Path) -> Result<ScalarMap, String> {
    let img = image::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let grey = img.to_luma32f();
    ScalarMap::from_vec(
        grey.width() as usize,
        grey.height() as usize,
        grey.into_raw(),
    )
    .map_err(|e| e.to_string())
}

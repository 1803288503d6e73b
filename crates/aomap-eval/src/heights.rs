//! The height maps shipped with real materials: the AO from the given height (its depth fitted to
//! the normals, `--height auto`) against the AO from the height integrated from the normals,
//! both scored against the baked AO.

use std::path::PathBuf;

use aomap_pipeline::height_map::{find_sibling, Origin, RawHeight};
use aomap_pipeline::settings::HeightSource;
use aomap_pipeline::{bake_normals, Extras, Method, Settings};

use crate::metrics::{mae, pearson};
use crate::real::Material;

/// Prints, for every material with a height map next to its normal map, the fit (depth and r)
/// and Pearson r, MAE and mean level of `horizon` and `combined` with and without the height
/// map; then the means. Every number comes from [`bake_normals`], the code `aomap` runs.
pub fn table(materials: &[Material]) -> Result<(), String> {
    let methods = [Method::Horizon, Method::Combined];
    println!(
        "| material | depth (texels/unit) | fit r | horizon r: integrated → height map | \
         combined r: integrated → height map | combined MAE | combined mean (baked) |"
    );
    println!("| --- | ---: | ---: | ---: | ---: | ---: | ---: |");
    let mut sums = [[0.0f64; 2]; 2];
    let mut mae_sums = [0.0f64; 2];
    let mut level_sums = [0.0f64; 3];
    let mut n = 0usize;
    // Per material, combined's r with the height map at each candidate relief gain.
    let mut by_gain: Vec<[f64; GAINS.len()]> = Vec::new();
    for m in materials {
        let Some(height_path) = find_sibling(&m.normal_path) else {
            continue;
        };
        let base = crate::real::material_settings(m);
        let (normals, baked) = crate::real::load_packed(m, &base)?;
        let map = aomap_io::read_height_map(&height_path, &base.read_options())
            .map_err(|e| e.to_string())?;
        let raw = RawHeight {
            map,
            origin: Origin::Found(PathBuf::from(&height_path)),
        };
        let mut cells = Vec::new();
        let mut fit = None;
        for (i, method) in methods.iter().enumerate() {
            let settings = Settings {
                method: *method,
                height_map: HeightSource::Auto,
                ..base.clone()
            };
            let plain = bake_normals(&settings, normals.clone(), None, None, Extras::default())
                .map_err(|e| e.to_string())?;
            let given = bake_normals(
                &settings,
                normals.clone(),
                None,
                Some(std::borrow::Cow::Borrowed(&raw)),
                Extras::default(),
            )
            .map_err(|e| e.to_string())?;
            fit = given.height_map.clone();
            let (a, b) = (&plain.outputs.ao, &given.outputs.ao);
            let r = [
                pearson(a.data(), baked.data()),
                pearson(b.data(), baked.data()),
            ];
            sums[i][0] += r[0];
            sums[i][1] += r[1];
            cells.push(format!("{:.3} → {:.3}", r[0], r[1]));
            if *method == Method::Combined {
                let e = [mae(a.data(), baked.data()), mae(b.data(), baked.data())];
                mae_sums[0] += e[0];
                mae_sums[1] += e[1];
                level_sums[0] += a.mean();
                level_sums[1] += b.mean();
                level_sums[2] += baked.mean();
                cells.push(format!("{:.3} → {:.3}", e[0], e[1]));
                cells.push(format!(
                    "{:.3} → {:.3} ({:.3})",
                    a.mean(),
                    b.mean(),
                    baked.mean()
                ));
            }
        }
        let fit = fit.ok_or("no fit")?;
        let mut row = [0.0; GAINS.len()];
        for (g, gain) in GAINS.iter().enumerate() {
            // The combined method deepens a given height by RELIEF_GAIN; the height scale
            // multiplies it, so `gain / RELIEF_GAIN` as the scale is that gain.
            let settings = Settings {
                method: Method::Combined,
                height_scale: f64::from(*gain / aomap::combined::RELIEF_GAIN),
                ..base.clone()
            };
            let ao = bake_normals(
                &settings,
                normals.clone(),
                None,
                Some(std::borrow::Cow::Borrowed(&raw)),
                Extras::default(),
            )
            .map_err(|e| e.to_string())?
            .outputs
            .ao;
            row[g] = pearson(ao.data(), baked.data());
        }
        by_gain.push(row);
        println!(
            "| {} | {:.2} | {:.3} | {} |{}",
            m.name,
            fit.depth,
            fit.r,
            cells.join(" | "),
            if fit.used { "" } else { " (not used)" }
        );
        n += 1;
        eprintln!("{}: done", m.name);
    }
    if n == 0 {
        return Err("no material has a height map".to_owned());
    }
    let k = n as f64;
    println!(
        "| **mean of {n}** | | | **{:.3} → {:.3}** | **{:.3} → {:.3}** | **{:.3} → {:.3}** | **{:.3} → {:.3} ({:.3})** |",
        sums[0][0] / k,
        sums[0][1] / k,
        sums[1][0] / k,
        sums[1][1] / k,
        mae_sums[0] / k,
        mae_sums[1] / k,
        level_sums[0] / k,
        level_sums[1] / k,
        level_sums[2] / k
    );
    println!(
        "\n| combined with the height map, relief gain | {} |",
        GAINS.map(|g| g.to_string()).join(" | ")
    );
    println!("| --- |{}", " ---: |".repeat(GAINS.len()));
    let means: Vec<f64> = (0..GAINS.len())
        .map(|g| by_gain.iter().map(|r| r[g]).sum::<f64>() / k)
        .collect();
    println!(
        "| mean r (in sample) | {} |",
        means
            .iter()
            .map(|m| format!("{m:.3}"))
            .collect::<Vec<_>>()
            .join(" | ")
    );
    // Leave one out: the gain that is best on the other materials, scored on the one left out.
    let mut loo = 0.0;
    let mut chosen = Vec::new();
    for (i, row) in by_gain.iter().enumerate() {
        let best = (0..GAINS.len())
            .max_by(|&a, &b| {
                let others = |g: usize| -> f64 {
                    by_gain
                        .iter()
                        .enumerate()
                        .filter(|(j, _)| *j != i)
                        .map(|(_, r)| r[g])
                        .sum()
                };
                others(a).total_cmp(&others(b))
            })
            .expect("gains");
        loo += row[best] / k;
        chosen.push(GAINS[best].to_string());
    }
    println!(
        "\nLeave-one-out mean r of combined with the height map (gain chosen on the others): \
         {loo:.3} (gains chosen: {})",
        chosen.join(", ")
    );
    Ok(())
}

/// The relief gains the leave-one-out check chooses from (the combined method's is
/// [`aomap::combined::RELIEF_GAIN`]).
const GAINS: [f32; 4] = [1.0, 1.5, 2.0, 3.0];

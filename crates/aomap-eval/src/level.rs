//! The level of the combined method's AO against the baked AO, and the occlusion gain chosen by
//! leave-one-out.
//!
//! Pearson r ignores level; a user sees it first. The combined method's fusion ends with
//! `AO = clamp(1 − o, 0, 1)`, where `o` is the fused occlusion; a gain `g` on it,
//! `clamp(1 − g·o, 0, 1)`, would leave r unchanged (up to texels clamped at 0) and scale how
//! dark the map is. Applied to the output, `clamp(1 − g·(1 − AO), 0, 1)` is the same map. This
//! table scores candidate gains on each material (MAE and mean level against the baked AO),
//! then chooses the gain on all materials but one and scores the one left out, for the runs
//! without and with the materials' own height maps. Every map comes from [`bake_normals`], the
//! code `aomap` runs. The tool has no such gain: the table is the evidence that one chosen on
//! these materials would not carry to others (docs/QUALITY.md).

use std::path::PathBuf;

use aomap::ScalarMap;
use aomap_pipeline::height_map::{find_sibling, Origin, RawHeight};
use aomap_pipeline::settings::HeightSource;
use aomap_pipeline::{bake_normals, Extras, Method, Settings};

use crate::metrics::{mae, pearson};
use crate::real::Material;

/// The gains scored: 1 to 3 in steps of 0.05.
fn gains() -> Vec<f64> {
    (0..=40).map(|i| 1.0 + 0.05 * i as f64).collect()
}

/// `clamp(1 − g·(1 − ao), 0, 1)`: the AO with its occlusion scaled by `g`.
fn with_gain(ao: &[f32], g: f64) -> Vec<f32> {
    ao.iter()
        .map(|&a| (1.0 - g * (1.0 - a as f64)).clamp(0.0, 1.0) as f32)
        .collect()
}

/// One configuration's maps: the combined AO and the baked AO of each material it covers.
struct Runs {
    label: &'static str,
    names: Vec<String>,
    maps: Vec<(ScalarMap, ScalarMap)>,
}

/// Prints the level table for the combined method's defaults, without and with height maps.
pub fn table(materials: &[Material]) -> Result<(), String> {
    let mut plain = Runs {
        label: "without height maps (all materials)",
        names: Vec::new(),
        maps: Vec::new(),
    };
    let mut given = Runs {
        label: "with the material's height map (where it has one)",
        names: Vec::new(),
        maps: Vec::new(),
    };
    for m in materials {
        let base = Settings {
            method: Method::Combined,
            height_map: HeightSource::None,
            ..crate::real::material_settings(m)
        };
        let (normals, baked) = crate::real::load_packed(m, &base)?;
        let run = |height: Option<&RawHeight>| {
            bake_normals(
                &base,
                normals.clone(),
                None,
                height.map(std::borrow::Cow::Borrowed),
                Extras::default(),
            )
            .map(|b| b.outputs.ao)
            .map_err(|e| format!("{}: {e}", m.name))
        };
        plain.names.push(m.name.clone());
        plain.maps.push((run(None)?, baked.clone()));
        if let Some(path) = find_sibling(&m.normal_path) {
            let map = aomap_io::read_height_map(&path, &base.read_options())
                .map_err(|e| e.to_string())?;
            let raw = RawHeight {
                map,
                origin: Origin::Found(PathBuf::from(&path)),
            };
            given.names.push(m.name.clone());
            given.maps.push((run(Some(&raw))?, baked));
        }
        eprintln!("{}: done", m.name);
    }
    for runs in [&plain, &given] {
        report(runs);
    }
    Ok(())
}

/// Mean MAE over `set` (indices into `runs.maps`) at gain `g`.
fn mean_mae(runs: &Runs, set: &[usize], g: f64) -> f64 {
    set.iter()
        .map(|&i| {
            let (ao, baked) = &runs.maps[i];
            mae(&with_gain(ao.data(), g), baked.data())
        })
        .sum::<f64>()
        / set.len() as f64
}

fn report(runs: &Runs) {
    let n = runs.maps.len();
    if n < 2 {
        return;
    }
    let gains = gains();
    let all: Vec<usize> = (0..n).collect();
    let best = |set: &[usize]| -> f64 {
        gains
            .iter()
            .copied()
            .min_by(|&a, &b| mean_mae(runs, set, a).total_cmp(&mean_mae(runs, set, b)))
            .expect("gains")
    };
    println!("\n## Combined, {}\n", runs.label);
    println!(
        "| material | gain chosen on the others | r | MAE at gain 1 → chosen | mean AO at gain 1 → chosen | baked mean |"
    );
    println!("| --- | ---: | ---: | ---: | ---: | ---: |");
    let (mut sum_mae, mut sum_mae1, mut sum_level, mut sum_level1, mut sum_baked, mut sum_r) =
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for out in 0..n {
        let train: Vec<usize> = (0..n).filter(|&k| k != out).collect();
        let g = best(&train);
        let (ao, baked) = &runs.maps[out];
        let at = |g: f64| with_gain(ao.data(), g);
        let (one, chosen) = (at(1.0), at(g));
        let mean = |v: &[f32]| v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64;
        let r = pearson(&chosen, baked.data());
        let (e1, e) = (mae(&one, baked.data()), mae(&chosen, baked.data()));
        let (l1, l) = (mean(&one), mean(&chosen));
        println!(
            "| {} | {g:.2} | {r:.3} | {e1:.3} → {e:.3} | {l1:.3} → {l:.3} | {:.3} |",
            runs.names[out],
            baked.mean()
        );
        sum_mae += e;
        sum_mae1 += e1;
        sum_level += l;
        sum_level1 += l1;
        sum_baked += baked.mean();
        sum_r += r;
    }
    let k = n as f64;
    println!(
        "| **leave-one-out mean** | | **{:.3}** | **{:.3} → {:.3}** | **{:.3} → {:.3}** | **{:.3}** |",
        sum_r / k,
        sum_mae1 / k,
        sum_mae / k,
        sum_level1 / k,
        sum_level / k,
        sum_baked / k
    );
    let g = best(&all);
    println!(
        "\nIn sample (all {n}): gain {g:.2}, MAE {:.3} (gain 1, the tool's output: {:.3}).",
        mean_mae(runs, &all, g),
        mean_mae(runs, &all, 1.0)
    );
}

//! `aomap-eval real --explore`: the variants of the combined method tried on the real materials,
//! so that the evidence in `docs/combined.md` can be reproduced.
//!
//! Every term (differential, horizon and cavity variants) is computed once per material and
//! cached; every fusion of every differential–horizon pair, with and without each cavity variant,
//! is then scored. The output lists the terms, the fusions ranked by
//! mean Pearson r, and a leave-one-out check: for each material, the configuration with the best
//! mean over the other nine is chosen and scored on it.

use aomap::combined::fuse_weighted;
use aomap::differential::{differential_ao, DifferentialParams};
use aomap::filter::{blur_normals, high_pass};
use aomap::height::{integrate_normals, HeightParams};
use aomap::horizon::{horizon_ao, HorizonParams};
use aomap::{NormalMap, ScalarMap, Wrap};

use crate::cache::Cache;
use crate::metrics::pearson;
use crate::real::{load, Material};

/// A horizon-term variant.
#[derive(Clone, Copy)]
pub struct HorizonVariant {
    pub radius: f32,
    pub scale: f32,
    /// σ of the high-pass of the height, as a multiple of the radius (0 = none).
    pub high_pass: f32,
    /// σ (texels) of the blur of the normals before the integration (0 = none).
    pub smooth: f32,
    pub directions: u32,
}

impl HorizonVariant {
    pub fn label(&self) -> String {
        let mut s = format!("hor r{} s{}", self.radius, self.scale);
        if self.high_pass > 0.0 {
            s += &format!(" hp{}r", self.high_pass);
        }
        if self.smooth > 0.0 {
            s += &format!(" sm{}", self.smooth);
        }
        if self.directions != 16 {
            s += &format!(" d{}", self.directions);
        }
        s
    }

    /// The horizon AO of `normals` for this variant.
    pub fn compute(&self, normals: &NormalMap) -> Result<ScalarMap, String> {
        let e = |e: aomap::Error| e.to_string();
        let hp = HeightParams {
            height_scale: self.scale,
            ..Default::default()
        };
        let src = if self.smooth > 0.0 {
            blur_normals(normals, self.smooth).map_err(e)?
        } else {
            normals.clone()
        };
        let mut height = integrate_normals(&src, &hp).map_err(e)?;
        if self.high_pass > 0.0 {
            height = high_pass(&height, self.high_pass * self.radius, Wrap::Repeat).map_err(e)?;
        }
        let p = HorizonParams {
            radius: self.radius,
            directions: self.directions,
        };
        horizon_ao(&height, normals, &p).map_err(e)
    }
}

/// A differential-term variant: the mean AO over several steps, optionally on blurred normals.
#[derive(Clone)]
pub struct DiffVariant {
    pub steps: Vec<f32>,
    pub smooth: f32,
}

impl DiffVariant {
    pub fn label(&self) -> String {
        let steps: Vec<String> = self.steps.iter().map(|s| s.to_string()).collect();
        let mut s = format!("diff s{}", steps.join("+"));
        if self.smooth > 0.0 {
            s += &format!(" sm{}", self.smooth);
        }
        s
    }

    pub fn compute(&self, normals: &NormalMap) -> Result<ScalarMap, String> {
        let e = |e: aomap::Error| e.to_string();
        let src = if self.smooth > 0.0 {
            blur_normals(normals, self.smooth).map_err(e)?
        } else {
            normals.clone()
        };
        let mut acc = vec![0.0f32; normals.len()];
        for &step in &self.steps {
            let p = DifferentialParams {
                step,
                ..Default::default()
            };
            let d = differential_ao(&src, &p).map_err(e)?;
            acc.iter_mut().zip(d.data()).for_each(|(a, v)| *a += v);
        }
        let n = self.steps.len() as f32;
        acc.iter_mut().for_each(|a| *a /= n);
        ScalarMap::from_vec(normals.width(), normals.height(), acc).map_err(|e| e.to_string())
    }
}

/// A cavity-term variant: `blur(h, sigma) − h` on the height of the normals blurred by `smooth`.
#[derive(Clone, Copy)]
pub struct CavityVariant {
    pub smooth: f32,
    pub sigma: f32,
}

impl CavityVariant {
    pub fn label(&self) -> String {
        format!("cav sm{} σ{}", self.smooth, self.sigma)
    }

    pub fn compute(&self, normals: &NormalMap) -> Result<ScalarMap, String> {
        let e = |e: aomap::Error| e.to_string();
        let src = blur_normals(normals, self.smooth).map_err(e)?;
        let height = integrate_normals(&src, &HeightParams::default()).map_err(e)?;
        let mut c = high_pass(&height, self.sigma, Wrap::Repeat).map_err(e)?;
        c.data_mut().iter_mut().for_each(|v| *v = -*v);
        Ok(c)
    }
}

/// How the terms are fused.
#[derive(Clone, Copy)]
enum Fusion {
    /// [`fuse_weighted`] without a cavity term: std-normalised weighted sum of occlusions.
    Std(f32),
    /// [`fuse_weighted`] with the cavity variant of that index and weight `c`.
    StdCavity(f32, usize, f32),
    /// Each occlusion replaced by its rank quantile, weighted sum.
    Rank(f32),
    /// `AO_h · AO_d'`, the differential occlusion rescaled to the horizon's spread.
    Product,
    /// Only the differential occlusion above its median (its pits), then as `Std`.
    Pits(f32),
}

impl Fusion {
    fn label(&self, cavities: &[CavityVariant]) -> String {
        match self {
            Fusion::Std(w) => format!("std w{w}"),
            Fusion::StdCavity(w, i, c) => format!("std w{w} + {} c{c}", cavities[*i].label()),
            Fusion::Rank(w) => format!("rank w{w}"),
            Fusion::Product => "product".into(),
            Fusion::Pits(w) => format!("pits w{w}"),
        }
    }

    /// `none` is a constant map (no cavity term).
    fn apply(
        &self,
        d: &ScalarMap,
        h: &ScalarMap,
        cavities: &[ScalarMap],
        none: &ScalarMap,
    ) -> Vec<f32> {
        match *self {
            Fusion::Std(w) => fuse_weighted(d, h, none, w, 0.0).into_vec(),
            Fusion::StdCavity(w, i, c) => fuse_weighted(d, h, &cavities[i], w, c).into_vec(),
            Fusion::Rank(w) => {
                let (rd, rh) = (ranks(d.data()), ranks(h.data()));
                rd.iter()
                    .zip(&rh)
                    .map(|(a, b)| 1.0 - (w * a + (1.0 - w) * b))
                    .collect()
            }
            Fusion::Product => {
                let (sd, sh) = (d.std_dev() as f32, h.std_dev() as f32);
                let k = if sd > 0.0 { sh / sd } else { 0.0 };
                d.data()
                    .iter()
                    .zip(h.data())
                    .map(|(&a, &b)| b * (1.0 - k * (1.0 - a)).max(0.0))
                    .collect()
            }
            Fusion::Pits(w) => {
                let mut od: Vec<f32> = d.data().iter().map(|v| 1.0 - v).collect();
                let mut sorted = od.clone();
                sorted.sort_by(|a, b| a.total_cmp(b));
                let med = sorted[sorted.len() / 2];
                od.iter_mut().for_each(|v| *v = (*v - med).max(0.0));
                let dm = ScalarMap::from_vec(
                    d.width(),
                    d.height(),
                    od.iter().map(|v| 1.0 - v).collect(),
                )
                .expect("same size");
                fuse_weighted(&dm, h, none, w, 0.0).into_vec()
            }
        }
    }
}

fn ranks(v: &[f32]) -> Vec<f32> {
    // Occlusion rank: 1 − AO ascending → quantile in [0, 1].
    let mut idx: Vec<usize> = (0..v.len()).collect();
    idx.sort_by(|&a, &b| v[b].total_cmp(&v[a]));
    let mut out = vec![0.0f32; v.len()];
    let n = (v.len().max(2) - 1) as f32;
    for (r, &i) in idx.iter().enumerate() {
        out[i] = r as f32 / n;
    }
    out
}

/// The horizon variants tried.
pub fn horizon_variants() -> Vec<HorizonVariant> {
    let v = |radius, scale, high_pass, smooth, directions| HorizonVariant {
        radius,
        scale,
        high_pass,
        smooth,
        directions,
    };
    vec![
        v(32.0, 1.0, 0.0, 0.0, 8),
        v(64.0, 1.0, 0.0, 0.0, 8),
        v(32.0, 2.0, 0.0, 0.0, 8),
        v(32.0, 1.0, 0.5, 0.0, 8),
        v(32.0, 1.0, 1.0, 0.0, 8),
        v(32.0, 1.0, 2.0, 0.0, 8),
        v(64.0, 1.0, 1.0, 0.0, 8),
        v(16.0, 1.0, 1.0, 0.0, 8),
        v(32.0, 2.0, 1.0, 0.0, 8),
        v(32.0, 1.0, 1.0, 1.5, 8),
        v(32.0, 1.0, 0.0, 1.5, 8),
        v(32.0, 1.0, 0.0, 3.0, 8),
        v(64.0, 1.0, 0.0, 2.0, 8),
        v(32.0, 1.0, 0.0, 2.0, 16),
        v(32.0, 1.0, 0.0, 0.75, 8),
        v(32.0, 2.0, 0.0, 0.75, 8),
        v(32.0, 3.0, 0.0, 0.75, 8),
        v(32.0, 2.0, 0.0, 1.5, 8),
        v(32.0, 2.0, 2.0, 0.75, 8),
        v(64.0, 2.0, 0.0, 0.75, 8),
    ]
}

/// How many of [`diff_variants`] (the first) enter the fusions.
const FUSED_DIFFS: usize = 3;

/// The differential variants tried.
pub fn diff_variants() -> Vec<DiffVariant> {
    vec![
        DiffVariant {
            steps: vec![1.0],
            smooth: 0.0,
        },
        DiffVariant {
            steps: vec![1.0, 2.0, 4.0],
            smooth: 0.0,
        },
        DiffVariant {
            steps: vec![1.0, 2.0, 4.0, 8.0],
            smooth: 0.0,
        },
        DiffVariant {
            steps: vec![2.0],
            smooth: 0.0,
        },
        DiffVariant {
            steps: vec![1.0],
            smooth: 1.0,
        },
    ]
}

/// The cavity variants tried.
pub fn cavity_variants() -> Vec<CavityVariant> {
    let v = |smooth, sigma| CavityVariant { smooth, sigma };
    vec![v(0.75, 4.0), v(0.75, 8.0), v(0.75, 16.0), v(1.5, 8.0)]
}

/// Scores of candidate configurations, `[material][candidate]`.
pub struct Scores {
    /// One label per candidate.
    pub labels: Vec<String>,
    /// Pearson r against the baked AO.
    pub r: Vec<Vec<f64>>,
    /// Mean absolute error against the baked AO.
    pub mae: Vec<Vec<f64>>,
    /// Mean AO of the candidate's map.
    pub level: Vec<Vec<f64>>,
}

impl Scores {
    /// Empty scores for `materials` materials.
    pub fn new(materials: usize) -> Self {
        Self {
            labels: Vec::new(),
            r: vec![Vec::new(); materials],
            mae: vec![Vec::new(); materials],
            level: vec![Vec::new(); materials],
        }
    }

    /// Records material `k`'s scores of an AO map (`ao` against `baked`).
    pub fn push(&mut self, k: usize, ao: &[f32], baked: &[f32]) {
        self.r[k].push(pearson(ao, baked));
        self.mae[k].push(crate::metrics::mae(ao, baked));
        self.level[k].push(ao.iter().map(|&v| v as f64).sum::<f64>() / ao.len() as f64);
    }

    /// Mean over the materials of `rows[·][i]`.
    pub fn mean(rows: &[Vec<f64>], i: usize) -> f64 {
        rows.iter().map(|r| r[i]).sum::<f64>() / rows.len() as f64
    }
}

/// Leave-one-out: for each material, the candidate (of `candidates`, indices into `r[k]`) with
/// the best mean r over the other materials.
pub fn leave_one_out(r: &[Vec<f64>], candidates: &[usize]) -> Vec<usize> {
    (0..r.len())
        .map(|out| {
            let s = |i: usize| {
                (0..r.len())
                    .filter(|&k| k != out)
                    .map(|k| r[k][i])
                    .sum::<f64>()
            };
            *candidates
                .iter()
                .max_by(|&&a, &&b| s(a).total_cmp(&s(b)))
                .expect("candidates")
        })
        .collect()
}

/// The fusions of the `--explore` grid.
fn fusions(cavities: usize) -> Vec<Fusion> {
    let mut fusions = vec![
        Fusion::Std(0.3),
        Fusion::Std(0.5),
        Fusion::Std(0.7),
        Fusion::Rank(0.5),
        Fusion::Product,
        Fusion::Pits(0.5),
    ];
    for i in 0..cavities {
        for c in [0.1, 0.2, 0.3] {
            fusions.push(Fusion::StdCavity(0.5, i, c));
        }
    }
    fusions.push(Fusion::StdCavity(0.3, 1, 0.2));
    fusions.push(Fusion::StdCavity(0.7, 1, 0.2));
    fusions
}

/// The `--explore` grid scored on every material.
pub struct Grid {
    /// The terms' labels.
    pub term_labels: Vec<String>,
    /// The terms' r, `[material][term]`.
    pub term_r: Vec<Vec<f64>>,
    /// The fusions' scores.
    pub fusions: Scores,
}

/// Every term of the `--explore` grid and every fusion, scored on every material.
pub fn grid(materials: &[Material], cache: &Cache) -> Result<Grid, String> {
    let hvs = horizon_variants();
    let dvs = diff_variants();
    let cvs = cavity_variants();
    let fusions = fusions(cvs.len());
    let mut term_labels: Vec<String> = Vec::new();
    let mut term_r: Vec<Vec<f64>> = Vec::new();
    let mut scores = Scores::new(materials.len());
    for (k, m) in materials.iter().enumerate() {
        let (normals, baked) = load(m)?;
        let mut tr = Vec::new();
        let ds: Vec<ScalarMap> = dvs
            .iter()
            .map(|d| cache.get_or(&format!("{} {}", m.name, d.label()), || d.compute(&normals)))
            .collect::<Result<_, _>>()?;
        let hs: Vec<ScalarMap> = hvs
            .iter()
            .map(|h| cache.get_or(&format!("{} {}", m.name, h.label()), || h.compute(&normals)))
            .collect::<Result<_, _>>()?;
        let cs: Vec<ScalarMap> = cvs
            .iter()
            .map(|c| cache.get_or(&format!("{} {}", m.name, c.label()), || c.compute(&normals)))
            .collect::<Result<_, _>>()?;
        let none =
            ScalarMap::filled(normals.width(), normals.height(), 0.0).map_err(|e| e.to_string())?;
        let first = k == 0;
        for (d, map) in dvs.iter().zip(&ds) {
            tr.push(pearson(map.data(), baked.data()));
            if first {
                term_labels.push(d.label());
            }
        }
        for (h, map) in hvs.iter().zip(&hs) {
            tr.push(pearson(map.data(), baked.data()));
            if first {
                term_labels.push(h.label());
            }
        }
        for (c, map) in cvs.iter().zip(&cs) {
            // Occlusion-like: deeper = more occluded, so the AO-like sign is negative.
            let ao: Vec<f32> = map.data().iter().map(|v| -v).collect();
            tr.push(pearson(&ao, baked.data()));
            if first {
                term_labels.push(c.label());
            }
        }
        // Fusions only with the differential variants that are candidates (the first
        // FUSED_DIFFS); the others are listed as terms.
        for (dv, d) in dvs.iter().zip(&ds).take(FUSED_DIFFS) {
            for (hv, h) in hvs.iter().zip(&hs) {
                for f in &fusions {
                    scores.push(k, &f.apply(d, h, &cs, &none), baked.data());
                    if first {
                        scores.labels.push(format!(
                            "{} · {} · {}",
                            dv.label(),
                            hv.label(),
                            f.label(&cvs)
                        ));
                    }
                }
            }
        }
        eprintln!("{}: done", m.name);
        term_r.push(tr);
    }
    Ok(Grid {
        term_labels,
        term_r,
        fusions: scores,
    })
}

/// Runs the exploration and prints its tables.
pub fn run(materials: &[Material], cache: &Cache) -> Result<(), String> {
    let Grid {
        term_labels,
        term_r,
        fusions: scores,
    } = grid(materials, cache)?;
    let (fusion_labels, fusion_r) = (&scores.labels, &scores.r);
    let names: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
    println!("## Terms\n");
    print_table(&names, &term_labels, &term_r, None);
    println!("\n## Fusions, best 40 by mean\n");
    let mut order: Vec<usize> = (0..fusion_labels.len()).collect();
    let mean = |i: usize| Scores::mean(fusion_r, i);
    order.sort_by(|&a, &b| mean(b).total_cmp(&mean(a)));
    print_table(
        &names,
        fusion_labels,
        fusion_r,
        Some(&order[..order.len().min(40)]),
    );
    println!("\n## Around the default: diff s1+2+4, std w0.5, horizon r32\n");
    let near: Vec<usize> = (0..fusion_labels.len())
        .filter(|&i| {
            let l = &fusion_labels[i];
            l.starts_with("diff s1+2+4 · hor r32 ")
                && l.contains(" · std w0.5")
                && (l.contains(" sm0.75 ") || l.contains("s1 sm1.5 d8"))
        })
        .collect();
    print_table(&names, fusion_labels, fusion_r, Some(&near));
    println!(
        "\n## Leave-one-out over all {} fusions\n",
        fusion_labels.len()
    );
    let all: Vec<usize> = (0..fusion_labels.len()).collect();
    let chosen = leave_one_out(fusion_r, &all);
    let mut loo = Vec::new();
    for (out, &best) in chosen.iter().enumerate() {
        println!(
            "- {}: chose `{}` → r = {:.3}",
            names[out], fusion_labels[best], fusion_r[out][best]
        );
        loo.push(fusion_r[out][best]);
    }
    println!(
        "\nleave-one-out mean r = {:.3}",
        loo.iter().sum::<f64>() / loo.len() as f64
    );
    Ok(())
}

/// Prints a markdown table with one row per label (`rows[material][label]`).
pub fn print_table(names: &[&str], labels: &[String], rows: &[Vec<f64>], order: Option<&[usize]>) {
    println!("| method | {} | mean |", names.join(" | "));
    println!("| --- |{} ---: |", " ---: |".repeat(names.len()));
    let all: Vec<usize> = (0..labels.len()).collect();
    for &i in order.unwrap_or(&all) {
        let rs: Vec<f64> = rows.iter().map(|r| r[i]).collect();
        let mean = rs.iter().sum::<f64>() / rs.len() as f64;
        println!(
            "| {} | {} | {mean:.3} |",
            labels[i],
            rs.iter()
                .map(|r| format!("{r:.3}"))
                .collect::<Vec<_>>()
                .join(" | ")
        );
    }
}

/// The default table: differential, horizon and combined with the tool's default settings,
/// and the differential method at the paper's listing strength, per material and mean.
///
/// Every map is what the `aomap` command computes: the normals read with the settings' read
/// options (the convention fixed to the material's measured one, see
/// [`material_settings`](crate::real::material_settings)), then
/// [`aomap_pipeline::compute_ao`]. The cache key holds the full settings, so a change of any
/// default recomputes the maps.
pub fn final_table(materials: &[Material], cache: &Cache) -> Result<(), String> {
    use aomap_pipeline::{compute_ao, Method, Settings};
    use std::hash::{Hash, Hasher};
    let defaults = Settings::default();
    let labels = vec![
        format!("diff s{}", defaults.step),
        format!("hor r{} s{}", defaults.radius, defaults.height_scale),
        format!("combined (defaults, mix {})", defaults.mix),
        "differential, strength 1024 (the paper's listing)".to_owned(),
    ];
    // The settings of each row, given a material's base settings.
    let rows_settings = |base: &Settings| -> Vec<Settings> {
        let with = |method| Settings {
            method,
            ..base.clone()
        };
        vec![
            with(Method::Differential),
            with(Method::Horizon),
            with(Method::Combined),
            Settings {
                strength: 1024.0,
                ..with(Method::Differential)
            },
        ]
    };
    // The combined method's fixed constants are not settings: they join the key.
    let constants = {
        use aomap::combined::*;
        format!(
            "{HIGH_PASS_PER_RADIUS} {NORMAL_SMOOTHING} {DIFFERENTIAL_OCTAVES} {RELIEF_GAIN} \
             {CAVITY_SIGMA} {CAVITY_WEIGHT}"
        )
    };
    let key = |m: &Material, s: &Settings| {
        let mut hasher = std::collections::hash_map::DefaultHasher::new();
        (s.to_toml(), &constants).hash(&mut hasher);
        format!("{} pipeline {:016x}", m.name, hasher.finish())
    };
    let mut listing_mean_ao = 0.0;
    let mut rows = Vec::new();
    let mut mae_rows = Vec::new();
    let mut level_rows = Vec::new();
    for m in materials {
        let runs = rows_settings(&crate::real::material_settings(m));
        // Every row reads the normals the same way (only the method and strength differ).
        let (normals, baked) = crate::real::load_packed(m, &runs[0])?;
        let maps: Vec<ScalarMap> = runs
            .iter()
            .map(|s| {
                cache.get_or(&key(m, s), || {
                    compute_ao(s, &normals).map_err(|e| e.to_string())
                })
            })
            .collect::<Result<_, _>>()?;
        listing_mean_ao += maps[3].mean() / materials.len() as f64;
        rows.push(
            maps.iter()
                .map(|a| pearson(a.data(), baked.data()))
                .collect(),
        );
        mae_rows.push(
            maps.iter()
                .map(|a| crate::metrics::mae(a.data(), baked.data()))
                .collect(),
        );
        let mut levels: Vec<f64> = maps.iter().map(|a| a.mean()).collect();
        levels.push(baked.mean());
        level_rows.push(levels);
        eprintln!("{}: done", m.name);
    }
    let names: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
    print_table(&names, &labels, &rows, None);
    println!("\nMean AO with the listing's strength 1024: {listing_mean_ao:.3}");
    println!("\n## Mean absolute error against the baked AO\n");
    print_table(&names, &labels, &mae_rows, None);
    println!("\n## Mean AO\n");
    let mut level_labels = labels.clone();
    level_labels.push("baked AO".to_owned());
    print_table(&names, &level_labels, &level_rows, None);
    Ok(())
}

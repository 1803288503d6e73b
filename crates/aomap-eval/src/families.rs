//! `aomap-eval real --families`: leave-one-out over reduced families of the combined method's
//! constants, beside the full `--explore` grid, so that the choice of the defaults in
//! `docs/combined.md` can be reproduced.
//!
//! A family fixes some constants of the standard fusion (the std-normalised weighted sum of the
//! differential, horizon and cavity terms, [`fuse_weighted`]) and leaves the others free over a
//! few values each. For each family, the in-sample figure is its best configuration's mean over
//! the ten materials; the leave-one-out figure chooses, for each material, the configuration with
//! the best mean r over the other nine and scores it on that one. A family with fewer free
//! constants can only lose in sample; it gains out of sample when the choices it no longer makes
//! were near-ties that did not carry over to the tenth material.
//!
//! The terms are those of `--explore` (8 horizon directions, the Gaussian detrend), cached under
//! the same keys.

use std::collections::HashMap;

use aomap::combined::fuse_weighted;
use aomap::ScalarMap;

use crate::cache::Cache;
use crate::explore::{leave_one_out, CavityVariant, DiffVariant, HorizonVariant, Scores};
use crate::real::{load, Material};

/// One configuration of the standard fusion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config {
    /// The differential term is the mean over the steps 1, 2, 4, … (this many).
    pub octaves: u32,
    /// σ, texels, of the blur of the normals before the integration (horizon and cavity).
    pub smoothing: f32,
    /// Relief gain: the height scale of the horizon term.
    pub gain: f32,
    /// σ of the detrend of the height, as a multiple of the radius (0 = none).
    pub detrend: f32,
    /// Horizon radius, texels.
    pub radius: f32,
    /// Weight of the differential term against the horizon term.
    pub mix: f32,
    /// σ, texels, of the cavity term's local mean.
    pub cavity_sigma: f32,
    /// Weight of the cavity term (0 = none).
    pub cavity_weight: f32,
}

impl Config {
    /// The constants of `aomap::combined` (the horizon at 8 directions, as in the whole grid).
    pub fn code_defaults() -> Self {
        use aomap::combined::*;
        Self {
            octaves: DIFFERENTIAL_OCTAVES,
            smoothing: NORMAL_SMOOTHING,
            gain: RELIEF_GAIN,
            detrend: HIGH_PASS_PER_RADIUS,
            radius: DEFAULT_RADIUS,
            mix: DEFAULT_MIX,
            cavity_sigma: CAVITY_SIGMA,
            cavity_weight: CAVITY_WEIGHT,
        }
    }

    fn diff(&self) -> DiffVariant {
        DiffVariant {
            steps: (0..self.octaves).map(|k| (1u32 << k) as f32).collect(),
            smooth: 0.0,
        }
    }

    fn horizon(&self) -> HorizonVariant {
        HorizonVariant {
            radius: self.radius,
            scale: self.gain,
            high_pass: self.detrend,
            smooth: self.smoothing,
            directions: 8,
        }
    }

    fn cavity(&self) -> CavityVariant {
        CavityVariant {
            smooth: self.smoothing,
            sigma: self.cavity_sigma,
        }
    }

    /// The label, in the `--explore` grid's words where the configuration is in it.
    pub fn label(&self) -> String {
        let fusion = if self.cavity_weight > 0.0 {
            format!(
                "std w{} + {} c{}",
                self.mix,
                self.cavity().label(),
                self.cavity_weight
            )
        } else {
            format!("std w{}", self.mix)
        };
        format!(
            "{} · {} · {fusion}",
            self.diff().label(),
            self.horizon().label()
        )
    }
}

/// A constant that a family leaves free, and the values it may take.
struct Axis {
    name: &'static str,
    set: fn(&mut Config, f32),
    values: Vec<f32>,
}

/// The axis of the constant `name`, written into a configuration by `set`, over `values`.
fn axis(name: &'static str, set: fn(&mut Config, f32), values: &[f32]) -> Axis {
    Axis {
        name,
        set,
        values: values.to_vec(),
    }
}
fn octaves(values: &[f32]) -> Axis {
    axis("octaves", |c, v| c.octaves = v as u32, values)
}
fn smoothing(values: &[f32]) -> Axis {
    axis("smoothing", |c, v| c.smoothing = v, values)
}
fn gain(values: &[f32]) -> Axis {
    axis("gain", |c, v| c.gain = v, values)
}
fn detrend(values: &[f32]) -> Axis {
    axis("detrend", |c, v| c.detrend = v, values)
}
fn mix(values: &[f32]) -> Axis {
    axis("mix", |c, v| c.mix = v, values)
}
fn cavity_sigma(values: &[f32]) -> Axis {
    axis("cavity σ", |c, v| c.cavity_sigma = v, values)
}
fn cavity_weight(values: &[f32]) -> Axis {
    axis("cavity weight", |c, v| c.cavity_weight = v, values)
}

/// A family of configurations: `base` with the constants of `free` over their values.
pub struct Family {
    pub name: String,
    base: Config,
    free: Vec<Axis>,
}

impl Family {
    /// The names of the free constants.
    pub fn free(&self) -> Vec<&'static str> {
        self.free.iter().map(|a| a.name).collect()
    }

    /// Every configuration of the family (without duplicates: with no cavity term its σ is
    /// moot).
    pub fn configs(&self) -> Vec<Config> {
        let mut out = vec![self.base];
        for axis in &self.free {
            out = out
                .iter()
                .flat_map(|c| {
                    axis.values.iter().map(move |&v| {
                        let mut c = *c;
                        (axis.set)(&mut c, v);
                        c
                    })
                })
                .collect();
        }
        let mut seen = std::collections::HashSet::new();
        out.retain(|c| seen.insert(c.label()));
        out
    }
}

/// The gains tried where the gain is free.
const GAINS: [f32; 6] = [1.0, 1.5, 2.0, 2.5, 3.0, 4.0];

/// The families compared.
pub fn families() -> Vec<Family> {
    // The code's defaults with the detrend dropped: the starting point of every reduction.
    let base = Config {
        detrend: 0.0,
        ..Config::code_defaults()
    };
    // The three terms weighted alike: no mix and no cavity weight to choose.
    let thirds = Config {
        mix: 0.5,
        cavity_weight: 1.0 / 3.0,
        ..base
    };
    let family = |name: &str, base: Config, free: Vec<Axis>| Family {
        name: name.to_owned(),
        base,
        free,
    };
    vec![
        family("the code's constants", Config::code_defaults(), vec![]),
        family("detrend dropped", base, vec![]),
        family(
            "detrend (× radius)",
            base,
            vec![detrend(&[0.0, 0.5, 1.0, 2.0])],
        ),
        family("gain", base, vec![gain(&GAINS)]),
        family(
            "cavity weight",
            base,
            vec![cavity_weight(&[0.0, 0.1, 0.2, 0.3, 0.4])],
        ),
        family(
            "gain, cavity weight",
            base,
            vec![gain(&GAINS), cavity_weight(&[0.0, 0.1, 0.2, 0.3, 0.4])],
        ),
        family(
            "gain, mix",
            base,
            vec![gain(&GAINS), mix(&[0.3, 0.4, 0.5, 0.6, 0.7])],
        ),
        family("three terms alike", thirds, vec![]),
        family("three terms alike, gain", thirds, vec![gain(&GAINS)]),
        family(
            "gain, smoothing",
            base,
            vec![gain(&GAINS), smoothing(&[0.75, 1.5])],
        ),
        family(
            "gain, octaves",
            base,
            vec![gain(&GAINS), octaves(&[1.0, 3.0, 4.0])],
        ),
        family(
            "gain, cavity weight, mix",
            base,
            vec![
                gain(&GAINS),
                cavity_weight(&[0.0, 0.1, 0.2, 0.3, 0.4]),
                mix(&[0.3, 0.4, 0.5, 0.6, 0.7]),
            ],
        ),
        family(
            "gain, cavity weight, cavity σ",
            base,
            vec![
                gain(&GAINS),
                cavity_weight(&[0.0, 0.1, 0.2, 0.3, 0.4]),
                cavity_sigma(&[4.0, 8.0, 16.0]),
            ],
        ),
        family(
            "all seven",
            base,
            vec![
                octaves(&[1.0, 3.0, 4.0]),
                smoothing(&[0.75, 1.5]),
                gain(&[1.0, 2.0, 3.0]),
                detrend(&[0.0, 2.0]),
                mix(&[0.3, 0.5, 0.7]),
                cavity_sigma(&[4.0, 8.0, 16.0]),
                cavity_weight(&[0.0, 0.1, 0.2, 0.3]),
            ],
        ),
    ]
}

/// Scores every configuration of `configs` on every material.
pub fn score(materials: &[Material], cache: &Cache, configs: &[Config]) -> Result<Scores, String> {
    let mut scores = Scores::new(materials.len());
    scores.labels = configs.iter().map(Config::label).collect();
    for (k, m) in materials.iter().enumerate() {
        let (normals, baked) = load(m)?;
        // The terms of this material, computed (or read from the cache) once each.
        let mut terms: HashMap<String, ScalarMap> = HashMap::new();
        let mut term = |label: String, compute: &dyn Fn() -> Result<ScalarMap, String>| {
            if !terms.contains_key(&label) {
                let map = cache.get_or(&format!("{} {label}", m.name), compute)?;
                terms.insert(label.clone(), map);
            }
            Ok::<_, String>(label)
        };
        let mut keys = Vec::new();
        for c in configs {
            let (d, h, cv) = (c.diff(), c.horizon(), c.cavity());
            keys.push((
                term(d.label(), &|| d.compute(&normals))?,
                term(h.label(), &|| h.compute(&normals))?,
                term(cv.label(), &|| cv.compute(&normals))?,
            ));
        }
        for (c, (d, h, cv)) in configs.iter().zip(&keys) {
            let ao = fuse_weighted(&terms[d], &terms[h], &terms[cv], c.mix, c.cavity_weight);
            scores.push(k, ao.data(), baked.data());
        }
        eprintln!("{}: done ({} terms)", m.name, terms.len());
    }
    Ok(scores)
}

/// One family's figures.
struct Row {
    name: String,
    /// The free constants, in words.
    free: String,
    configs: usize,
    /// The best configuration on all materials.
    best: usize,
    /// Each fold's choice.
    chosen: Vec<usize>,
}

/// Prints the in-sample and leave-one-out figures of every family and of the full grid.
pub fn run(materials: &[Material], cache: &Cache) -> Result<(), String> {
    let families = families();
    let mut configs: Vec<Config> = Vec::new();
    let mut members: Vec<Vec<usize>> = Vec::new();
    for f in &families {
        let mut idx = Vec::new();
        for c in f.configs() {
            let i = match configs.iter().position(|x| x.label() == c.label()) {
                Some(i) => i,
                None => {
                    configs.push(c);
                    configs.len() - 1
                }
            };
            idx.push(i);
        }
        members.push(idx);
    }
    let scores = score(materials, cache, &configs)?;
    let grid = crate::explore::grid(materials, cache)?.fusions;
    let best_of = |r: &[Vec<f64>], idx: &[usize]| {
        *idx.iter()
            .max_by(|&&a, &&b| Scores::mean(r, a).total_cmp(&Scores::mean(r, b)))
            .expect("configurations")
    };
    let mut rows: Vec<(Row, &Scores)> = families
        .iter()
        .zip(&members)
        .map(|(f, idx)| {
            let free = f.free();
            let row = Row {
                name: f.name.clone(),
                free: if free.is_empty() {
                    "0".to_owned()
                } else {
                    format!("{}: {}", free.len(), free.join(", "))
                },
                configs: idx.len(),
                best: best_of(&scores.r, idx),
                chosen: leave_one_out(&scores.r, idx),
            };
            (row, &scores)
        })
        .collect();
    let all: Vec<usize> = (0..grid.labels.len()).collect();
    rows.push((
        Row {
            name: "the whole `--explore` grid".to_owned(),
            free: "all (terms and fusion)".to_owned(),
            configs: all.len(),
            best: best_of(&grid.r, &all),
            chosen: leave_one_out(&grid.r, &all),
        },
        &grid,
    ));
    let baked_level = {
        let mut sum = 0.0;
        for m in materials {
            sum += load(m)?.1.mean();
        }
        sum / materials.len() as f64
    };
    let n = materials.len() as f64;
    println!(
        "| family | free | configs | in-sample r | LOO r | MAE | mean AO | LOO MAE | LOO mean AO |"
    );
    println!("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |");
    for (row, s) in &rows {
        let loo = |v: &[Vec<f64>]| {
            row.chosen
                .iter()
                .enumerate()
                .map(|(k, &i)| v[k][i])
                .sum::<f64>()
                / n
        };

        println!(
            "| {} | {} | {} | {:.3} | **{:.3}** | {:.3} | {:.3} | {:.3} | {:.3} |",
            row.name,
            row.free,
            row.configs,
            Scores::mean(&s.r, row.best),
            loo(&s.r),
            Scores::mean(&s.mae, row.best),
            Scores::mean(&s.level, row.best),
            loo(&s.mae),
            loo(&s.level),
        );
    }
    println!("\nMean AO of the baked maps: {baked_level:.3}");
    println!("\n## Choices\n");
    let names: Vec<&str> = materials.iter().map(|m| m.name.as_str()).collect();
    for (row, s) in &rows {
        println!("- {}: in sample `{}`", row.name, s.labels[row.best]);
        let mut distinct: Vec<(usize, Vec<&str>)> = Vec::new();
        for (k, &i) in row.chosen.iter().enumerate() {
            match distinct.iter_mut().find(|(j, _)| *j == i) {
                Some((_, left_out)) => left_out.push(names[k]),
                None => distinct.push((i, vec![names[k]])),
            }
        }
        for (i, left_out) in distinct {
            let rs: Vec<String> = left_out
                .iter()
                .map(|name| {
                    let k = names.iter().position(|x| x == name).expect("material");
                    format!("{name} {:.3}", s.r[k][i])
                })
                .collect();
            println!("  - `{}` when leaving out {}", s.labels[i], rs.join(", "));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_family_is_the_product_of_its_free_constants() {
        let f = Family {
            name: "test".to_owned(),
            base: Config::code_defaults(),
            free: vec![
                gain(&[1.0, 2.0, 3.0]),
                cavity_weight(&[0.0, 0.1]),
                cavity_sigma(&[4.0, 8.0]),
            ],
        };
        // Without a cavity term its σ is moot: 3 gains × (1 + 2 cavity variants).
        let configs = f.configs();
        assert_eq!(configs.len(), 9);
        assert_eq!(f.free(), ["gain", "cavity weight", "cavity σ"]);
        assert!(configs.iter().all(|c| c.mix == Config::code_defaults().mix));
    }

    #[test]
    fn labels_name_the_explore_terms() {
        let c = Config {
            octaves: 3,
            smoothing: 0.75,
            gain: 2.5,
            detrend: 0.0,
            radius: 32.0,
            mix: 0.5,
            cavity_sigma: 8.0,
            cavity_weight: 0.2,
        };
        assert_eq!(
            c.label(),
            "diff s1+2+4 · hor r32 s2.5 sm0.75 d8 · std w0.5 + cav sm0.75 σ8 c0.2"
        );
    }
}

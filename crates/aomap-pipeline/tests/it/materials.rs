//! The normal-map content check on real material sets: every normal map must pass it and every
//! other map (AO, height, packed ARM) fail it. The materials are not part of the repository, so
//! the test is ignored by default:
//!
//!     MATERIALS_DIR=../shared/testdata/materials cargo test -p aomap-pipeline --test it materials -- --ignored --nocapture
//!
//! (`MATERIALS_DIR` defaults to `../shared/testdata/materials` next to the repository.) It
//! prints one line per file with the measured statistics; docs/pipeline.md quotes them.

use std::path::PathBuf;

use aomap_io::{IoErrorKind, ReadOptions};
use aomap_pipeline::evidence::normal_map_evidence;

fn materials_dir() -> PathBuf {
    std::env::var_os("MATERIALS_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/testdata/materials")
        })
}

#[test]
#[ignore = "needs the real materials (MATERIALS_DIR)"]
fn every_normal_map_passes_and_every_other_map_fails() {
    let dir = materials_dir();
    let mut sets: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    sets.sort();
    assert!(!sets.is_empty(), "no material sets in {}", dir.display());
    let mut wrong = Vec::new();
    let (mut normals, mut others) = (0, 0);
    for set in sets {
        let mut files: Vec<PathBuf> = std::fs::read_dir(&set)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| aomap_io::is_supported_input(p))
            .collect();
        files.sort();
        for file in files {
            let stem = file.file_stem().unwrap().to_string_lossy().into_owned();
            let is_normal = stem == "normal";
            let name = format!(
                "{}/{}",
                set.file_name().unwrap().to_string_lossy(),
                file.file_name().unwrap().to_string_lossy()
            );
            let passes = match aomap_io::read_packed_normals(&file, &ReadOptions::default()) {
                Ok(n) => {
                    let e = normal_map_evidence(&n);
                    // The fraction of unit vectors at other tolerances, for the record.
                    let map = n.to_normal_map();
                    let lengths: Vec<f32> = (0..map.height())
                        .flat_map(|y| (0..map.width()).map(move |x| (x, y)))
                        .map(|(x, y)| {
                            let [a, b, c] = map.get(x, y);
                            (a * a + b * b + c * c).sqrt()
                        })
                        .collect();
                    let within = |tol: f32| {
                        lengths.iter().filter(|l| (*l - 1.0).abs() <= tol).count() as f32
                            / lengths.len() as f32
                            * 100.0
                    };
                    println!(
                        "{name:<44} unit {:>5.1}% (±0.05 {:>5.1}%, ±0.1 {:>5.1}%, ±0.3 {:>5.1}%)  mean z {:+.3}  {}",
                        e.unit_fraction * 100.0,
                        within(0.05),
                        within(0.1),
                        within(0.3),
                        e.mean_z,
                        if e.is_normal_map() {
                            "normal map"
                        } else {
                            "not a normal map"
                        }
                    );
                    e.is_normal_map()
                }
                Err(e) if matches!(e.kind(), IoErrorKind::SingleChannel) => {
                    println!("{name:<44} single-channel: not a normal map");
                    false
                }
                Err(e) => panic!("{e}"),
            };
            if is_normal {
                normals += 1;
            } else {
                others += 1;
            }
            if passes != is_normal {
                wrong.push(name);
            }
        }
    }
    println!("{normals} normal maps, {others} other maps");
    assert!(wrong.is_empty(), "misclassified: {wrong:?}");
}

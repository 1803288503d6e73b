//! Evaluation tooling for aomap: agreement metrics, synthetic ground truth and quality tables.
//! The `aomap-eval` binary drives it; see `docs/QUALITY.md` for the tables it produces.

pub mod cache;
pub mod explore;
pub mod families;
pub mod heights;
pub mod level;
pub mod metrics;
pub mod real;
pub mod sheet;
pub mod synthetic;
pub mod tiling;

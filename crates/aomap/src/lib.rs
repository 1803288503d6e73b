//! # aomap — ambient occlusion maps from tangent-space normal maps
//!
//! The core library: plain buffer types and the functions that compute AO from them. It does no
//! file I/O (see the `aomap-io` crate for image formats) so it can be embedded anywhere: a CLI, a
//! web server, a game engine's asset pipeline.
//!
//! * [`NormalMap`] — decoded tangent-space normals, stored as three `f32` planes.
//! * [`ScalarMap`] — a single-channel `f32` image: AO, height, masks.
//! * [`coverage`] — which texels carry a surface: the gaps of atlas bakes and masks.
//! * [`Wrap`] — how samples outside the image are addressed (tiling or clamped): a property of
//!   each normal map ([`NormalRows::wrap`]), read by every method from the normals it is given.
//! * [`sample`] — bilinear sampling at texel-centre coordinates.
//! * [`differential`] — the differential AO method of Li (see `docs/differential.md`).
//! * [`height`] — height reconstructed from the normals by least-squares integration.
//! * [`horizon`] — exact-horizon, cosine-weighted AO of a height field (see `docs/horizon.md`).
//! * [`raytrace`] — the ray-traced reference AO of a height field.
//! * [`normals`] — the normals of a height field, as a baker writes them.
//! * [`combined`] — the differential, horizon and cavity terms fused.
//! * [`detect`] — the green-channel convention and tiling of a map, told from its normals.
//! * [`filter`] — separable box and Gaussian blur, high-pass.
//! * [`post`] — levels, gamma and invert: the post-processing artists apply to any AO.
//! * [`progress`] — the stage a long computation is in and how far it is, for front ends.
//! * [`simd`] — the instruction-set level of the kernels (`AOMAP_SIMD`), and the crate's only
//!   unsafe code.
//!
//! ```
//! use aomap::{NormalMap, Convention, differential::{differential_ao, DifferentialParams}};
//! // A flat map: every texel is (128, 128, 255), the normal (0, 0, 1) up to quantisation.
//! let rgb: Vec<u8> = [128u8, 128, 255].repeat(4 * 4);
//! let map = NormalMap::from_interleaved_u8(4, 4, 3, &rgb, Convention::OpenGl).unwrap();
//! let ao = differential_ao(&map, &DifferentialParams::default()).unwrap();
//! assert!(ao.data().iter().all(|&v| (v - 1.0).abs() < 1e-3));
//! ```

#![deny(unsafe_code)]
#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks)]

mod columns;
pub mod combined;
pub mod convention;
pub mod coverage;
pub mod depth;
pub mod detect;
pub mod differential;
pub mod error;
pub mod filter;
pub mod height;
pub mod horizon;
pub mod normal_map;
pub mod normals;
pub mod packed;
pub mod post;
pub mod progress;
pub mod raytrace;
pub mod rows;
pub mod sample;
pub mod scalar_map;
// The kernels and raw-memory operations behind safe functions: the one module allowed unsafe
// code.
#[allow(unsafe_code)]
pub mod simd;
pub mod wrap;

pub use convention::Convention;
pub use error::{Error, Result};
pub use normal_map::NormalMap;
pub use normals::normals_from_height;
pub use packed::{PackedData, PackedNormals};
pub use rows::{NormalRows, WithWrap};
pub use scalar_map::ScalarMap;
pub use wrap::Wrap;

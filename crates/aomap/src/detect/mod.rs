//! What a map's normals alone tell about how it was made.
//!
//! * [`convention`] — the green-channel convention (OpenGL or DirectX), from the integrability
//!   of the implied gradient field.
//! * [`tiling`] — whether the map tiles (its opposite borders continue each other), from the
//!   closure of the implied height profiles over a period and the continuity across the seam.
//!
//! Both stream the rows of any [`NormalRows`](crate::rows::NormalRows) source once.

pub mod convention;
pub mod tiling;

pub use convention::{detect_convention, ConventionEstimate, MIN_NZ, WEAK_CONFIDENCE};
pub use tiling::{detect_tiling, AxisTiling, TilingEstimate};

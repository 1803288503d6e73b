//! The core's tests, one binary: the differential method against a naive reference and its
//! properties, the horizon method against the ray tracer on every SIMD level, the height
//! integration and the detectors on synthetic fields.

mod detect_convention;
mod detect_tiling;
mod differential_golden;
mod differential_properties;
mod height_synthetic;
mod horizon;

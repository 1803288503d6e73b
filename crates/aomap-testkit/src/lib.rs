//! Test support shared by aomap's crates: fixtures written on the fly ([`images`]), folder
//! helpers ([`files`]) and readers of the outputs that do not share code with the writers
//! under test ([`exr`], [`tga`]).

pub mod exr;
pub mod files;
pub mod images;
pub mod tga;

pub use self::exr::read_exr_scalar;
pub use files::{entries, permissions_ignored, put};
pub use images::{bumpy_packed, bumpy_rgb, grey_png, normal_map, png_bytes, GIF};

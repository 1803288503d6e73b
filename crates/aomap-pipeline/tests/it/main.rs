//! The pipeline's tests, one binary: texels without data, and (ignored unless the materials
//! folder is given) the real materials end to end.

mod edges;
mod height_map;
mod materials;
mod no_data;
mod stages;

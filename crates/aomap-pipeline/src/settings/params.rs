//! The settings as the core's and the image crate's parameter types.
//!
//! The only place where settings become `aomap::*Params`, `aomap_io::ReadOptions` and
//! `aomap_io::WriteOptions`: every front end gets the same conversion (`f64` to `f32` included).

use aomap::combined::CombinedParams;
use aomap::differential::DifferentialParams;
use aomap::height::HeightParams;
use aomap::horizon::HorizonParams;
use aomap::post::PostProcess;
use aomap::raytrace::RaytraceParams;
use aomap::Wrap;
use aomap_io::{ReadOptions, WriteOptions};

use super::{PostSettings, Settings};
use crate::{Extras, Method};

impl PostSettings {
    /// The core library's post-processing with these settings.
    pub fn post_process(&self) -> PostProcess {
        PostProcess {
            black: self.black as f32,
            white: self.white as f32,
            gamma: self.gamma as f32,
            invert: self.invert,
        }
    }
}

impl Settings {
    /// The settings with the wrap fixed to `wrap` (what the method runs with once `auto` is
    /// decided for a map).
    pub fn with_wrap(&self, wrap: Wrap) -> Settings {
        Settings {
            wrap: wrap.into(),
            ..self.clone()
        }
    }

    /// The fixed wrap; `auto`, which is decided per map ([`crate::decide::resolve_wrap`]),
    /// reads as its fallback `repeat` here.
    pub fn fixed_wrap(&self) -> Wrap {
        self.wrap.fixed().unwrap_or(Wrap::Repeat)
    }

    /// Parameters of the differential method. The wrap is not among them: it belongs to the
    /// normal map the method runs on ([`aomap::NormalRows::wrap`]).
    pub fn differential_params(&self) -> DifferentialParams {
        DifferentialParams {
            step: self.step as f32,
            strength: self.strength as f32,
        }
    }

    /// Parameters of the height integration (horizon, raytrace, combined, `aomap height`).
    pub fn height_params(&self) -> HeightParams {
        HeightParams {
            min_nz: self.min_nz as f32,
            height_scale: self.height_scale as f32,
        }
    }

    /// Parameters of the horizon method.
    pub fn horizon_params(&self) -> HorizonParams {
        HorizonParams {
            directions: self.directions,
            radius: self.radius as f32,
        }
    }

    /// Parameters of the ray-traced reference.
    pub fn raytrace_params(&self) -> RaytraceParams {
        RaytraceParams {
            rays: self.rays,
            radius: self.radius as f32,
            ..RaytraceParams::default()
        }
    }

    /// Parameters of the combined method.
    pub fn combined_params(&self) -> CombinedParams {
        CombinedParams {
            differential: self.differential_params(),
            height: self.height_params(),
            horizon: self.horizon_params(),
            mix: self.mix as f32,
        }
    }

    /// True when the results depend on the green-channel convention: the height-based methods
    /// and the height and bent-normal outputs do; the differential AO alone does not (flipping
    /// y flips both slope differences it squares).
    pub fn convention_matters(&self, extras: Extras) -> bool {
        self.uses_height() || extras.height || extras.bent_normals
    }

    /// True when the method works from a height field integrated from the normals.
    pub fn uses_height(&self) -> bool {
        self.method != Method::Differential
    }

    /// How inputs are decoded (`auto` reads as OpenGL; the convention is decided afterwards).
    pub fn read_options(&self) -> ReadOptions {
        ReadOptions {
            convention: self.convention.fixed().unwrap_or_default(),
            max_pixels: self.output.max_pixels,
        }
    }

    /// How outputs are encoded; `overwrite` allows replacing an existing file.
    pub fn write_options(&self, overwrite: bool) -> WriteOptions {
        WriteOptions {
            bits: self.output.bits,
            compression: self.output.compression,
            overwrite,
            dds: self.output.dds_format.fixed(),
        }
    }
}

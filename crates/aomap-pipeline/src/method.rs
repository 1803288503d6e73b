//! The AO methods a run can use.

use std::fmt;
use std::str::FromStr;

use crate::settings::Named;

/// The AO method.
///
/// In presets and on the command line a method is its lowercase name. Methods other than
/// `differential` will take parameters of their own in a preset table named after the method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Method {
    /// Li's differential method: fast, local, driven by the normals' slope differences over
    /// `step` texels, scaled by `strength`.
    #[default]
    Differential,
    /// Height integrated from the normals, then exact-horizon, cosine-weighted AO over
    /// `directions` slices within `radius` texels: physically based.
    Horizon,
    /// Height integrated from the normals, then `rays` cosine-weighted rays per texel marched
    /// against it within `radius`: the slow, bake-grade reference.
    Raytrace,
    /// The differential, horizon and cavity terms fused (weight `mix` on the differential
    /// term against the horizon term).
    Combined,
}

impl Method {
    /// Every method, in the order they are listed to users.
    pub const ALL: &'static [Method] = &[
        Method::Differential,
        Method::Horizon,
        Method::Raytrace,
        Method::Combined,
    ];

    /// The lowercase name used on the command line and in presets.
    pub fn name(self) -> &'static str {
        match self {
            Method::Differential => "differential",
            Method::Horizon => "horizon",
            Method::Raytrace => "raytrace",
            Method::Combined => "combined",
        }
    }

    /// The name shown in the page's method list.
    pub fn label(self) -> &'static str {
        match self {
            Method::Differential => "Differential",
            Method::Horizon => "Horizon",
            Method::Raytrace => "Ray traced",
            Method::Combined => "Combined",
        }
    }

    /// One sentence on what the method is and when to pick it.
    pub fn description(self) -> &'static str {
        match self {
            Method::Differential => {
                "Fast and local: occlusion from the normals' slope differences over the step."
            }
            Method::Horizon => {
                "Physically based: exact horizons over slice directions within the radius, on \
                 heights integrated from the normals."
            }
            Method::Raytrace => {
                "The bake-grade reference: rays marched against heights integrated from the \
                 normals (slow)."
            }
            Method::Combined => {
                "The differential, horizon and cavity terms fused; mix weighs the differential \
                 term against the horizon term."
            }
        }
    }
}

impl Named for Method {
    const WHAT: &'static str = "method";
    fn all() -> &'static [Self] {
        Method::ALL
    }
    fn name(self) -> &'static str {
        Method::name(self)
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::from_name(s)
    }
}

impl serde::Serialize for Method {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

//! The green-channel convention of a tangent-space normal map.

use std::fmt;
use std::str::FromStr;

/// Which way the green channel points.
///
/// aomap works in the OpenGL frame internally: +x is right (along increasing column), +y is *up*
/// the image (towards row 0), +z out of the surface. A DirectX map stores y pointing down the
/// image; it has its y negated when it is decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Convention {
    /// Green = up the image (OpenGL, Blender, Maya, Unity).
    #[default]
    OpenGl,
    /// Green = down the image (DirectX, Unreal, 3ds Max, Substance's DirectX export).
    DirectX,
}

impl Convention {
    /// The factor applied to the decoded y component to bring it into the OpenGL frame.
    pub fn y_sign(self) -> f32 {
        match self {
            Convention::OpenGl => 1.0,
            Convention::DirectX => -1.0,
        }
    }

    /// The lowercase name used on the command line and in presets.
    pub fn name(self) -> &'static str {
        match self {
            Convention::OpenGl => "opengl",
            Convention::DirectX => "directx",
        }
    }
}

impl fmt::Display for Convention {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Convention {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "opengl" | "gl" => Ok(Convention::OpenGl),
            "directx" | "dx" => Ok(Convention::DirectX),
            other => Err(format!(
                "unknown convention '{other}' (expected opengl or directx)"
            )),
        }
    }
}

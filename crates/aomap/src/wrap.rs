//! Addressing of texels outside the image.

use std::fmt;
use std::str::FromStr;

/// How a texel index outside `0..n` is mapped back into the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Wrap {
    /// Indices are taken modulo the size: the texture tiles. Most material textures do.
    #[default]
    Repeat,
    /// Indices are clamped to the nearest edge texel.
    Clamp,
}

impl Wrap {
    /// Maps the (possibly out-of-range) index `i` into `0..n`. `n` must be non-zero.
    ///
    /// `Repeat`: `i mod n` (Euclidean, so −1 ↦ n − 1). `Clamp`: `min(max(i, 0), n − 1)`.
    #[inline]
    pub fn index(self, i: isize, n: usize) -> usize {
        debug_assert!(n > 0);
        match self {
            Wrap::Repeat => i.rem_euclid(n as isize) as usize,
            Wrap::Clamp => i.clamp(0, n as isize - 1) as usize,
        }
    }

    /// The lowercase name used on the command line and in presets.
    pub fn name(self) -> &'static str {
        match self {
            Wrap::Repeat => "repeat",
            Wrap::Clamp => "clamp",
        }
    }
}

impl fmt::Display for Wrap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Parses a [`Wrap::name`] (ASCII case ignored); nothing else is accepted.
impl FromStr for Wrap {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "repeat" => Ok(Wrap::Repeat),
            "clamp" => Ok(Wrap::Clamp),
            other => Err(format!(
                "unknown wrap mode '{other}' (expected repeat or clamp)"
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeat_is_euclidean_modulo() {
        assert_eq!(Wrap::Repeat.index(-1, 5), 4);
        assert_eq!(Wrap::Repeat.index(-6, 5), 4);
        assert_eq!(Wrap::Repeat.index(7, 5), 2);
        assert_eq!(Wrap::Repeat.index(3, 1), 0);
    }

    #[test]
    fn names_round_trip_and_nothing_else_parses() {
        for wrap in [Wrap::Repeat, Wrap::Clamp] {
            assert_eq!(wrap.name().parse::<Wrap>(), Ok(wrap));
            assert_eq!(wrap.to_string().parse::<Wrap>(), Ok(wrap));
        }
        for other in ["tile", "tiled", "wrap", "auto", ""] {
            assert!(other.parse::<Wrap>().is_err(), "{other:?} parsed");
        }
    }

    #[test]
    fn clamp_sticks_to_edges() {
        assert_eq!(Wrap::Clamp.index(-3, 5), 0);
        assert_eq!(Wrap::Clamp.index(9, 5), 4);
        assert_eq!(Wrap::Clamp.index(2, 5), 2);
    }
}

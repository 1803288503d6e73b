//! How files are read and written: the options and the named settings they are made of.
//!
//! [`BitDepth`], [`Compression`], [`DdsFormat`] and [`Channel`] each list their values in `ALL`,
//! have a lowercase [`name`](BitDepth::name) (shown by `Display`) and parse from it in any case;
//! the parse error lists the names.

use std::fmt;
use std::str::FromStr;

use aomap::Convention;

/// Default pixel budget: inputs whose header claims more texels are refused before decoding.
pub const DEFAULT_MAX_PIXELS: u64 = 1 << 30;

/// How inputs are decoded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReadOptions {
    /// Green-channel convention of the input (DirectX maps have y negated on load).
    pub convention: Convention,
    /// Refuse inputs whose header claims more than this many texels, before allocating.
    pub max_pixels: u64,
}

impl Default for ReadOptions {
    fn default() -> Self {
        Self {
            convention: Convention::OpenGl,
            max_pixels: DEFAULT_MAX_PIXELS,
        }
    }
}

/// How outputs are encoded and written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WriteOptions {
    pub bits: BitDepth,
    pub compression: Compression,
    /// Replace an existing output file.
    pub overwrite: bool,
    /// Encoding of DDS outputs; `None` picks BC4 for 8-bit and R16 for 16-bit output.
    pub dds: Option<DdsFormat>,
}

impl WriteOptions {
    /// The DDS encoding these options ask for.
    pub fn dds_format(&self) -> DdsFormat {
        self.dds.unwrap_or(match self.bits {
            BitDepth::Eight => DdsFormat::Bc4,
            BitDepth::Sixteen => DdsFormat::R16,
        })
    }
}

/// Bits per channel of integer outputs (EXR is always 32-bit float).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum BitDepth {
    #[default]
    Eight,
    Sixteen,
}

impl BitDepth {
    /// Every depth, smallest first.
    pub const ALL: &'static [Self] = &[BitDepth::Eight, BitDepth::Sixteen];

    /// The name: `8` or `16`.
    pub fn name(self) -> &'static str {
        match self {
            BitDepth::Eight => "8",
            BitDepth::Sixteen => "16",
        }
    }
}

/// Deflate compression effort of PNG and OpenEXR outputs; the other formats ignore it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Compression {
    /// PNG: the encoder's fast mode (a deflate implementation tuned for PNG rows), 10–50×
    /// faster than the default zlib level for files only ~5% larger. OpenEXR: zlib level 1 for
    /// its ZIP blocks, about a third of level 4's time for files up to a fifth larger (float
    /// texels compress poorly at any level). AO maps are written often and read rarely, so this
    /// is the default.
    #[default]
    Fast,
    /// A balanced zlib level (OpenEXR: level 4, the OpenEXR library's own).
    Default,
    /// The highest zlib level: slowest, smallest files.
    Best,
}

impl Compression {
    /// Every level, fastest first.
    pub const ALL: &'static [Self] = &[Compression::Fast, Compression::Default, Compression::Best];

    /// The lowercase name: `fast`, `default` or `best`.
    pub fn name(self) -> &'static str {
        match self {
            Compression::Fast => "fast",
            Compression::Default => "default",
            Compression::Best => "best",
        }
    }
}

/// Encoding of a DDS AO output (see [`crate::formats::dds`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum DdsFormat {
    /// Block-compressed single channel (BC4), 4 bits per texel.
    #[default]
    Bc4,
    /// Uncompressed 8-bit single channel.
    R8,
    /// Uncompressed 16-bit single channel.
    R16,
}

impl DdsFormat {
    /// Every format, as listed to users.
    pub const ALL: &'static [Self] = &[DdsFormat::Bc4, DdsFormat::R8, DdsFormat::R16];

    /// The lowercase name used on the command line and in presets: `bc4`, `r8` or `r16`.
    pub fn name(self) -> &'static str {
        match self {
            DdsFormat::Bc4 => "bc4",
            DdsFormat::R8 => "r8",
            DdsFormat::R16 => "r16",
        }
    }
}

/// One channel of an RGBA texture.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Channel {
    #[default]
    R,
    G,
    B,
    A,
}

impl Channel {
    /// Every channel, in RGBA order.
    pub const ALL: &'static [Self] = &[Channel::R, Channel::G, Channel::B, Channel::A];

    /// The channel's index in RGBA order.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The lowercase name: `r`, `g`, `b` or `a`.
    pub fn name(self) -> &'static str {
        ["r", "g", "b", "a"][self.index()]
    }

    /// The colour's full name, also accepted when parsing: `red`, `green`, `blue` or `alpha`.
    fn long_name(self) -> &'static str {
        ["red", "green", "blue", "alpha"][self.index()]
    }
}

/// `Display` as the name, and `FromStr` from it in any case.
macro_rules! named {
    ($t:ty, $what:literal) => {
        impl fmt::Display for $t {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.name())
            }
        }

        impl FromStr for $t {
            type Err = String;
            fn from_str(s: &str) -> Result<Self, Self::Err> {
                parse_named(s, Self::ALL, Self::name, $what)
            }
        }
    };
}

named!(BitDepth, "bit depth");
named!(Compression, "compression");
named!(DdsFormat, "DDS format");

impl fmt::Display for Channel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Channel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Channel::ALL
            .iter()
            .copied()
            .find(|c| c.long_name().eq_ignore_ascii_case(s))
            .map_or_else(
                || parse_named(s, Channel::ALL, Channel::name, "channel"),
                Ok,
            )
    }
}

/// The value of `all` named `s` (any case), or an error that lists the names:
/// "unknown `what` 's' (expected a, b or c)".
fn parse_named<T: Copy>(
    s: &str,
    all: &[T],
    name: fn(T) -> &'static str,
    what: &str,
) -> Result<T, String> {
    all.iter()
        .copied()
        .find(|&v| name(v).eq_ignore_ascii_case(s))
        .ok_or_else(|| {
            let names: Vec<&str> = all.iter().map(|&v| name(v)).collect();
            let expected = match names.split_last() {
                Some((last, rest)) if !rest.is_empty() => format!("{} or {last}", rest.join(", ")),
                _ => names.concat(),
            };
            format!("unknown {what} '{s}' (expected {expected})")
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round_trip<T>(all: &[T])
    where
        T: Copy + PartialEq + fmt::Debug + fmt::Display + FromStr<Err = String>,
    {
        for &v in all {
            assert_eq!(v.to_string().parse::<T>(), Ok(v));
            assert_eq!(v.to_string().to_ascii_uppercase().parse::<T>(), Ok(v));
        }
    }

    #[test]
    fn names_parse_back_in_any_case() {
        round_trip(BitDepth::ALL);
        round_trip(Compression::ALL);
        round_trip(DdsFormat::ALL);
        round_trip(Channel::ALL);
        let names = |all: &[Channel]| all.iter().map(|c| c.name()).collect::<Vec<_>>();
        assert_eq!(names(Channel::ALL), ["r", "g", "b", "a"]);
        assert_eq!("Alpha".parse::<Channel>(), Ok(Channel::A));
        assert_eq!("BC4".parse::<DdsFormat>(), Ok(DdsFormat::Bc4));
        assert_eq!("16".parse::<BitDepth>(), Ok(BitDepth::Sixteen));
    }

    #[test]
    fn errors_list_the_names() {
        assert_eq!(
            "zip".parse::<Compression>(),
            Err("unknown compression 'zip' (expected fast, default or best)".to_string())
        );
        assert_eq!(
            "12".parse::<BitDepth>(),
            Err("unknown bit depth '12' (expected 8 or 16)".to_string())
        );
        assert_eq!(
            "bc7".parse::<DdsFormat>(),
            Err("unknown DDS format 'bc7' (expected bc4, r8 or r16)".to_string())
        );
        assert_eq!(
            "x".parse::<Channel>(),
            Err("unknown channel 'x' (expected r, g, b or a)".to_string())
        );
    }

    #[test]
    fn dds_format_follows_the_bit_depth() {
        let mut opts = WriteOptions::default();
        assert_eq!(opts.dds_format(), DdsFormat::Bc4);
        opts.bits = BitDepth::Sixteen;
        assert_eq!(opts.dds_format(), DdsFormat::R16);
        opts.dds = Some(DdsFormat::R8);
        assert_eq!(opts.dds_format(), DdsFormat::R8);
    }
}

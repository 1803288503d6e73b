//! The values settings hold, and how each type of setting reads and prints them.
//!
//! A setting's type implements [`SettingValue`]: its [`Kind`] (which control and which
//! command-line parser it gets), its conversion to and from a [`Value`] (what TOML presets,
//! the JSON report and the page exchange) and its parser for command-line text. Choice types
//! implement [`Named`] instead, once, and get the rest from it; `auto` variants are
//! [`OrAuto`].

use std::fmt;

use aomap::{Convention, Wrap};
use aomap_io::{BitDepth, Channel, Compression, DdsFormat};

/// A setting's value, independent of its Rust type.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A real number.
    Float(f64),
    /// A whole number (negative ones only ever reach validation, which refuses them).
    Int(i64),
    /// A switch.
    Bool(bool),
    /// A name (of a choice) or free text.
    Text(String),
}

impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Float(v) => write!(f, "{v}"),
            Value::Int(v) => write!(f, "{v}"),
            Value::Bool(v) => write!(f, "{v}"),
            Value::Text(v) => f.write_str(v),
        }
    }
}

impl Value {
    /// The value as a real number, for range checks (`None` for switches and text).
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            Value::Float(v) => Some(*v),
            Value::Int(v) => Some(*v as f64),
            _ => None,
        }
    }

    /// The value as JSON.
    pub fn to_json(&self) -> serde_json::Value {
        match self {
            Value::Float(v) => serde_json::Number::from_f64(*v)
                .map(serde_json::Value::Number)
                // JSON has no infinity: an unlimited radius travels as the text "inf".
                .unwrap_or_else(|| serde_json::Value::String(v.to_string())),
            Value::Int(v) => serde_json::Value::from(*v),
            Value::Bool(v) => serde_json::Value::Bool(*v),
            Value::Text(v) => serde_json::Value::String(v.clone()),
        }
    }
}

/// What kind of value a setting takes: decides its page control and command-line parser.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// A real number (`inf` parses as infinity).
    Float,
    /// A whole number.
    Int,
    /// A switch.
    Bool,
    /// One name out of a list.
    Choice,
    /// Free text.
    Text,
}

/// A type a setting can have.
pub trait SettingValue: Sized {
    /// The kind of value.
    const KIND: Kind;
    /// The value, to print or exchange.
    fn to_value(&self) -> Value;
    /// The typed value of `v`; the error says what was expected.
    fn from_value(v: &Value) -> Result<Self, String>;
    /// The names a choice accepts, in the order they are listed to users (empty otherwise).
    fn choices() -> Vec<&'static str> {
        Vec::new()
    }
    /// Command-line text as a value of this kind (not yet range-checked).
    fn parse(text: &str) -> Result<Value, String> {
        parse_as(Self::KIND, text)
    }
}

/// Command-line text as a value of `kind`.
fn parse_as(kind: Kind, text: &str) -> Result<Value, String> {
    let t = text.trim();
    match kind {
        Kind::Float => t
            .parse::<f64>()
            .map(Value::Float)
            .map_err(|_| format!("'{text}' is not a number")),
        Kind::Int => t
            .parse::<i64>()
            .map(Value::Int)
            .map_err(|_| format!("'{text}' is not a whole number")),
        Kind::Bool => match t.to_ascii_lowercase().as_str() {
            "true" | "yes" | "on" | "1" => Ok(Value::Bool(true)),
            "false" | "no" | "off" | "0" => Ok(Value::Bool(false)),
            _ => Err(format!("'{text}' is not true or false")),
        },
        Kind::Choice | Kind::Text => Ok(Value::Text(text.to_owned())),
    }
}

fn type_error(expected: &str, v: &Value) -> String {
    match v {
        Value::Text(s) => format!("expected {expected}, found '{s}'"),
        other => format!("expected {expected}, found {other}"),
    }
}

impl SettingValue for f64 {
    const KIND: Kind = Kind::Float;
    fn to_value(&self) -> Value {
        Value::Float(*self)
    }
    fn from_value(v: &Value) -> Result<Self, String> {
        match v {
            Value::Float(f) => Ok(*f),
            Value::Int(i) => Ok(*i as f64),
            // JSON's spelling of an unlimited distance.
            Value::Text(s) if s.eq_ignore_ascii_case("inf") => Ok(f64::INFINITY),
            other => Err(type_error("a number", other)),
        }
    }
}

/// Whole numbers: from integers, or from reals without a fraction (JSON from a page).
fn whole(v: &Value) -> Result<i64, String> {
    match v {
        Value::Int(i) => Ok(*i),
        Value::Float(f) if f.fract() == 0.0 && f.abs() < 9.0e15 => Ok(*f as i64),
        other => Err(type_error("a whole number", other)),
    }
}

impl SettingValue for u32 {
    const KIND: Kind = Kind::Int;
    fn to_value(&self) -> Value {
        Value::Int((*self).into())
    }
    fn from_value(v: &Value) -> Result<Self, String> {
        let i = whole(v)?;
        u32::try_from(i).map_err(|_| format!("{i} is out of range"))
    }
}

impl SettingValue for u64 {
    const KIND: Kind = Kind::Int;
    fn to_value(&self) -> Value {
        Value::Int(i64::try_from(*self).unwrap_or(i64::MAX))
    }
    fn from_value(v: &Value) -> Result<Self, String> {
        let i = whole(v)?;
        u64::try_from(i).map_err(|_| format!("{i} is out of range"))
    }
}

impl SettingValue for bool {
    const KIND: Kind = Kind::Bool;
    fn to_value(&self) -> Value {
        Value::Bool(*self)
    }
    fn from_value(v: &Value) -> Result<Self, String> {
        match v {
            Value::Bool(b) => Ok(*b),
            other => Err(type_error("true or false", other)),
        }
    }
}

impl SettingValue for String {
    const KIND: Kind = Kind::Text;
    fn to_value(&self) -> Value {
        Value::Text(self.clone())
    }
    fn from_value(v: &Value) -> Result<Self, String> {
        match v {
            Value::Text(s) => Ok(s.clone()),
            other => Err(type_error("text", other)),
        }
    }
}

/// Where the height-based methods get their height from: integrated from the normals, a height
/// map file, or a sibling file found by its name (`--height none|FILE|auto`).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum HeightSource {
    /// Integrate the normals.
    #[default]
    None,
    /// A file next to the normal map named like it with a height word ([`crate::height_map`]).
    Auto,
    /// This file.
    File(std::path::PathBuf),
}

impl HeightSource {
    /// The text presets and flags use: `none`, `auto` or the path.
    pub fn text(&self) -> String {
        match self {
            HeightSource::None => "none".to_owned(),
            HeightSource::Auto => "auto".to_owned(),
            HeightSource::File(p) => p.display().to_string(),
        }
    }
}

impl SettingValue for HeightSource {
    const KIND: Kind = Kind::Text;
    fn to_value(&self) -> Value {
        Value::Text(self.text())
    }
    fn from_value(v: &Value) -> Result<Self, String> {
        match v {
            Value::Text(s) if s.trim().is_empty() || s.eq_ignore_ascii_case("none") => {
                Ok(HeightSource::None)
            }
            Value::Text(s) if s.eq_ignore_ascii_case("auto") => Ok(HeightSource::Auto),
            Value::Text(s) => Ok(HeightSource::File(s.into())),
            other => Err(type_error("a file name, auto or none", other)),
        }
    }
}

/// A real number or `auto` (fitted per map): the depth of a height map.
impl SettingValue for OrAuto<f64> {
    const KIND: Kind = Kind::Text;
    fn to_value(&self) -> Value {
        match self {
            OrAuto::Auto => Value::Text("auto".to_owned()),
            OrAuto::Fixed(v) => Value::Float(*v),
        }
    }
    fn from_value(v: &Value) -> Result<Self, String> {
        let value = match v {
            Value::Text(s) if s.trim().eq_ignore_ascii_case("auto") => return Ok(OrAuto::Auto),
            Value::Text(s) => s
                .trim()
                .parse::<f64>()
                .map_err(|_| format!("expected a number or auto, found '{s}'"))?,
            Value::Float(f) => *f,
            Value::Int(i) => *i as f64,
            other => return Err(type_error("a number or auto", other)),
        };
        if value.is_finite() && value != 0.0 {
            Ok(OrAuto::Fixed(value))
        } else {
            Err(format!("{value} is not a finite, non-zero number"))
        }
    }
}

/// A choice: a closed set of named values.
pub trait Named: Copy + PartialEq + 'static {
    /// What one value is called in messages ("method", "wrap").
    const WHAT: &'static str;
    /// Every value, in the order they are listed to users.
    fn all() -> &'static [Self];
    /// The lowercase name used on the command line, in presets and in JSON.
    fn name(self) -> &'static str;
    /// Other names accepted when reading (old or short spellings).
    fn aliases() -> &'static [(&'static str, Self)] {
        &[]
    }
    /// The value named `s` (any case), or an error that lists the names:
    /// "unknown method 'x' (expected differential, horizon, raytrace or combined)".
    fn from_name(s: &str) -> Result<Self, String> {
        let names: Vec<&str> = Self::all().iter().map(|v| v.name()).collect();
        Self::all()
            .iter()
            .copied()
            .find(|v| v.name().eq_ignore_ascii_case(s))
            .or_else(|| {
                Self::aliases()
                    .iter()
                    .find(|(a, _)| a.eq_ignore_ascii_case(s))
                    .map(|&(_, v)| v)
            })
            .ok_or_else(|| {
                format!(
                    "unknown {} '{s}' (expected {})",
                    Self::WHAT,
                    or_list(&names)
                )
            })
    }
}

/// "a, b or c".
pub fn or_list(names: &[&str]) -> String {
    match names.split_last() {
        None => String::new(),
        Some((last, [])) => (*last).to_owned(),
        Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
    }
}

/// Choices are settings: their names are their values.
macro_rules! choice_setting {
    ($($t:ty),* $(,)?) => {$(
        impl SettingValue for $t {
            const KIND: Kind = Kind::Choice;
            fn to_value(&self) -> Value {
                Value::Text(self.name().to_owned())
            }
            fn from_value(v: &Value) -> Result<Self, String> {
                match v {
                    Value::Text(s) => <$t as Named>::from_name(s),
                    other => <$t as Named>::from_name(&other.to_string()),
                }
            }
            fn choices() -> Vec<&'static str> {
                <$t as Named>::all().iter().map(|v| v.name()).collect()
            }
        }
    )*};
}

/// A choice that can also be `auto`: decided per map by a detector.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum OrAuto<T> {
    /// Decided per map.
    #[default]
    Auto,
    /// Fixed by the user.
    Fixed(T),
}

impl<T: Copy> OrAuto<T> {
    /// The fixed value, `None` for `auto`.
    pub fn fixed(self) -> Option<T> {
        match self {
            OrAuto::Auto => None,
            OrAuto::Fixed(v) => Some(v),
        }
    }
}

impl<T> From<T> for OrAuto<T> {
    fn from(v: T) -> Self {
        OrAuto::Fixed(v)
    }
}

impl<T: Named> OrAuto<T> {
    /// `auto` or the fixed value's name.
    pub fn name(self) -> &'static str {
        match self {
            OrAuto::Auto => "auto",
            OrAuto::Fixed(v) => v.name(),
        }
    }
}

impl<T: Named> fmt::Display for OrAuto<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl<T: Named> std::str::FromStr for OrAuto<T> {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.eq_ignore_ascii_case("auto") {
            return Ok(OrAuto::Auto);
        }
        T::from_name(s).map(OrAuto::Fixed).map_err(|_| {
            let mut names: Vec<&str> = T::all().iter().map(|v| v.name()).collect();
            names.push("auto");
            format!("unknown {} '{s}' (expected {})", T::WHAT, or_list(&names))
        })
    }
}

impl<T: Named> SettingValue for OrAuto<T> {
    const KIND: Kind = Kind::Choice;
    fn to_value(&self) -> Value {
        Value::Text(self.name().to_owned())
    }
    fn from_value(v: &Value) -> Result<Self, String> {
        v.to_string().parse()
    }
    fn choices() -> Vec<&'static str> {
        let mut names: Vec<&str> = T::all().iter().map(|v| v.name()).collect();
        names.push("auto");
        names
    }
}

impl Named for Wrap {
    const WHAT: &'static str = "wrap";
    fn all() -> &'static [Self] {
        &[Wrap::Repeat, Wrap::Clamp]
    }
    fn name(self) -> &'static str {
        Wrap::name(self)
    }
}

impl Named for Convention {
    const WHAT: &'static str = "convention";
    fn all() -> &'static [Self] {
        &[Convention::OpenGl, Convention::DirectX]
    }
    fn name(self) -> &'static str {
        Convention::name(self)
    }
    fn aliases() -> &'static [(&'static str, Self)] {
        &[("gl", Convention::OpenGl), ("dx", Convention::DirectX)]
    }
}

/// The image crate's choices, by the names and order it gives them.
macro_rules! io_choice {
    ($($t:ty => $what:literal),* $(,)?) => {$(
        impl Named for $t {
            const WHAT: &'static str = $what;
            fn all() -> &'static [Self] {
                <$t>::ALL
            }
            fn name(self) -> &'static str {
                <$t>::name(self)
            }
        }
    )*};
}

io_choice!(Compression => "compression", DdsFormat => "DDS format");

impl Named for Channel {
    const WHAT: &'static str = "channel";
    fn all() -> &'static [Self] {
        Channel::ALL
    }
    fn name(self) -> &'static str {
        Channel::name(self)
    }
    fn aliases() -> &'static [(&'static str, Self)] {
        &[
            ("red", Channel::R),
            ("green", Channel::G),
            ("blue", Channel::B),
            ("alpha", Channel::A),
        ]
    }
}

choice_setting!(Compression, DdsFormat, Channel, crate::Method);

/// Bit depths are numbers in presets (`bits = 16`) and a choice of two on the command line.
impl SettingValue for BitDepth {
    const KIND: Kind = Kind::Choice;
    fn to_value(&self) -> Value {
        Value::Int(
            self.name()
                .parse()
                .expect("bit depths are named by their number"),
        )
    }
    fn from_value(v: &Value) -> Result<Self, String> {
        let text = v.to_string();
        BitDepth::ALL
            .iter()
            .copied()
            .find(|b| b.name() == text)
            .ok_or_else(|| format!("unsupported bit depth {text} (expected 8 or 16)"))
    }
    fn choices() -> Vec<&'static str> {
        BitDepth::ALL.iter().map(|b| b.name()).collect()
    }
}

/// Serde for every setting field, through its [`Value`]: numbers as numbers, choices by name.
pub(crate) mod serde_value {
    use super::{SettingValue, Value};
    use serde::de::{self, Deserializer, Visitor};
    use serde::Serializer;
    use std::fmt;

    pub fn serialize<T: SettingValue, S: Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
        match v.to_value() {
            Value::Float(f) => s.serialize_f64(f),
            Value::Int(i) => s.serialize_i64(i),
            Value::Bool(b) => s.serialize_bool(b),
            Value::Text(t) => s.serialize_str(&t),
        }
    }

    pub fn deserialize<'de, T: SettingValue, D: Deserializer<'de>>(d: D) -> Result<T, D::Error> {
        let v = d.deserialize_any(AnyValue)?;
        T::from_value(&v).map_err(de::Error::custom)
    }

    struct AnyValue;

    impl Visitor<'_> for AnyValue {
        type Value = Value;
        fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
            f.write_str("a number, true/false or a name")
        }
        fn visit_bool<E>(self, v: bool) -> Result<Value, E> {
            Ok(Value::Bool(v))
        }
        fn visit_i64<E>(self, v: i64) -> Result<Value, E> {
            Ok(Value::Int(v))
        }
        fn visit_u64<E: de::Error>(self, v: u64) -> Result<Value, E> {
            i64::try_from(v)
                .map(Value::Int)
                .map_err(|_| E::custom(format!("{v} is out of range")))
        }
        fn visit_f64<E>(self, v: f64) -> Result<Value, E> {
            Ok(Value::Float(v))
        }
        fn visit_str<E>(self, v: &str) -> Result<Value, E> {
            Ok(Value::Text(v.to_owned()))
        }
    }
}

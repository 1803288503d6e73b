//! The settings schema: one [`Spec`] per setting, made by [`settings_table!`] from the
//! setting's single declaration, and everything every front end derives from it.
//!
//! A declaration gives the field, its type, its default and a [`Meta`] (help, valid range,
//! which methods read it, whether it is a distance in texels, its command-line and page
//! presentation). From the specs come the command-line flags, the TOML presets and the JSON
//! report (through serde on the generated structs), validation ([`Check`]), the page's
//! controls (`/api/methods`) and the README's table (checked by a test).

use super::value::{Kind, Value};
use crate::Method;

/// Which methods read a setting.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Uses {
    /// Every method (wrap, convention, levels, outputs).
    All,
    /// Only these methods.
    Only(&'static [Method]),
}

impl Uses {
    /// True when `method` reads the setting.
    pub fn includes(self, method: Method) -> bool {
        match self {
            Uses::All => true,
            Uses::Only(list) => list.contains(&method),
        }
    }

    /// The methods that read the setting, in [`Method::ALL`] order.
    pub fn methods(self) -> Vec<Method> {
        Method::ALL
            .iter()
            .copied()
            .filter(|&m| self.includes(m))
            .collect()
    }
}

/// The valid values of a numeric setting. Messages read "invalid NAME = VALUE: REASON".
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Check {
    /// Anything the type holds.
    Any,
    /// Finite and greater than zero.
    Positive,
    /// Greater than zero; `inf` means no limit.
    PositiveOrInf,
    /// Finite and zero or more.
    NonNegative,
    /// Finite, any sign.
    Finite,
    /// In `[0, 1]`.
    Unit,
    /// In `(0, 1]`.
    OpenUnit,
    /// A whole number in `lo..=hi`.
    Between(i64, i64),
    /// A whole number of at least this.
    AtLeast(i64),
}

impl Check {
    /// Why `v` is refused, `None` when it is valid.
    pub fn reason(self, v: &Value) -> Option<String> {
        let x = v.as_f64()?;
        let finite = || (!x.is_finite()).then(|| "must be a finite number".to_owned());
        let fails = |ok: bool, reason: &str| (!ok).then(|| reason.to_owned());
        match self {
            Check::Any => None,
            Check::Finite => finite(),
            Check::Positive => finite().or_else(|| fails(x > 0.0, "must be greater than zero")),
            Check::PositiveOrInf => fails(x > 0.0, "must be greater than zero (inf for no limit)"),
            Check::NonNegative => finite().or_else(|| fails(x >= 0.0, "must be zero or more")),
            Check::Unit => fails((0.0..=1.0).contains(&x), "must be between 0 and 1"),
            Check::OpenUnit => fails(x > 0.0 && x <= 1.0, "must be in (0, 1]"),
            Check::Between(lo, hi) => fails(
                x >= lo as f64 && x <= hi as f64,
                &format!("must be between {lo} and {hi}"),
            ),
            Check::AtLeast(lo) => fails(x >= lo as f64, &format!("must be at least {lo}")),
        }
    }

    /// The range in words, for the README and the help ("> 0", "0 to 1"); empty for [`Check::Any`].
    pub fn describe(self) -> String {
        match self {
            Check::Any | Check::Finite => String::new(),
            Check::Positive => "> 0".into(),
            Check::PositiveOrInf => "> 0, or inf".into(),
            Check::NonNegative => "≥ 0".into(),
            Check::Unit => "0 to 1".into(),
            Check::OpenUnit => "(0, 1]".into(),
            Check::Between(lo, hi) => format!("{lo} to {hi}"),
            Check::AtLeast(lo) => format!("≥ {lo}"),
        }
    }
}

/// Where the command line's help lists a setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Group {
    /// Method, wrap, convention.
    Every,
    /// The differential term's step and strength.
    Differential,
    /// Settings of the methods that work on a height field.
    Height,
    /// Levels, invert and the no-data fill.
    Levels,
    /// Encoding and naming of outputs.
    Output,
}

impl Group {
    /// The help heading.
    pub fn heading(self) -> &'static str {
        match self {
            Group::Every => "AO (every method)",
            Group::Differential => "Differential and combined",
            Group::Height => "Height-based methods",
            Group::Levels => "Levels",
            Group::Output => "Output",
        }
    }
}

/// A setting's control on the page.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Page {
    /// The control's label.
    pub label: &'static str,
    /// For numbers, the slider's `(min, max, increment)` (the field accepts any valid value).
    pub slider: Option<(f64, f64, f64)>,
}

impl Page {
    /// A control without a slider (a choice or a switch).
    pub const fn control(label: &'static str) -> Option<Page> {
        Some(Page {
            label,
            slider: None,
        })
    }

    /// A number with a slider from `min` to `max` by `increment`.
    pub const fn slider(label: &'static str, min: f64, max: f64, increment: f64) -> Option<Page> {
        Some(Page {
            label,
            slider: Some((min, max, increment)),
        })
    }
}

/// How a setting is presented; everything about it but its field, type and default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Meta {
    /// One line of help: the page's tooltip, the start of the command line's help.
    pub help: &'static str,
    /// More for the command line's help (after `help`), when one line is not enough.
    pub details: &'static str,
    /// The name in messages when it is not the key ("white point").
    pub name: Option<&'static str>,
    /// The command-line flag when it is not the key's last part with `-` for `_`.
    pub flag: Option<&'static str>,
    /// The value's placeholder in the help (`TEXELS`).
    pub value_name: &'static str,
    /// The help section.
    pub group: Group,
    /// The valid values.
    pub check: Check,
    /// The methods that read it.
    pub uses: Uses,
    /// A distance in texels: scaled with the map (the page divides it on a downscaled preview).
    pub texels: bool,
    /// The page's control; `None` for settings the page does not offer.
    pub page: Option<Page>,
    /// Also read by `aomap height` (the integration's settings and the output encoding).
    pub height_command: bool,
}

impl Meta {
    /// The starting point of every declaration (`..Meta::DEFAULT`).
    pub const DEFAULT: Meta = Meta {
        help: "",
        details: "",
        name: None,
        flag: None,
        value_name: "V",
        group: Group::Every,
        check: Check::Any,
        uses: Uses::All,
        texels: false,
        page: None,
        height_command: false,
    };
}

/// One setting of [`super::Settings`], with typed access through [`Value`]s.
pub struct Spec {
    /// The dotted path in presets and JSON (`step`, `post.gamma`, `output.bits`).
    pub key: &'static str,
    /// Its presentation and checks.
    pub meta: Meta,
    /// The kind of value.
    pub kind: Kind,
    pub(crate) choices: fn() -> Vec<&'static str>,
    pub(crate) parse: fn(&str) -> Result<Value, String>,
    pub(crate) get: fn(&super::Settings) -> Value,
    pub(crate) set: fn(&mut super::Settings, &Value) -> Result<(), String>,
    pub(crate) default: fn() -> Value,
}

impl std::fmt::Debug for Spec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Spec").field("key", &self.key).finish()
    }
}

impl Spec {
    /// The key's last part (`gamma` for `post.gamma`).
    pub fn leaf(&self) -> &'static str {
        self.key.rsplit('.').next().unwrap_or(self.key)
    }

    /// The name in messages.
    pub fn name(&self) -> &'static str {
        self.meta.name.unwrap_or_else(|| self.leaf())
    }

    /// The command-line flag, without the dashes.
    pub fn flag(&self) -> String {
        match self.meta.flag {
            Some(f) => f.to_owned(),
            None => self.leaf().replace('_', "-"),
        }
    }

    /// The help with the valid range and the details: "Mid-tone gamma: ... darkens (> 0)."
    pub fn help_text(&self) -> String {
        let mut text = self.meta.help.to_owned();
        let range = self.meta.check.describe();
        if !range.is_empty() {
            text = format!("{} ({range}).", text.trim_end_matches('.'));
        }
        if !self.meta.details.is_empty() {
            text = format!("{text} {}", self.meta.details);
        }
        text
    }

    /// The names a choice accepts.
    pub fn choices(&self) -> Vec<&'static str> {
        (self.choices)()
    }

    /// The default value.
    pub fn default_value(&self) -> Value {
        (self.default)()
    }

    /// The value in `settings`.
    pub fn get(&self, settings: &super::Settings) -> Value {
        (self.get)(settings)
    }

    /// Checks `value` against the type and range, then stores it in `settings`.
    /// The error is the sentence to show ("invalid mix = 1.5: must be between 0 and 1").
    pub fn set(&self, settings: &mut super::Settings, value: &Value) -> Result<(), String> {
        self.check(value)?;
        (self.set)(settings, value).map_err(|e| format!("invalid {}: {e}", self.name()))
    }

    /// Command-line text as this setting's value (range not checked yet).
    pub fn parse(&self, text: &str) -> Result<Value, String> {
        (self.parse)(text)
    }

    /// The range check of `value`, as the sentence to show.
    pub fn check(&self, value: &Value) -> Result<(), String> {
        match self.meta.check.reason(value) {
            None => Ok(()),
            Some(reason) => Err(format!("invalid {} = {value}: {reason}", self.name())),
        }
    }
}

/// Declares a table of settings once: generates the struct (serde through
/// [`SettingValue`](super::value::SettingValue)), its `Default` and one [`Spec`] per field,
/// reached from [`super::Settings`] by the path in `at (...)`.
macro_rules! settings_table {
    (
        $(#[$attr:meta])*
        pub struct $name:ident at $root:tt {
            $(
                $(#[doc = $doc:literal])*
                $field:ident : $ty:ty = $default:expr, $meta:expr;
            )*
        }
        $(tables { $($(#[doc = $tdoc:literal])* $table:ident : $tty:ty),* $(,)? })?
    ) => {
        $(#[$attr])*
        #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
        #[serde(default, deny_unknown_fields)]
        pub struct $name {
            $(
                $(#[doc = $doc])*
                #[serde(with = "crate::settings::value::serde_value")]
                pub $field: $ty,
            )*
            $($($(#[doc = $tdoc])* pub $table: $tty,)*)?
        }

        impl Default for $name {
            fn default() -> Self {
                Self {
                    $($field: $default,)*
                    $($($table: <$tty>::default(),)*)?
                }
            }
        }

        impl $name {
            /// The specs of this table's settings, in declaration order.
            pub const SPECS: &'static [$crate::settings::Spec] = &[
                $(
                    $crate::settings::Spec {
                        key: $crate::settings::schema::key_of!($root, $field),
                        meta: $meta,
                        kind: <$ty as $crate::settings::SettingValue>::KIND,
                        choices: <$ty as $crate::settings::SettingValue>::choices,
                        parse: <$ty as $crate::settings::SettingValue>::parse,
                        get: |s: &$crate::settings::Settings| {
                            $crate::settings::SettingValue::to_value(
                                &$crate::settings::schema::place!($root, s, $field),
                            )
                        },
                        set: |s: &mut $crate::settings::Settings, v: &$crate::settings::Value| {
                            $crate::settings::schema::place!($root, s, $field) =
                                <$ty as $crate::settings::SettingValue>::from_value(v)?;
                            Ok(())
                        },
                        default: || {
                            let d: $ty = $default;
                            $crate::settings::SettingValue::to_value(&d)
                        },
                    },
                )*
            ];
        }
    };
}

/// The dotted key of `field` in the table at `root`.
macro_rules! key_of {
    ((), $field:ident) => {
        stringify!($field)
    };
    (($table:ident), $field:ident) => {
        concat!(stringify!($table), ".", stringify!($field))
    };
}

/// The field `field` of the table at `root`, in the settings `s`.
macro_rules! place {
    ((), $s:ident, $field:ident) => {
        $s.$field
    };
    (($table:ident), $s:ident, $field:ident) => {
        $s.$table.$field
    };
}

pub(crate) use {key_of, place, settings_table};

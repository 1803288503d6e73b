//! The description of every method's parameters that the page builds its controls from
//! (`GET /api/methods`), so a method added to [`aomap_pipeline::Method`] shows up without page
//! changes.
//!
//! Parameters are addressed by their dotted path in the settings JSON (`step`,
//! `post.gamma`, `horizon.radius`), the same keys a TOML preset uses. Defaults are always read
//! from [`Settings::default`], so they cannot drift from the pipeline. Ranges, labels, help
//! texts and which method reads which setting come from the tables below; a method they do not
//! know yet is shown with every numeric setting (and a preset table named after it, if any),
//! with generic ranges for unknown ones.

use aomap_pipeline::{Method, Settings};
use serde::Serialize;
use serde_json::{json, Value};

/// What kind of control a parameter needs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ParamKind {
    /// A real number: a slider and a number field.
    Float,
    /// A whole number: a slider and a number field with integer steps.
    Int,
    /// A checkbox.
    Bool,
    /// One of `choices`: a drop-down.
    Choice,
}

/// One adjustable setting.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamSpec {
    /// Dotted path in the settings JSON, e.g. `step` or `post.gamma`.
    pub key: String,
    /// Short label for the control.
    pub label: String,
    /// One sentence of help.
    pub description: String,
    pub kind: ParamKind,
    /// Slider range (the number field accepts any value the settings accept).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
    /// Slider increment.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub increment: Option<f64>,
    /// The allowed values of a [`ParamKind::Choice`].
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub choices: Vec<String>,
    /// The default value, from [`Settings::default`].
    pub default: Value,
    /// A distance in texels: on a downscaled preview proxy it is divided by the downscale
    /// factor so the preview matches the full-resolution result.
    pub texels: bool,
    /// The methods that read this setting (every method for the shared ones); the page shows
    /// them in the control's tooltip.
    pub methods: Vec<String>,
}

/// One AO method and the parameters it uses.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MethodSpec {
    /// The name used in settings and presets (`differential`).
    pub name: String,
    pub label: String,
    pub description: String,
    pub params: Vec<ParamSpec>,
}

/// Known parameters: key, label, description, kind, slider min/max/increment, texel distance.
struct Known {
    key: &'static str,
    label: &'static str,
    description: &'static str,
    kind: ParamKind,
    range: (f64, f64, f64),
    texels: bool,
}

const KNOWN: &[Known] = &[
    Known {
        key: "step",
        label: "Step",
        description: "Sampling distance in texels: larger steps pick up broader shapes.",
        kind: ParamKind::Float,
        range: (0.1, 16.0, 0.05),
        texels: true,
    },
    Known {
        // Strength scales the normals' slope differences against the step, itself measured in
        // texels, so a proxy downscaled by f needs strength / f for the same shading.
        key: "strength",
        label: "Strength",
        description: "Depth of the occlusion: higher gives darker, more contrasted AO.",
        kind: ParamKind::Float,
        range: (0.0, 16.0, 0.05),
        texels: true,
    },
    Known {
        key: "radius",
        label: "Radius",
        description: "Largest distance, in texels, at which an occluder counts.",
        kind: ParamKind::Float,
        range: (1.0, 256.0, 0.5),
        texels: true,
    },
    Known {
        key: "directions",
        label: "Directions",
        description: "Slice directions over a half turn: more is smoother and slower.",
        kind: ParamKind::Int,
        range: (1.0, 64.0, 1.0),
        texels: false,
    },
    Known {
        key: "height_scale",
        label: "Height scale",
        description: "Multiplier of the heights integrated from the normals (1 matches them).",
        kind: ParamKind::Float,
        range: (0.0, 8.0, 0.05),
        texels: false,
    },
    Known {
        key: "rays",
        label: "Rays",
        description: "Rays traced per texel: more is smoother and slower.",
        kind: ParamKind::Int,
        range: (1.0, 1024.0, 1.0),
        texels: false,
    },
    Known {
        key: "min_nz",
        label: "Min normal z",
        description:
            "Caps the slope of broken, near-horizontal normals when heights are integrated.",
        kind: ParamKind::Float,
        range: (0.01, 0.5, 0.01),
        texels: false,
    },
    Known {
        key: "mix",
        label: "Mix",
        description: "Weight of the differential term against the horizon term.",
        kind: ParamKind::Float,
        range: (0.0, 1.0, 0.01),
        texels: false,
    },
    Known {
        key: "seed",
        label: "Seed",
        description: "Random seed of the ray directions: the same seed gives the same map.",
        kind: ParamKind::Int,
        range: (0.0, 1000.0, 1.0),
        texels: false,
    },
];

/// The settings' defaults as JSON.
pub(crate) fn default_settings_json() -> Value {
    serde_json::to_value(Settings::default()).expect("settings serialise to JSON")
}

/// The value at a dotted `key` of a settings JSON object.
pub(crate) fn lookup<'a>(settings: &'a Value, key: &str) -> Option<&'a Value> {
    key.split('.').try_fold(settings, |v, part| v.get(part))
}

/// A mutable reference to the value at a dotted `key`.
pub(crate) fn lookup_mut<'a>(settings: &'a mut Value, key: &str) -> Option<&'a mut Value> {
    key.split('.').try_fold(settings, |v, part| v.get_mut(part))
}

fn title_case(key: &str) -> String {
    let last = key.rsplit('.').next().unwrap_or(key);
    let mut s = last.replace('_', " ");
    if let Some(first) = s.get(0..1) {
        let upper = first.to_uppercase();
        s.replace_range(0..1, &upper);
    }
    s
}

/// Describes the parameter at `key` whose default is `default`.
fn describe(key: &str, default: &Value) -> Option<ParamSpec> {
    let leaf = key.rsplit('.').next().unwrap_or(key);
    if let Some(k) = KNOWN.iter().find(|k| k.key == leaf) {
        let (min, max, inc) = k.range;
        return Some(ParamSpec {
            key: key.to_owned(),
            label: k.label.to_owned(),
            description: k.description.to_owned(),
            kind: k.kind,
            min: Some(min),
            max: Some(max),
            increment: Some(inc),
            choices: Vec::new(),
            default: default.clone(),
            texels: k.texels,
            methods: methods_reading(key),
        });
    }
    let (kind, min, max, inc) = match default {
        Value::Bool(_) => (ParamKind::Bool, None, None, None),
        Value::Number(n) if n.is_f64() => {
            let d = n.as_f64().unwrap_or(1.0).abs();
            (
                ParamKind::Float,
                Some(0.0),
                Some((d * 4.0).max(1.0)),
                Some(0.01),
            )
        }
        Value::Number(n) => {
            let d = n.as_f64().unwrap_or(1.0).abs();
            (
                ParamKind::Int,
                Some(0.0),
                Some((d * 4.0).max(16.0)),
                Some(1.0),
            )
        }
        _ => return None,
    };
    Some(ParamSpec {
        key: key.to_owned(),
        label: title_case(key),
        description: String::new(),
        kind,
        min,
        max,
        increment: inc,
        choices: Vec::new(),
        default: default.clone(),
        texels: matches!(leaf, "distance" | "length" | "blur" | "spread"),
        methods: methods_reading(key),
    })
}

/// Which settings each known method reads (the fields its `aomap_pipeline::Settings::*_params`
/// take), in the order they are shown.
const USES: &[(&str, &[&str])] = &[
    ("differential", &["step", "strength"]),
    (
        "horizon",
        &["radius", "directions", "height_scale", "min_nz"],
    ),
    ("raytrace", &["radius", "rays", "height_scale", "min_nz"]),
    (
        "combined",
        &[
            "step",
            "strength",
            "radius",
            "directions",
            "height_scale",
            "min_nz",
            "mix",
        ],
    ),
];

/// The methods whose [`USES`] entry lists `key`, in [`Method::ALL`] order; a key of a settings
/// table named after a method belongs to that method.
fn methods_reading(key: &str) -> Vec<String> {
    Method::ALL
        .iter()
        .map(|m| m.name())
        .filter(|name| {
            USES.iter()
                .any(|(m, keys)| m == name && keys.contains(&key))
                || key.split('.').next() == Some(*name)
        })
        .map(str::to_owned)
        .collect()
}

/// Every method's name, for the shared settings.
fn every_method() -> Vec<String> {
    Method::ALL.iter().map(|m| m.name().to_owned()).collect()
}

/// Top-level settings that are not a method's parameters.
const SHARED_KEYS: &[&str] = &["method", "wrap", "convention", "post", "output"];

/// The parameters of `method`: those [`USES`] lists; for a method it does not know yet, every
/// top-level numeric setting, plus the fields of a settings table named after the method.
fn method_params(method: Method, defaults: &Value) -> Vec<ParamSpec> {
    let name = method.name();
    let keys: Vec<String> = match USES.iter().find(|(m, _)| *m == name) {
        Some((_, keys)) => keys.iter().map(|k| k.to_string()).collect(),
        None => {
            let mut keys: Vec<String> = defaults
                .as_object()
                .map(|o| {
                    o.iter()
                        .filter(|(k, v)| !SHARED_KEYS.contains(&k.as_str()) && !v.is_object())
                        .map(|(k, _)| k.clone())
                        .collect()
                })
                .unwrap_or_default();
            if let Some(Value::Object(table)) = defaults.get(name) {
                keys.extend(table.keys().map(|field| format!("{name}.{field}")));
            }
            keys
        }
    };
    keys.iter()
        .filter_map(|key| lookup(defaults, key).and_then(|d| describe(key, d)))
        .collect()
}

fn method_text(method: Method) -> (String, String) {
    match method.name() {
        "differential" => (
            "Differential".into(),
            "Fast and local: occlusion from the normals' slope differences over the step.".into(),
        ),
        "horizon" => (
            "Horizon".into(),
            "Physically based: exact horizons over slice directions within the radius, on heights \
             integrated from the normals."
                .into(),
        ),
        "raytrace" => (
            "Ray traced".into(),
            "The bake-grade reference: rays marched against heights integrated from the normals \
             (slow)."
                .into(),
        ),
        "combined" => (
            "Combined".into(),
            "The differential, horizon and cavity terms fused; mix weighs the differential term \
             against the horizon term."
                .into(),
        ),
        other => (title_case(other), String::new()),
    }
}

/// The settings every method shares: wrap, convention and the post-processing.
fn common_params(defaults: &Value) -> Vec<ParamSpec> {
    let choice = |key: &str, label: &str, description: &str, choices: &[&str]| ParamSpec {
        key: key.into(),
        label: label.into(),
        description: description.into(),
        kind: ParamKind::Choice,
        min: None,
        max: None,
        increment: None,
        choices: choices.iter().map(|c| c.to_string()).collect(),
        default: lookup(defaults, key).cloned().unwrap_or(Value::Null),
        texels: false,
        methods: every_method(),
    };
    let number = |key: &str, label: &str, description: &str, range: (f64, f64, f64)| ParamSpec {
        key: key.into(),
        label: label.into(),
        description: description.into(),
        kind: ParamKind::Float,
        min: Some(range.0),
        max: Some(range.1),
        increment: Some(range.2),
        choices: Vec::new(),
        default: lookup(defaults, key).cloned().unwrap_or(Value::Null),
        texels: false,
        methods: every_method(),
    };
    vec![
        choice(
            "wrap",
            "Wrap",
            "Repeat for tiling textures, clamp for the others, auto to detect whether the map tiles.",
            &["repeat", "clamp", "auto"],
        ),
        choice(
            "convention",
            "Convention",
            "Green channel of the normal map: detected, OpenGL (green up) or DirectX (green down).",
            &["auto", "opengl", "directx"],
        ),
        number(
            "post.black",
            "Black point",
            "AO value mapped to black: raising it deepens the occlusion.",
            (0.0, 0.99, 0.01),
        ),
        number(
            "post.white",
            "White point",
            "AO value mapped to white: lowering it brightens open areas.",
            (0.01, 1.0, 0.01),
        ),
        number(
            "post.gamma",
            "Gamma",
            "Mid-tone gamma: above 1 brightens, below 1 darkens.",
            (0.1, 4.0, 0.01),
        ),
        ParamSpec {
            key: "post.invert".into(),
            label: "Invert".into(),
            description: "Output 1 − AO: a cavity mask, white where occluded.".into(),
            kind: ParamKind::Bool,
            min: None,
            max: None,
            increment: None,
            choices: Vec::new(),
            default: lookup(defaults, "post.invert")
                .cloned()
                .unwrap_or(Value::Bool(false)),
            texels: false,
            methods: every_method(),
        },
    ]
}

/// The method descriptions of `GET /api/methods`: every method of [`Method::ALL`] with its
/// parameters, the shared settings, and the complete default settings.
pub fn method_catalog() -> Value {
    let defaults = default_settings_json();
    let methods: Vec<MethodSpec> = Method::ALL
        .iter()
        .map(|&m| {
            let (label, description) = method_text(m);
            MethodSpec {
                name: m.name().to_owned(),
                label,
                description,
                params: method_params(m, &defaults),
            }
        })
        .collect();
    json!({
        "methods": methods,
        "common": common_params(&defaults),
        "defaults": defaults,
    })
}

/// The texel-distance parameters of the method named in `settings`, for proxy scaling.
pub(crate) fn texel_keys(method: Method) -> Vec<String> {
    let defaults = default_settings_json();
    method_params(method, &defaults)
        .into_iter()
        .filter(|p| p.texels)
        .map(|p| p.key)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_method_is_listed_with_defaults_from_the_settings() {
        let catalog = method_catalog();
        let methods = catalog["methods"].as_array().unwrap();
        assert_eq!(methods.len(), Method::ALL.len());
        let diff = methods
            .iter()
            .find(|m| m["name"] == "differential")
            .unwrap();
        let step = diff["params"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["key"] == "step")
            .unwrap();
        assert_eq!(step["default"], json!(Settings::default().step));
        assert_eq!(step["kind"], "float");
        assert_eq!(catalog["defaults"]["post"]["gamma"], json!(1.0));
        let common = catalog["common"].as_array().unwrap();
        assert!(common.iter().any(|p| p["key"] == "post.invert"));
    }

    #[test]
    fn every_method_has_parameters_that_exist_in_the_settings() {
        let defaults = default_settings_json();
        for &m in Method::ALL {
            let params = method_params(m, &defaults);
            assert!(!params.is_empty(), "{m}");
            for p in &params {
                assert!(lookup(&defaults, &p.key).is_some(), "{m}: {}", p.key);
                assert!(!p.description.is_empty(), "{m}: {}", p.key);
            }
        }
    }

    #[test]
    fn every_parameter_names_the_methods_that_read_it() {
        let catalog = method_catalog();
        let params = |method: &str| -> Vec<Value> {
            catalog["methods"]
                .as_array()
                .unwrap()
                .iter()
                .find(|m| m["name"] == method)
                .unwrap()["params"]
                .as_array()
                .unwrap()
                .clone()
        };
        let step = params("differential")
            .into_iter()
            .find(|p| p["key"] == "step")
            .unwrap();
        assert_eq!(step["methods"], json!(["differential", "combined"]));
        let radius = params("horizon")
            .into_iter()
            .find(|p| p["key"] == "radius")
            .unwrap();
        assert_eq!(
            radius["methods"],
            json!(["horizon", "raytrace", "combined"])
        );
        for p in catalog["common"].as_array().unwrap() {
            assert_eq!(p["methods"].as_array().unwrap().len(), Method::ALL.len());
        }
        // Every method's parameters list that method.
        for &m in Method::ALL {
            for p in params(m.name()) {
                assert!(
                    p["methods"].as_array().unwrap().contains(&json!(m.name())),
                    "{m}: {p}"
                );
            }
        }
    }

    #[test]
    fn unknown_parameters_get_generic_controls() {
        let spec = describe("horizon.samples", &json!(8)).unwrap();
        assert_eq!(spec.kind, ParamKind::Int);
        assert_eq!(spec.label, "Samples");
        let spec = describe("horizon.falloff", &json!(0.5)).unwrap();
        assert_eq!(spec.kind, ParamKind::Float);
        assert!(describe("horizon.name", &json!("x")).is_none());
        let spec = describe("horizon.radius", &json!(16.0)).unwrap();
        assert!(spec.texels);
    }

    #[test]
    fn dotted_keys_reach_nested_values() {
        let mut v = json!({"post": {"gamma": 2.0}});
        assert_eq!(lookup(&v, "post.gamma"), Some(&json!(2.0)));
        *lookup_mut(&mut v, "post.gamma").unwrap() = json!(3.0);
        assert_eq!(v["post"]["gamma"], json!(3.0));
        assert!(lookup(&v, "post.nothing").is_none());
    }
}

//! `GET /api/methods`: the page's controls, made from the settings schema
//! ([`aomap_pipeline::Settings::specs`]), so a setting or a method added to the pipeline shows
//! up on the page without changes here.
//!
//! Parameters are addressed by their dotted key in the settings JSON (`step`, `post.gamma`),
//! the same keys a TOML preset uses. A method's parameters are the settings only some methods
//! read that include it; the settings every method reads are `common`. Settings whose
//! declaration has no page control (output encoding, naming) are left out.

use aomap_pipeline::settings::{Kind, Uses};
use aomap_pipeline::{Method, Settings, Spec};
use serde::Serialize;
use serde_json::{json, Value};

/// One adjustable setting.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ParamSpec {
    /// Dotted path in the settings JSON, e.g. `step` or `post.gamma`.
    pub key: String,
    /// Short label for the control.
    pub label: String,
    /// One sentence of help.
    pub description: String,
    /// The control: `float`, `int` (sliders), `bool` (a checkbox), `choice` (a drop-down).
    pub kind: Kind,
    /// Slider range (the number field accepts any value the settings accept).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
    /// Slider increment.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub increment: Option<f64>,
    /// The allowed values of a choice.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub choices: Vec<String>,
    /// The default value, from the schema.
    pub default: Value,
    /// A distance in texels: on a downscaled preview proxy it is divided by the downscale
    /// factor so the preview matches the full-resolution result.
    pub texels: bool,
    /// The methods that read this setting; the page shows them in the control's tooltip.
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

/// The page control of `spec`, when its declaration gives one.
fn param(spec: &Spec) -> Option<ParamSpec> {
    let page = spec.meta.page?;
    let label = page.label;
    let (min, max, increment) = match page.slider {
        Some((lo, hi, step)) => (Some(lo), Some(hi), Some(step)),
        None => (None, None, None),
    };
    Some(ParamSpec {
        key: spec.key.to_owned(),
        label: label.to_owned(),
        description: spec.meta.help.to_owned(),
        kind: spec.kind,
        min,
        max,
        increment,
        choices: spec.choices().into_iter().map(str::to_owned).collect(),
        default: spec.default_value().to_json(),
        texels: spec.meta.texels,
        methods: spec
            .meta
            .uses
            .methods()
            .into_iter()
            .map(|m| m.name().to_owned())
            .collect(),
    })
}

/// The parameters of `method`: the settings only some methods read, `method` among them.
fn method_params(method: Method) -> Vec<ParamSpec> {
    Settings::specs()
        .filter(|s| matches!(s.meta.uses, Uses::Only(_)) && s.meta.uses.includes(method))
        .filter_map(param)
        .collect()
}

/// The method descriptions of `GET /api/methods`: every method of [`Method::ALL`] with its
/// parameters, the shared settings, and the complete default settings.
pub fn method_catalog() -> Value {
    let defaults = serde_json::to_value(Settings::default()).expect("settings serialise to JSON");
    let methods: Vec<MethodSpec> = Method::ALL
        .iter()
        .map(|&m| MethodSpec {
            name: m.name().to_owned(),
            label: m.label().to_owned(),
            description: m.description().to_owned(),
            params: method_params(m),
        })
        .collect();
    let common: Vec<ParamSpec> = Settings::specs()
        .filter(|s| s.meta.uses == Uses::All && s.key != "method")
        .filter_map(param)
        .collect();
    json!({
        "methods": methods,
        "common": common,
        "defaults": defaults,
    })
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
        assert!(common.iter().any(|p| p["key"] == "post.fill"));
    }

    #[test]
    fn every_parameter_exists_in_the_settings_and_has_help() {
        let defaults = &method_catalog()["defaults"];
        let lookup = |key: &str| key.split('.').try_fold(defaults, |v, part| v.get(part));
        for &m in Method::ALL {
            let params = method_params(m);
            assert!(!params.is_empty(), "{m}");
            for p in &params {
                assert_eq!(lookup(&p.key), Some(&p.default), "{m}: {}", p.key);
                assert!(!p.description.is_empty(), "{m}: {}", p.key);
            }
        }
    }

    #[test]
    fn only_settings_of_the_schema_are_offered() {
        // The page once offered a `seed` that no setting read.
        let catalog = method_catalog();
        let all = catalog["methods"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|m| m["params"].as_array().unwrap().clone())
            .chain(catalog["common"].as_array().unwrap().clone());
        for p in all {
            let key = p["key"].as_str().unwrap();
            assert!(Settings::spec(key).is_some(), "{key}");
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
        for &m in Method::ALL {
            for p in params(m.name()) {
                assert!(
                    p["methods"].as_array().unwrap().contains(&json!(m.name())),
                    "{m}: {p}"
                );
            }
        }
    }
}

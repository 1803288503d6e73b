use super::*;
use crate::PipelineError;

const WRAPS: [WrapSetting; 3] = [
    OrAuto::Fixed(Wrap::Repeat),
    OrAuto::Fixed(Wrap::Clamp),
    OrAuto::Auto,
];

#[test]
fn setting_names_parse_in_any_case_and_errors_list_them() {
    assert_eq!("Horizon".parse::<Method>(), Ok(Method::Horizon));
    assert_eq!(
        "BC4".parse::<DdsFormatSetting>(),
        Ok(OrAuto::Fixed(DdsFormat::Bc4))
    );
    for w in &WRAPS {
        assert_eq!(w.to_string().parse::<WrapSetting>(), Ok(*w));
    }
    assert_eq!(
        "voodoo".parse::<Method>().unwrap_err(),
        "unknown method 'voodoo' (expected differential, horizon, raytrace or combined)"
    );
    assert_eq!(
        Compression::from_name("zip").unwrap_err(),
        "unknown compression 'zip' (expected fast, default or best)"
    );
}

#[test]
fn defaults_match_the_documented_values() {
    let s = Settings::default();
    assert_eq!(s.method, Method::Combined);
    assert_eq!(s.height_map, HeightSource::Auto);
    assert_eq!((s.step, s.strength), (1.0, 1.0));
    assert_eq!(s.wrap, OrAuto::Fixed(Wrap::Repeat));
    assert_eq!(s.convention, OrAuto::Auto);
    assert_eq!(s.post, PostSettings::default());
    assert_eq!(s.output.bits, BitDepth::Eight);
    assert_eq!(s.output.compression, Compression::Fast);
    assert_eq!(s.output.suffix, "_ao");
    assert_eq!(s.output.max_pixels, 1 << 30);
    s.validate().unwrap();
}

#[test]
fn empty_preset_is_the_default() {
    assert_eq!(Settings::from_toml("").unwrap(), Settings::default());
}

#[test]
fn toml_round_trips() {
    let s = Settings {
        step: 2.5,
        strength: 0.1,
        wrap: OrAuto::Fixed(Wrap::Clamp),
        convention: OrAuto::Fixed(Convention::DirectX),
        post: PostSettings {
            black: 0.1,
            white: 0.9,
            gamma: 2.2,
            invert: true,
            fill: 0.5,
        },
        output: OutputSettings {
            bits: BitDepth::Sixteen,
            compression: Compression::Best,
            suffix: "_occlusion".into(),
            max_pixels: 12345,
            dds_format: OrAuto::Fixed(DdsFormat::R8),
            pack_channel: Channel::G,
        },
        ..Settings::default()
    };
    let text = s.to_toml();
    assert!(text.contains("strength = 0.1\n"), "{text}");
    assert!(text.contains("bits = 16\n"), "{text}");
    assert!(text.contains("wrap = \"clamp\"\n"), "{text}");
    assert_eq!(Settings::from_toml(&text).unwrap(), s);
    assert_eq!(
        Settings::from_toml(&Settings::default().to_toml()).unwrap(),
        Settings::default()
    );
}

#[test]
fn every_convention_round_trips() {
    for c in [
        OrAuto::Auto,
        OrAuto::Fixed(Convention::OpenGl),
        OrAuto::Fixed(Convention::DirectX),
    ] {
        let s = Settings {
            convention: c,
            ..Settings::default()
        };
        let text = s.to_toml();
        assert!(text.contains(&format!("convention = \"{c}\"\n")), "{text}");
        assert_eq!(Settings::from_toml(&text).unwrap(), s);
    }
    assert_eq!(
        Settings::from_toml("convention = \"gl\"")
            .unwrap()
            .convention,
        OrAuto::Fixed(Convention::OpenGl)
    );
}

#[test]
fn every_wrap_round_trips() {
    for w in WRAPS {
        let s = Settings {
            wrap: w,
            ..Settings::default()
        };
        let text = s.to_toml();
        assert!(text.contains(&format!("wrap = \"{w}\"\n")), "{text}");
        assert_eq!(Settings::from_toml(&text).unwrap(), s);
        assert_eq!(w.name().to_uppercase().parse::<WrapSetting>(), Ok(w));
    }
    assert_eq!(
        Settings::from_toml("wrap = \"auto\"").unwrap().wrap,
        OrAuto::Auto
    );
    assert!("mirror".parse::<WrapSetting>().is_err());
}

#[test]
fn partial_tables_keep_defaults() {
    let s = Settings::from_toml("[output]\nbits = 16\n").unwrap();
    assert_eq!(s.output.bits, BitDepth::Sixteen);
    assert_eq!(s.output.suffix, "_ao");
    assert_eq!(s.step, 1.0);
}

#[test]
fn unknown_keys_are_rejected_with_the_line() {
    let e = Settings::from_toml("step = 2.0\nstrenght = 3.0\n").unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, PipelineError::Preset(_)));
    assert!(msg.contains("line 2"), "{msg}");
    assert!(msg.contains("strenght"), "{msg}");
    assert!(!msg.contains('\n'), "{msg}");
    let e = Settings::from_toml("[post]\nblack = 0.1\nshadows = 1\n").unwrap_err();
    assert!(e.to_string().contains("shadows"), "{e}");
}

#[test]
fn bad_values_are_rejected() {
    for text in [
        "method = \"horizonx\"",
        "wrap = \"mirror\"",
        "convention = \"up\"",
        "[output]\nbits = 12",
        "[output]\ncompression = \"max\"",
        "step = \"one\"",
    ] {
        assert!(
            matches!(Settings::from_toml(text), Err(PipelineError::Preset(_))),
            "{text}"
        );
    }
    for text in [
        "step = 0.0",
        "step = -1.0",
        "[post]\nwhite = 0.0",
        "[post]\ngamma = 0.0",
        "[output]\nmax_pixels = 0",
        "[output]\nsuffix = \"a/b\"",
    ] {
        assert!(
            matches!(
                Settings::from_toml(text),
                Err(PipelineError::InvalidSetting(_))
            ),
            "{text}"
        );
    }
}

#[test]
fn every_setting_is_checked_whatever_the_method() {
    for text in [
        "mix = 1.5",
        "strength = -1.0",
        "radius = -3.0",
        "directions = 0",
        "rays = 0",
        "min_nz = 0.0",
        "height_scale = -1.0",
        "method = \"horizon\"\nstep = -1.0",
        "method = \"raytrace\"\nmix = -0.5",
    ] {
        assert!(
            matches!(
                Settings::from_toml(text),
                Err(PipelineError::InvalidSetting(_))
            ),
            "{text}"
        );
    }
    for text in [
        "strength = 0.0",
        "height_scale = 0.0",
        "radius = inf",
        "mix = 1.0",
    ] {
        Settings::from_toml(text).unwrap_or_else(|e| panic!("{text}: {e}"));
    }
}

#[test]
fn messages_show_the_values_as_given() {
    let e = Settings::from_toml("[post]\nblack = 0.3\nwhite = 0.2").unwrap_err();
    assert_eq!(
        e.to_string(),
        "invalid white point = 0.2: must be greater than the black point"
    );
    let e = Settings::from_toml("mix = 1.1").unwrap_err();
    assert_eq!(e.to_string(), "invalid mix = 1.1: must be between 0 and 1");
    let e = Settings::from_toml("step = -0.1").unwrap_err();
    assert_eq!(
        e.to_string(),
        "invalid step = -0.1: must be greater than zero"
    );
}

#[test]
fn names_parse_case_insensitively() {
    assert_eq!("Differential".parse::<Method>(), Ok(Method::Differential));
    assert_eq!(Compression::from_name("BEST"), Ok(Compression::Best));
    assert!("x".parse::<Method>().is_err());
}

/// README's table of settings is the schema's ([`markdown_table`]): it cannot drift from the
/// flags, defaults and ranges. `AOMAP_UPDATE_README=1 cargo test -p aomap-pipeline readme`
/// rewrites it.
#[test]
fn readme_lists_the_settings_of_the_schema() {
    const BEGIN: &str = "<!-- settings table: begin (written from the settings schema) -->\n";
    const END: &str = "<!-- settings table: end -->";
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md");
    let readme = std::fs::read_to_string(path).unwrap();
    let start = readme
        .find(BEGIN)
        .expect("README has the settings table's start marker")
        + BEGIN.len();
    let end = readme
        .find(END)
        .expect("README has the settings table's end marker");
    let table = markdown_table();
    if std::env::var_os("AOMAP_UPDATE_README").is_some() {
        let updated = format!("{}{table}{}", &readme[..start], &readme[end..]);
        std::fs::write(path, updated).unwrap();
        return;
    }
    assert!(
        readme[start..end] == table,
        "README's settings table differs from the schema; run \
         `AOMAP_UPDATE_README=1 cargo test -p aomap-pipeline readme`. Expected:\n{table}"
    );
}

#[test]
fn every_setting_has_help_a_unique_flag_and_a_valid_default() {
    let mut flags = std::collections::HashSet::new();
    let defaults = Settings::default();
    for spec in Settings::specs() {
        assert!(!spec.meta.help.is_empty(), "{}", spec.key);
        assert!(flags.insert(spec.flag()), "{}", spec.key);
        assert_eq!(spec.get(&defaults), spec.default_value(), "{}", spec.key);
        spec.check(&spec.default_value()).unwrap();
        // Every value round-trips through the schema's setter.
        let mut s = Settings::default();
        spec.set(&mut s, &spec.default_value()).unwrap();
        assert_eq!(s, defaults, "{}", spec.key);
    }
    defaults.validate().unwrap();
}

#[test]
fn the_core_defaults_are_the_tool_defaults() {
    // A library user calling the core with its defaults gets the AO the tool makes by default.
    let s = Settings::default();
    let differential = aomap::differential::DifferentialParams::default();
    assert_eq!(
        (differential.step, differential.strength),
        (s.step as f32, s.strength as f32)
    );
    let height = aomap::height::HeightParams::default();
    assert_eq!(
        (height.min_nz, height.height_scale),
        (s.min_nz as f32, s.height_scale as f32)
    );
    let horizon = aomap::horizon::HorizonParams::default();
    assert_eq!(
        (horizon.directions, horizon.radius),
        (s.directions, s.radius as f32)
    );
    let raytrace = aomap::raytrace::RaytraceParams::default();
    assert_eq!((raytrace.rays, raytrace.radius), (s.rays, s.radius as f32));
    let combined = aomap::combined::CombinedParams::default();
    assert_eq!(combined.mix, s.mix as f32);
    assert_eq!(combined.horizon, horizon);
}

#[test]
fn an_unlimited_radius_is_valid_for_every_method() {
    for method in Method::ALL {
        let s = Settings {
            method: *method,
            radius: f64::INFINITY,
            ..Settings::default()
        };
        s.validate().unwrap_or_else(|e| panic!("{method}: {e}"));
    }
}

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
    assert_eq!(s.method, Method::Differential);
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

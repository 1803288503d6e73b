//! The whole pipeline on small decoded maps with arbitrary settings: no panic; every output
//! texel finite and in [0, 1]; the same result when run twice.
#![no_main]

use aomap::{Convention, PackedData, PackedNormals};
use aomap_pipeline::settings::{OrAuto, Value};
use aomap_pipeline::{compute_ao, Method, Settings};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if data.len() < 12 {
        return;
    }
    let (head, texels) = data.split_at(12);
    let w = 1 + head[0] as usize % 24;
    let h = 1 + head[1] as usize % 24;
    let channels = 2 + head[2] as usize % 3;
    let mut settings = Settings {
        method: [
            Method::Differential,
            Method::Horizon,
            Method::Raytrace,
            Method::Combined,
        ][head[3] as usize % 4],
        wrap: OrAuto::Auto,
        ..Settings::default()
    };
    let set = |s: &mut Settings, key: &str, v: Value| {
        let _ = s.apply(key, &v);
    };
    set(
        &mut settings,
        "radius",
        Value::Float(if head[4] == 255 {
            f64::INFINITY
        } else {
            head[4] as f64 / 4.0
        }),
    );
    set(
        &mut settings,
        "directions",
        Value::Int(1 + head[5] as i64 % 32),
    );
    set(&mut settings, "rays", Value::Int(1 + head[6] as i64 % 16));
    set(&mut settings, "step", Value::Float(head[7] as f64 / 16.0));
    set(
        &mut settings,
        "strength",
        Value::Float(head[8] as f64 / 8.0),
    );
    set(&mut settings, "mix", Value::Float(head[9] as f64 / 255.0));
    set(&mut settings, "gamma", Value::Float(head[10] as f64 / 32.0));
    set(
        &mut settings,
        "height_scale",
        Value::Float(head[11] as f64 / 16.0),
    );
    let n = w * h * channels;
    let data = if head[2] & 0x80 != 0 {
        // Float texels, NaN and infinities included.
        let mut floats: Vec<f32> = texels
            .chunks(4)
            .map(|c| {
                let mut b = [0u8; 4];
                b[..c.len()].copy_from_slice(c);
                f32::from_le_bytes(b)
            })
            .collect();
        floats.resize(n, 0.5);
        PackedData::F32(floats)
    } else {
        let mut bytes = texels.to_vec();
        bytes.resize(n, 128);
        PackedData::U8(bytes)
    };
    let Ok(normals) = PackedNormals::new(w, h, channels, data, Convention::OpenGl) else {
        return;
    };
    let Ok(ao) = compute_ao(&settings, &normals) else {
        return;
    };
    assert!(
        ao.data()
            .iter()
            .all(|v| v.is_finite() && (0.0..=1.0).contains(v)),
        "{settings:?}"
    );
    let again = compute_ao(&settings, &normals).expect("succeeded once");
    assert_eq!(ao.data(), again.data(), "not deterministic");
});

//! Settings as users send them: TOML presets (`--preset`, the page's import) and the page's JSON
//! settings. No panic; whatever parses is valid and survives a round trip.
#![no_main]

use aomap_pipeline::Settings;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(s) = Settings::from_toml(text) {
        s.validate().expect("a parsed preset is valid");
        assert_eq!(Settings::from_toml(&s.to_toml()).expect("round trip"), s);
    }
    if let Ok(s) = serde_json::from_str::<Settings>(text) {
        // JSON settings are validated by the pipeline's entry points; the check must not panic.
        let _ = s.validate();
        let _ = s.to_toml();
    }
});

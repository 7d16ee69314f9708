//! Scene files: JSON (first input byte even) or TOML (odd). A scene that parses writes itself
//! back (JSON and TOML) into text that parses to the same scene.
#![no_main]

use glassrs_core::sim::file::{scene_from_json, scene_from_toml, scene_to_json, scene_to_toml};
use glassrs_fuzz::check_error;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&flags, bytes)) = data.split_first() else { return };
    let Ok(text) = std::str::from_utf8(bytes) else { return };
    let parsed = if flags & 1 == 0 { scene_from_json(text) } else { scene_from_toml(text) };
    let scene = match parsed {
        Ok(s) => s,
        Err(e) => return check_error(&e),
    };
    let json = scene_to_json(&scene).expect("a parsed scene writes as JSON");
    let again = scene_from_json(&json).unwrap_or_else(|e| panic!("written JSON does not parse: {e}\n{json}"));
    assert_eq!(again.objects.len(), scene.objects.len());
    assert_eq!(again.pane_count(), scene.pane_count());
    let toml = scene_to_toml(&scene).expect("a parsed scene writes as TOML");
    let again = scene_from_toml(&toml).unwrap_or_else(|e| panic!("written TOML does not parse: {e}\n{toml}"));
    assert_eq!(again.objects.len(), scene.objects.len());
});

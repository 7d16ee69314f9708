//! Scene files: TOML or JSON holding a [`SceneSpec`]. Errors are [`Error::Format`] for syntax
//! and [`Error::Input`] for values, both naming the field and the line.
//!
//! ```toml
//! name = "my_office"
//! sensor = { position = [0.0, 0.0, 0.9], yaw_deg = 0.0 }
//! [[object]]
//! kind = "wall"
//! from = [3.0, -2.0]
//! to = [3.0, 0.5]
//! height = 2.6
//! [[object]]
//! kind = "pane"
//! from = [3.0, 0.5]
//! to = [3.0, 2.0]
//! height = 2.5
//! glazing = 2
//! ```

use std::path::Path;

use super::scene::{Scene, SceneSpec};
use crate::error::{Error, Result};

/// Parse a TOML scene.
pub fn scene_from_toml(text: &str) -> Result<Scene> {
    let spec: SceneSpec = toml::from_str(text).map_err(|e| {
        let line = e.span().map(|s| 1 + text[..s.start.min(text.len())].matches('\n').count());
        let msg = e.message().trim().to_string();
        let value_error = msg.starts_with("expected a")
            || msg.starts_with("unknown variant")
            || msg.contains("missing field")
            || msg.starts_with("unknown field");
        let full = match line {
            Some(l) => format!("scene file, line {l}: {msg}"),
            None => format!("scene file: {msg}"),
        };
        if value_error && !msg.starts_with("invalid") {
            Error::Input(full)
        } else {
            Error::Format(full)
        }
    })?;
    Scene::from_spec(&spec).map_err(|e| match e {
        Error::Input(m) => Error::Input(with_line(text, &m)),
        other => other,
    })
}

/// Prefix a value error `object[i]: field…` with the line of that field in the TOML text (the
/// i-th `[[object]]` table; the key's own line when it is written there).
fn with_line(text: &str, msg: &str) -> String {
    let line = (|| {
        let rest = msg.strip_prefix("object[")?;
        let (idx, rest) = rest.split_once("]: ")?;
        let idx: usize = idx.parse().ok()?;
        let key: String = rest.chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
        let lines: Vec<&str> = text.lines().collect();
        let headers: Vec<usize> = lines
            .iter()
            .enumerate()
            .filter(|(_, l)| l.trim_start().starts_with("[[object]]"))
            .map(|(i, _)| i)
            .collect();
        let start = *headers.get(idx)?;
        let end = lines
            .iter()
            .enumerate()
            .skip(start + 1)
            .find(|(_, l)| l.trim_start().starts_with('['))
            .map_or(lines.len(), |(i, _)| i);
        let found = (start + 1..end).find(|&i| {
            let l = lines[i].trim_start();
            l.strip_prefix(key.as_str()).is_some_and(|r| r.trim_start().starts_with('='))
        });
        Some(found.unwrap_or(start) + 1)
    })();
    match line {
        Some(l) => format!("scene file, line {l}: {msg}"),
        None => format!("scene file: {msg}"),
    }
}

/// Parse a JSON scene (the same fields; objects under `"object"`).
pub fn scene_from_json(text: &str) -> Result<Scene> {
    let spec: SceneSpec = serde_json::from_str(text).map_err(|e| {
        let msg = format!("scene file, line {} column {}: {e}", e.line(), e.column());
        if e.is_data() {
            Error::Input(msg)
        } else {
            Error::Format(msg)
        }
    })?;
    Scene::from_spec(&spec)
}

/// Read a scene file: `.json` as JSON, anything else as TOML.
pub fn load_scene(path: &Path) -> Result<Scene> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::io(format!("reading scene {}", path.display()), e))?;
    let mut s = if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json")) {
        scene_from_json(&text)?
    } else {
        scene_from_toml(&text)?
    };
    if s.name.is_empty() {
        s.name = path.file_stem().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    }
    Ok(s)
}

/// The scene as TOML text (readable back with [`scene_from_toml`]).
pub fn scene_to_toml(scene: &Scene) -> Result<String> {
    toml::to_string(&scene.to_spec()).map_err(|e| Error::format(format!("scene to TOML: {e}")))
}

/// The scene as JSON text.
pub fn scene_to_json(scene: &Scene) -> Result<String> {
    serde_json::to_string_pretty(&scene.to_spec()).map_err(|e| Error::format(format!("scene to JSON: {e}")))
}

//! Scene files: TOML or JSON holding a [`SceneSpec`]. Errors are [`Error::Format`] for syntax
//! and [`Error::Input`] for values, both naming the field and the line (and for JSON the
//! column).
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

/// Parse a JSON scene (the same fields; objects under `"object"`). Errors name the line and
/// column, and the field as a path (`object[1].size[2]`).
pub fn scene_from_json(text: &str) -> Result<Scene> {
    // serde reads a struct from a JSON array too (`[]` would be a scene with nothing in it)
    if !text.trim_start().starts_with('{') {
        return Err(Error::Input(
            "scene file: expected a JSON object ({\"name\": ..., \"object\": [...]}) at the top".into(),
        ));
    }
    let spec: SceneSpec = serde_json::from_str(text).map_err(|e| {
        let full = e.to_string();
        // serde_json appends " at line L column C": the position goes in front instead
        let msg = full.rsplit_once(" at line ").map_or(full.as_str(), |(m, _)| m);
        let place = format!("scene file, line {} column {}", e.line(), e.column());
        // a wrong type or number names no field: the innermost value at the position does (for
        // an object, read whole for its `kind` tag, the position is the object's end)
        let at = offset_of(text, e.line(), e.column());
        let path = json_values(text)
            .into_iter()
            .rev()
            .find(|v| v.start <= at && at <= v.end && !v.path.is_empty())
            .map(|v| v.path)
            .filter(|_| !(msg.contains("field") || msg.contains("variant")));
        let full = match path {
            Some(p) => format!("{place}: {p}: {msg}"),
            None => format!("{place}: {msg}"),
        };
        if e.is_data() {
            Error::Input(full)
        } else {
            Error::Format(full)
        }
    })?;
    Scene::from_spec(&spec).map_err(|e| match e {
        Error::Input(m) => Error::Input(with_json_position(text, &m)),
        other => other,
    })
}

/// Prefix a value error `object[i]: field[k]: …` (or `sensor.position[k]: …`) with the line and
/// column of that value in the JSON text (of the deepest part of the path found).
fn with_json_position(text: &str, msg: &str) -> String {
    let mut path = String::new();
    let is_path = |s: &str| {
        s.starts_with(|c: char| c.is_ascii_alphabetic())
            && s.chars().all(|c| c.is_ascii_alphanumeric() || "_.[]".contains(c))
    };
    for seg in msg.split(": ").take_while(|s| is_path(s)) {
        if !path.is_empty() {
            path.push('.');
        }
        path.push_str(seg);
    }
    let values = json_values(text);
    let mut want = path.as_str();
    let found = loop {
        if want.is_empty() {
            break None;
        }
        if let Some(v) = values.iter().find(|v| v.path == want) {
            break Some(v.start);
        }
        // the field may be absent (a default): fall back to its parent
        want = &want[..want.rfind(['.', '[']).unwrap_or(0)];
    };
    match found {
        Some(at) => {
            let (line, col) = line_column(text, at);
            format!("scene file, line {line} column {col}: {msg}")
        }
        None => format!("scene file: {msg}"),
    }
}

/// One value of a JSON document: its path (`object[2].size[1]`; empty for the root) and its
/// byte span.
struct JsonValue {
    path: String,
    start: usize,
    end: usize,
}

/// Every value of a JSON document, in document order (a parent before its children). Stops
/// quietly at a syntax error: serde_json reports those.
fn json_values(text: &str) -> Vec<JsonValue> {
    let mut out = Vec::new();
    walk(text, 0, &mut String::new(), &mut out);
    out
}

fn skip_ws(b: &[u8], mut i: usize) -> usize {
    while b.get(i).is_some_and(|c| c.is_ascii_whitespace()) {
        i += 1;
    }
    i
}

/// The string starting at `i` (its raw text between the quotes) and the index after it.
fn json_string(text: &str, i: usize) -> Option<(&str, usize)> {
    let b = text.as_bytes();
    if b.get(i) != Some(&b'"') {
        return None;
    }
    let mut j = i + 1;
    loop {
        match *b.get(j)? {
            b'\\' => j += 2,
            b'"' => return Some((&text[i + 1..j], j + 1)),
            _ => j += 1,
        }
    }
}

/// Record the value at `i` (after white space) and everything in it; the index after it.
fn walk(text: &str, i: usize, path: &mut String, out: &mut Vec<JsonValue>) -> Option<usize> {
    let b = text.as_bytes();
    let start = skip_ws(b, i);
    let slot = out.len();
    out.push(JsonValue { path: path.clone(), start, end: start });
    let parent = path.len();
    let end = match *b.get(start)? {
        open @ (b'{' | b'[') => {
            let close = if open == b'{' { b'}' } else { b']' };
            let mut i = skip_ws(b, start + 1);
            let mut index = 0;
            if b.get(i) == Some(&close) {
                i + 1
            } else {
                loop {
                    if open == b'{' {
                        let (key, j) = json_string(text, i)?;
                        i = skip_ws(b, j);
                        if b.get(i) != Some(&b':') {
                            return None;
                        }
                        i += 1;
                        if !path.is_empty() {
                            path.push('.');
                        }
                        path.push_str(key);
                    } else {
                        path.push_str(&format!("[{index}]"));
                    }
                    i = skip_ws(b, walk(text, i, path, out)?);
                    path.truncate(parent);
                    index += 1;
                    match *b.get(i)? {
                        b',' => i = skip_ws(b, i + 1),
                        c if c == close => break i + 1,
                        _ => return None,
                    }
                }
            }
        }
        b'"' => json_string(text, start)?.1,
        _ => {
            let mut j = start;
            while b.get(j).is_some_and(|c| !b",]} \t\r\n".contains(c)) {
                j += 1;
            }
            j
        }
    };
    out[slot].end = end;
    Some(end)
}

/// Byte offset of (1-based) `line` and `column` (serde_json's position).
fn offset_of(text: &str, line: usize, column: usize) -> usize {
    let start: usize = text.split_inclusive('\n').take(line.saturating_sub(1)).map(str::len).sum();
    (start + column.saturating_sub(1)).min(text.len())
}

/// 1-based line and column (in characters) of a byte offset.
fn line_column(text: &str, at: usize) -> (usize, usize) {
    let before = &text[..at.min(text.len())];
    let line_start = before.rfind('\n').map_or(0, |k| k + 1);
    (1 + before.matches('\n').count(), 1 + before[line_start..].chars().count())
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

//! Partial JSON configuration laid over a full one: the one way egm's CLIs and bindings
//! accept `--config '{"matcher": {"score": {"kernel": 2}}}'`-style overrides.

use crate::error::{EgmError, Result};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// `base` with the fields of the JSON object `json` replaced; nested objects merge key by
/// key. Unknown keys and wrong types are errors naming the JSON (and the unknown key).
pub fn overlay_json<T: Serialize + DeserializeOwned>(base: &T, json: &str) -> Result<T> {
    fn merge(a: &mut serde_json::Value, b: serde_json::Value) {
        match (a, b) {
            (serde_json::Value::Object(a), serde_json::Value::Object(b)) => {
                for (k, v) in b {
                    merge(a.entry(k).or_insert(serde_json::Value::Null), v);
                }
            }
            (a, b) => *a = b,
        }
    }
    let bad = |e: serde_json::Error| EgmError::invalid("config", json, e.to_string());
    let mut v = serde_json::to_value(base).map_err(bad)?;
    let over: serde_json::Value = serde_json::from_str(json).map_err(bad)?;
    if !over.is_object() {
        return Err(EgmError::invalid("config", json, "must be a JSON object"));
    }
    merge(&mut v, over.clone());
    // The field that fails is named, with the value given for it (not the whole JSON).
    let out: T = serde_path_to_error::deserialize(v).map_err(|e| {
        let path = e.path().to_string();
        let given = path
            .split('.')
            .try_fold(&over, |v, key| v.get(key))
            .map_or_else(|| json.to_string(), |v| v.to_string());
        EgmError::invalid(
            format!("config field `{path}`"),
            given,
            e.into_inner().to_string(),
        )
    })?;
    // A struct without `deny_unknown_fields` drops unknown keys silently; a key of the
    // overlay that is not in the result read back is such a key (a typo, most often).
    let back = serde_json::to_value(&out).map_err(bad)?;
    if let Some(path) = first_unknown(&over, &back, "") {
        return Err(EgmError::invalid(
            "config",
            json,
            format!("unknown field `{path}`"),
        ));
    }
    Ok(out)
}

/// A (partial) JSON configuration read over the struct's serde defaults (every config
/// struct is `#[serde(default)]`); a syntax or type error names `what` ("slam config",
/// "graph config") with the line and column. Validation is the caller's.
pub fn parse_json<T: DeserializeOwned>(what: &str, text: &str) -> Result<T> {
    serde_json::from_str(text).map_err(|e| {
        EgmError::invalid(
            what,
            format!("line {} column {}", e.line(), e.column()),
            e.to_string(),
        )
    })
}

/// The JSON text of the preset `name` in a table of (name, JSON) pairs; an unknown name is
/// an error on field "preset" that lists the table's names after `listing` ("known
/// presets").
pub fn preset_text<'a>(presets: &[(&str, &'a str)], name: &str, listing: &str) -> Result<&'a str> {
    presets
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
        .ok_or_else(|| {
            let names: Vec<&str> = presets.iter().map(|(n, _)| *n).collect();
            EgmError::invalid("preset", name, format!("{listing}: {}", names.join(", ")))
        })
}

/// The dotted path of the first key of `over` that `known` lacks (objects only).
fn first_unknown(over: &serde_json::Value, known: &serde_json::Value, at: &str) -> Option<String> {
    let (serde_json::Value::Object(o), serde_json::Value::Object(k)) = (over, known) else {
        return None;
    };
    o.iter().find_map(|(key, v)| {
        let path = if at.is_empty() {
            key.clone()
        } else {
            format!("{at}.{key}")
        };
        match k.get(key) {
            None => Some(path),
            Some(kv) => first_unknown(v, kv, &path),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::slam::SlamConfig;

    #[test]
    fn nested_fields_merge_and_bad_json_is_an_error() {
        let base = SlamConfig::default();
        let c: SlamConfig = overlay_json(&base, r#"{"particles": 7, "jitter": {"fraction": 0.3}}"#)
            .expect("overlay");
        assert_eq!(c.particles, 7);
        assert_eq!(c.jitter.fraction, 0.3);
        assert_eq!(c.jitter.sigma_xy, base.jitter.sigma_xy);
        assert!(overlay_json(&base, "[1, 2]").is_err());
        assert!(overlay_json(&base, r#"{"particles": "many"}"#).is_err());
    }

    #[test]
    fn a_value_of_the_wrong_kind_names_its_field_and_value() {
        let base = SlamConfig::default();
        let e = overlay_json(&base, r#"{"particles": -5}"#)
            .expect_err("negative count")
            .to_string();
        assert!(e.contains("`particles`") && e.contains("-5"), "{e}");
        assert!(
            !e.contains("resolution"),
            "the whole config in the message: {e}"
        );
        let e = overlay_json(&base, r#"{"jitter": {"fraction": "a lot"}}"#)
            .expect_err("a string for a number")
            .to_string();
        assert!(
            e.contains("`jitter.fraction`") && e.contains("a lot"),
            "{e}"
        );
    }

    #[test]
    fn unknown_keys_are_errors_naming_the_key() {
        let base = SlamConfig::default();
        for (json, key) in [
            (r#"{"partcles": 5}"#, "`partcles`"),
            (r#"{"jitter": {"fracton": 0.2}}"#, "`jitter.fracton`"),
            (
                r#"{"matcher": {"score": {"kernal": 2}}}"#,
                "`matcher.score.kernal`",
            ),
        ] {
            let e = overlay_json(&base, json).expect_err(json).to_string();
            assert!(e.contains(key), "{json}: {e}");
        }
        // Switching a tagged variant brings its own fields; null for an Option is known.
        let c: SlamConfig = overlay_json(
            &base,
            r#"{"resampling": {"policy": {"kind": "always"}}, "obs_gain_particles": null}"#,
        )
        .expect("known keys");
        assert_eq!(c.obs_gain_particles, None);
    }
}

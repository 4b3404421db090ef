//! Partial JSON configuration laid over a full one: the one way egm's CLIs and bindings
//! accept `--config '{"matcher": {"score": {"kernel": 2}}}'`-style overrides.

use crate::error::{EgmError, Result};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// `base` with the fields of the JSON object `json` replaced; nested objects merge key by
/// key. Unknown keys and wrong types are errors naming the JSON.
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
    merge(&mut v, over);
    serde_json::from_value(v).map_err(bad)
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
}

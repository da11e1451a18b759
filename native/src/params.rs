//! Loading a model from JSON (`--params FILE`): the file `aaubot model --json` writes, or a bare
//! parameter object. Errors name the file and the field.

use aaubot_core::model::{RobotModel, RobotParams};

/// Parses parameters from JSON text: either a bare [`RobotParams`] object or the output of
/// `aaubot model --json`, whose `params` key holds them.
pub fn params_from_json(text: &str) -> Result<RobotParams, String> {
    let value: serde_json::Value =
        serde_json::from_str(text).map_err(|e| format!("not valid JSON: {e}"))?;
    let inner = match value.get("params") {
        Some(p) if value.get("total_mass_kg").is_some() => p.clone(),
        _ => value,
    };
    serde_path_to_error::deserialize(inner).map_err(|e| {
        let path = e.path().to_string();
        if path == "." {
            format!("{}", e.inner())
        } else {
            format!("field `{path}`: {}", e.inner())
        }
    })
}

/// Builds a model from JSON text, validating every value.
pub fn model_from_json(text: &str) -> Result<RobotModel, String> {
    let params = params_from_json(text)?;
    RobotModel::new(params).map_err(|e| format!("invalid model: {e}"))
}

/// The model for a command: the built-in thesis model, or the one in `path`.
pub fn load_model(path: Option<&str>) -> Result<RobotModel, String> {
    match path {
        None => Ok(RobotModel::thesis()),
        Some(p) => {
            let text = crate::files::read_config(p)?;
            model_from_json(&text).map_err(|e| format!("{p}: {e}"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_the_thesis_parameters() {
        let p = RobotParams::thesis();
        let text = serde_json::to_string(&p).unwrap();
        assert_eq!(params_from_json(&text).unwrap(), p);
    }

    #[test]
    fn errors_name_the_field() {
        let mut v = serde_json::to_value(RobotParams::thesis()).unwrap();
        v["links"][3]["mass_kg"] = serde_json::json!("heavy");
        let e = params_from_json(&v.to_string()).unwrap_err();
        assert!(e.contains("links[3].mass_kg"), "{e}");

        let mut v = serde_json::to_value(RobotParams::thesis()).unwrap();
        v["links"][3]["mass_kg"] = serde_json::json!(-2.0);
        let e = model_from_json(&v.to_string()).unwrap_err();
        assert!(e.contains("links[3].mass_kg") && e.contains("> 0"), "{e}");

        let mut v = serde_json::to_value(RobotParams::thesis()).unwrap();
        v.as_object_mut().unwrap().remove("gear");
        assert!(
            params_from_json(&v.to_string())
                .unwrap_err()
                .contains("gear")
        );

        let mut v = serde_json::to_value(RobotParams::thesis()).unwrap();
        v["gear"]["stifness"] = serde_json::json!(1.0);
        assert!(
            params_from_json(&v.to_string())
                .unwrap_err()
                .contains("stifness")
        );

        assert!(
            params_from_json("{not json")
                .unwrap_err()
                .contains("not valid JSON")
        );
    }
}

//! Enums named as serde names them (`snake_case`): one list of variants serves the API, the
//! store's TEXT columns, messages and the command line, so no hand-written table of names can
//! drift from it.

use serde::Serialize;
use serde::de::DeserializeOwned;

/// The name of a unit variant.
pub fn name_of<T: Serialize>(value: &T) -> String {
    match serde_json::to_value(value) {
        Ok(serde_json::Value::String(name)) => name,
        other => unreachable!("not a unit variant: {other:?}"),
    }
}

/// The variant of this name.
pub fn by_name<T: DeserializeOwned>(name: &str) -> Result<T, serde_json::Error> {
    serde_json::from_value(serde_json::Value::String(name.to_owned()))
}

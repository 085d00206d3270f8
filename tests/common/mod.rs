//! What the fidelity tests share: reading the Gymnasium fixtures.

use std::path::PathBuf;

use serde::{Deserialize, Deserializer};

/// A float the generators wrote as a decimal string, parsed exactly (serde_json's default number
/// parsing can land one ulp off).
#[derive(Debug, Clone, Copy)]
pub struct Exact(pub f64);

impl<'de> Deserialize<'de> for Exact {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let text = String::deserialize(deserializer)?;
        text.parse().map(Exact).map_err(serde::de::Error::custom)
    }
}

/// The text of `tests/fixtures/gymnasium/<name>`; a missing file names the script that makes it.
pub fn read_fixture(name: &str, generator: &str) -> String {
    let path: PathBuf = [
        env!("CARGO_MANIFEST_DIR"),
        "tests",
        "fixtures",
        "gymnasium",
        name,
    ]
    .iter()
    .collect();
    std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{}: {e}; run tests/fixtures/{generator}", path.display()))
}

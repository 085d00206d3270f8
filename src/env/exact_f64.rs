//! Serde form for the `f64` values of a snapshot: shortest round-trip decimal strings.
//!
//! serde_json, without its `float_roundtrip` feature, parses about one 17-digit number in ten to a
//! neighbouring float, so a snapshot written to disk as plain numbers would resume one ulp off and,
//! in a chaotic env such as Acrobot, drift from the run it continues. Rust's own `f64` formatting
//! and parsing are exact, and strings also carry NaN and infinities that JSON numbers cannot.

use serde::de::{Deserializer, Error as _};
use serde::ser::Serializer;
use serde::{Deserialize, Serialize};

/// `#[serde(with = "exact_f64")]` for an `[f64; N]` or a `Vec<f64>`.
pub(super) fn serialize<S: Serializer>(values: &[f64], serializer: S) -> Result<S::Ok, S::Error> {
    // `Display` prints the shortest string that parses back to the same bits.
    let text: Vec<String> = values.iter().map(f64::to_string).collect();
    text.serialize(serializer)
}

pub(super) fn deserialize<'de, D, T>(deserializer: D) -> Result<T, D::Error>
where
    D: Deserializer<'de>,
    T: TryFrom<Vec<f64>>,
{
    let text = Vec::<String>::deserialize(deserializer)?;
    let values = text
        .iter()
        .map(|t| {
            t.parse::<f64>()
                .map_err(|_| D::Error::custom(format!("`{t}` is not a float")))
        })
        .collect::<Result<Vec<f64>, _>>()?;
    let len = values.len();
    T::try_from(values).map_err(|_| D::Error::custom(format!("wrong number of floats: {len}")))
}

#[cfg(test)]
mod tests {
    use serde::{Deserialize, Serialize};

    #[derive(Debug, Serialize, Deserialize)]
    struct Holder {
        #[serde(with = "super")]
        pair: [f64; 2],
        #[serde(with = "super")]
        list: Vec<f64>,
    }

    #[test]
    fn floats_survive_json_text_bit_for_bit() {
        let awkward = [0.1 + 0.2, -1.0 / 3.0e300, f64::MIN_POSITIVE / 3.0, f64::NAN];
        let holder = Holder {
            pair: [std::f64::consts::PI, f64::NEG_INFINITY],
            list: awkward.to_vec(),
        };
        let text = serde_json::to_string(&holder).expect("serializes");
        let back: Holder = serde_json::from_str(&text).expect("parses");
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back.pair), bits(&holder.pair));
        assert_eq!(bits(&back.list), bits(&holder.list));
    }

    #[test]
    fn wrong_length_and_non_numbers_are_errors() {
        let short = r#"{"pair": ["1"], "list": []}"#;
        let error = serde_json::from_str::<Holder>(short).unwrap_err();
        assert!(
            error.to_string().contains("wrong number of floats: 1"),
            "{error}"
        );
        let word = r#"{"pair": ["1", "one"], "list": []}"#;
        let error = serde_json::from_str::<Holder>(word).unwrap_err();
        assert!(
            error.is_data() && error.to_string().contains("one"),
            "{error}"
        );
    }
}

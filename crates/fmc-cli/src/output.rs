//! The output conventions every command follows (`docs/cli.md`): JSON objects carry
//! `"schema": "fmc/<command>/v1"` and a unit in every numeric key; CSV headers are
//! `name_unit` with joints counted from 1; numbers in CSV are [`num`]; a usage error
//! (a bad value given on the command line) exits with status 2 ([`Usage`]).

use std::fmt;

/// The exit status of a usage error: a command-line value that parses but is not
/// acceptable (out of range, the wrong count), as clap's own parse errors.
pub const USAGE_EXIT: u8 = 2;

/// A usage error: a value given on the command line that the command cannot accept. The
/// message names the flag; `main` exits with [`USAGE_EXIT`].
#[derive(Debug)]
pub struct Usage(pub String);

impl fmt::Display for Usage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Usage {}

/// Fails with a [`Usage`] error (exit status 2), formatted as `format!`.
#[macro_export]
macro_rules! usage {
    ($($arg:tt)*) => {
        return Err(anyhow::Error::new($crate::output::Usage(format!($($arg)*))))
    };
}

/// A number as every CSV column prints it: rounded to 10 significant digits, then in the
/// shortest form that reads back as that rounded value (`7.748969`, not
/// `7.748968999999999`; `1.5e-7`, `2`); exponent form below 1e-5 and from 1e10 in
/// magnitude. Bounded (at most 17 characters) and round-trippable: parsing the text and
/// printing it again gives the same text.
pub fn num(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    let r: f64 = format!("{x:.9e}").parse().unwrap_or(x);
    if (1e-5..1e10).contains(&r.abs()) {
        format!("{r}")
    } else {
        format!("{r:e}")
    }
}

/// `value` (an object) with `"schema": "fmc/<command>/v1"` added.
pub fn with_schema(command: &str, value: serde_json::Value) -> serde_json::Value {
    let mut map = serde_json::Map::new();
    map.insert(
        "schema".into(),
        serde_json::Value::from(format!("fmc/{command}/v1")),
    );
    match value {
        serde_json::Value::Object(o) => map.extend(o),
        other => {
            map.insert("value".into(), other);
        }
    }
    serde_json::Value::Object(map)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_short_and_read_back() {
        assert_eq!(num(7.748968999999999), "7.748969");
        assert_eq!(num(0.30000000000000004), "0.3");
        assert_eq!(num(2.0), "2");
        assert_eq!(num(-1.5e-7), "-1.5e-7");
        assert_eq!(num(1e300), "1e300");
        assert_eq!(num(0.0), "0");
        for x in [
            1.0 / 3.0,
            -123.456_789_012_3,
            6.02e23,
            1e-9,
            99_999.999_999_9,
        ] {
            let s = num(x);
            assert!(s.len() <= 17, "{s}");
            let back: f64 = s.parse().unwrap_or(f64::NAN);
            assert_eq!(num(back), s);
        }
    }

    #[test]
    fn schema_is_added() {
        let v = with_schema("fk", serde_json::json!({"a": 1}));
        assert_eq!(v["schema"], "fmc/fk/v1");
        assert_eq!(v["a"], 1);
    }
}

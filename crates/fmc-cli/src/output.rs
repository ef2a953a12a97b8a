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

/// A number as every CSV column prints it (`fmc_math::text::num`: 10 significant digits,
/// the shortest form that reads back).
pub use fmc_math::text::num;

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

/// Writes a report: as one line of JSON with `"schema": "fmc/<schema>/v1"` added when
/// `json` is set ([`with_schema`]), else as its text.
pub fn print_report<R: serde::Serialize + fmt::Display>(
    out: &mut dyn std::io::Write,
    json: bool,
    schema: &str,
    report: &R,
) -> anyhow::Result<()> {
    if json {
        return crate::args::write_json(out, &with_schema(schema, serde_json::to_value(report)?));
    }
    write!(out, "{report}")?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schema_is_added() {
        let v = with_schema("fk", serde_json::json!({"a": 1}));
        assert_eq!(v["schema"], "fmc/fk/v1");
        assert_eq!(v["a"], 1);
    }
}

/// An error and its causes on one line, joined by `: ` as anyhow's `{:#}` does, without
/// the causes a message already quotes: an error that displays its source *and* returns
/// it from `source()` (a wrapper such as a device error behind a cell error) would
/// otherwise print the same words two or three times.
pub fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let m = cause.to_string();
        if m.is_empty() || line.ends_with(&m) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&m);
    }
    line
}

#[cfg(test)]
mod one_line_tests {
    use super::one_line;

    #[derive(Debug)]
    struct Inner;
    impl std::fmt::Display for Inner {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("module 3 reports serial 90001")
        }
    }
    impl std::error::Error for Inner {}

    /// Displays its source and returns it.
    #[derive(Debug)]
    struct Wrapper(Inner);
    impl std::fmt::Display for Wrapper {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            write!(f, "PowerCube modules on can0: {}", self.0)
        }
    }
    impl std::error::Error for Wrapper {
        fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
            Some(&self.0)
        }
    }

    #[test]
    fn a_cause_the_message_already_quotes_is_printed_once() {
        let e = anyhow::Error::new(Wrapper(Inner)).context("building cell `bench`");
        assert_eq!(
            one_line(&e),
            "building cell `bench`: PowerCube modules on can0: module 3 reports serial 90001"
        );
        assert_eq!(format!("{e:#}").matches("serial 90001").count(), 2);
        // Distinct causes are all kept.
        let e = anyhow::anyhow!("no reply within 100 ms").context("reading module 2");
        assert_eq!(one_line(&e), "reading module 2: no reply within 100 ms");
    }
}

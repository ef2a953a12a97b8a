//! `docs/model-format.md` is the module documentation of `src/toml_format.rs` followed by
//! that of `src/urdf.rs` ("Your robot's URDF") under a title, kept identical by this test.
//! After editing a module doc, run the test with `UPDATE_DOCS=1` to rewrite the page.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    reason = "test code"
)]

use std::path::PathBuf;

const HEADER: &str = "# Robot model files: the fmc TOML format, and URDF\n\n\
<!-- This page is the module documentation of crates/fmc-model/src/toml_format.rs followed by\n     \
that of crates/fmc-model/src/urdf.rs; the test crates/fmc-model/tests/format_doc.rs keeps\n     \
them identical (UPDATE_DOCS=1 rewrites it). -->\n\n";

fn module_doc(src: &str) -> String {
    let mut out = String::new();
    for line in src.lines().take_while(|l| l.starts_with("//!")) {
        let body = line.strip_prefix("//!").unwrap_or_default();
        out.push_str(body.strip_prefix(' ').unwrap_or(body));
        out.push('\n');
    }
    out
}

#[test]
fn docs_page_matches_module_doc() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/model-format.md");
    let expected = format!(
        "{HEADER}{}\n{}",
        module_doc(include_str!("../src/toml_format.rs")),
        module_doc(include_str!("../src/urdf.rs"))
    );
    let page = std::fs::read_to_string(&path).unwrap_or_default();
    if page == expected {
        return;
    }
    if std::env::var_os("UPDATE_DOCS").is_some() {
        std::fs::write(&path, expected).unwrap();
        return;
    }
    panic!(
        "{} differs from the module docs of crates/fmc-model/src/toml_format.rs and \
         src/urdf.rs; run `UPDATE_DOCS=1 cargo test -p fmc-model --test format_doc` to rewrite it",
        path.display()
    );
}

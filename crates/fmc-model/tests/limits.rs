//! Every limit of the loaders (docs/model-format.md, Limits) is hit, and its error names
//! the file and the limit.

#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers outside #[test] functions

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use fmc_model::{MAX_JOINTS, MAX_URDF_DEPTH, MAX_URDF_ELEMENTS, ModelError, load};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("fmc-model-limits-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn write(name: &str, text: &str) -> PathBuf {
    let path = scratch(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn toml_chain(n: usize) -> String {
    let mut s = String::from("name = \"long\"\n");
    for i in 0..n {
        writeln!(s, "[[joint]]\nname = \"j{i}\"\na = 0.1\nalpha_deg = 90.0").unwrap();
    }
    for _ in 0..n {
        s += "[[link]]\nmass = 1.0\ninertia_diag = [0.01, 0.01, 0.01]\n";
    }
    s
}

fn urdf_chain(n: usize) -> String {
    let mut s = String::from("<robot name=\"long\">\n<link name=\"l0\"/>\n");
    for i in 1..=n {
        writeln!(
            s,
            "<link name=\"l{i}\"><inertial><mass value=\"1\"/><inertia ixx=\"0.01\" \
             iyy=\"0.01\" izz=\"0.01\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link>\n\
             <joint name=\"j{i}\" type=\"continuous\"><parent link=\"l{}\"/>\
             <child link=\"l{i}\"/><origin xyz=\"0 0 0.1\"/><axis xyz=\"0 1 0\"/></joint>",
            i - 1
        )
        .unwrap();
    }
    s + "</robot>\n"
}

fn message(path: &Path) -> String {
    load(path).unwrap_err().to_string()
}

#[test]
fn joint_limit_holds_for_toml_with_the_line() {
    let ok = write("chain64.toml", &toml_chain(MAX_JOINTS));
    assert_eq!(load(&ok).unwrap().dof(), 64);
    let path = write("chain65.toml", &toml_chain(MAX_JOINTS + 1));
    let m = message(&path);
    // The 65th [[joint]] table starts on line 1 + 64 * 4 + 1.
    assert_eq!(
        m,
        format!(
            "{}:258: robot field `joint`: 65 joints, more than the limit of 64 \
             (docs/model-format.md, Limits)",
            path.display()
        )
    );
    let m = message(&write("chain400.toml", &toml_chain(400)));
    assert!(m.contains("400 joints, more than the limit of 64"), "{m}");
}

#[test]
fn joint_limit_holds_for_urdf() {
    let ok = write("chain64.urdf", &urdf_chain(MAX_JOINTS));
    assert_eq!(load(&ok).unwrap().dof(), 64);
    let path = write("chain65.urdf", &urdf_chain(MAX_JOINTS + 1));
    assert_eq!(
        message(&path),
        format!(
            "{}: robot field `joints`: 65 joints, more than the limit of 64 \
             (docs/model-format.md, Limits)",
            path.display()
        )
    );
}

#[test]
fn urdf_element_limit() {
    let mut s = String::from("<robot name=\"many\">\n");
    for i in 0..=MAX_URDF_ELEMENTS {
        writeln!(s, "<link name=\"l{i}\"/>").unwrap();
    }
    s += "</robot>\n";
    let path = write("many.urdf", &s);
    let m = message(&path);
    assert_eq!(
        m,
        format!(
            "{}: robot field `links`: 1025 URDF links, more than the limit of 1024 \
             (docs/model-format.md, Limits)",
            path.display()
        )
    );
}

#[test]
fn urdf_nesting_limit_refuses_a_deep_file_without_overflowing_the_stack() {
    for depth in [MAX_URDF_DEPTH + 1, 30_000] {
        let mut s = String::from("<robot name=\"deep\"><link name=\"a\">");
        s += &"<x>".repeat(depth);
        s += &"</x>".repeat(depth);
        s += "</link></robot>";
        let path = write("deep.urdf", &s);
        let m = message(&path);
        assert_eq!(
            m,
            format!(
                "{}: URDF: line 1: XML elements nested more than 64 deep, the limit \
                 (docs/model-format.md, Limits)",
                path.display()
            )
        );
    }
    // Comments, CDATA, quoted `>` and empty elements do not count as nesting.
    let mut s = String::from("<?xml version=\"1.0\"?>\n<robot name=\"flat\">\n");
    for _ in 0..200 {
        s += "<!-- <a><b> --><![CDATA[<c>]]><link name=\"x\"/>\n";
    }
    s += "<link name=\"q&gt;\" />\n</robot>";
    let m = message(&write("flat.urdf", &s));
    assert!(!m.contains("nested"), "{m}");
}

#[test]
fn file_size_limit_names_file_and_limit() {
    let path = scratch("huge.toml");
    let mut text = toml_chain(2);
    text += &"#".repeat(16 * 1024 * 1024);
    std::fs::write(&path, text).unwrap();
    assert_eq!(
        message(&path),
        format!(
            "{}: cannot read: larger than the input limit of 16 MiB (16777216 bytes)",
            path.display()
        )
    );
    std::fs::remove_file(&path).unwrap();
}

#[cfg(unix)]
#[test]
fn an_endless_file_is_refused_at_the_limit() {
    for ext in ["toml", "urdf"] {
        let link = scratch(&format!("endless.{ext}"));
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
        let err = load(&link).unwrap_err();
        assert!(matches!(err, ModelError::Io { .. }), "{err}");
        assert!(err.to_string().contains("16 MiB"), "{err}");
    }
}

#[test]
fn duplicate_names_in_toml_are_refused_with_both_lines() {
    let text = "name = \"dup\"\n\
                [[joint]]\nname = \"elbow\"\n\
                [[joint]]\nname = \"elbow\"\n\
                [[link]]\nmass = 1.0\ninertia_diag = [0.01, 0.01, 0.01]\n\
                [[link]]\nmass = 1.0\ninertia_diag = [0.01, 0.01, 0.01]\n";
    let path = write("dup-joint.toml", text);
    assert_eq!(
        message(&path),
        format!(
            "{}:5: joint 2 \"elbow\" field `name`: name \"elbow\" is used twice (first on \
             line 3); names must be unique",
            path.display()
        )
    );
    let text = "name = \"dup\"\n\
                [[joint]]\n[[joint]]\n\
                [[link]]\nname = \"link2\"\nmass = 1.0\ninertia_diag = [0.01, 0.01, 0.01]\n\
                [[link]]\nmass = 1.0\ninertia_diag = [0.01, 0.01, 0.01]\n";
    let path = write("dup-link.toml", text);
    // The first link is named like the second's default name.
    assert_eq!(
        message(&path),
        format!(
            "{}:8: link 2 \"link2\" field `name`: name \"link2\" is used twice (first on line \
             5); names must be unique",
            path.display()
        )
    );
}

#[test]
fn deeply_nested_toml_is_an_error_not_a_crash() {
    for depth in [100, 30_000] {
        let text = format!("name = {}1{}\n", "[".repeat(depth), "]".repeat(depth));
        let m = message(&write("nested.toml", &text));
        assert!(m.contains("nested.toml:1"), "{m}");
        let text = format!("name = {}1{}\n", "{a = ".repeat(depth), "}".repeat(depth));
        let m = message(&write("nested.toml", &text));
        assert!(m.contains("nested.toml:1"), "{m}");
    }
}

//! Bad robot descriptions are rejected with one-line errors that name the file, the line,
//! the item and the field; nothing panics.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    reason = "test code"
)]

use std::path::Path;

use fmc_model::{Item, ModelError, Problem, RobotModel, load};

/// A valid description; each test replaces one marker line (`#J1`, `#J3`, `#L2`, `#TOP`)
/// with a bad line, or the marker stays a comment.
const BASE: &str = r#"name = "bad"
#TOP
[[joint]]
alpha_deg = 0.0
limits_deg = [-90.0, 90.0]
#J1

[[joint]]
name = "elbow"
a = 0.3

[[joint]]
d = 0.1
#J3

[[link]]
mass = 1.0
inertia_diag = [0.01, 0.01, 0.01]

[[link]]
#L2
inertia_diag = [0.01, 0.01, 0.01]

[[link]]
mass = 1.0
inertia_diag = [0.01, 0.01, 0.01]
"#;

const FILE: &str = "fixtures/robots/bad.toml";

/// `BASE` with `marker` replaced by `line` (and link 2 given a mass unless the marker is
/// `#L2`), and the 1-based line number of the replacement.
fn text_with(marker: &str, line: &str) -> (String, usize) {
    let mut text = BASE.replace(marker, line);
    if marker != "#L2" {
        text = text.replace("#L2", "mass = 2.0");
    }
    let n = BASE
        .lines()
        .position(|l| l == marker)
        .map(|i| i + 1)
        .unwrap();
    (text, n)
}

fn error(marker: &str, line: &str) -> (ModelError, usize) {
    let (text, n) = text_with(marker, line);
    let e = RobotModel::from_toml_str(&text, Some(Path::new(FILE))).unwrap_err();
    (e, n)
}

/// Asserts the message names the file and line, the item, and the field, and is one line.
fn assert_names(e: &ModelError, line: usize, item: &str, field: &str) -> String {
    let s = e.to_string();
    assert!(!s.contains('\n'), "{s}");
    let prefix = format!("{FILE}:{line}: {item} field `{field}`: ");
    assert!(s.starts_with(&prefix), "\n got: {s}\nwant: {prefix}...");
    assert_eq!(e.line(), Some(line));
    assert_eq!(e.file(), Some(Path::new(FILE)));
    s
}

#[test]
fn base_is_valid() {
    let (text, _) = text_with("#J1", "# nothing");
    let m = RobotModel::from_toml_str(&text, None).unwrap();
    assert_eq!(m.dof(), 3);
    assert_eq!(m.joints[1].name, "elbow");
}

#[test]
fn unknown_key() {
    let (e, n) = error("#J3", "alpah_deg = 5.0");
    let s = assert_names(&e, n, "joint 3", "alpah_deg");
    assert!(s.contains("unknown field `alpah_deg`"), "{s}");
    assert!(matches!(
        e,
        ModelError::Invalid {
            problem: Problem::Format { .. },
            ..
        }
    ));
    // At the top level, too.
    let (e, n) = error("#TOP", "colour = \"red\"");
    assert_names(&e, n, "robot", "colour");
}

#[test]
fn nan_is_rejected() {
    let (e, n) = error("#L2", "mass = nan");
    let s = assert_names(&e, n, "link 2", "mass");
    assert!(s.ends_with("not a finite number (NaN)"), "{s}");
    let (e, n) = error("#J3", "theta = -nan");
    assert_names(&e, n, "joint 3", "theta");
    let (e, n) = error("#TOP", "gravity = [0.0, inf, -9.81]");
    let s = assert_names(&e, n, "robot", "gravity");
    assert!(s.ends_with("not a finite number (inf)"), "{s}");
}

#[test]
fn negative_mass() {
    let (e, n) = error("#L2", "mass = -1.5");
    let s = assert_names(&e, n, "link 2", "mass");
    assert_eq!(
        s,
        format!("{FILE}:{n}: link 2 field `mass`: negative mass -1.5 kg")
    );
    assert!(matches!(
        e,
        ModelError::Invalid {
            item: Item::Link {
                index: Some(2),
                name: None
            },
            problem: Problem::NegativeMass { value: -1.5 },
            ..
        }
    ));
}

#[test]
fn inertia_not_positive_definite() {
    let (text, _) = text_with("#J1", "# nothing");
    let text = text.replacen(
        "inertia_diag = [0.01, 0.01, 0.01]",
        "inertia_diag = [0.0, 0.01, 0.01]",
        1,
    );
    let e = RobotModel::from_toml_str(&text, Some(Path::new(FILE))).unwrap_err();
    let s = assert_names(&e, 18, "link 1", "inertia_diag");
    assert!(s.contains("not positive definite"), "{s}");
    // A full tensor with a negative principal moment.
    let (text, _) = text_with("#J1", "# nothing");
    let text = text.replacen(
        "inertia_diag = [0.01, 0.01, 0.01]",
        "inertia = [[0.01, 0.02, 0.0], [0.02, 0.01, 0.0], [0.0, 0.0, 0.01]]",
        1,
    );
    let e = RobotModel::from_toml_str(&text, Some(Path::new(FILE))).unwrap_err();
    let s = assert_names(&e, 18, "link 1", "inertia");
    assert!(s.contains("not positive definite"), "{s}");
}

#[test]
fn inertia_violating_triangle_inequality() {
    let (text, _) = text_with("#J1", "# nothing");
    let text = text.replacen(
        "inertia_diag = [0.01, 0.01, 0.01]",
        "inertia_diag = [1.0, 1.0, 3.0]",
        1,
    );
    let e = RobotModel::from_toml_str(&text, Some(Path::new(FILE))).unwrap_err();
    let s = assert_names(&e, 18, "link 1", "inertia_diag");
    assert!(s.contains("triangle inequality"), "{s}");
    assert!(matches!(
        e,
        ModelError::Invalid {
            problem: Problem::TriangleInequality {
                moments: [1.0, 1.0, 3.0]
            },
            ..
        }
    ));
}

#[test]
fn inertia_not_symmetric() {
    let (text, _) = text_with("#J1", "# nothing");
    let text = text.replacen(
        "inertia_diag = [0.01, 0.01, 0.01]",
        "inertia = [[0.01, 0.001, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.01]]",
        1,
    );
    let e = RobotModel::from_toml_str(&text, Some(Path::new(FILE))).unwrap_err();
    let s = assert_names(&e, 18, "link 1", "inertia");
    assert!(s.contains("not symmetric"), "{s}");
}

#[test]
fn limits_min_above_max() {
    let (e, n) = error("#J3", "limits = [1.0, -1.0]");
    let s = assert_names(&e, n, "joint 3", "limits");
    assert!(s.ends_with("lower limit 1 is above upper limit -1"), "{s}");
    // In degrees, reported in the file's degrees.
    let (text, _) = text_with("#J1", "# nothing");
    let text = text.replace("limits_deg = [-90.0, 90.0]", "limits_deg = [90.0, -90.0]");
    let e = RobotModel::from_toml_str(&text, Some(Path::new(FILE))).unwrap_err();
    let s = assert_names(&e, 5, "joint 1", "limits_deg");
    assert!(
        s.ends_with("lower limit 90 is above upper limit -90"),
        "{s}"
    );
}

#[test]
fn zero_length_axis() {
    let (e, n) = error("#TOP", "[[joint]]\naxis = [0.0, 0.0, 0.0]");
    // The inserted joint is the first, its axis on the line after the marker's.
    let s = assert_names(&e, n + 1, "joint 1", "axis");
    assert!(s.ends_with("zero-length axis"), "{s}");
}

#[test]
fn both_radian_and_degree_forms() {
    let (e, n) = error("#J1", "alpha = 0.5");
    let s = assert_names(&e, n, "joint 1", "alpha");
    assert!(
        s.ends_with("cannot be given together with `alpha_deg`"),
        "{s}"
    );
    let (e, n) = error("#J3", "offset = 0.1\noffset_deg = 5.0");
    assert_names(&e, n + 1, "joint 3", "offset_deg");
}

#[test]
fn dh_mixed_with_origin() {
    let (e, n) = error("#J3", "origin = { xyz = [0.0, 0.0, 0.1] }");
    let s = assert_names(&e, n, "joint 3", "origin");
    assert!(s.ends_with("cannot be given together with `d`"), "{s}");
}

#[test]
fn named_joint_is_named() {
    let (text, _) = text_with("#J1", "# nothing");
    let text = text.replace("a = 0.3", "a = 0.3\nmax_effort = -2.0");
    let e = RobotModel::from_toml_str(&text, Some(Path::new(FILE))).unwrap_err();
    let s = assert_names(&e, 11, "joint 2 \"elbow\"", "max_effort");
    assert!(s.ends_with("must be positive, got -2"), "{s}");
}

#[test]
fn syntax_error_names_line_and_column() {
    let (text, n) = text_with("#J3", "theta = = 1.0");
    let e = RobotModel::from_toml_str(&text, Some(Path::new(FILE))).unwrap_err();
    let ModelError::TomlSyntax { line, column, .. } = &e else {
        panic!("syntax error expected, got {e}");
    };
    assert_eq!((*line, *column), (n, 9));
    let s = e.to_string();
    assert!(
        s.starts_with(&format!("{FILE}:{n}: TOML syntax error at column 9: ")),
        "{s}"
    );
    assert!(!s.contains('\n'));
}

#[test]
fn wrong_count_of_links() {
    let text = BASE.replace("#L2", "mass = 2.0") + "\n[[link]]\nmass = 0.0\n";
    let e = RobotModel::from_toml_str(&text, Some(Path::new(FILE))).unwrap_err();
    let line = text.lines().count() - 1; // the fourth [[link]] header
    let s = assert_names(&e, line, "robot", "link");
    assert!(
        s.ends_with("3 joints but 4 links (each joint moves exactly one link)"),
        "{s}"
    );
}

const URDF_FLOATING: &str = r#"<robot name="floater">
  <link name="world"/>
  <link name="body"/>
  <link name="arm"><inertial><mass value="1"/>
    <inertia ixx="0.1" iyy="0.1" izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="free" type="floating">
    <parent link="world"/><child link="body"/>
  </joint>
  <joint name="hinge" type="continuous">
    <parent link="body"/><child link="arm"/>
  </joint>
</robot>"#;

#[test]
fn urdf_floating_joint_is_unsupported() {
    let e = RobotModel::from_urdf_str(URDF_FLOATING, Some(Path::new("floater.urdf")), None)
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "floater.urdf: joint \"free\": unsupported: floating joint (6 degrees of freedom)"
    );
    assert!(matches!(e, ModelError::Unsupported { .. }));
}

const URDF_BRANCHING: &str = r#"<robot name="two-fingers">
  <link name="palm"/>
  <link name="left"/>
  <link name="right"/>
  <joint name="l" type="prismatic">
    <parent link="palm"/><child link="left"/><axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.1"/>
  </joint>
  <joint name="r" type="prismatic">
    <parent link="palm"/><child link="right"/><axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.1"/>
  </joint>
</robot>"#;

#[test]
fn urdf_branching_without_tip_names_the_leaves() {
    let e =
        RobotModel::from_urdf_str(URDF_BRANCHING, Some(Path::new("hand.urdf")), None).unwrap_err();
    assert_eq!(
        e.to_string(),
        "hand.urdf: the kinematic tree branches and no tip link was given; candidate tips: \
         \"left\" (1 movable joint), \"right\" (1 movable joint)"
    );
    // With a tip, the chain to it loads (the other finger, massless here, is locked at 0
    // and carried by the base).
    let m = RobotModel::from_urdf_str(URDF_BRANCHING, None, Some("right")).unwrap();
    assert_eq!(m.dof(), 1);
    assert_eq!(m.joints[0].name, "r");
}

#[test]
fn urdf_syntax_error_is_one_line() {
    let e = RobotModel::from_urdf_str(
        "<robot name='x'><link name='a'>",
        Some(Path::new("x.urdf")),
        None,
    )
    .unwrap_err();
    let s = e.to_string();
    assert!(s.starts_with("x.urdf: URDF: "), "{s}");
    assert!(!s.contains('\n'), "{s}");
}

#[test]
fn urdf_nan_inertia_names_the_link() {
    let text = URDF_FLOATING
        .replace(r#"type="floating""#, r#"type="fixed""#)
        .replace(r#"ixx="0.1""#, r#"ixx="NaN""#);
    let e = RobotModel::from_urdf_str(&text, None, None).unwrap_err();
    assert_eq!(
        e.to_string(),
        "link \"arm\" field `inertial/inertia`: not a finite number (NaN)"
    );
}

#[test]
fn load_errors_name_the_path() {
    let missing = Path::new("fixtures/robots/does-not-exist.toml");
    let e = load(missing).unwrap_err();
    assert!(matches!(e, ModelError::Io { .. }));
    assert!(
        e.to_string()
            .starts_with("fixtures/robots/does-not-exist.toml: cannot read: ")
    );
    let e = load(Path::new("robot.yaml")).unwrap_err();
    assert_eq!(
        e.to_string(),
        "robot.yaml: unknown model format (expected a `.toml` or `.urdf` file)"
    );
}

#[test]
fn load_reads_a_generated_file_and_reports_its_name() {
    let dir = std::env::temp_dir().join(format!("fmc-model-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    let (text, n) = text_with("#L2", "mass = -1.5");
    std::fs::write(&path, text).unwrap();
    let e = load(&path).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "{}:{n}: link 2 field `mass`: negative mass -1.5 kg",
            path.display()
        )
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

//! Property tests: random valid models written as TOML load back equal (to 1e-12), and
//! damaged input never panics.

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    reason = "test code"
)]

use std::fmt::Write as _;
use std::path::PathBuf;

use fmc_math::Pose;
use fmc_model::{
    FtCapacity, FtSensorMount, Joint, JointGeometry, JointKind, JointLimits, Link, RobotModel,
};
use nalgebra::{Matrix3, Rotation3, Unit, Vector3, Vector6};
use proptest::prelude::*;

// ----------------------------------------------------------------------------------------
// Writing a model in the TOML format (SI keys only; rotations of origins as fixed angles,
// of the tool and sensor as matrices).

fn num(x: f64) -> String {
    // `{:?}` prints the shortest text that reads back to the same f64, in a TOML-valid
    // form (`1.0`, `-0.25`, `1e-7`).
    format!("{x:?}")
}

fn vec3(v: &Vector3<f64>) -> String {
    format!("[{}, {}, {}]", num(v.x), num(v.y), num(v.z))
}

fn mat3(m: &Matrix3<f64>) -> String {
    let row = |i: usize| {
        format!(
            "[{}, {}, {}]",
            num(m[(i, 0)]),
            num(m[(i, 1)]),
            num(m[(i, 2)])
        )
    };
    format!("[{}, {}, {}]", row(0), row(1), row(2))
}

fn to_toml(m: &RobotModel) -> String {
    let mut s = String::new();
    writeln!(s, "name = {:?}", m.name).unwrap();
    writeln!(s, "gravity = {}", vec3(&m.gravity)).unwrap();
    for j in &m.joints {
        writeln!(s, "\n[[joint]]\nname = {:?}", j.name).unwrap();
        if j.kind == JointKind::Prismatic {
            writeln!(s, "type = \"prismatic\"").unwrap();
        }
        match &j.geometry {
            JointGeometry::ModifiedDh { alpha, a, d, theta } => {
                writeln!(
                    s,
                    "alpha = {}\na = {}\nd = {}\ntheta = {}",
                    num(*alpha),
                    num(*a),
                    num(*d),
                    num(*theta)
                )
                .unwrap();
            }
            JointGeometry::Fixed { origin, axis } => {
                let [x, y, z, rx, ry, rz] = origin.to_fixed_angles();
                writeln!(
                    s,
                    "origin = {{ xyz = {}, rpy = {} }}\naxis = {}",
                    vec3(&Vector3::new(x, y, z)),
                    vec3(&Vector3::new(rx, ry, rz)),
                    vec3(axis)
                )
                .unwrap();
            }
        }
        writeln!(s, "offset = {}", num(j.offset)).unwrap();
        if let Some(l) = &j.limits {
            writeln!(s, "limits = [{}, {}]", num(l.min), num(l.max)).unwrap();
            if let Some(v) = l.max_velocity {
                writeln!(s, "max_velocity = {}", num(v)).unwrap();
            }
            if let Some(e) = l.max_effort {
                writeln!(s, "max_effort = {}", num(e)).unwrap();
            }
        }
        if let Some(module) = &j.module {
            writeln!(s, "module = {module:?}").unwrap();
        }
    }
    for l in &m.links {
        writeln!(
            s,
            "\n[[link]]\nname = {:?}\nmass = {}\ncom = {}\ninertia = {}",
            l.name,
            num(l.mass),
            vec3(&l.com),
            mat3(&l.inertia)
        )
        .unwrap();
    }
    if let Some(t) = &m.tool {
        writeln!(
            s,
            "\n[tool]\nxyz = {}\nrotation = {}",
            vec3(&t.translation),
            mat3(t.rotation.matrix())
        )
        .unwrap();
    }
    if let Some(f) = &m.ft_sensor {
        writeln!(
            s,
            "\n[ft_sensor]\nmodel = {:?}\nrotation_sensor_in_tool = {}\nxyz = {}",
            f.model,
            mat3(f.tool_from_sensor.rotation.matrix()),
            vec3(&f.tool_from_sensor.translation)
        )
        .unwrap();
        if let Some(k) = &f.stiffness {
            let k: Vec<String> = k.iter().map(|&x| num(x)).collect();
            writeln!(s, "stiffness_diag = [{}]", k.join(", ")).unwrap();
        }
        if let Some(c) = &f.capacity {
            writeln!(
                s,
                "capacity = {{ axial_n = {}, transverse_n = {}, torque_nm = {} }}",
                num(c.axial_force),
                num(c.transverse_force),
                num(c.torque)
            )
            .unwrap();
        }
        if let Some(r) = f.max_rate_hz {
            writeln!(s, "max_rate_hz = {}", num(r)).unwrap();
        }
        if let Some(b) = f.serial_baud {
            writeln!(s, "serial_baud = {b}").unwrap();
        }
        if let Some(r) = f.signal_to_noise {
            writeln!(s, "signal_to_noise = {}", num(r)).unwrap();
        }
    }
    s
}

// ----------------------------------------------------------------------------------------
// Random valid models.

fn rotation() -> impl Strategy<Value = Rotation3<f64>> {
    // Pitch kept away from ±90° so fixed angles read back accurately.
    (-3.1..3.1f64, -1.4..1.4f64, -3.1..3.1f64)
        .prop_map(|(r, p, y)| Rotation3::from_euler_angles(r, p, y))
}

fn vector(range: f64) -> impl Strategy<Value = Vector3<f64>> {
    (-range..range, -range..range, -range..range).prop_map(|(x, y, z)| Vector3::new(x, y, z))
}

fn name() -> impl Strategy<Value = String> {
    "[a-z][a-z0-9_ ]{0,10}"
}

fn limits() -> impl Strategy<Value = Option<JointLimits>> {
    proptest::option::of(
        (
            -3.0..0.0f64,
            0.0..3.0f64,
            proptest::option::of(0.1..10.0f64),
            proptest::option::of(0.1..500.0f64),
        )
            .prop_map(|(min, max, max_velocity, max_effort)| JointLimits {
                min,
                max,
                max_velocity,
                max_effort,
            }),
    )
}

fn joint() -> impl Strategy<Value = Joint> {
    let dh = (-3.1..3.1f64, -1.0..1.0f64, -1.0..1.0f64, -3.1..3.1f64)
        .prop_map(|(alpha, a, d, theta)| JointGeometry::ModifiedDh { alpha, a, d, theta });
    let fixed = (rotation(), vector(1.0), vector(1.0))
        .prop_filter("axis must not be tiny", |(_, _, a)| a.norm() > 1e-3)
        .prop_map(|(r, t, a)| JointGeometry::Fixed {
            origin: Pose::new(r, t),
            axis: Unit::new_normalize(a),
        });
    (
        name(),
        prop_oneof![Just(JointKind::Revolute), Just(JointKind::Prismatic)],
        prop_oneof![dh, fixed],
        -3.0..3.0f64,
        limits(),
        proptest::option::of(name()),
    )
        .prop_map(|(name, kind, geometry, offset, limits, module)| Joint {
            name,
            kind,
            geometry,
            offset,
            limits,
            module,
        })
}

fn link() -> impl Strategy<Value = Link> {
    let massive = (
        name(),
        0.01..20.0f64,
        vector(0.5),
        (0.01..1.0f64, 0.01..1.0f64, 0.01..1.0f64),
        rotation(),
    )
        .prop_map(|(name, mass, com, (x, y, z), r)| {
            // A solid box of this mass and these sides: always a physical inertia.
            let k = mass / 12.0;
            let principal = Vector3::new(
                k * (y * y + z * z),
                k * (x * x + z * z),
                k * (x * x + y * y),
            );
            let i = r.matrix() * Matrix3::from_diagonal(&principal) * r.matrix().transpose();
            Link {
                name,
                mass,
                com,
                inertia: (i + i.transpose()) * 0.5,
            }
        });
    let massless = (name(), vector(0.5)).prop_map(|(name, com)| Link {
        name,
        mass: 0.0,
        com,
        inertia: Matrix3::zeros(),
    });
    prop_oneof![4 => massive, 1 => massless]
}

fn sensor() -> impl Strategy<Value = FtSensorMount> {
    (
        name(),
        rotation(),
        vector(0.2),
        proptest::option::of(proptest::array::uniform6(1.0..1e8f64)),
        proptest::option::of((1.0..2000.0f64, 1.0..2000.0f64, 1.0..200.0f64)),
        proptest::option::of(1.0..10000.0f64),
        proptest::option::of(1u32..1_000_000),
        proptest::option::of(1.0..1000.0f64),
    )
        .prop_map(|(model, r, t, k, c, rate, baud, snr)| FtSensorMount {
            model,
            tool_from_sensor: Pose::new(r, t),
            stiffness: k.map(Vector6::from),
            capacity: c.map(|(axial_force, transverse_force, torque)| FtCapacity {
                axial_force,
                transverse_force,
                torque,
            }),
            max_rate_hz: rate,
            serial_baud: baud,
            signal_to_noise: snr,
        })
}

fn model() -> impl Strategy<Value = RobotModel> {
    (1usize..8).prop_flat_map(|n| {
        (
            name(),
            vector(20.0),
            proptest::collection::vec(joint(), n),
            proptest::collection::vec(link(), n),
            proptest::option::of((rotation(), vector(0.5)).prop_map(|(r, t)| Pose::new(r, t))),
            proptest::option::of(sensor()),
        )
            .prop_map(|(name, gravity, mut joints, mut links, tool, ft_sensor)| {
                // Names are unique in a valid model: suffix each with its position.
                for (i, j) in joints.iter_mut().enumerate() {
                    j.name = format!("{}_{}", j.name, i + 1);
                }
                for (i, l) in links.iter_mut().enumerate() {
                    l.name = format!("{}_{}", l.name, i + 1);
                }
                RobotModel {
                    name,
                    gravity,
                    joints,
                    links,
                    tool,
                    ft_sensor,
                }
            })
    })
}

// ----------------------------------------------------------------------------------------
// Comparison to a tolerance.

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12
}

fn close_slice<'a>(
    a: impl IntoIterator<Item = &'a f64>,
    b: impl IntoIterator<Item = &'a f64>,
) -> bool {
    a.into_iter().zip(b).all(|(x, y)| close(*x, *y))
}

fn assert_close(a: &RobotModel, b: &RobotModel) {
    assert_eq!(a.name, b.name);
    assert!(close_slice(a.gravity.iter(), b.gravity.iter()));
    assert_eq!(a.joints.len(), b.joints.len());
    for (x, y) in a.joints.iter().zip(&b.joints) {
        assert_eq!((&x.name, x.kind, &x.module), (&y.name, y.kind, &y.module));
        assert!(close(x.offset, y.offset));
        match (&x.geometry, &y.geometry) {
            (
                JointGeometry::ModifiedDh { alpha, a, d, theta },
                JointGeometry::ModifiedDh {
                    alpha: alpha2,
                    a: a2,
                    d: d2,
                    theta: theta2,
                },
            ) => assert!(
                close(*alpha, *alpha2)
                    && close(*a, *a2)
                    && close(*d, *d2)
                    && close(*theta, *theta2)
            ),
            (
                JointGeometry::Fixed { origin, axis },
                JointGeometry::Fixed {
                    origin: origin2,
                    axis: axis2,
                },
            ) => {
                assert!(
                    origin.approx_eq(origin2, 1e-12),
                    "{origin:?} vs {origin2:?}"
                );
                assert!(close_slice(axis.iter(), axis2.iter()));
            }
            (g, h) => panic!("geometry changed: {g:?} -> {h:?}"),
        }
        match (&x.limits, &y.limits) {
            (None, None) => {}
            (Some(l), Some(m)) => {
                assert!(close(l.min, m.min) && close(l.max, m.max));
                assert_eq!(l.max_velocity.is_some(), m.max_velocity.is_some());
                assert_eq!(l.max_effort.is_some(), m.max_effort.is_some());
                assert!(close(
                    l.max_velocity.unwrap_or(0.0),
                    m.max_velocity.unwrap_or(0.0)
                ));
                assert!(close(
                    l.max_effort.unwrap_or(0.0),
                    m.max_effort.unwrap_or(0.0)
                ));
            }
            (l, m) => panic!("limits changed: {l:?} -> {m:?}"),
        }
    }
    for (x, y) in a.links.iter().zip(&b.links) {
        assert_eq!(x.name, y.name);
        assert!(close(x.mass, y.mass));
        assert!(close_slice(x.com.iter(), y.com.iter()));
        assert!(close_slice(x.inertia.iter(), y.inertia.iter()));
    }
    match (&a.tool, &b.tool) {
        (None, None) => {}
        (Some(t), Some(u)) => assert!(t.approx_eq(u, 1e-12)),
        (t, u) => panic!("tool changed: {t:?} -> {u:?}"),
    }
    assert_eq!(a.ft_sensor.is_some(), b.ft_sensor.is_some());
    if let (Some(s), Some(t)) = (&a.ft_sensor, &b.ft_sensor) {
        assert_eq!(s.model, t.model);
        assert!(s.tool_from_sensor.approx_eq(&t.tool_from_sensor, 1e-12));
        assert_eq!(s.stiffness, t.stiffness);
        assert_eq!(s.capacity, t.capacity);
        assert_eq!(
            (s.max_rate_hz, s.serial_baud, s.signal_to_noise),
            (t.max_rate_hz, t.serial_baud, t.signal_to_noise)
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn written_models_load_back_equal(m in model()) {
        prop_assert!(m.validate().is_ok(), "generated model invalid: {:?}", m.validate());
        let text = to_toml(&m);
        let back = RobotModel::from_toml_str(&text, None)
            .map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        assert_close(&m, &back);
    }

    #[test]
    fn damaged_toml_never_panics(cuts in proptest::collection::vec((0usize..4000, 0usize..20, "[\\[\\]{}=,.\"a-z0-9 \n-]{0,3}"), 1..4)) {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/robots/powercube.toml");
        let mut text = std::fs::read_to_string(path).unwrap();
        for (at, len, insert) in cuts {
            let at = floor_char_boundary(&text, at % (text.len() + 1));
            let end = floor_char_boundary(&text, (at + len).min(text.len()));
            text.replace_range(at..end, &insert);
        }
        // Either result is fine; an error must be one line.
        if let Err(e) = RobotModel::from_toml_str(&text, None) {
            prop_assert!(!e.to_string().contains('\n'), "{}", e);
        }
    }

    #[test]
    fn damaged_urdf_never_panics(cuts in proptest::collection::vec((0usize..9000, 0usize..30, "[<>/=\" a-z0-9.\n-]{0,3}"), 1..4)) {
        let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/robots/redundant7.urdf");
        let mut text = std::fs::read_to_string(path).unwrap();
        for (at, len, insert) in cuts {
            let at = floor_char_boundary(&text, at % (text.len() + 1));
            let end = floor_char_boundary(&text, (at + len).min(text.len()));
            text.replace_range(at..end, &insert);
        }
        if let Err(e) = RobotModel::from_urdf_str(&text, None, None) {
            prop_assert!(!e.to_string().contains('\n'), "{}", e);
        }
    }
}

fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

//! Writing a robot model in the project's TOML robot format (docs/model-format.md), so an
//! identified model is a robot file that `fmc_model::load` reads back.
//!
//! Every value is written in SI with Rust's shortest round-trip float formatting, so the
//! model read back is the model written, bit for bit, except for rotations given by
//! fixed angles (joint origins), which round-trip to a few ulps.

use std::fmt::Write as _;

use fmc_model::{JointGeometry, JointKind, RobotModel};

fn v3(v: &nalgebra::Vector3<f64>) -> String {
    format!("[{:?}, {:?}, {:?}]", v.x, v.y, v.z)
}

fn m3(m: &nalgebra::Matrix3<f64>) -> String {
    let row = |i: usize| format!("[{:?}, {:?}, {:?}]", m[(i, 0)], m[(i, 1)], m[(i, 2)]);
    format!("[{}, {}, {}]", row(0), row(1), row(2))
}

fn quoted(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The TOML text of `model`, preceded by `header` as comment lines.
pub fn model_to_toml(model: &RobotModel, header: &str) -> String {
    let mut s = String::new();
    for line in header.lines() {
        let _ = writeln!(s, "# {line}");
    }
    let _ = writeln!(s, "name = {}", quoted(&model.name));
    let _ = writeln!(s, "gravity = {}", v3(&model.gravity));
    for joint in &model.joints {
        let _ = writeln!(s, "\n[[joint]]");
        let _ = writeln!(s, "name = {}", quoted(&joint.name));
        if joint.kind == JointKind::Prismatic {
            let _ = writeln!(s, "type = \"prismatic\"");
        }
        match joint.geometry {
            JointGeometry::ModifiedDh { alpha, a, d, theta } => {
                let _ = writeln!(
                    s,
                    "alpha = {alpha:?}\na = {a:?}\nd = {d:?}\ntheta = {theta:?}"
                );
            }
            JointGeometry::Fixed { origin, axis } => {
                let f = origin.to_fixed_angles();
                let _ = writeln!(
                    s,
                    "origin = {{ xyz = [{:?}, {:?}, {:?}], rpy = [{:?}, {:?}, {:?}] }}",
                    f[0], f[1], f[2], f[3], f[4], f[5]
                );
                let _ = writeln!(s, "axis = {}", v3(&axis));
            }
        }
        if joint.offset != 0.0 {
            let _ = writeln!(s, "offset = {:?}", joint.offset);
        }
        if let Some(l) = joint.limits {
            let _ = writeln!(s, "limits = [{:?}, {:?}]", l.min, l.max);
            if let Some(v) = l.max_velocity {
                let _ = writeln!(s, "max_velocity = {v:?}");
            }
            if let Some(e) = l.max_effort {
                let _ = writeln!(s, "max_effort = {e:?}");
            }
        }
        if let Some(m) = &joint.module {
            let _ = writeln!(s, "module = {}", quoted(m));
        }
    }
    for link in &model.links {
        let _ = writeln!(s, "\n[[link]]");
        let _ = writeln!(s, "name = {}", quoted(&link.name));
        let _ = writeln!(s, "mass = {:?}", link.mass);
        let _ = writeln!(s, "com = {}", v3(&link.com));
        let _ = writeln!(s, "inertia = {}", m3(&link.inertia));
    }
    if let Some(tool) = &model.tool {
        let _ = writeln!(s, "\n[tool]");
        let _ = writeln!(s, "xyz = {}", v3(&tool.translation));
        let _ = writeln!(s, "rotation = {}", m3(tool.rotation.matrix()));
    }
    if let Some(ft) = &model.ft_sensor {
        let _ = writeln!(s, "\n[ft_sensor]");
        let _ = writeln!(s, "model = {}", quoted(&ft.model));
        let _ = writeln!(
            s,
            "rotation_sensor_in_tool = {}",
            m3(ft.tool_from_sensor.rotation.matrix())
        );
        let _ = writeln!(s, "xyz = {}", v3(&ft.tool_from_sensor.translation));
        if let Some(k) = ft.stiffness {
            let _ = writeln!(
                s,
                "stiffness_diag = [{:?}, {:?}, {:?}, {:?}, {:?}, {:?}]",
                k[0], k[1], k[2], k[3], k[4], k[5]
            );
        }
        if let Some(c) = ft.capacity {
            let _ = writeln!(
                s,
                "capacity = {{ axial_n = {:?}, transverse_n = {:?}, torque_nm = {:?} }}",
                c.axial_force, c.transverse_force, c.torque
            );
        }
        if let Some(r) = ft.max_rate_hz {
            let _ = writeln!(s, "max_rate_hz = {r:?}");
        }
        if let Some(b) = ft.serial_baud {
            let _ = writeln!(s, "serial_baud = {b}");
        }
        if let Some(r) = ft.signal_to_noise {
            let _ = writeln!(s, "signal_to_noise = {r:?}");
        }
    }
    s
}

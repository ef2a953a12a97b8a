//! The task frame formalism (De Schutter and Van Brussel; thesis sections 2.2.2, 4.7): each
//! of the six task-frame directions is either force-controlled or velocity-controlled.

use fmc_math::Pose;
use fmc_math::nalgebra::{Rotation3, Vector6};
use serde::Deserialize;

/// The specification of one task-frame direction.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum AxisSpec {
    /// Regulate the force (N) or moment (N·m) along this direction (artificial force
    /// constraint; the natural constraint is on velocity).
    Force(f64),
    /// Move at this velocity (m/s or rad/s) along this direction.
    Velocity(f64),
}

/// A task frame: its orientation in the base and the six axis specifications
/// `[x, y, z, rx, ry, rz]`.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskFrame {
    /// Orientation of the task frame in the base.
    pub orientation: Rotation3<f64>,
    /// Per-axis specification.
    pub axes: [AxisSpec; 6],
}

impl TaskFrame {
    /// A task frame from the thesis's fixed angles (rad) and axis specs.
    pub fn from_fixed_angles(rx: f64, ry: f64, rz: f64, axes: [AxisSpec; 6]) -> Self {
        Self {
            orientation: Pose::from_fixed_angles(0.0, 0.0, 0.0, rx, ry, rz).rotation,
            axes,
        }
    }

    /// The selection matrix diagonal (true = force-controlled), for
    /// `fmc_control::HybridControl`.
    pub fn selection(&self) -> [bool; 6] {
        let mut s = [false; 6];
        for (i, a) in self.axes.iter().enumerate() {
            s[i] = matches!(a, AxisSpec::Force(_));
        }
        s
    }

    /// The force references (0 on velocity axes), task frame.
    pub fn force_reference(&self) -> Vector6<f64> {
        Vector6::from_fn(|i, _| match self.axes[i] {
            AxisSpec::Force(f) => f,
            AxisSpec::Velocity(_) => 0.0,
        })
    }

    /// The velocity references (0 on force axes), task frame.
    pub fn velocity_reference(&self) -> Vector6<f64> {
        Vector6::from_fn(|i, _| match self.axes[i] {
            AxisSpec::Velocity(v) => v,
            AxisSpec::Force(_) => 0.0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn selection_and_references() {
        let f = TaskFrame::from_fixed_angles(
            0.0,
            0.0,
            0.0,
            [
                AxisSpec::Velocity(0.01),
                AxisSpec::Velocity(0.0),
                AxisSpec::Force(22.0),
                AxisSpec::Velocity(0.0),
                AxisSpec::Velocity(0.0),
                AxisSpec::Velocity(0.0),
            ],
        );
        assert_eq!(f.selection(), [false, false, true, false, false, false]);
        assert_eq!(f.force_reference()[2], 22.0);
        assert_eq!(f.velocity_reference()[0], 0.01);
    }
}

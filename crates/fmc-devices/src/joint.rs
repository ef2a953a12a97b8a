//! Joint state and command values for [`crate::JointModule`] and [`crate::Arm`].

use thiserror::Error;

use crate::error::{Error, ErrorKind};

/// The measured state of one joint, SI: rad, rad/s, N·m for a revolute joint; m, m/s, N
/// for a prismatic one.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointState {
    /// Position, rad or m.
    pub position: f64,
    /// Velocity, rad/s or m/s.
    pub velocity: f64,
    /// Effort (torque or force) the actuator applies, N·m or N; from the motor current
    /// where the module has no torque sensor.
    pub effort: f64,
}

/// A command value was refused: NaN or infinite.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[error("joint command `{what}` = {value} is not finite")]
pub struct InvalidCommandValue {
    /// Which value, e.g. `"position"`.
    pub what: &'static str,
    /// The value given.
    pub value: f64,
}

impl Error for InvalidCommandValue {
    fn kind(&self) -> ErrorKind {
        ErrorKind::InvalidCommand
    }
}

fn finite(what: &'static str, value: f64) -> Result<f64, InvalidCommandValue> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(InvalidCommandValue { what, value })
    }
}

/// A set-point for one joint in one control mode. The values are private and checked at
/// construction, so a `JointCommand` never holds NaN or an infinity (DESIGN.md: NaN and
/// infinity are rejected at every public boundary that takes commands).
///
/// ```
/// use fmc_devices::JointCommand;
/// assert!(JointCommand::position(0.5).is_ok());
/// assert!(JointCommand::velocity(f64::NAN).is_err());
/// assert!(JointCommand::effort(f64::INFINITY).is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointCommand(Mode);

#[derive(Debug, Clone, Copy, PartialEq)]
enum Mode {
    Position {
        position: f64,
        max_velocity: Option<f64>,
    },
    Velocity(f64),
    Effort(f64),
}

/// The control mode of a [`JointCommand`], with its value(s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointSetpoint {
    /// Go to `position` (rad or m), at most at `max_velocity` (rad/s or m/s) if given.
    Position {
        /// Target position.
        position: f64,
        /// Speed limit for the move, `> 0`.
        max_velocity: Option<f64>,
    },
    /// Move at this velocity (rad/s or m/s).
    Velocity(f64),
    /// Apply this effort (N·m or N).
    Effort(f64),
}

impl JointCommand {
    /// Go to `position` (rad or m).
    ///
    /// # Errors
    /// [`InvalidCommandValue`] if it is not finite.
    pub fn position(position: f64) -> Result<Self, InvalidCommandValue> {
        Ok(Self(Mode::Position {
            position: finite("position", position)?,
            max_velocity: None,
        }))
    }

    /// Go to `position` at most at `max_velocity` (`> 0`).
    ///
    /// # Errors
    /// [`InvalidCommandValue`] if either is not finite or the speed is not positive.
    pub fn position_with_speed(
        position: f64,
        max_velocity: f64,
    ) -> Result<Self, InvalidCommandValue> {
        let v = finite("max_velocity", max_velocity)?;
        if v <= 0.0 {
            return Err(InvalidCommandValue {
                what: "max_velocity",
                value: v,
            });
        }
        Ok(Self(Mode::Position {
            position: finite("position", position)?,
            max_velocity: Some(v),
        }))
    }

    /// Move at `velocity` (rad/s or m/s).
    ///
    /// # Errors
    /// [`InvalidCommandValue`] if it is not finite.
    pub fn velocity(velocity: f64) -> Result<Self, InvalidCommandValue> {
        Ok(Self(Mode::Velocity(finite("velocity", velocity)?)))
    }

    /// Apply `effort` (N·m or N).
    ///
    /// # Errors
    /// [`InvalidCommandValue`] if it is not finite.
    pub fn effort(effort: f64) -> Result<Self, InvalidCommandValue> {
        Ok(Self(Mode::Effort(finite("effort", effort)?)))
    }

    /// The mode and value(s), all finite.
    pub fn setpoint(&self) -> JointSetpoint {
        match self.0 {
            Mode::Position {
                position,
                max_velocity,
            } => JointSetpoint::Position {
                position,
                max_velocity,
            },
            Mode::Velocity(v) => JointSetpoint::Velocity(v),
            Mode::Effort(e) => JointSetpoint::Effort(e),
        }
    }
}

/// The states of every joint of an arm, sized once ([`JointStates::new`]) and filled by
/// [`crate::Arm::read`] each cycle without allocating.
#[derive(Debug, Clone, PartialEq)]
pub struct JointStates(Vec<JointState>);

impl JointStates {
    /// Zeroed states for `dof` joints.
    pub fn new(dof: usize) -> Self {
        Self(vec![JointState::default(); dof])
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether there are no joints.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The states, joint 1 first (joint i is index i − 1, as in the thesis's appendix A).
    pub fn as_slice(&self) -> &[JointState] {
        &self.0
    }

    /// The states, mutable (for drivers filling them).
    pub fn as_mut_slice(&mut self) -> &mut [JointState] {
        &mut self.0
    }

    /// Joint positions into `out` (which must have [`JointStates::len`] entries).
    ///
    /// # Errors
    /// [`ErrorKind::InvalidCommand`] if `out` has the wrong length.
    pub fn positions_into(&self, out: &mut [f64]) -> Result<(), ErrorKind> {
        if out.len() != self.0.len() {
            return Err(ErrorKind::InvalidCommand);
        }
        for (o, s) in out.iter_mut().zip(&self.0) {
            *o = s.position;
        }
        Ok(())
    }
}

/// Commands for every joint of an arm; each entry is a checked [`JointCommand`] or `None`
/// (leave that joint as it is). Sized once, reused each cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct JointCommands(Vec<Option<JointCommand>>);

impl JointCommands {
    /// No command for any of `dof` joints.
    pub fn new(dof: usize) -> Self {
        Self(vec![None; dof])
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether there are no joints.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Sets the command of joint index `i` (0-based).
    ///
    /// # Errors
    /// [`ErrorKind::InvalidCommand`] if `i` is out of range.
    pub fn set(&mut self, i: usize, command: JointCommand) -> Result<(), ErrorKind> {
        let slot = self.0.get_mut(i).ok_or(ErrorKind::InvalidCommand)?;
        *slot = Some(command);
        Ok(())
    }

    /// Position commands for every joint from `q` (rad or m).
    ///
    /// # Errors
    /// [`ErrorKind::InvalidCommand`] if `q` has the wrong length or a non-finite entry;
    /// the commands are then unchanged.
    pub fn set_positions(&mut self, q: &[f64]) -> Result<(), ErrorKind> {
        if q.len() != self.0.len() || q.iter().any(|v| !v.is_finite()) {
            return Err(ErrorKind::InvalidCommand);
        }
        for (slot, v) in self.0.iter_mut().zip(q) {
            *slot = JointCommand::position(*v).ok();
        }
        Ok(())
    }

    /// Clears every command.
    pub fn clear(&mut self) {
        self.0.iter_mut().for_each(|c| *c = None);
    }

    /// The commands, joint 1 first.
    pub fn as_slice(&self) -> &[Option<JointCommand>] {
        &self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_reject_non_finite_values() {
        assert!(JointCommand::position(f64::NAN).is_err());
        assert!(JointCommand::position_with_speed(1.0, 0.0).is_err());
        assert!(JointCommand::position_with_speed(1.0, f64::NAN).is_err());
        let e = JointCommand::effort(f64::NEG_INFINITY).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::InvalidCommand);
        assert_eq!(e.what, "effort");
        assert_eq!(
            JointCommand::position_with_speed(0.2, 1.0)
                .unwrap()
                .setpoint(),
            JointSetpoint::Position {
                position: 0.2,
                max_velocity: Some(1.0)
            }
        );
    }

    #[test]
    fn command_sets_are_checked() {
        let mut c = JointCommands::new(3);
        assert!(c.set(3, JointCommand::velocity(1.0).unwrap()).is_err());
        assert!(c.set_positions(&[0.0, f64::NAN, 0.0]).is_err());
        assert!(c.as_slice().iter().all(Option::is_none));
        c.set_positions(&[0.1, 0.2, 0.3]).unwrap();
        assert_eq!(
            c.as_slice()[1].unwrap().setpoint(),
            JointSetpoint::Position {
                position: 0.2,
                max_velocity: None
            }
        );
        c.clear();
        assert!(c.as_slice()[1].is_none());
        let s = JointStates::new(3);
        let mut q = [1.0; 2];
        assert!(s.positions_into(&mut q).is_err());
    }
}

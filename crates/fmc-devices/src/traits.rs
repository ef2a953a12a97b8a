//! The narrow device traits (DESIGN.md "Narrow traits"): one capability each, blocking,
//! with the driver's error in the shared [`ErrorType`].

use std::time::Duration;

use crate::can::CanFrame;
use crate::error::ErrorType;
use crate::joint::{JointCommand, JointCommands, JointState, JointStates};
use crate::sample::WrenchSample;

/// A six-axis force/torque sensor (OSCAR's `RRATISensor::Read`, thesis table 3-1).
///
/// `read` blocks until the next sample or the driver's timeout. An `Ok` sample is healthy
/// data ([`WrenchSample::is_healthy`]): drivers report device error and saturation status
/// as an `Err` whose [`crate::Error::kind`] is [`crate::ErrorKind::DeviceFault`] or
/// [`crate::ErrorKind::Saturated`].
pub trait ForceTorqueSensor: ErrorType {
    /// The next sample, in the sensor frame unless the implementation says otherwise
    /// ([`WrenchSample::frame`]).
    ///
    /// # Errors
    /// The driver's error: timeout, disconnection, protocol, device status.
    fn read(&mut self) -> Result<WrenchSample, Self::Error>;

    /// The next sample if one has already arrived, without waiting for one: `Ok(None)`
    /// when nothing new is there. A streaming driver (Net F/T RDT, the serial
    /// controller's stream) returns its queued samples one by one, oldest first, so a
    /// pipeline can pass the whole stream through its filters and a controller can use the
    /// newest ([`crate::FtPipeline::read_latest`]).
    ///
    /// A sensor that makes a sample only when asked (a simulated sensor evaluated on
    /// demand, a polled device) never has one queued: the provided method returns
    /// `Ok(None)`, and readers fall back to [`ForceTorqueSensor::read`].
    ///
    /// # Errors
    /// As [`ForceTorqueSensor::read`].
    fn try_read(&mut self) -> Result<Option<WrenchSample>, Self::Error> {
        Ok(None)
    }
}

/// One actuated joint (a PowerCube module, a simulated joint).
pub trait JointModule: ErrorType {
    /// The measured position, velocity and effort.
    ///
    /// # Errors
    /// The driver's error.
    fn state(&mut self) -> Result<JointState, Self::Error>;

    /// Sends a (checked, finite) set-point.
    ///
    /// # Errors
    /// The driver's error; [`crate::ErrorKind::InvalidCommand`] for a set-point the
    /// module refuses (out of its limits, unsupported mode).
    fn command(&mut self, command: JointCommand) -> Result<(), Self::Error>;

    /// Stops the joint now (brake or zero velocity, as the module does it).
    ///
    /// # Errors
    /// The driver's error.
    fn halt(&mut self) -> Result<(), Self::Error>;
}

/// A serial arm of [`Arm::dof`] joints read and commanded together once per cycle.
pub trait Arm: ErrorType {
    /// Number of joints.
    fn dof(&self) -> usize;

    /// Fills `states` (sized [`Arm::dof`]) with every joint's state, without allocating.
    ///
    /// # Errors
    /// The driver's error; [`crate::ErrorKind::InvalidCommand`] if `states` has the wrong
    /// length.
    fn read(&mut self, states: &mut JointStates) -> Result<(), Self::Error>;

    /// Sends `commands` (sized [`Arm::dof`]; `None` entries leave a joint as it is).
    ///
    /// # Errors
    /// The driver's error; [`crate::ErrorKind::InvalidCommand`] if `commands` has the
    /// wrong length.
    fn write(&mut self, commands: &JointCommands) -> Result<(), Self::Error>;

    /// One control cycle's traffic: sends `commands` and fills `states`, as
    /// [`Arm::write`] then [`Arm::read`] (the provided method). A driver whose protocol
    /// answers a command with the joint's state implements it as one pipelined exchange
    /// (the PowerCube chain: one frame out and one back per module, instead of three
    /// rounds), which is what a closed loop calls once per cycle.
    ///
    /// The states are those measured when the commands arrived: the loop that computes
    /// its next command from them sees them one period old.
    ///
    /// # Errors
    /// As [`Arm::write`] and [`Arm::read`].
    fn exchange(
        &mut self,
        commands: &JointCommands,
        states: &mut JointStates,
    ) -> Result<(), Self::Error> {
        self.write(commands)?;
        self.read(states)
    }
}

/// A CAN bus endpoint (SocketCAN, a virtual bus).
pub trait CanBus: ErrorType {
    /// Queues one frame for transmission.
    ///
    /// # Errors
    /// The driver's error (bus off, buffer full, disconnected).
    fn send(&mut self, frame: &CanFrame) -> Result<(), Self::Error>;

    /// The next received frame, or `None` if none arrived within `timeout`.
    ///
    /// # Errors
    /// The driver's error (disconnected, bus error).
    fn recv(&mut self, timeout: Duration) -> Result<Option<CanFrame>, Self::Error>;
}

impl<T: ForceTorqueSensor + ?Sized> ForceTorqueSensor for &mut T {
    fn read(&mut self) -> Result<WrenchSample, Self::Error> {
        T::read(self)
    }
    fn try_read(&mut self) -> Result<Option<WrenchSample>, Self::Error> {
        T::try_read(self)
    }
}

impl<T: ForceTorqueSensor + ?Sized> ForceTorqueSensor for Box<T> {
    fn read(&mut self) -> Result<WrenchSample, Self::Error> {
        T::read(self)
    }
    fn try_read(&mut self) -> Result<Option<WrenchSample>, Self::Error> {
        T::try_read(self)
    }
}

impl<T: JointModule + ?Sized> JointModule for &mut T {
    fn state(&mut self) -> Result<JointState, Self::Error> {
        T::state(self)
    }
    fn command(&mut self, command: JointCommand) -> Result<(), Self::Error> {
        T::command(self, command)
    }
    fn halt(&mut self) -> Result<(), Self::Error> {
        T::halt(self)
    }
}

impl<T: Arm + ?Sized> Arm for &mut T {
    fn dof(&self) -> usize {
        T::dof(self)
    }
    fn read(&mut self, states: &mut JointStates) -> Result<(), Self::Error> {
        T::read(self, states)
    }
    fn write(&mut self, commands: &JointCommands) -> Result<(), Self::Error> {
        T::write(self, commands)
    }
    fn exchange(
        &mut self,
        commands: &JointCommands,
        states: &mut JointStates,
    ) -> Result<(), Self::Error> {
        T::exchange(self, commands, states)
    }
}

impl<T: Arm + ?Sized> Arm for Box<T> {
    fn dof(&self) -> usize {
        T::dof(self)
    }
    fn read(&mut self, states: &mut JointStates) -> Result<(), Self::Error> {
        T::read(self, states)
    }
    fn write(&mut self, commands: &JointCommands) -> Result<(), Self::Error> {
        T::write(self, commands)
    }
    fn exchange(
        &mut self,
        commands: &JointCommands,
        states: &mut JointStates,
    ) -> Result<(), Self::Error> {
        T::exchange(self, commands, states)
    }
}

impl<T: CanBus + ?Sized> CanBus for &mut T {
    fn send(&mut self, frame: &CanFrame) -> Result<(), Self::Error> {
        T::send(self, frame)
    }
    fn recv(&mut self, timeout: Duration) -> Result<Option<CanFrame>, Self::Error> {
        T::recv(self, timeout)
    }
}

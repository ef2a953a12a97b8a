//! Device interfaces of fmc: the narrow traits every driver and simulator implements, the
//! shared error kinds, and the force/torque sensor pipeline that OSCAR's `RRATISensor`
//! offered (thesis section 3.1.2, table 3-1).
//!
//! * Traits (blocking, one capability each, embedded-hal style): [`ForceTorqueSensor`],
//!   [`JointModule`], [`Arm`], [`CanBus`], sharing [`ErrorType`]; every driver error maps
//!   to an [`ErrorKind`] through [`Error::kind`].
//! * Values: [`WrenchSample`] (SI wrench, frame, sequence, timestamp, [`StatusFlags`]),
//!   [`JointState`], checked [`JointCommand`]s (never NaN), [`JointStates`] /
//!   [`JointCommands`] sized once, [`CanFrame`] with a checked 11-bit [`CanId`].
//! * The sensor pipeline: [`FtPipeline`] wraps any sensor with a [`WrenchProcessor`]:
//!   bias and auto-bias over N readings (section 3.1.2.2), the spatial transform
//!   sensor → tool → base-aligned frame (eq. 3-7 / 4-1, appendix E's mount), moving
//!   average or low-pass ([`Smoothing`]), per-axis dead band (section 4.2), saturation
//!   against the rated capacity ([`SensorCapacity`]), staleness, and tool gravity
//!   compensation ([`ToolLoad`]).
//! * Time ([`Timestamp`], [`Clock`], [`Pacer`]; [`WallClock`] for hardware, [`SimClock`]
//!   shared by every simulated device of a cell, [`AnyClock`] for either): the one time
//!   model of every sample, staleness check, bus deadline and loop.
//! * Tool identification: [`identify_tool`] finds a tool's mass, centre of mass and the
//!   sensor offset from readings at three or more orientations.
//!
//! ```
//! use fmc_devices::{ErrorKind, ErrorType, ForceTorqueSensor, FtPipeline, WrenchFrame, WrenchSample};
//! use fmc_math::{Pose, Wrench};
//! use fmc_math::nalgebra::Vector3;
//! use std::f64::consts::PI;
//!
//! struct Constant(u64, Wrench);
//! impl ErrorType for Constant { type Error = ErrorKind; }
//! impl ForceTorqueSensor for Constant {
//!     fn read(&mut self) -> Result<WrenchSample, ErrorKind> {
//!         self.0 += 1;
//!         Ok(WrenchSample::new(self.1, self.0))
//!     }
//! }
//!
//! // 10 N along the sensor's z axis; appendix E's mount turns sensor z into tool −z.
//! let sensor = Constant(0, Wrench::new(Vector3::new(0.0, 0.0, 10.0), Vector3::zeros()));
//! let mut ft = FtPipeline::new(sensor);
//! ft.processor_mut().set_spatial_transform(Pose::rot_z(-PI / 2.0) * Pose::rot_x(PI))?;
//! ft.processor_mut().apply_transform(WrenchFrame::Tool);
//! let s = ft.read()?;
//! assert!((s.wrench.force - Vector3::new(0.0, 0.0, -10.0)).norm() < 1e-12);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

mod can;
mod error;
mod joint;
mod pipeline;
mod processor;
mod sample;
mod time;
mod tool_id;
mod traits;

pub use can::{CanFrame, CanFrameError, CanId};
pub use error::{Error, ErrorKind, ErrorType};
pub use joint::{
    InvalidCommandValue, JointCommand, JointCommands, JointSetpoint, JointState, JointStates,
};
pub use pipeline::{FtPipeline, PipelineError, PipelineStats};
pub use processor::{
    ConfigError, ProcessError, SaturationPolicy, SensorCapacity, Smoothing, ToolLoad,
    WrenchProcessor,
};
pub use sample::{StatusFlags, WrenchFrame, WrenchSample};
pub use time::{AnyClock, Clock, Pacer, SimClock, Timestamp, WallClock};
pub use tool_id::{
    IdentificationError, MIN_ORIENTATION_ANGLE_DEG, OBSERVATIONS_MAX_BYTES, ObservationsError,
    ToolIdentification, ToolObservation, identify_tool, read_tool_observations,
    sensor_orientation_deg,
};
pub use traits::{Arm, CanBus, ForceTorqueSensor, JointModule};

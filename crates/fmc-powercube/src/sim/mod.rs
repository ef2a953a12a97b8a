//! Simulated PowerCube modules that answer the M5 protocol on any bus backend: the
//! module model ([`SimModule`]), its parameters ([`ModuleSpec`], from
//! `fixtures/modules/*.toml`), fault injection ([`Injection`]) and runners
//! ([`SimRunner`] on any [`fmc_devices::CanBus`], [`SimArm`] on a virtual bus, and
//! [`open_bus`] for bus specs such as `sim:6`). Feature `sim` (on by default).

mod module;
mod runner;
mod spec;

pub use module::{Injection, RAW_CURRENT_FULL_SCALE, SIM_STEP, SOFT_LIMIT_MARGIN, SimModule};
pub use runner::{
    DEFAULT_SIM_MODULES, IDLE_TICK, SharedModule, SimArm, SimRunner, SimulatorError, open_bus,
};
pub use spec::{ControlSpec, HomingSpec, LimitSpec, ModuleKind, ModuleSpec, MotorSpec, SpecError};

//! Simulated PowerCube modules that answer the M5 protocol on any bus backend: the
//! module model ([`SimModule`]), its parameters ([`ModuleSpec`], from
//! `fixtures/modules/*.toml`), fault injection ([`Injection`]) and runners
//! ([`SimRunner`] on any [`fmc_devices::CanBus`], [`SimArm`] on a virtual bus).

mod module;
mod runner;
mod spec;

pub use module::{Injection, RAW_CURRENT_FULL_SCALE, SIM_STEP, SimModule};
pub use runner::{IDLE_TICK, SharedModule, SimArm, SimError, SimRunner};
pub use spec::{
    ControlSpec, FrictionSpec, HomingSpec, LimitSpec, ModuleKind, ModuleSpec, MotorSpec, SpecError,
};

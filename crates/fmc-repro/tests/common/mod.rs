//! Shared set-up of the closed-loop tests on the experiment rig.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use fmc_cell::{Rig, RigConfig};
use fmc_control::{CartesianLaw, PositionForceController, Resolver, SafetyLimits, Supervisor};
use fmc_sim::{EnvironmentFile, Faults, Fidelity, ServoParams, nominal_q};

pub fn env(name: &str) -> EnvironmentFile {
    EnvironmentFile::load(&fmc_testkit::fixture(&format!("environments/{name}.toml"))).unwrap()
}

pub fn rig(environment: Option<&str>, seed: Option<u64>, faults: Faults) -> Rig {
    Rig::new(
        &fmc_testkit::fixture("robots/powercube.toml"),
        RigConfig {
            q0: nominal_q().to_vec(),
            environment: environment.map(env),
            fidelity: Fidelity::PositionServo(ServoParams::default()),
            seed,
            faults,
            moving_average: 16,
            sensor_rate_hz: if faults == Faults::default() {
                240.0
            } else {
                0.0
            },
        },
    )
    .unwrap()
}

pub fn controller_with<L: CartesianLaw>(
    rig: &Rig,
    law: L,
    rate_hz: f64,
    limits: SafetyLimits,
) -> PositionForceController<L> {
    PositionForceController::new(
        (*rig.chain).clone(),
        law,
        Resolver::dls_default(6),
        Supervisor::new(limits).unwrap(),
        1.0 / rate_hz,
    )
    .unwrap()
}

pub fn controller<L: CartesianLaw>(rig: &Rig, law: L, rate_hz: f64) -> PositionForceController<L> {
    let limits = SafetyLimits::thesis_defaults(rig.joint_limits());
    controller_with(rig, law, rate_hz, limits)
}

//! Identification for fmc: measuring the testbed as the thesis's chapter 3 does, and the
//! arm's dynamic parameters beyond it (section 2.1.3). Every procedure runs on the
//! `fmc-devices` traits (a `JointModule`, an `Arm`, a `ForceTorqueSensor`), never on a
//! driver, so the same code identifies a simulated module on the virtual bus and a real
//! one over SocketCAN or socketcand. `docs/identification.md` describes each procedure,
//! its equations and the steps a user with the hardware takes.
#![warn(missing_docs)]

// The testbed (section 3.1.1): current–torque map, trifilar pendulum, knife edge.
mod current_torque;
mod error;
mod trifilar;

pub use current_torque::{
    BarLoad, CurrentTorqueFit, CurrentTorquePlan, CurrentTorquePoint, CurrentTorqueReport,
    CurrentTorqueRig, HysteresisLevel, PlanRefused, PlanRequest, RigError, Settle, StaticLimits,
    Sweep, fit_current_torque, run_current_torque,
};
pub use error::IdentError;
pub use trifilar::{
    CalibrationRun, FittedCorrection, InertiaCorrection, KnifeEdge, PlatePeriod, Shape,
    TimedObject, TrifilarPendulum, TrifilarReport, TrifilarResult, knife_edge_com,
};

// Arm dynamic parameters (joint-torque regressor, base parameters, excitation, estimation).
mod base;
mod dynamics_report;
mod estimate;
mod excitation;
mod procedure;
mod recording;
mod regressor;
mod robot_toml;
mod settings;
pub use base::BaseParameters;
pub use dynamics_report::DynamicsIdentSummary;
pub use estimate::{
    Completion, CompletionOptions, Dataset, DynamicsIdentError, Estimate, Identification,
    IdentifiedArm, Validation, closest_full_parameters, compare_torques, estimate, identify,
    identify_with, inconsistent_links, physically_consistent_parameters, realise,
    realise_unchecked, stack, validate,
};
pub use excitation::{
    Excitation, ExcitationLimits, ExcitationOptions, FourierTrajectory, excitation_condition,
    optimise_excitation,
};
/// The workspace's one seeded generator, which the random states, excitation starts and
/// simulated measurement noise of this crate draw from (re-exported for the callers that
/// seed a simulated procedure).
pub use fmc_signal::SplitMix64;
pub use procedure::{
    CompletionOutcome, DynamicsIdentOptions, DynamicsIdentReport, ExcitationDesign, FileProvenance,
    FilterOptions, IdentifiedFiles, Refusal, RunReport, RunSource, SimulatedFriction,
    SimulationOptions, base_parameter_unit, friction_path, identify_dynamics,
};
pub use recording::{RecordedRun, SensorNoise, simulate_run, zero_phase_lowpass};
pub use regressor::{
    FrictionTerms, LINK_PARAMETER_NAMES, LINK_PARAMETERS, RegressorData, chain_parameters,
    joint_torque_regressor, link_from_parameters, link_parameters, parameter_names,
    physical_inconsistency, pseudo_inertia,
};
pub use robot_toml::{JointFrictionEntry, JointFrictionFile, model_to_toml};
pub use settings::{MAX_HOLD_OUT, Rule, Setting, SettingError, check_hold_out};

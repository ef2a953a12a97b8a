//! The actuator classes of table 6-5 and the uni-domain baselines of table 5-1, built from
//! the thesis's two prime movers (table 5-4) so that every class faces the same task with
//! the same hardware.
//!
//! | class | sub-systems | arrangement | prime movers (scale) |
//! | --- | --- | --- | --- |
//! | FVA | force/motion (the FMA) | velocity summing through the 2-DOF gear train | motion at `g₁ = 0.007341` (≈136:1), force at `g₂ = −0.10111` (9.89:1) |
//! | FFA | dual fault-tolerant force/force | parallel (force summing) | two force motors at 9.89:1 |
//! | VVA | dual fault-tolerant motion/motion | series (velocity summing) | two motion motors at 136:1 |
//! | FfA | layered force/force | parallel, scales `ρ` apart | force motors at 9.89:1 (macro) and 0.718:1 (mini) |
//! | VvA | layered motion/motion | series, scales `ρ` apart | motion motors at 136:1 (macro) and 1873:1 (micro) |
//! | velocity generator | uni-domain (table 5-1) | single | motion motor at 136:1 |
//! | force generator | uni-domain (table 5-1) | single | force motor at 9.89:1 |
//!
//! The layered classes use one motor type at two gear scales `ρ = 13.77` apart (the FMA's
//! scale change), so that the difference from the FMA is the domain of the sub-systems, not
//! the scale: force generators stay at low ratios (backdrivable), velocity generators at
//! high ones (table 5-1).
//!
//! Table 6-5 lists FfA as "serial"; fmc builds it in parallel, as the thesis's own example
//! of layered force actuation (the parallel coupled micro-macro actuator, PaCMMA) is, and as
//! force/force summing works (eq. 6-5). Table 6-5 and section 5.1 call the FMA "parallel";
//! its differential sums velocities (eq. 5-5 is eq. 6-3 with scales), which is series
//! summing in the terms of section 6.4.2 — fmc models what the gear train does.

use serde::Serialize;

use crate::actuator::MultiInput;
use crate::control::{ControlConfig, DesignModel, Weighting};
use crate::envelope::{EnvelopeSpec, sweep};
use crate::error::FmaError;
use crate::gear::StarCompound;
use crate::params::PrimeMover;
use crate::sim::{AsBuilt, ModelKind, Run, SimConfig, simulate};
use crate::task::DeburringTask;
use fmc_criteria::envelope::EnvelopeGrid;

/// An actuator class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum ActuatorClass {
    /// Force/motion actuator (the FMA).
    Fva,
    /// Dual fault-tolerant force/force, parallel.
    Ffa,
    /// Dual fault-tolerant motion/motion, series.
    Vva,
    /// Layered force/force (mixed scales), parallel.
    FfaLayered,
    /// Layered motion/motion (mixed scales), series.
    VvaLayered,
    /// Uni-domain pure velocity generator, 136:1.
    VelocityGenerator,
    /// Uni-domain pure force generator, 9.89:1.
    ForceGenerator,
}

impl ActuatorClass {
    /// Every class, the FMA first.
    pub const ALL: [ActuatorClass; 7] = [
        ActuatorClass::Fva,
        ActuatorClass::Ffa,
        ActuatorClass::Vva,
        ActuatorClass::FfaLayered,
        ActuatorClass::VvaLayered,
        ActuatorClass::VelocityGenerator,
        ActuatorClass::ForceGenerator,
    ];

    /// The accepted names.
    pub const NAMES: &'static str = "FVA, FFA, VVA, FfA, VvA, velocity-generator, force-generator";

    /// The class's name (table 6-5's notation).
    pub fn name(self) -> &'static str {
        match self {
            ActuatorClass::Fva => "FVA",
            ActuatorClass::Ffa => "FFA",
            ActuatorClass::Vva => "VVA",
            ActuatorClass::FfaLayered => "FfA",
            ActuatorClass::VvaLayered => "VvA",
            ActuatorClass::VelocityGenerator => "velocity-generator",
            ActuatorClass::ForceGenerator => "force-generator",
        }
    }

    /// Parses a name (case-sensitive for FfA/VvA, which differ from FFA/VVA only in case).
    pub fn parse(name: &str) -> Result<ActuatorClass, FmaError> {
        ActuatorClass::ALL
            .into_iter()
            .find(|c| c.name() == name)
            .ok_or_else(|| FmaError::UnknownName {
                kind: "actuator class",
                name: name.to_string(),
                expected: Self::NAMES,
            })
    }

    /// A one-line description.
    pub fn description(self) -> &'static str {
        match self {
            ActuatorClass::Fva => {
                "force/motion: motion motor 136:1 + force motor 9.89:1, 2-DOF differential (velocity summing)"
            }
            ActuatorClass::Ffa => {
                "dual fault-tolerant: two force motors 9.89:1 in parallel (force summing)"
            }
            ActuatorClass::Vva => {
                "dual fault-tolerant: two motion motors 136:1 in series (velocity summing)"
            }
            ActuatorClass::FfaLayered => {
                "layered force: force motors 9.89:1 (macro) + 0.718:1 (mini) in parallel"
            }
            ActuatorClass::VvaLayered => {
                "layered motion: motion motors 136:1 (macro) + 1873:1 (micro) in series"
            }
            ActuatorClass::VelocityGenerator => "uni-domain: one motion motor at 136:1",
            ActuatorClass::ForceGenerator => "uni-domain: one force motor at 9.89:1",
        }
    }

    /// Whether the class has two equal prime movers for fault tolerance.
    pub fn is_fault_tolerant(self) -> bool {
        matches!(self, ActuatorClass::Ffa | ActuatorClass::Vva)
    }

    /// The actuator.
    pub fn build(self) -> Result<AnyActuator, FmaError> {
        let g = StarCompound::thesis().closed_form();
        let (m, f) = (PrimeMover::motion(), PrimeMover::force());
        let motion_scale = 1.0 / 136.0;
        let force_scale = 1.0 / 9.89;
        let rho = g.rho;
        Ok(match self {
            ActuatorClass::Fva => {
                AnyActuator::Series(MultiInput::velocity_summing([m, f], [g.g1, g.g2])?)
            }
            ActuatorClass::Vva => AnyActuator::Series(MultiInput::velocity_summing(
                [m.labelled("motion-a"), m.labelled("motion-b")],
                [motion_scale, motion_scale],
            )?),
            ActuatorClass::VvaLayered => AnyActuator::Series(MultiInput::velocity_summing(
                [m.labelled("macro"), m.labelled("micro")],
                [motion_scale, motion_scale / rho],
            )?),
            ActuatorClass::Ffa => AnyActuator::Parallel(MultiInput::force_summing(
                [f.labelled("force-a"), f.labelled("force-b")],
                [force_scale, force_scale],
            )?),
            ActuatorClass::FfaLayered => AnyActuator::Parallel(MultiInput::force_summing(
                [f.labelled("macro"), f.labelled("mini")],
                [force_scale, force_scale * rho],
            )?),
            ActuatorClass::VelocityGenerator => {
                AnyActuator::Single(MultiInput::velocity_summing([m], [motion_scale])?)
            }
            ActuatorClass::ForceGenerator => {
                AnyActuator::Single(MultiInput::velocity_summing([f], [force_scale])?)
            }
        })
    }

    /// The controller each class runs by default: the thesis's weighting for the FVA,
    /// least-norm speeds for the other series classes, least copper loss for the parallel
    /// ones; internal motion held (coupled model).
    pub fn default_control(self) -> ControlConfig {
        let mut c = ControlConfig::thesis_held();
        c.weighting = match self {
            ActuatorClass::Fva => Weighting::thesis(),
            ActuatorClass::Vva | ActuatorClass::VvaLayered => Weighting::Identity,
            ActuatorClass::Ffa | ActuatorClass::FfaLayered => Weighting::CopperLoss,
            ActuatorClass::VelocityGenerator | ActuatorClass::ForceGenerator => Weighting::Identity,
        };
        c
    }
}

/// An actuator of any class (the const-generic sizes made concrete).
#[derive(Debug, Clone, PartialEq)]
pub enum AnyActuator {
    /// Two prime movers, velocity summing (two coordinates).
    Series(MultiInput<2, 2>),
    /// Two prime movers, force summing (one coordinate).
    Parallel(MultiInput<2, 1>),
    /// One prime mover.
    Single(MultiInput<1, 1>),
}

impl AnyActuator {
    /// Number of prime movers.
    pub fn n_motors(&self) -> usize {
        match self {
            AnyActuator::Series(_) | AnyActuator::Parallel(_) => 2,
            AnyActuator::Single(_) => 1,
        }
    }

    /// Runs the task (see [`simulate`]).
    pub fn simulate(
        &self,
        model: ModelKind,
        built: &AsBuilt,
        design: &DesignModel,
        control: &ControlConfig,
        task: &DeburringTask,
        cfg: &SimConfig,
    ) -> Result<Run, FmaError> {
        match self {
            AnyActuator::Series(a) => simulate(a, model, built, design, control, task, cfg),
            AnyActuator::Parallel(a) => simulate(a, model, built, design, control, task, cfg),
            AnyActuator::Single(a) => simulate(a, model, built, design, control, task, cfg),
        }
    }

    /// Sweeps the torque–speed envelope (see [`sweep`]); `nominal` is the weighting of
    /// nominal operation (region C).
    pub fn envelope(
        &self,
        spec: &EnvelopeSpec,
        nominal: &Weighting,
        progress: Option<&(dyn Fn(usize) + Sync)>,
    ) -> Result<EnvelopeGrid, FmaError> {
        match self {
            AnyActuator::Series(a) => sweep(a, spec, nominal, progress),
            AnyActuator::Parallel(a) => sweep(a, spec, nominal, progress),
            AnyActuator::Single(a) => sweep(a, spec, nominal, progress),
        }
    }

    /// A grid spec that covers the actuator's attainable region (see
    /// [`EnvelopeSpec::covering`]).
    pub fn envelope_spec(&self, n_speed: usize, n_torque: usize) -> Result<EnvelopeSpec, FmaError> {
        match self {
            AnyActuator::Series(a) => EnvelopeSpec::covering(a, n_speed, n_torque),
            AnyActuator::Parallel(a) => EnvelopeSpec::covering(a, n_speed, n_torque),
            AnyActuator::Single(a) => EnvelopeSpec::covering(a, n_speed, n_torque),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_class_builds_and_parses() {
        for c in ActuatorClass::ALL {
            assert_eq!(ActuatorClass::parse(c.name()).unwrap(), c);
            let a = c.build().unwrap();
            assert!(a.n_motors() >= 1);
            assert!(!c.description().is_empty());
            assert!(c.default_control().validate().is_ok());
        }
        assert!(ActuatorClass::parse("fva").is_err());
        assert!(ActuatorClass::Ffa.is_fault_tolerant() && !ActuatorClass::Fva.is_fault_tolerant());
    }
}

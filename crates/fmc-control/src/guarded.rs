//! A guarded approach in front of any contact law (the first phases of figure 4-17), on
//! the phase machine of `fmc-task`.

use fmc_math::nalgebra::{Unit, Vector3, Vector6};
use fmc_task::{Phase, PhaseMachine, PhasePlan};

use crate::cartesian::{CartesianLaw, CartesianState};
use crate::error::ControlError;

/// Phase of a [`GuardedApproach`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ApproachPhase {
    /// Free motion toward the surface at the approach velocity (figure 4-17 (i)).
    Approach,
    /// In contact: the inner law runs (figure 4-17 (ii)-(iii)).
    Contact,
}

/// Moves at a constant approach velocity along `direction` until the force against the
/// motion exceeds `threshold` (contact detected), then hands over to the inner law (reset
/// at the hand-over, so no integral wound up during the approach).
///
/// The phases are those of `fmc-task`'s [`PhaseMachine`] (figure 4-17) with no transition
/// phase and an unbounded contact phase: it detects the contact from the normal force
/// `−F · d` and the machine's time is the sum of the control periods `dt`.
///
/// The thesis's experiments approach at 2.25 mm/s (0.15 mm per 15 Hz cycle, section 4.3.1),
/// 2.5 mm/s (section 4.4) and 1.25 mm/s (section 4.5).
#[derive(Debug, Clone)]
pub struct GuardedApproach<L> {
    direction: Unit<Vector3<f64>>,
    speed: f64,
    inner: L,
    machine: PhaseMachine,
    t: f64,
    cycles: u64,
    contact_cycle: Option<u64>,
}

impl<L: CartesianLaw> GuardedApproach<L> {
    /// Approach along `direction` at `speed` (m/s, `> 0`), contact when the wrench's force
    /// component against `direction` exceeds `threshold` (N, `> 0`).
    ///
    /// # Errors
    /// [`ControlError::InvalidParameter`].
    pub fn new(
        direction: Vector3<f64>,
        speed: f64,
        threshold: f64,
        inner: L,
    ) -> Result<Self, ControlError> {
        let valid = speed.is_finite()
            && speed > 0.0
            && threshold.is_finite()
            && threshold > 0.0
            && direction.iter().all(|x| x.is_finite());
        if !valid || direction.norm() < 1e-12 {
            return Err(ControlError::InvalidParameter {
                what: "approach",
                reason: "direction non-zero, speed and threshold > 0",
            });
        }
        let plan = PhasePlan {
            contact_threshold: threshold,
            transition_time: 0.0,
            contact_time: f64::INFINITY,
            retract_distance: f64::INFINITY,
            loss_threshold: 0.0,
        };
        Ok(Self {
            direction: Unit::new_normalize(direction),
            speed,
            inner,
            machine: PhaseMachine::new(plan),
            t: 0.0,
            cycles: 0,
            contact_cycle: None,
        })
    }

    /// The phase.
    pub fn phase(&self) -> ApproachPhase {
        match self.machine.phase() {
            Phase::Approach => ApproachPhase::Approach,
            _ => ApproachPhase::Contact,
        }
    }

    /// The phase machine (its contact time is in seconds since the first step).
    pub fn machine(&self) -> &PhaseMachine {
        &self.machine
    }

    /// The cycle (0-based count of `step` calls) at which contact was detected.
    pub fn contact_cycle(&self) -> Option<u64> {
        self.contact_cycle
    }

    /// The inner law.
    pub fn inner_mut(&mut self) -> &mut L {
        &mut self.inner
    }
}

impl<L: CartesianLaw> CartesianLaw for GuardedApproach<L> {
    fn step(&mut self, s: &CartesianState) -> Result<Vector6<f64>, ControlError> {
        let k = self.cycles;
        let t = self.t;
        self.cycles += 1;
        self.t += s.dt;
        if self.machine.phase() == Phase::Approach {
            let f = Vector3::new(s.wrench[0], s.wrench[1], s.wrench[2]);
            if self.machine.update(t, -f.dot(&self.direction), 0.0) == Phase::Approach {
                let d = self.direction.into_inner() * (self.speed * s.dt);
                return Ok(Vector6::new(d.x, d.y, d.z, 0.0, 0.0, 0.0));
            }
            self.contact_cycle = Some(k);
            self.inner.reset();
        }
        self.inner.step(s)
    }

    fn reset(&mut self) {
        self.machine.reset();
        self.t = 0.0;
        self.cycles = 0;
        self.contact_cycle = None;
        self.inner.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cartesian::CompliantControl;
    use fmc_math::Pose;

    #[test]
    fn approaches_then_hands_over_on_contact() {
        let inner = CompliantControl::new(
            Vector6::repeat(1e-3),
            Vector6::new(0.0, 0.0, 5.0, 0.0, 0.0, 0.0),
        )
        .unwrap();
        let mut g = GuardedApproach::new(-Vector3::z(), 2.25e-3, 1.0, inner).unwrap();
        let st = |fz: f64| CartesianState {
            wrench: Vector6::new(0.0, 0.0, fz, 0.0, 0.0, 0.0),
            pose: Pose::IDENTITY,
            dt: 1.0 / 15.0,
        };
        let du = g.step(&st(0.0)).unwrap();
        assert!((du[2] + 0.15e-3).abs() < 1e-12);
        assert_eq!(g.phase(), ApproachPhase::Approach);
        let du = g.step(&st(3.0)).unwrap();
        assert_eq!(g.phase(), ApproachPhase::Contact);
        assert_eq!(g.contact_cycle(), Some(1));
        assert_eq!(g.machine().contact_time(), Some(1.0 / 15.0));
        assert!((du[2] + 2e-3).abs() < 1e-12); // inner law: 1e-3 * (3 - 5)
        // Stays in contact whatever the force does; reset starts a new approach.
        g.step(&st(0.0)).unwrap();
        assert_eq!(g.phase(), ApproachPhase::Contact);
        g.reset();
        assert_eq!(g.phase(), ApproachPhase::Approach);
        assert_eq!(g.contact_cycle(), None);
    }
}

//! The contact-task phases of figure 4-17 as a state machine with contact detection.

/// A phase of figure 4-17.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// (i) Unconstrained motion toward the surface at the approach velocity.
    Approach,
    /// (ii) Contact transition: the force law runs with reduced gain (impact damping).
    Transition,
    /// (iii) Controlled contact under force control.
    Contact,
    /// (iv) Retract: free-space motion away from the surface.
    Retract,
    /// Finished.
    Done,
}

impl Phase {
    /// A short name for reports.
    pub fn name(self) -> &'static str {
        match self {
            Self::Approach => "approach",
            Self::Transition => "transition",
            Self::Contact => "contact",
            Self::Retract => "retract",
            Self::Done => "done",
        }
    }
}

/// Parameters of the phase machine (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhasePlan {
    /// Contact is detected when the force against the approach direction exceeds this, N.
    pub contact_threshold: f64,
    /// Length of the transition phase, s (0: none).
    pub transition_time: f64,
    /// Time in controlled contact before retracting, s (`f64::INFINITY`: never).
    pub contact_time: f64,
    /// Retract distance, m.
    pub retract_distance: f64,
    /// Contact is lost (back to approach) when the force falls below this, N, during
    /// the transition (a bounce).
    pub loss_threshold: f64,
}

/// The state machine: feed it the time, the contact force along the approach normal and the
/// distance retracted; it says which phase the task is in.
#[derive(Debug, Clone)]
pub struct PhaseMachine {
    plan: PhasePlan,
    phase: Phase,
    since: f64,
    contact_at: Option<f64>,
}

impl PhaseMachine {
    /// Starts in [`Phase::Approach`].
    pub fn new(plan: PhasePlan) -> Self {
        Self {
            plan,
            phase: Phase::Approach,
            since: 0.0,
            contact_at: None,
        }
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// The parameters.
    pub fn plan(&self) -> PhasePlan {
        self.plan
    }

    /// Back to [`Phase::Approach`] with no contact recorded, as [`PhaseMachine::new`].
    pub fn reset(&mut self) {
        *self = Self::new(self.plan);
    }

    /// When contact was first detected.
    pub fn contact_time(&self) -> Option<f64> {
        self.contact_at
    }

    /// Time since contact (the `t_c` of eq. 4-12), 0 before contact.
    pub fn time_since_contact(&self, t: f64) -> f64 {
        self.contact_at.map_or(0.0, |c| (t - c).max(0.0))
    }

    /// Advances the machine. `normal_force` is the force pushing back against the approach
    /// (N, positive in contact); `retracted` is the distance moved away since retract began.
    pub fn update(&mut self, t: f64, normal_force: f64, retracted: f64) -> Phase {
        let p = self.plan;
        let next = match self.phase {
            Phase::Approach if normal_force > p.contact_threshold => {
                if self.contact_at.is_none() {
                    self.contact_at = Some(t);
                }
                if p.transition_time > 0.0 {
                    Phase::Transition
                } else {
                    Phase::Contact
                }
            }
            Phase::Transition if normal_force < p.loss_threshold => Phase::Approach,
            Phase::Transition if t - self.since >= p.transition_time => Phase::Contact,
            Phase::Contact if t - self.since >= p.contact_time => Phase::Retract,
            Phase::Retract if retracted >= p.retract_distance => Phase::Done,
            other => other,
        };
        if next != self.phase {
            self.phase = next;
            self.since = t;
        }
        self.phase
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_through_the_four_phases_of_figure_4_17() {
        let mut m = PhaseMachine::new(PhasePlan {
            contact_threshold: 1.0,
            transition_time: 0.5,
            contact_time: 2.0,
            retract_distance: 0.01,
            loss_threshold: 0.1,
        });
        assert_eq!(m.update(0.0, 0.0, 0.0), Phase::Approach);
        assert_eq!(m.update(1.0, 2.0, 0.0), Phase::Transition);
        assert_eq!(m.contact_time(), Some(1.0));
        assert_eq!(m.update(1.2, 3.0, 0.0), Phase::Transition);
        assert_eq!(m.update(1.5, 3.0, 0.0), Phase::Contact);
        assert!((m.time_since_contact(2.0) - 1.0).abs() < 1e-12);
        assert_eq!(m.update(3.5, 3.0, 0.0), Phase::Retract);
        assert_eq!(m.update(3.6, 0.0, 0.005), Phase::Retract);
        assert_eq!(m.update(3.7, 0.0, 0.011), Phase::Done);
        assert_eq!(m.phase().name(), "done");
        m.reset();
        assert_eq!(m.phase(), Phase::Approach);
        assert_eq!(m.contact_time(), None);
        assert_eq!(m.plan().contact_threshold, 1.0);
    }
}

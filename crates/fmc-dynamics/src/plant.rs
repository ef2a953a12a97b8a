//! A rigid-body arm as a simulated plant.

use core::borrow::Borrow;

use fmc_kinematics::Chain;

use crate::data::DynamicsData;
use crate::error::DynamicsError;
use crate::forward::forward_dynamics;
use crate::friction::Friction;
use crate::integrate::MechanicalSystem;

/// The arm of a [`Chain`] driven by joint torques, with per-joint friction: a
/// [`MechanicalSystem`] whose acceleration is the forward dynamics of
/// `τ_applied − F(q̇)`. The applied torques are held constant between calls to
/// [`ArmPlant::set_torques`] (a zero-order hold, as a controller's output).
///
/// The plant holds its chain as any `C: Borrow<Chain>`: borrowed (`ArmPlant<&Chain>`, for
/// a simulation in one scope) or shared (`ArmPlant<Arc<Chain>>`, for a plant that lives in
/// a longer-lived simulator).
#[derive(Debug, Clone)]
pub struct ArmPlant<C: Borrow<Chain>> {
    chain: C,
    data: DynamicsData,
    torques: Vec<f64>,
    friction: Vec<Friction>,
    net: Vec<f64>,
}

impl<C: Borrow<Chain>> ArmPlant<C> {
    /// A frictionless plant with zero applied torques.
    pub fn new(chain: C) -> ArmPlant<C> {
        let n = chain.borrow().dof();
        let data = DynamicsData::new(chain.borrow());
        ArmPlant {
            chain,
            data,
            torques: vec![0.0; n],
            friction: vec![Friction::none(); n],
            net: vec![0.0; n],
        }
    }

    /// Sets the friction model of every joint.
    ///
    /// # Panics
    /// If `friction.len()` differs from the DOF.
    pub fn set_friction(&mut self, friction: &[Friction]) {
        assert_eq!(
            friction.len(),
            self.chain().dof(),
            "one friction model per joint"
        );
        self.friction.copy_from_slice(friction);
    }

    /// Sets the applied joint torques (N·m or N), refusing non-finite values.
    ///
    /// # Errors
    /// [`DynamicsError::NotFinite`] naming the first non-finite torque (the held torques
    /// are then unchanged).
    ///
    /// # Panics
    /// If `tau.len()` differs from the DOF.
    pub fn set_torques(&mut self, tau: &[f64]) -> Result<(), DynamicsError> {
        assert_eq!(tau.len(), self.chain().dof(), "one torque per joint");
        if let Some(i) = tau.iter().position(|x| !x.is_finite()) {
            return Err(DynamicsError::NotFinite {
                what: "tau",
                index: i,
            });
        }
        self.torques.copy_from_slice(tau);
        Ok(())
    }

    /// The dynamics workspace (e.g. for energies at the current state).
    pub fn data_mut(&mut self) -> &mut DynamicsData {
        &mut self.data
    }

    /// The chain.
    pub fn chain(&self) -> &Chain {
        self.chain.borrow()
    }
}

impl<C: Borrow<Chain>> MechanicalSystem for ArmPlant<C> {
    fn dof(&self) -> usize {
        self.chain().dof()
    }

    fn acceleration(
        &mut self,
        _t: f64,
        q: &[f64],
        qd: &[f64],
        qdd: &mut [f64],
    ) -> Result<(), DynamicsError> {
        for i in 0..self.net.len() {
            self.net[i] = self.torques[i] - self.friction[i].torque(qd[i]);
        }
        let a = forward_dynamics(self.chain.borrow(), &mut self.data, q, qd, &self.net)?;
        qdd.copy_from_slice(a.as_slice());
        Ok(())
    }
}

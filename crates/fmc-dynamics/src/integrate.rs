//! Fixed-step integrators over small system traits, so plants and controllers can be
//! simulated.
//!
//! * [`OdeSystem`]: any first-order system `ẋ = f(t, x)`; integrated by [`Rk4`] (the
//!   classic fourth-order Runge-Kutta of OSCAR's `RRRungeKutta`).
//! * [`MechanicalSystem`]: a second-order system `q̈ = a(t, q, q̇)`; integrated by
//!   [`SemiImplicitEuler`] (`q̇ += a dt`, then `q += q̇ dt`: symplectic, first order) or by
//!   [`Rk4`] through [`Mechanical`], which views it as a first-order system with state
//!   `x = [q; q̇]`.
//!
//! Integrators own their stage buffers, sized at construction; a step allocates nothing.

use crate::error::DynamicsError;

/// A first-order system `ẋ = f(t, x)`.
pub trait OdeSystem {
    /// Dimension of the state.
    fn dim(&self) -> usize;
    /// Writes `f(t, x)` into `dxdt`. Fails (e.g. on a non-finite input) with a typed error.
    fn derivative(&mut self, t: f64, x: &[f64], dxdt: &mut [f64]) -> Result<(), DynamicsError>;
}

/// A second-order (mechanical) system `q̈ = a(t, q, q̇)`.
pub trait MechanicalSystem {
    /// Number of generalised coordinates.
    fn dof(&self) -> usize;
    /// Writes the accelerations at `(t, q, q̇)` into `qdd`.
    fn acceleration(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        qdd: &mut [f64],
    ) -> Result<(), DynamicsError>;
}

/// A [`MechanicalSystem`] seen as an [`OdeSystem`] with state `x = [q; q̇]`.
pub struct Mechanical<'a, S: MechanicalSystem>(pub &'a mut S);

impl<S: MechanicalSystem> OdeSystem for Mechanical<'_, S> {
    fn dim(&self) -> usize {
        2 * self.0.dof()
    }
    fn derivative(&mut self, t: f64, x: &[f64], dxdt: &mut [f64]) -> Result<(), DynamicsError> {
        let n = self.0.dof();
        let (q, qd) = x.split_at(n);
        let (dq, dqd) = dxdt.split_at_mut(n);
        dq.copy_from_slice(qd);
        self.0.acceleration(t, q, qd, dqd)
    }
}

/// The classic fourth-order Runge-Kutta method with a fixed step.
#[derive(Debug, Clone)]
pub struct Rk4 {
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    tmp: Vec<f64>,
    state: Vec<f64>,
}

impl Rk4 {
    /// An integrator for states of dimension `dim` (allocates its stage buffers once).
    pub fn new(dim: usize) -> Rk4 {
        Rk4 {
            k1: vec![0.0; dim],
            k2: vec![0.0; dim],
            k3: vec![0.0; dim],
            k4: vec![0.0; dim],
            tmp: vec![0.0; dim],
            state: vec![0.0; dim],
        }
    }

    /// Advances `x` from `t` to `t + dt` in place.
    ///
    /// # Panics
    /// If `x` or the system's dimension differs from the integrator's.
    pub fn step<S: OdeSystem + ?Sized>(
        &mut self,
        sys: &mut S,
        t: f64,
        x: &mut [f64],
        dt: f64,
    ) -> Result<(), DynamicsError> {
        let n = self.k1.len();
        assert!(x.len() == n && sys.dim() == n, "state dimension mismatch");
        check_step(dt)?;
        sys.derivative(t, x, &mut self.k1)?;
        for i in 0..n {
            self.tmp[i] = x[i] + 0.5 * dt * self.k1[i];
        }
        sys.derivative(t + 0.5 * dt, &self.tmp, &mut self.k2)?;
        for i in 0..n {
            self.tmp[i] = x[i] + 0.5 * dt * self.k2[i];
        }
        sys.derivative(t + 0.5 * dt, &self.tmp, &mut self.k3)?;
        for i in 0..n {
            self.tmp[i] = x[i] + dt * self.k3[i];
        }
        sys.derivative(t + dt, &self.tmp, &mut self.k4)?;
        for i in 0..n {
            x[i] += dt / 6.0 * (self.k1[i] + 2.0 * self.k2[i] + 2.0 * self.k3[i] + self.k4[i]);
        }
        Ok(())
    }

    /// Advances a mechanical system's `(q, q̇)` by one step (RK4 on `[q; q̇]`). The
    /// integrator must have been made for dimension `2 N`.
    pub fn step_mechanical<S: MechanicalSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        q: &mut [f64],
        qd: &mut [f64],
        dt: f64,
    ) -> Result<(), DynamicsError> {
        let n = sys.dof();
        assert!(
            q.len() == n && qd.len() == n && self.k1.len() == 2 * n,
            "dimension mismatch"
        );
        // The packed state lives in its own buffer, moved out for the step (no allocation).
        let mut x = core::mem::take(&mut self.state);
        x[..n].copy_from_slice(q);
        x[n..].copy_from_slice(qd);
        let result = self.step(&mut Mechanical(sys), t, &mut x, dt);
        if result.is_ok() {
            q.copy_from_slice(&x[..n]);
            qd.copy_from_slice(&x[n..]);
        }
        self.state = x;
        result
    }
}

fn check_step(dt: f64) -> Result<(), DynamicsError> {
    if dt.is_finite() && dt > 0.0 {
        Ok(())
    } else {
        Err(DynamicsError::InvalidParameter {
            name: "dt",
            reason: "the step must be finite and positive",
        })
    }
}

/// Semi-implicit (symplectic) Euler for mechanical systems: `q̇ ← q̇ + a(t, q, q̇) dt`,
/// then `q ← q + q̇ dt`. First order, but it keeps the energy of conservative systems
/// bounded over long runs, where explicit Euler drifts.
#[derive(Debug, Clone)]
pub struct SemiImplicitEuler {
    qdd: Vec<f64>,
}

impl SemiImplicitEuler {
    /// An integrator for `dof` coordinates.
    pub fn new(dof: usize) -> SemiImplicitEuler {
        SemiImplicitEuler {
            qdd: vec![0.0; dof],
        }
    }

    /// Advances `(q, q̇)` from `t` to `t + dt` in place.
    pub fn step<S: MechanicalSystem>(
        &mut self,
        sys: &mut S,
        t: f64,
        q: &mut [f64],
        qd: &mut [f64],
        dt: f64,
    ) -> Result<(), DynamicsError> {
        let n = self.qdd.len();
        assert!(
            q.len() == n && qd.len() == n && sys.dof() == n,
            "dimension mismatch"
        );
        check_step(dt)?;
        sys.acceleration(t, q, qd, &mut self.qdd)?;
        for i in 0..n {
            qd[i] += self.qdd[i] * dt;
            q[i] += qd[i] * dt;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit harmonic oscillator q̈ = −q.
    struct Oscillator;
    impl MechanicalSystem for Oscillator {
        fn dof(&self) -> usize {
            1
        }
        fn acceleration(
            &mut self,
            _t: f64,
            q: &[f64],
            _qd: &[f64],
            qdd: &mut [f64],
        ) -> Result<(), DynamicsError> {
            qdd[0] = -q[0];
            Ok(())
        }
    }

    #[test]
    fn rk4_is_fourth_order_on_the_oscillator() {
        let err = |dt: f64| {
            let mut rk = Rk4::new(2);
            let (mut q, mut qd) = ([1.0], [0.0]);
            let steps = (1.0 / dt).round() as usize;
            for k in 0..steps {
                rk.step_mechanical(&mut Oscillator, k as f64 * dt, &mut q, &mut qd, dt)
                    .unwrap();
            }
            (q[0] - 1.0f64.cos()).abs()
        };
        let ratio = err(0.02) / err(0.01);
        assert!((ratio - 16.0).abs() < 1.0, "error ratio {ratio}");
    }

    #[test]
    fn rk4_on_a_first_order_system_matches_step_mechanical() {
        let dt = 0.05;
        let mut a = Rk4::new(2);
        let mut b = Rk4::new(2);
        let mut x = [1.0, 0.0];
        let (mut q, mut qd) = ([1.0], [0.0]);
        for k in 0..40 {
            a.step(&mut Mechanical(&mut Oscillator), k as f64 * dt, &mut x, dt)
                .unwrap();
            b.step_mechanical(&mut Oscillator, k as f64 * dt, &mut q, &mut qd, dt)
                .unwrap();
        }
        assert!((x[0] - q[0]).abs() < 1e-14 && (x[1] - qd[0]).abs() < 1e-14);
    }

    #[test]
    fn semi_implicit_euler_keeps_oscillator_energy_bounded() {
        let dt = 0.01;
        let mut e = SemiImplicitEuler::new(1);
        let (mut q, mut qd) = ([1.0], [0.0]);
        let mut worst: f64 = 0.0;
        for k in 0..100_000 {
            e.step(&mut Oscillator, k as f64 * dt, &mut q, &mut qd, dt)
                .unwrap();
            let energy = 0.5 * (q[0] * q[0] + qd[0] * qd[0]);
            worst = worst.max((energy - 0.5).abs());
        }
        assert!(worst < 0.01, "energy error {worst}");
    }

    #[test]
    fn bad_step_is_an_error() {
        let mut rk = Rk4::new(2);
        let mut x = [0.0, 0.0];
        assert!(
            rk.step(&mut Mechanical(&mut Oscillator), 0.0, &mut x, f64::NAN)
                .is_err()
        );
        assert!(
            rk.step(&mut Mechanical(&mut Oscillator), 0.0, &mut x, -1.0)
                .is_err()
        );
    }
}

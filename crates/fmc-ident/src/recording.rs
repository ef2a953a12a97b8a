//! Recorded runs: joint positions and torques over time (from the arm, or from the
//! simulated rigid-body arm), and how they become identification data.
//!
//! CSV layout: a header `t,q1,…,qN,tau1,…,tauN` (any names; the first column is time in
//! s, then `N` positions in rad, then `N` torques in N·m), one row per sample at a
//! constant rate. Speeds and accelerations are not measured:
//! [`RecordedRun::to_dataset_filtered`] low-passes positions and torques with zero-phase
//! filters (a second-order Butterworth run forward and backward, so no lag; the torques'
//! cut-off may be higher, to keep friction's steps at speed reversals) and differentiates
//! the positions by central differences, then drops the ends the filter has not settled
//! on and decimates.
//!
//! A recording of `fmc run --record` (MCAP) is not a source: it holds joint positions
//! (`/fmc/joints`) but no joint torques, currents or efforts.

use fmc_dynamics::ArmPlant;
use fmc_dynamics::{DynamicsData, MechanicalSystem, Rk4, rnea};

use crate::estimate::{Dataset, DynamicsIdentError, IdentifiedArm};
use crate::excitation::FourierTrajectory;
use fmc_signal::SplitMix64;

/// A recorded run.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedRun {
    /// Joints.
    pub n: usize,
    /// Sample times, s (constant step).
    pub t: Vec<f64>,
    /// Joint positions, sample-major, rad.
    pub q: Vec<f64>,
    /// Joint torques, sample-major, N·m.
    pub tau: Vec<f64>,
}

/// Sensor noise of the simulated arm: standard deviations of white Gaussian noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorNoise {
    /// On each joint position, rad.
    pub position: f64,
    /// On each joint torque, N·m.
    pub torque: f64,
}

impl RecordedRun {
    /// Reads a CSV recording with `n` joints.
    ///
    /// # Errors
    /// [`DynamicsIdentError::Data`] naming the line of a malformed row.
    pub fn from_csv(text: &str, n: usize) -> Result<RecordedRun, DynamicsIdentError> {
        let mut rec = RecordedRun {
            n,
            t: Vec::new(),
            q: Vec::new(),
            tau: Vec::new(),
        };
        for (line_no, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            let values: Result<Vec<f64>, _> = fields.iter().map(|f| f.parse::<f64>()).collect();
            let Ok(values) = values else {
                if rec.t.is_empty() {
                    continue; // the header
                }
                return Err(DynamicsIdentError::Data(format!(
                    "line {}: not a row of numbers",
                    line_no + 1
                )));
            };
            if values.len() != 1 + 2 * n {
                return Err(DynamicsIdentError::Data(format!(
                    "line {}: {} columns, expected 1 + 2·{n} (t, q1..q{n}, tau1..tau{n})",
                    line_no + 1,
                    values.len()
                )));
            }
            rec.t.push(values[0]);
            rec.q.extend_from_slice(&values[1..=n]);
            rec.tau.extend_from_slice(&values[1 + n..]);
        }
        Ok(rec)
    }

    /// The recording as CSV (the layout [`RecordedRun::from_csv`] reads).
    pub fn to_csv(&self) -> String {
        let mut s = String::from("t");
        for i in 1..=self.n {
            s.push_str(&format!(",q{i}"));
        }
        for i in 1..=self.n {
            s.push_str(&format!(",tau{i}"));
        }
        s.push('\n');
        for k in 0..self.t.len() {
            s.push_str(&format!("{:?}", self.t[k]));
            for v in self.q[k * self.n..(k + 1) * self.n]
                .iter()
                .chain(&self.tau[k * self.n..(k + 1) * self.n])
            {
                s.push_str(&format!(",{v:?}"));
            }
            s.push('\n');
        }
        s
    }

    /// Identification data: filtered at `cutoff_hz`, differentiated, `trim` seconds dropped
    /// at each end, every `decimate`-th sample kept.
    ///
    /// # Errors
    /// [`DynamicsIdentError::Data`] when there are too few samples or the time step is not
    /// constant and positive.
    pub fn to_dataset(
        &self,
        cutoff_hz: f64,
        trim: f64,
        decimate: usize,
    ) -> Result<Dataset, DynamicsIdentError> {
        self.to_dataset_filtered(cutoff_hz, cutoff_hz, trim, decimate)
    }

    /// [`RecordedRun::to_dataset`] with the torques low-passed at `torque_cutoff_hz` and the
    /// positions at `position_cutoff_hz`. Both filters are zero-phase, so the two differ
    /// only in gain, which is within 1e-4 of 1 below a fifth of the lower cut-off: a
    /// higher torque cut-off keeps the fast torque steps of Coulomb friction at speed
    /// reversals where the regressor's friction columns (of the filtered speeds) put them.
    ///
    /// # Errors
    /// As [`RecordedRun::to_dataset`].
    pub fn to_dataset_filtered(
        &self,
        position_cutoff_hz: f64,
        torque_cutoff_hz: f64,
        trim: f64,
        decimate: usize,
    ) -> Result<Dataset, DynamicsIdentError> {
        let m = self.t.len();
        if m < 10 {
            return Err(DynamicsIdentError::Data(format!("{m} samples are too few")));
        }
        let dt = (self.t[m - 1] - self.t[0]) / (m - 1) as f64;
        if dt.is_nan()
            || dt <= 0.0
            || self
                .t
                .windows(2)
                .any(|w| ((w[1] - w[0]) - dt).abs() > 1e-6 * dt.max(1e-9))
        {
            return Err(DynamicsIdentError::Data(
                "the time step is not constant and positive".into(),
            ));
        }
        let n = self.n;
        let column = |v: &[f64], i: usize| (0..m).map(|k| v[k * n + i]).collect::<Vec<f64>>();
        let mut qf = Vec::with_capacity(n);
        let mut tf = Vec::with_capacity(n);
        for i in 0..n {
            qf.push(zero_phase_lowpass(
                &column(&self.q, i),
                dt,
                position_cutoff_hz,
            ));
            tf.push(zero_phase_lowpass(
                &column(&self.tau, i),
                dt,
                torque_cutoff_hz,
            ));
        }
        let skip = ((trim / dt).ceil() as usize).max(1);
        if 2 * skip + 1 >= m {
            return Err(DynamicsIdentError::Data(
                "the recording is shorter than the trimmed ends".into(),
            ));
        }
        let mut data = Dataset::new(n);
        let (mut q, mut qd, mut qdd, mut tau) =
            (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let mut k = skip;
        while k < m - skip {
            for i in 0..n {
                let x = &qf[i];
                q[i] = x[k];
                qd[i] = (x[k + 1] - x[k - 1]) / (2.0 * dt);
                qdd[i] = (x[k + 1] - 2.0 * x[k] + x[k - 1]) / (dt * dt);
                tau[i] = tf[i][k];
            }
            data.push(&q, &qd, &qdd, &tau);
            k += decimate.max(1);
        }
        Ok(data)
    }
}

/// A second-order Butterworth low-pass run forward and backward (zero phase), its state
/// started at the first sample so a signal that starts away from zero has no transient.
pub fn zero_phase_lowpass(x: &[f64], dt: f64, cutoff_hz: f64) -> Vec<f64> {
    let wc = (std::f64::consts::PI * cutoff_hz * dt).tan();
    let k = wc * wc;
    let sq = std::f64::consts::SQRT_2 * wc;
    let norm = 1.0 / (1.0 + sq + k);
    let (b0, b1, b2) = (k * norm, 2.0 * k * norm, k * norm);
    let (a1, a2) = (2.0 * (k - 1.0) * norm, (1.0 - sq + k) * norm);
    let pass = |x: &[f64]| -> Vec<f64> {
        let mut y = Vec::with_capacity(x.len());
        let (mut x1, mut x2, mut y1, mut y2) = (x[0], x[0], x[0], x[0]);
        for &xi in x {
            let yi = b0 * xi + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
            x2 = x1;
            x1 = xi;
            y2 = y1;
            y1 = yi;
            y.push(yi);
        }
        y
    };
    let mut y = pass(x);
    y.reverse();
    let mut z = pass(&y);
    z.reverse();
    z
}

/// Runs the simulated rigid-body arm `truth` along `trajectory` for `duration` s: RK4 at
/// step `dt` on the forward dynamics with the arm's friction, driven by a computed-torque
/// controller of the true model,
/// `τ = M(q) (q̈_r + kp (q_r − q) + kd (q̇_r − q̇)) + h(q, q̇) + F(q̇_r)` (one RNEA call at
/// the measured state), so the tracking error obeys `ë + kd ė + kp e ≈ 0` on every joint
/// whatever the arm's inertia and gravity load (`kp` in 1/s², `kd` in 1/s). The friction
/// is fed forward at the reference speed: fed back at the measured one, its steep slope
/// at a speed reversal (`Fc / v_ε`) over a light wrist's inertia makes the held torque
/// chatter from step to step. Records the
/// positions and the applied torques every step, each with the sensor noise (seeded). The
/// torque is held over each step; the one recorded at a step's start is the mean of the
/// values held before and after it, which is what the second difference of the positions
/// there responds to (recording the new value alone would put the torques half a step
/// ahead of the motion: a bias of `τ̇ dt / 2` in every sample).
///
/// A joint PD in N·m/rad plus the trajectory's feed-forward does not do: on a 7-joint arm
/// the shoulder's gravity stiffness exceeds a PD gain that is stable on the light wrist,
/// the arm falls away from the trajectory (errors of a radian) and the run is no longer
/// the band-limited excitation the filters assume.
///
/// # Errors
/// [`DynamicsIdentError::Data`] if the forward dynamics fails (a singular mass matrix).
#[allow(clippy::too_many_arguments)]
pub fn simulate_run(
    truth: &IdentifiedArm,
    trajectory: &FourierTrajectory,
    duration: f64,
    dt: f64,
    kp_per_s2: f64,
    kd_per_s: f64,
    noise: SensorNoise,
    seed: u64,
) -> Result<RecordedRun, DynamicsIdentError> {
    let n = truth.chain.dof();
    let mut plant = ArmPlant::new(&truth.chain);
    plant.set_friction(&truth.friction);
    let mut rk4 = Rk4::new(2 * n);
    let mut dynamics = DynamicsData::new(&truth.chain);
    let (mut qr, mut qdr, mut qddr) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    trajectory.evaluate(0.0, &mut qr, &mut qdr, &mut qddr);
    let (mut q, mut qd) = (qr.clone(), qdr.clone());
    let mut tau = vec![0.0; n];
    let mut command = vec![0.0; n];
    let mut held = vec![0.0; n];
    let mut rng = SplitMix64::new(seed);
    let steps = (duration / dt).round() as usize;
    let mut rec = RecordedRun {
        n,
        t: Vec::with_capacity(steps + 1),
        q: Vec::with_capacity((steps + 1) * n),
        tau: Vec::with_capacity((steps + 1) * n),
    };
    for step in 0..=steps {
        let t = step as f64 * dt;
        trajectory.evaluate(t, &mut qr, &mut qdr, &mut qddr);
        for i in 0..n {
            command[i] = qddr[i] + kp_per_s2 * (qr[i] - q[i]) + kd_per_s * (qdr[i] - qd[i]);
        }
        let ff = rnea(&truth.chain, &mut dynamics, &q, &qd, &command);
        for i in 0..n {
            tau[i] = ff[i] + truth.friction[i].torque(qdr[i]);
        }
        if step == 0 {
            held.copy_from_slice(&tau);
        }
        rec.t.push(t);
        for i in 0..n {
            rec.q.push(q[i] + noise.position * rng.gaussian());
        }
        // The torque is held over each step, so at a sample instant it steps from the
        // previous step's value to this one's; the mean of the two is the torque the
        // positions' central differences see (the held value alone lags by half a step).
        for i in 0..n {
            rec.tau
                .push(0.5 * (held[i] + tau[i]) + noise.torque * rng.gaussian());
        }
        held.copy_from_slice(&tau);
        if step == steps {
            break;
        }
        plant
            .set_torques(&tau)
            .map_err(|e| DynamicsIdentError::Data(format!("simulated arm: {e}")))?;
        debug_assert_eq!(plant.dof(), n);
        rk4.step_mechanical(&mut plant, t, &mut q, &mut qd, dt)
            .map_err(|e| DynamicsIdentError::Data(format!("simulated arm: {e}")))?;
    }
    Ok(rec)
}

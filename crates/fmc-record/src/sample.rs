//! [`CycleSample`]: what one control cycle hands the recorder (SI, fixed size, `Copy`).

/// Joints a sample carries (arms with more are recorded to their first `MAX_JOINTS`).
pub const MAX_JOINTS: usize = 16;

/// One control cycle, as the loop saw and commanded it. Every field is a plain value so
/// that a sample moves into the recorder's queue without allocating. Values that a cycle
/// does not have are `NaN` (written as JSON `null`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleSample {
    /// The cycle's index from the start of the run.
    pub cycle: u64,
    /// Time of the cycle from the start of the run, s (the cell's clock: simulated time
    /// on simulated cells).
    pub t_s: f64,
    /// The task phase the cycle ran (index into [`crate::RunInfo::phases`]; one past the
    /// end: done).
    pub phase: u16,
    /// The processed wrench the law saw: base-aligned (eq. 4-1), `[Fx, Fy, Fz, τx, τy, τz]`,
    /// N and N·m.
    pub wrench: [f64; 6],
    /// The newest fresh sample as the sensor sent it: its own frame, before bias, filters
    /// and transform, N and N·m (`NaN`: not available).
    pub wrench_sensor: [f64; 6],
    /// The commanded tool position in the base frame, m.
    pub position_m: [f64; 3],
    /// The commanded tool orientation, a unit quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
    /// The displacement commanded this cycle `Δu = [Δp; Δθ]`, m and rad.
    pub du: [f64; 6],
    /// The commanded tool twist `Δu / T`, m/s and rad/s.
    pub twist: [f64; 6],
    /// The force reference along the contact normal, N.
    pub reference_n: f64,
    /// The normal force used for the metrics, N (the true contact force of a simulated
    /// world, the measured one on hardware).
    pub normal_force_n: f64,
    /// The true tool position of a simulated world, m (`NaN` on hardware).
    pub true_position_m: [f64; 3],
    /// Number of joints in `q_*` (at most [`MAX_JOINTS`]).
    pub dof: u8,
    /// The joint command sent this cycle, rad (m for prismatic joints).
    pub q_commanded: [f64; MAX_JOINTS],
    /// The joints measured this cycle, rad.
    pub q_measured: [f64; MAX_JOINTS],
    /// Whether the sensor gave no fresh sample this cycle (no motion commanded).
    pub held: bool,
    /// The supervisor's stop reason once it has stopped (its code), else `None`.
    pub stopped: Option<&'static str>,
    /// Time the cycle's work took on the cell's clock, s.
    pub busy_s: f64,
}

impl CycleSample {
    /// A sample for cycle `cycle` at `t_s` with every measured value `NaN`, no joints,
    /// identity orientation.
    pub fn new(cycle: u64, t_s: f64) -> Self {
        Self {
            cycle,
            t_s,
            phase: 0,
            wrench: [f64::NAN; 6],
            wrench_sensor: [f64::NAN; 6],
            position_m: [f64::NAN; 3],
            orientation: [0.0, 0.0, 0.0, 1.0],
            du: [f64::NAN; 6],
            twist: [f64::NAN; 6],
            reference_n: f64::NAN,
            normal_force_n: f64::NAN,
            true_position_m: [f64::NAN; 3],
            dof: 0,
            q_commanded: [f64::NAN; MAX_JOINTS],
            q_measured: [f64::NAN; MAX_JOINTS],
            held: false,
            stopped: None,
            busy_s: f64::NAN,
        }
    }

    /// Sets the joints (the first [`MAX_JOINTS`] of each).
    pub fn set_joints(&mut self, commanded: &[f64], measured: &[f64]) {
        let n = commanded.len().min(MAX_JOINTS);
        self.dof = n as u8;
        for i in 0..MAX_JOINTS {
            self.q_commanded[i] = if i < n { commanded[i] } else { f64::NAN };
            self.q_measured[i] = measured
                .get(i)
                .copied()
                .filter(|_| i < n)
                .unwrap_or(f64::NAN);
        }
    }
}

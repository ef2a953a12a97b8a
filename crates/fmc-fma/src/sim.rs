//! Running the deburring task on an actuator model: the fixed-step loop (controller at
//! the integration rate, zero-order hold, RK4), optional recording, streaming metrics,
//! fault injection.

use fmc_criteria::Summing;
use fmc_dynamics::Friction;
use fmc_signal::SplitMix64;
use nalgebra::SVector;
use serde::Serialize;

use crate::actuator::MultiInput;
use crate::control::{ControlConfig, Controller, DesignModel, Measurement};
use crate::coupled::CoupledPlant;
use crate::error::{FmaError, positive};
use crate::params::Link;
use crate::plant::{ActuatorPlant, EnergyLedger, Fault, MotorStatus, StepInputs};
use crate::reduced::ReducedPlant;
use crate::task::DeburringTask;

/// The most prime movers a recorded sample holds.
pub const MAX_MOTORS: usize = 4;

/// Which actuator model to simulate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum ModelKind {
    /// The thesis's reduced model (eq. 5-23): internal motion eliminated by `G⁺`.
    Reduced,
    /// Every prime-mover shaft a state (the coupled model).
    Coupled,
}

impl ModelKind {
    /// `"reduced"` or `"coupled"`.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Reduced => "reduced",
            ModelKind::Coupled => "coupled",
        }
    }
}

/// Loop settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SimConfig {
    /// Step (and control period), s.
    pub dt: f64,
    /// Simulated time, s.
    pub duration: f64,
    /// Seed of the disturbance noise ([`fmc_signal::SplitMix64`]).
    pub seed: u64,
    /// Keep every sample.
    pub record: bool,
    /// A prime-mover failure to inject.
    pub fault: Option<Fault>,
}

impl Default for SimConfig {
    /// 1 kHz for the task's 10 s, seed 1, recording, no fault.
    fn default() -> Self {
        SimConfig {
            dt: 1e-3,
            duration: 10.0,
            seed: 1,
            record: true,
            fault: None,
        }
    }
}

/// The plant around the model: as-built link and joint friction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AsBuilt {
    /// The as-built link (table 5-3).
    pub link: Link,
    /// The joint friction (eq. 5-29).
    pub friction: Friction,
}

impl AsBuilt {
    /// Table 5-3's as-built link with eq. 5-29's friction.
    pub fn thesis() -> AsBuilt {
        AsBuilt {
            link: Link::as_built(),
            friction: Friction::thesis_eq_5_29(),
        }
    }
}

/// One recorded instant (prime-mover arrays hold `n_motors` valid entries).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Sample {
    /// Time, s.
    pub t: f64,
    /// Output position, rad.
    pub q: f64,
    /// Output velocity, rad/s.
    pub qd: f64,
    /// Planned position, rad.
    pub q_des: f64,
    /// Planned velocity, rad/s.
    pub qd_des: f64,
    /// Measured external torque (with sensor noise), N·m.
    pub tau_ext: f64,
    /// External torque acting on the plant, N·m.
    pub tau_ext_plant: f64,
    /// Burr coefficient at `q` (eq. 5-26), N·m·s/rad.
    pub burr: f64,
    /// Weight `w` of eq. 5-30 in use (the second diagonal entry of `W`).
    pub w: f64,
    /// Output torque of the actuator (at the ring), `I q̈ + F + G + τ_ext`, N·m.
    pub tau_out: f64,
    /// Output torque the controller asked for, N·m.
    pub tau_cmd: f64,
    /// Terminal voltages, V.
    pub v: [f64; MAX_MOTORS],
    /// Armature currents, A.
    pub i: [f64; MAX_MOTORS],
    /// Prime-mover speeds, rad/s.
    pub qd_m: [f64; MAX_MOTORS],
    /// Prime-mover angles, rad.
    pub q_m: [f64; MAX_MOTORS],
    /// Electromagnetic torques `K_m i`, N·m.
    pub tau_m: [f64; MAX_MOTORS],
    /// Rotor kinetic energies, J.
    pub ke_m: [f64; MAX_MOTORS],
    /// Link kinetic energy, J.
    pub ke_link: f64,
    /// Homogeneous velocity commanded, rad/s.
    pub qd_null: [f64; MAX_MOTORS],
}

/// Error statistics over one window of the run. Serialized with the unit in every key
/// (`pos_max_rad`, `vel_rms_rad_per_s`, ...).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Window {
    /// Samples in the window.
    pub samples: usize,
    /// Largest absolute position error, rad.
    #[serde(rename = "pos_max_rad")]
    pub pos_max: f64,
    /// RMS position error, rad.
    #[serde(rename = "pos_rms_rad")]
    pub pos_rms: f64,
    /// Largest absolute velocity error, rad/s.
    #[serde(rename = "vel_max_rad_per_s")]
    pub vel_max: f64,
    /// RMS velocity error, rad/s.
    #[serde(rename = "vel_rms_rad_per_s")]
    pub vel_rms: f64,
}

#[derive(Debug, Clone, Copy, Default)]
struct WindowAcc {
    n: usize,
    pmax: f64,
    psq: f64,
    vmax: f64,
    vsq: f64,
}

impl WindowAcc {
    fn add(&mut self, e: f64, ev: f64) {
        self.n += 1;
        self.pmax = self.pmax.max(e.abs());
        self.psq += e * e;
        self.vmax = self.vmax.max(ev.abs());
        self.vsq += ev * ev;
    }
    fn finish(&self) -> Window {
        let n = self.n.max(1) as f64;
        Window {
            samples: self.n,
            pos_max: self.pmax,
            pos_rms: (self.psq / n).sqrt(),
            vel_max: self.vmax,
            vel_rms: (self.vsq / n).sqrt(),
        }
    }
}

/// The metrics of section 5.4.4/5.4.5 for one run. Means and ratios are over the task
/// (`0 ≤ t ≤ T`); prime-mover arrays hold `n_motors` valid entries.
///
/// *Windows.* "Large disturbance" samples are those where the noiseless burr torque
/// `B(q) q̇` is at or above the 4 N·m threshold of eq. 5-31 (the high-burr zone), and the
/// [`RECOVERY_TIME`] after it (the surge when the burr breaks off belongs to it); "small"
/// samples are all the others (no burr, low burr): the thesis's "< 4 N·m" and "> 4 N·m"
/// cases (section 5.4.5).
///
/// *Tracking performance* (the thesis gives percentages without a definition) is
/// `1 − max|q̇_d − q̇| / ω_peak` over a window: the feed-rate error relative to the planned
/// feed, which is what a deburring pass must hold. `position_performance` is the other
/// reading the thesis's pairing "95 % ≈ 0.005 rad" allows, `1 − max|e| / 0.1 rad`; the
/// thesis's second pair (84 % ≈ 0.025 rad) fits neither with the same scale.
///
/// *Serialized* with the unit in every key (`degraded_time_s`, `mean_speed_rad_per_s`,
/// ...) and the prime-mover arrays cut to their `n_motors` valid entries.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Summary {
    /// Number of prime movers.
    pub n_motors: usize,
    /// Errors over the whole task.
    pub all: Window,
    /// Errors where the burr torque is below 4 N·m.
    pub small: Window,
    /// Errors where the burr torque is 4 N·m or more.
    pub large: Window,
    /// Tracking performance (velocity reading) in the small-disturbance window.
    pub tracking_performance_small: f64,
    /// Tracking performance (velocity reading) in the large-disturbance window.
    pub tracking_performance_large: f64,
    /// Position reading `1 − max|e|/0.1 rad`, small-disturbance window.
    pub position_performance_small: f64,
    /// Position reading, large-disturbance window.
    pub position_performance_large: f64,
    /// Time with a velocity error above 5 % of the peak, s.
    pub degraded_time: f64,
    /// Mean |prime-mover speed|, rad/s.
    pub mean_speed: [f64; MAX_MOTORS],
    /// Mean |speed of prime mover 0| / mean |speed of prime mover 1| (thesis: ~7.5).
    pub velocity_ratio: f64,
    /// Mean |electromagnetic torque `K_m i`|, N·m.
    pub mean_torque: [f64; MAX_MOTORS],
    /// Mean |torque of prime mover 1| / mean |torque of prime mover 0| (thesis: ~20).
    pub torque_ratio: f64,
    /// Mean |`(K_m/R_a) v`| (the stall-equivalent torque of eq. 5-14's `K_M v`), N·m.
    pub mean_drive_torque: [f64; MAX_MOTORS],
    /// The same ratio for the stall-equivalent torques.
    pub drive_torque_ratio: f64,
    /// Largest |voltage|, V.
    pub peak_voltage: [f64; MAX_MOTORS],
    /// Largest |current|, A.
    pub peak_current: [f64; MAX_MOTORS],
    /// RMS current, A.
    pub rms_current: [f64; MAX_MOTORS],
    /// Prime mover 0's share of the rotor kinetic energy, energy-weighted:
    /// `∫T₀ dt / ∫ΣT dt` (the PVKE; thesis 83 % motion).
    pub pvke: f64,
    /// The time mean of the instantaneous share (where the rotors move).
    pub pvke_time_mean: f64,
    /// Smallest instantaneous share.
    pub pvke_min: f64,
    /// Largest instantaneous share.
    pub pvke_max: f64,
    /// Number of weight switches of eq. 5-31.
    pub weight_switches: usize,
    /// Output position at the end, rad.
    pub final_q: f64,
    /// Position error at the end, rad.
    pub final_error: f64,
    /// Voltages at the end (holding the link against gravity), V.
    pub final_voltage: [f64; MAX_MOTORS],
    /// Errors from 0.5 s after a fault to the end of the task (zeros without a fault).
    pub after_fault: Window,
}

impl Serialize for Summary {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let n = self.n_motors.min(MAX_MOTORS);
        let mut o = s.serialize_struct("Summary", 27)?;
        o.serialize_field("n_motors", &self.n_motors)?;
        o.serialize_field("all", &self.all)?;
        o.serialize_field("small", &self.small)?;
        o.serialize_field("large", &self.large)?;
        o.serialize_field("after_fault", &self.after_fault)?;
        o.serialize_field(
            "tracking_performance_small",
            &self.tracking_performance_small,
        )?;
        o.serialize_field(
            "tracking_performance_large",
            &self.tracking_performance_large,
        )?;
        o.serialize_field(
            "position_performance_small",
            &self.position_performance_small,
        )?;
        o.serialize_field(
            "position_performance_large",
            &self.position_performance_large,
        )?;
        o.serialize_field("degraded_time_s", &self.degraded_time)?;
        o.serialize_field("mean_speed_rad_per_s", &self.mean_speed[..n])?;
        o.serialize_field("velocity_ratio", &self.velocity_ratio)?;
        o.serialize_field("mean_torque_Nm", &self.mean_torque[..n])?;
        o.serialize_field("torque_ratio", &self.torque_ratio)?;
        o.serialize_field("mean_drive_torque_Nm", &self.mean_drive_torque[..n])?;
        o.serialize_field("drive_torque_ratio", &self.drive_torque_ratio)?;
        o.serialize_field("peak_voltage_V", &self.peak_voltage[..n])?;
        o.serialize_field("peak_current_A", &self.peak_current[..n])?;
        o.serialize_field("rms_current_A", &self.rms_current[..n])?;
        o.serialize_field("pvke", &self.pvke)?;
        o.serialize_field("pvke_time_mean", &self.pvke_time_mean)?;
        o.serialize_field("pvke_min", &self.pvke_min)?;
        o.serialize_field("pvke_max", &self.pvke_max)?;
        o.serialize_field("weight_switches", &self.weight_switches)?;
        o.serialize_field("final_q_rad", &self.final_q)?;
        o.serialize_field("final_error_rad", &self.final_error)?;
        o.serialize_field("final_voltage_V", &self.final_voltage[..n])?;
        o.end()
    }
}

#[derive(Debug, Clone, Copy, Default)]
struct Acc {
    all: WindowAcc,
    small: WindowAcc,
    large: WindowAcc,
    after: WindowAcc,
    degraded: f64,
    n_task: usize,
    speed: [f64; MAX_MOTORS],
    torque: [f64; MAX_MOTORS],
    drive: [f64; MAX_MOTORS],
    vpk: [f64; MAX_MOTORS],
    ipk: [f64; MAX_MOTORS],
    isq: [f64; MAX_MOTORS],
    ke0: f64,
    ke_all: f64,
    share_sum: f64,
    share_n: usize,
    share_min: f64,
    share_max: f64,
    switches: usize,
    last_w: Option<f64>,
    last_large: Option<f64>,
}

/// The threshold between small and large disturbances, N·m (eq. 5-31, section 5.4.5).
pub const LARGE_DISTURBANCE: f64 = 4.0;

/// How long after a large disturbance its recovery is still counted with it, s (the
/// thesis's "time-interval of 0.7 seconds", section 5.4.5).
pub const RECOVERY_TIME: f64 = 0.7;

/// A finished run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Run {
    /// Which model.
    pub model: ModelKind,
    /// Number of prime movers.
    pub n_motors: usize,
    /// Prime-mover labels.
    pub labels: Vec<&'static str>,
    /// Samples (empty unless recording).
    pub samples: Vec<Sample>,
    /// Metrics.
    pub summary: Summary,
    /// Energy flows.
    pub ledger: EnergyLedger,
}

impl Run {
    /// The CSV header of [`Run::write_csv`]: `name_unit` columns (SI), prime movers counted
    /// from 1: `t_s,q_rad,qd_rad_per_s,q_des_rad,qd_des_rad_per_s,v1_V..,i1_A..,
    /// qd_m1_rad_per_s..,tau_m1_Nm..,tau_ext_Nm,tau_ext_plant_Nm,burr_Nm_s_per_rad,w,
    /// tau_out_Nm,tau_cmd_Nm,q_m1_rad..,ke_m1_J..,ke_link_J,qd_null1_rad_per_s..`.
    pub fn csv_header(&self) -> String {
        let n = self.n_motors;
        let cols = |name: &str, unit: &str| {
            (1..=n)
                .map(|k| format!("{name}{k}_{unit}"))
                .collect::<Vec<_>>()
                .join(",")
        };
        format!(
            "t_s,q_rad,qd_rad_per_s,q_des_rad,qd_des_rad_per_s,{},{},{},{},tau_ext_Nm,tau_ext_plant_Nm,burr_Nm_s_per_rad,w,tau_out_Nm,tau_cmd_Nm,{},{},ke_link_J,{}",
            cols("v", "V"),
            cols("i", "A"),
            cols("qd_m", "rad_per_s"),
            cols("tau_m", "Nm"),
            cols("q_m", "rad"),
            cols("ke_m", "J"),
            cols("qd_null", "rad_per_s")
        )
    }

    /// The values of one CSV row of `s` in the order of [`Run::csv_header`], appended to
    /// `row` (cleared first).
    pub fn csv_row(&self, s: &Sample, row: &mut Vec<f64>) {
        let n = self.n_motors;
        row.clear();
        row.extend([s.t, s.q, s.qd, s.q_des, s.qd_des]);
        row.extend(&s.v[..n]);
        row.extend(&s.i[..n]);
        row.extend(&s.qd_m[..n]);
        row.extend(&s.tau_m[..n]);
        row.extend([
            s.tau_ext,
            s.tau_ext_plant,
            s.burr,
            s.w,
            s.tau_out,
            s.tau_cmd,
        ]);
        row.extend(&s.q_m[..n]);
        row.extend(&s.ke_m[..n]);
        row.push(s.ke_link);
        row.extend(&s.qd_null[..n]);
    }

    /// Writes the samples as CSV, one row per step, with [`Run::csv_header`]'s columns and
    /// every number in `{:.9e}` form (ten significant digits; the reproduction's files).
    pub fn write_csv(&self, out: &mut dyn std::io::Write) -> std::io::Result<()> {
        self.write_csv_with(out, |x| format!("{x:.9e}"))
    }

    /// [`Run::write_csv`] with every number as `number` prints it (`fmc fma simulate
    /// --csv` uses [`fmc_math::text::num`], the CLI's CSV convention).
    ///
    /// # Errors
    /// The first error of `out`.
    pub fn write_csv_with(
        &self,
        out: &mut dyn std::io::Write,
        number: impl Fn(f64) -> String,
    ) -> std::io::Result<()> {
        writeln!(out, "{}", self.csv_header())?;
        let mut row = Vec::new();
        for s in &self.samples {
            self.csv_row(s, &mut row);
            let text: Vec<String> = row.iter().copied().map(&number).collect();
            writeln!(out, "{}", text.join(","))?;
        }
        Ok(())
    }
}

/// Runs the deburring task on an actuator: the chosen model of the as-built plant, the
/// computed-torque controller with the as-designed load model.
///
/// The reduced model is defined for velocity summing only (it eliminates the internal
/// motion of the differential); force summing has no internal motion and uses the coupled
/// model (one coordinate) for both kinds.
pub fn simulate<const N: usize, const K: usize>(
    act: &MultiInput<N, K>,
    model: ModelKind,
    built: &AsBuilt,
    design: &DesignModel,
    control: &ControlConfig,
    task: &DeburringTask,
    cfg: &SimConfig,
) -> Result<Run, FmaError> {
    if N > MAX_MOTORS {
        return Err(FmaError::Unsupported(
            "more than four prime movers in a recorded run",
        ));
    }
    positive("dt", cfg.dt)?;
    positive("duration", cfg.duration)?;
    if let Some(f) = cfg.fault
        && (f.motor >= N
            || !f.at.is_finite()
            || !(f.detection_delay.is_finite() && f.detection_delay >= 0.0))
    {
        return Err(FmaError::InvalidParameter {
            name: "fault",
            reason: "names no prime mover or has a bad time",
        });
    }
    let mut ctrl = Controller::new(act.clone(), *design, *control)?;
    let labels = act.movers().iter().map(|m| m.label).collect();
    let (samples, summary, ledger) = match (model, act.summing()) {
        (ModelKind::Reduced, Summing::Velocity) => {
            let vs = MultiInput::<N, N>::velocity_summing(*act.movers(), *act.scales())?;
            let mut plant = ReducedPlant::new(vs, built.link, built.friction, *task, 0.0)?;
            run_loop(&mut plant, &mut ctrl, built, task, cfg)?
        }
        (ModelKind::Reduced, Summing::Force) => {
            return Err(FmaError::Unsupported(
                "the reduced model of a force-summing actuator (it has no internal motion: use the coupled model)",
            ));
        }
        (ModelKind::Coupled, _) => {
            let mut plant = CoupledPlant::new(act.clone(), built.link, built.friction, *task, 0.0)?;
            run_loop(&mut plant, &mut ctrl, built, task, cfg)?
        }
    };
    Ok(Run {
        model,
        n_motors: N,
        labels,
        samples,
        summary,
        ledger,
    })
}

fn arr<const N: usize>(v: &SVector<f64, N>) -> [f64; MAX_MOTORS] {
    let mut a = [0.0; MAX_MOTORS];
    for k in 0..N.min(MAX_MOTORS) {
        a[k] = v[k];
    }
    a
}

fn run_loop<const N: usize, const K: usize, P: ActuatorPlant<N>>(
    plant: &mut P,
    ctrl: &mut Controller<N, K>,
    built: &AsBuilt,
    task: &DeburringTask,
    cfg: &SimConfig,
) -> Result<(Vec<Sample>, Summary, EnergyLedger), FmaError> {
    let steps = (cfg.duration / cfg.dt).round() as usize;
    let mut samples = if cfg.record {
        Vec::with_capacity(steps + 1)
    } else {
        Vec::new()
    };
    let mut rng = SplitMix64::new(cfg.seed);
    let mut acc = Acc {
        share_min: f64::INFINITY,
        share_max: f64::NEG_INFINITY,
        ..Default::default()
    };
    let (mut faulted, mut notified) = (false, false);
    let movers: [crate::params::PrimeMover; N] = *ctrl.actuator().movers();
    let mut last_v = SVector::<f64, N>::zeros();
    let mut last_q = 0.0;
    let mut last_e = 0.0;
    for k in 0..=steps {
        let t = k as f64 * cfg.dt;
        if let Some(f) = cfg.fault {
            if !faulted && t >= f.at {
                plant.set_status(f.motor, f.kind)?;
                faulted = true;
            }
            if !notified && t >= f.at + f.detection_delay {
                ctrl.notify_fault(f.motor, f.kind)?;
                notified = true;
            }
        }
        let st = plant.state();
        let eta = rng.normal(0.0, task.noise_std);
        let burr = task.burr_torque(st.q, st.qd);
        let meas = Measurement {
            q: st.q,
            qd: st.qd,
            qd_m: st.qd_m,
            tau_ext: burr + task.sensor_noise(eta),
        };
        let plan = task.plan(t);
        let cmd = ctrl.update(cfg.dt, &meas, &plan)?;
        let inputs = StepInputs {
            voltages: cmd.voltages,
            eta: task.plant_noise(eta),
            weights: cmd.weights,
            null_velocity: cmd.null_velocity,
        };
        let currents = plant.currents(&cmd.voltages);
        // Metrics over the task.
        let e = plan.q - st.q;
        let ev = plan.qd - st.qd;
        let statuses = plant.statuses();
        if t <= task.period + 1e-12 {
            acc.all.add(e, ev);
            if burr >= LARGE_DISTURBANCE {
                acc.last_large = Some(t);
            }
            let recovering = acc.last_large.is_some_and(|tl| t - tl <= RECOVERY_TIME);
            if burr < LARGE_DISTURBANCE && !recovering {
                acc.small.add(e, ev);
            } else {
                acc.large.add(e, ev);
            }
            if ev.abs() > 0.05 * task.peak_velocity.abs() {
                acc.degraded += cfg.dt;
            }
            if let Some(f) = cfg.fault
                && t >= f.at + 0.5
            {
                acc.after.add(e, ev);
            }
            acc.n_task += 1;
            let mut ke = [0.0; MAX_MOTORS];
            for i in 0..N {
                let m = &movers[i].motor;
                let w = st.qd_m[i];
                let tau = m.torque_constant * currents[i];
                acc.speed[i] += w.abs();
                acc.torque[i] += tau.abs();
                let drive = if statuses[i] == MotorStatus::Healthy {
                    cmd.voltages[i]
                } else {
                    0.0
                };
                acc.drive[i] += (m.voltage_gain() * drive).abs();
                acc.vpk[i] = acc.vpk[i].max(cmd.voltages[i].abs());
                acc.ipk[i] = acc.ipk[i].max(currents[i].abs());
                acc.isq[i] += currents[i] * currents[i];
                ke[i] = 0.5 * m.rotor_inertia * w * w;
            }
            let total: f64 = ke.iter().sum();
            acc.ke0 += ke[0];
            acc.ke_all += total;
            if total > 1e-12 {
                let s = ke[0] / total;
                acc.share_sum += s;
                acc.share_n += 1;
                acc.share_min = acc.share_min.min(s);
                acc.share_max = acc.share_max.max(s);
            }
            let w = if N > 1 {
                cmd.weights[1]
            } else {
                cmd.weights[0]
            };
            if let Some(lw) = acc.last_w
                && lw != w
            {
                acc.switches += 1;
            }
            acc.last_w = Some(w);
        }
        if cfg.record {
            let qdd = plant.output_acceleration(t, &inputs)?;
            let ib = (built.link.inertia(), built.friction, built.link);
            let tau_plant = burr + task.plant_noise(eta);
            let mut s = Sample {
                t,
                q: st.q,
                qd: st.qd,
                q_des: plan.q,
                qd_des: plan.qd,
                tau_ext: meas.tau_ext,
                tau_ext_plant: tau_plant,
                burr: task.burr_coefficient(st.q),
                w: if N > 1 {
                    cmd.weights[1]
                } else {
                    cmd.weights[0]
                },
                tau_out: ib.0 * qdd + ib.1.torque(st.qd) + ib.2.gravity_torque(st.q) + tau_plant,
                tau_cmd: cmd.output_torque,
                v: arr(&cmd.voltages),
                i: arr(&currents),
                qd_m: arr(&st.qd_m),
                q_m: arr(&st.q_m),
                ke_link: 0.5 * ib.0 * st.qd * st.qd,
                qd_null: arr(&cmd.null_velocity),
                ..Default::default()
            };
            for i in 0..N {
                let m = &movers[i].motor;
                s.tau_m[i] = m.torque_constant * currents[i];
                s.ke_m[i] = 0.5 * m.rotor_inertia * st.qd_m[i] * st.qd_m[i];
            }
            samples.push(s);
        }
        last_v = cmd.voltages;
        last_q = st.q;
        last_e = e;
        if k == steps {
            break;
        }
        plant.step(t, cfg.dt, &inputs)?;
    }
    let n = acc.n_task.max(1) as f64;
    let mut summary = Summary {
        n_motors: N,
        all: acc.all.finish(),
        small: acc.small.finish(),
        large: acc.large.finish(),
        degraded_time: acc.degraded,
        weight_switches: acc.switches,
        final_q: last_q,
        final_error: last_e,
        final_voltage: arr(&last_v),
        after_fault: acc.after.finish(),
        pvke: if acc.ke_all > 0.0 {
            acc.ke0 / acc.ke_all
        } else {
            f64::NAN
        },
        pvke_time_mean: if acc.share_n > 0 {
            acc.share_sum / acc.share_n as f64
        } else {
            f64::NAN
        },
        pvke_min: acc.share_min,
        pvke_max: acc.share_max,
        ..Default::default()
    };
    let peak = task.peak_velocity.abs().max(f64::MIN_POSITIVE);
    summary.tracking_performance_small = (1.0 - summary.small.vel_max / peak).max(0.0);
    summary.tracking_performance_large = (1.0 - summary.large.vel_max / peak).max(0.0);
    summary.position_performance_small = (1.0 - summary.small.pos_max / 0.1).max(0.0);
    summary.position_performance_large = (1.0 - summary.large.pos_max / 0.1).max(0.0);
    for i in 0..N {
        summary.mean_speed[i] = acc.speed[i] / n;
        summary.mean_torque[i] = acc.torque[i] / n;
        summary.mean_drive_torque[i] = acc.drive[i] / n;
        summary.peak_voltage[i] = acc.vpk[i];
        summary.peak_current[i] = acc.ipk[i];
        summary.rms_current[i] = (acc.isq[i] / n).sqrt();
    }
    if N >= 2 {
        summary.velocity_ratio = summary.mean_speed[0] / summary.mean_speed[1];
        summary.torque_ratio = summary.mean_torque[1] / summary.mean_torque[0];
        summary.drive_torque_ratio = summary.mean_drive_torque[1] / summary.mean_drive_torque[0];
    }
    Ok((samples, summary, plant.ledger()))
}

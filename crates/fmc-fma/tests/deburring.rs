//! The deburring task end to end: the reduced and coupled models agree when the internal
//! motion is held, the coupled model's energy balance closes, fault tolerance of the dual
//! classes, the homogeneous criteria, the recorded CSV.
#![allow(clippy::unwrap_used, clippy::expect_used)] // helpers outside #[test] functions

use fmc_fma::classes::ActuatorClass;
use fmc_fma::compare::agreement;
use fmc_fma::control::{ControlConfig, CriterionChoice, DesignModel};
use fmc_fma::plant::{Fault, MotorStatus};
use fmc_fma::sim::{AsBuilt, ModelKind, Run, SimConfig};
use fmc_fma::task::{DeburringTask, NoiseEntry};

fn run(
    class: ActuatorClass,
    model: ModelKind,
    control: ControlConfig,
    task: DeburringTask,
    cfg: SimConfig,
) -> Run {
    class
        .build()
        .unwrap()
        .simulate(
            model,
            &AsBuilt::thesis(),
            &DesignModel::thesis(),
            &control,
            &task,
            &cfg,
        )
        .expect("simulation")
}

fn quiet() -> SimConfig {
    SimConfig {
        record: false,
        ..SimConfig::default()
    }
}

#[test]
fn reduced_and_coupled_agree_when_the_internal_motion_is_held() {
    // Tolerance: output within 1e-4 rad, prime-mover speed vector within 1 % RMS away from
    // the (two) weight switches, on the noiseless task.
    let mut task = DeburringTask::thesis();
    task.noise = NoiseEntry::None;
    let cfg = SimConfig::default();
    let reduced = run(
        ActuatorClass::Fva,
        ModelKind::Reduced,
        ControlConfig::thesis(),
        task,
        cfg,
    );
    let held = run(
        ActuatorClass::Fva,
        ModelKind::Coupled,
        ControlConfig::thesis_held(),
        task,
        cfg,
    );
    let a = agreement(&reduced, &held).unwrap();
    assert!(a.max_dq < 1e-4, "max Δq {}", a.max_dq);
    assert!(
        a.rel_rms_speed_settled < 0.01,
        "speed disagreement {}",
        a.rel_rms_speed_settled
    );
    // Eq. 5-28's voltages alone leave the internal motion to the damping: the split then is
    // the B_M-weighted one, and the speed ratio leaves the criterion's.
    let free = run(
        ActuatorClass::Fva,
        ModelKind::Coupled,
        ControlConfig::thesis(),
        task,
        cfg,
    );
    let b = agreement(&reduced, &free).unwrap();
    assert!(
        b.rel_rms_speed_settled > 0.1,
        "free internal motion should differ: {}",
        b.rel_rms_speed_settled
    );
    let r = reduced.summary.velocity_ratio;
    let f = free.summary.velocity_ratio;
    assert!((r - f).abs() > 0.1 * r, "ratios {r} {f}");
    // The damping-weighted split: ω1/ω2 = (g1/B_M1)/(g2/B_M2) in magnitude.
    let fm = fmc_fma::params::PrimeMover::motion();
    let ff = fmc_fma::params::PrimeMover::force();
    let g = fmc_fma::gear::StarCompound::thesis().closed_form();
    let natural = (g.g1 / fm.effective_damping() / (g.g2 / ff.effective_damping())).abs();
    assert!(
        (f - natural).abs() < 0.05 * natural,
        "free ratio {f} vs B_M split {natural}"
    );
}

#[test]
fn the_coupled_energy_balance_closes_within_one_percent() {
    let r = run(
        ActuatorClass::Fva,
        ModelKind::Coupled,
        ControlConfig::thesis_held(),
        DeburringTask::thesis(),
        quiet(),
    );
    let l = r.ledger;
    assert!(l.relative_residual().abs() < 0.01, "{l:?}");
    // Every term is there for a reason: the biggest sinks are copper and the lift.
    assert!(l.copper > 0.5 * l.electrical_in);
    assert!(l.potential_end - l.potential_start > 40.0);
    assert!(l.burr > 0.0 && l.joint_friction > 0.0 && l.motor_damping > 0.0);
    // Leaving a term out breaks the balance by more than the tolerance.
    let mut missing = l;
    missing.burr = 0.0;
    assert!(missing.relative_residual().abs() > 0.005);
    // The same holds for the reduced model, with its constraint work booked.
    let red = run(
        ActuatorClass::Fva,
        ModelKind::Reduced,
        ControlConfig::thesis(),
        DeburringTask::thesis(),
        quiet(),
    );
    assert!(
        red.ledger.relative_residual().abs() < 0.01,
        "{:?}",
        red.ledger
    );
}

#[test]
fn tracking_continues_after_one_prime_mover_of_a_dual_class_fails() {
    let mut ctl = ActuatorClass::Vva.default_control();
    ctl.saturate = true;
    let fault = |motor, kind| SimConfig {
        fault: Some(Fault {
            motor,
            kind,
            at: 5.0,
            detection_delay: 0.02,
        }),
        ..quiet()
    };
    // Series (velocity summing): a locked input leaves the other one driving.
    let vva = run(
        ActuatorClass::Vva,
        ModelKind::Coupled,
        ctl,
        DeburringTask::thesis(),
        fault(0, MotorStatus::Locked),
    );
    assert!(
        vva.summary.after_fault.pos_max < 0.02,
        "{:?}",
        vva.summary.after_fault
    );
    assert!((vva.summary.final_q - 1.5 * std::f64::consts::PI).abs() < 0.01);
    // Parallel (force summing): an open-circuited input leaves the other one pushing.
    let mut pctl = ActuatorClass::Ffa.default_control();
    pctl.saturate = true;
    let ffa = run(
        ActuatorClass::Ffa,
        ModelKind::Coupled,
        pctl,
        DeburringTask::thesis(),
        fault(1, MotorStatus::OpenCircuit),
    );
    assert!(
        ffa.summary.after_fault.pos_max < 0.02,
        "{:?}",
        ffa.summary.after_fault
    );
    // The dual failure modes do not survive: a free input in series lets the load fall, a
    // locked one in parallel jams the output.
    let vva_open = run(
        ActuatorClass::Vva,
        ModelKind::Coupled,
        ctl,
        DeburringTask::thesis(),
        fault(0, MotorStatus::OpenCircuit),
    );
    assert!(vva_open.summary.after_fault.pos_max > 0.5);
    let ffa_locked = run(
        ActuatorClass::Ffa,
        ModelKind::Coupled,
        pctl,
        DeburringTask::thesis(),
        fault(0, MotorStatus::Locked),
    );
    assert!(ffa_locked.summary.after_fault.pos_max > 0.5);
    assert!(
        ffa_locked.ledger.constraint_loss > 0.0,
        "the lock's impact loss is booked"
    );
    // The reduced model cannot represent a fault.
    let err = ActuatorClass::Fva.build().unwrap().simulate(
        ModelKind::Reduced,
        &AsBuilt::thesis(),
        &DesignModel::thesis(),
        &ControlConfig::thesis(),
        &DeburringTask::thesis(),
        &fault(0, MotorStatus::Locked),
    );
    assert!(err.is_err());
}

#[test]
fn the_partition_criterion_steers_the_kinetic_energy_split() {
    let choice = CriterionChoice::parse("partition").unwrap();
    let mut ctl = ControlConfig::thesis_held();
    ctl.weighting = choice.weighting;
    ctl.homogeneous = choice.homogeneous;
    let steered = run(
        ActuatorClass::Fva,
        ModelKind::Coupled,
        ctl,
        DeburringTask::thesis(),
        quiet(),
    );
    let plain = {
        let mut c = ControlConfig::thesis_held();
        c.weighting = choice.weighting;
        run(
            ActuatorClass::Fva,
            ModelKind::Coupled,
            c,
            DeburringTask::thesis(),
            quiet(),
        )
    };
    // Minimum-norm speeds give the motion motor a tiny share; the homogeneous term drives
    // it towards the 83 % target.
    assert!(plain.summary.pvke < 0.1, "{}", plain.summary.pvke);
    assert!(
        (steered.summary.pvke - 0.83).abs() < 0.05,
        "{}",
        steered.summary.pvke
    );
    // It does so in the null space: output tracking is unchanged.
    assert!((steered.summary.all.pos_max - plain.summary.all.pos_max).abs() < 1e-3);
}

#[test]
fn the_power_criterion_lowers_the_electrical_energy_against_min_norm() {
    let task = DeburringTask::thesis();
    let mk = |name: &str| {
        let c = CriterionChoice::parse(name).unwrap();
        let mut ctl = ControlConfig::thesis_held();
        ctl.weighting = c.weighting;
        ctl.homogeneous = c.homogeneous;
        run(ActuatorClass::Fva, ModelKind::Coupled, ctl, task, quiet())
    };
    let power = mk("power");
    let plain = mk("min-norm");
    assert!(
        power.ledger.electrical_in < plain.ledger.electrical_in,
        "{} vs {}",
        power.ledger.electrical_in,
        plain.ledger.electrical_in
    );
}

#[test]
fn the_csv_has_one_row_per_step_and_the_required_columns() {
    let cfg = SimConfig {
        duration: 0.5,
        ..SimConfig::default()
    };
    let r = run(
        ActuatorClass::Fva,
        ModelKind::Reduced,
        ControlConfig::thesis(),
        DeburringTask::thesis(),
        cfg,
    );
    let mut buf = Vec::new();
    r.write_csv(&mut buf).unwrap();
    let text = String::from_utf8(buf).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for col in [
        "t_s",
        "q_rad",
        "qd_rad_per_s",
        "q_des_rad",
        "qd_des_rad_per_s",
        "v1_V",
        "v2_V",
        "i1_A",
        "i2_A",
        "qd_m1_rad_per_s",
        "qd_m2_rad_per_s",
        "tau_m1_Nm",
        "tau_m2_Nm",
        "tau_ext_Nm",
    ] {
        assert!(header.contains(&col), "missing {col}");
    }
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 501);
    assert!(rows.iter().all(|r| r.split(',').count() == header.len()));
}

#[test]
fn seeds_change_the_noise_and_repeat_exactly() {
    let a = run(
        ActuatorClass::Fva,
        ModelKind::Reduced,
        ControlConfig::thesis(),
        DeburringTask::thesis(),
        quiet(),
    );
    let b = run(
        ActuatorClass::Fva,
        ModelKind::Reduced,
        ControlConfig::thesis(),
        DeburringTask::thesis(),
        quiet(),
    );
    let c = run(
        ActuatorClass::Fva,
        ModelKind::Reduced,
        ControlConfig::thesis(),
        DeburringTask::thesis(),
        SimConfig { seed: 2, ..quiet() },
    );
    assert_eq!(a.summary, b.summary);
    assert_ne!(a.summary.all.pos_rms, c.summary.all.pos_rms);
}

//! One control cycle (controller update and an RK4 plant step) allocates nothing, for the
//! reduced and the coupled model: a counting global allocator proves it.

use fmc_fma::classes::{ActuatorClass, AnyActuator};
use fmc_fma::control::{ControlConfig, Controller, DesignModel, Homogeneous, Measurement};
use fmc_fma::coupled::CoupledPlant;
use fmc_fma::plant::{ActuatorPlant, StepInputs};
use fmc_fma::reduced::ReducedPlant;
use fmc_fma::sim::AsBuilt;
use fmc_fma::task::DeburringTask;

#[global_allocator]
static GLOBAL: fmc_testkit::CountingAllocator = fmc_testkit::CountingAllocator;

fn cycle<P: ActuatorPlant<2>>(
    plant: &mut P,
    ctrl: &mut Controller<2, 2>,
    task: &DeburringTask,
    k: usize,
) {
    let t = k as f64 * 1e-3;
    let st = plant.state();
    let meas = Measurement {
        q: st.q,
        qd: st.qd,
        qd_m: st.qd_m,
        tau_ext: task.burr_torque(st.q, st.qd),
    };
    let Ok(cmd) = ctrl.update(1e-3, &meas, &task.plan(t)) else {
        return;
    };
    let inputs = StepInputs {
        voltages: cmd.voltages,
        eta: 0.1,
        weights: cmd.weights,
        null_velocity: cmd.null_velocity,
    };
    let _ = plant.currents(&cmd.voltages);
    let _ = plant.step(t, 1e-3, &inputs);
}

#[test]
fn a_control_cycle_allocates_nothing() {
    fmc_testkit::assert_counting();
    let AnyActuator::Series(fma) = ActuatorClass::Fva.build().unwrap() else {
        panic!("the FVA is a series actuator");
    };
    let task = DeburringTask::thesis();
    let built = AsBuilt::thesis();
    let mut held = ControlConfig::thesis_held();
    held.homogeneous = Homogeneous::Power;
    for cfg in [ControlConfig::thesis(), held] {
        let mut ctrl = Controller::new(fma.clone(), DesignModel::thesis(), cfg).unwrap();
        let mut coupled =
            CoupledPlant::new(fma.clone(), built.link, built.friction, task, 0.0).unwrap();
        let mut reduced =
            ReducedPlant::new(fma.clone(), built.link, built.friction, task, 0.0).unwrap();
        // Warm up outside the measurement (first-use initialisation of any lazy state).
        cycle(&mut coupled, &mut ctrl, &task, 0);
        let n = fmc_testkit::allocations_in(|| {
            for k in 1..200 {
                cycle(&mut coupled, &mut ctrl, &task, k);
                cycle(&mut reduced, &mut ctrl, &task, k);
            }
        });
        assert_eq!(n, 0, "a control cycle allocated");
        assert!(coupled.state().q.is_finite() && reduced.state().q.is_finite());
    }
}

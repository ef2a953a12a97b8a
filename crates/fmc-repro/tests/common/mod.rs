//! Shared set-up of the closed-loop tests: the chapter-4 laws on the `sim` cell (the
//! thesis's testbed) through the one loop, [`fmc_cell::Cell::run_controller`].
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use fmc_cell::{
    AfterCycle, ArmSpec, BeforeCycle, Cell, CellSpec, LoopPlan, LoopRun, RunObserver, RunOptions,
    SimWorld,
};
use fmc_control::{CartesianLaw, PositionForceController, Resolver, SafetyLimits, Supervisor};
use fmc_devices::JointStates;
use fmc_math::nalgebra::{Vector3, Vector6};
use fmc_sim::EnvironmentFile;

pub fn env(name: &str) -> EnvironmentFile {
    EnvironmentFile::load(&fmc_testkit::fixture(&format!("environments/{name}.toml"))).unwrap()
}

/// The PowerCube on the `sim` cell (or on the rigid-body plant at `omega` rad/s), at the
/// testbed's start pose above `environment`.
pub fn cell_on(environment: Option<&str>, seed: u64, rigid_omega: Option<f64>) -> Cell {
    let mut spec = CellSpec::preset("sim").unwrap();
    if let Some(omega_rad_per_s) = rigid_omega {
        spec.arm = ArmSpec::RigidPlant { omega_rad_per_s };
    }
    Cell::build(
        &spec,
        &fmc_testkit::fixture("robots/powercube.toml"),
        &SimWorld {
            environment: environment.map(env),
            seed,
        },
    )
    .unwrap()
}

pub fn cell(environment: Option<&str>, seed: u64) -> Cell {
    cell_on(environment, seed, None)
}

pub fn controller_with<L: CartesianLaw>(
    cell: &Cell,
    law: L,
    rate_hz: f64,
    limits: SafetyLimits,
) -> PositionForceController<L> {
    PositionForceController::new(
        cell.chain().clone(),
        law,
        Resolver::dls_default(cell.chain().dof()),
        Supervisor::new(limits).unwrap(),
        1.0 / rate_hz,
    )
    .unwrap()
}

pub fn controller<L: CartesianLaw>(
    cell: &Cell,
    law: L,
    rate_hz: f64,
) -> PositionForceController<L> {
    controller_with(cell, law, rate_hz, cell.limits())
}

/// A run's records with the world's truth of each cycle.
pub struct Traced {
    pub run: LoopRun,
    /// The true hand wrench after each cycle.
    pub hand: Vec<Vector6<f64>>,
    /// The true contact force after each cycle, base frame, N.
    pub contact: Vec<Vector3<f64>>,
    /// The tool velocity over the period before each cycle, m/s.
    pub velocity: Vec<Vector3<f64>>,
}

struct Tracer<F> {
    before: F,
    hand: Vec<Vector6<f64>>,
    contact: Vec<Vector3<f64>>,
}

impl<F: FnMut(&mut BeforeCycle<'_>)> RunObserver for Tracer<F> {
    fn before_cycle(&mut self, c: &mut BeforeCycle<'_>) {
        (self.before)(c);
    }
    fn after_cycle(&mut self, c: &AfterCycle<'_>) {
        let t = c.truth.unwrap();
        self.hand.push(t.hand_wrench());
        self.contact.push(t.contact_force());
    }
}

/// Runs `ctl` on `cell` for `cycles` cycles, `before` acting before each.
pub fn run<L: CartesianLaw>(
    cell: &mut Cell,
    ctl: &mut PositionForceController<L>,
    cycles: u64,
    before: impl FnMut(&mut BeforeCycle<'_>),
) -> Traced {
    let rate = 1.0 / ctl.dt();
    let plan = LoopPlan {
        name: "test".into(),
        phases: vec!["law".into(), "done".into()],
        rate_hz: rate,
        cycles,
        normal: -Vector3::z(),
    };
    let mut tracer = Tracer {
        before,
        hand: Vec::new(),
        contact: Vec::new(),
    };
    let mut prev = cell.start_tool_pose().translation;
    let run = cell
        .run_controller(ctl, &plan, &RunOptions::default(), &mut [&mut tracer])
        .unwrap();
    let velocity = run
        .records
        .iter()
        .map(|r| {
            let v = (r.position - prev) * rate;
            prev = r.position;
            v
        })
        .collect();
    Traced {
        run,
        hand: tracer.hand,
        contact: tracer.contact,
        velocity,
    }
}

/// Sets a constant hand push on the cell's world from this cycle on.
pub fn push(c: &mut BeforeCycle<'_>, f: Vector6<f64>) {
    assert!(
        c.truth
            .as_mut()
            .unwrap()
            .set_hand(Some(Box::new(move |_: f64, _: &fmc_math::Pose| f)))
    );
}

/// The joints as measured now.
pub fn joints(cell: &mut Cell) -> Vec<f64> {
    let mut s = JointStates::new(cell.chain().dof());
    cell.arm().read(&mut s).unwrap();
    s.as_slice().iter().map(|s| s.position).collect()
}

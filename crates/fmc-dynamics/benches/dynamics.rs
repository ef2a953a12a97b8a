//! Dynamics of the 6-DOF PowerCube: RNEA, CRBA, forward dynamics, the GKIC arrays I* and
//! P*, and one RK4 step of the free arm. The baseline (six pose compositions) of the
//! kinematics bench is repeated here so each bench binary carries its own reference.
#![allow(missing_docs, clippy::panic)]

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use fmc_dynamics::{
    ArmPlant, DynamicsData, Rk4, effective_inertia, forward_dynamics, inertia_power, mass_matrix,
    rnea,
};
use fmc_kinematics::Chain;

fn powercube() -> Chain {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/robots/powercube.toml");
    match fmc_model::load(&path) {
        Ok(m) => Chain::from_model(&m),
        Err(e) => panic!("{e}"),
    }
}

fn benches(c: &mut Criterion) {
    let chain = powercube();
    let mut data = DynamicsData::with_influence_coefficients(&chain);
    let q = [0.3, -0.4, 0.9, 0.2, 0.7, -0.5];
    let qd = [0.5, -0.2, 0.3, 1.0, -0.4, 0.8];
    let qdd = [1.0, 0.5, -0.5, 0.2, 0.1, -1.0];
    let tau = [1.0, 20.0, 5.0, 0.5, 0.3, 0.1];
    c.bench_function("dynamics/rnea_powercube", |b| {
        b.iter(|| {
            rnea(
                &chain,
                &mut data,
                black_box(&q),
                black_box(&qd),
                black_box(&qdd),
            )[0]
        })
    });
    c.bench_function("dynamics/crba_powercube", |b| {
        b.iter(|| mass_matrix(&chain, &mut data, black_box(&q))[(0, 0)])
    });
    c.bench_function("dynamics/forward_dynamics_powercube", |b| {
        b.iter(|| {
            forward_dynamics(
                &chain,
                &mut data,
                black_box(&q),
                black_box(&qd),
                black_box(&tau),
            )
            .map(|a| a[0])
            .unwrap_or(f64::NAN)
        })
    });
    c.bench_function("dynamics/gkic_istar_powercube", |b| {
        b.iter(|| effective_inertia(&chain, &mut data, black_box(&q))[(0, 0)])
    });
    c.bench_function("dynamics/gkic_pstar_powercube", |b| {
        b.iter(|| {
            inertia_power(&chain, &mut data, black_box(&q));
            data.inertia_power(0, 1, 2)
        })
    });
    let mut plant = ArmPlant::new(&chain);
    let mut rk = Rk4::new(12);
    c.bench_function("dynamics/rk4_step_free_arm_powercube", |b| {
        b.iter(|| {
            let (mut qs, mut qds) = (q, qd);
            let _ = rk.step_mechanical(&mut plant, 0.0, &mut qs, &mut qds, 1e-3);
            qs[0]
        })
    });
}

criterion_group!(dynamics, benches);
criterion_main!(dynamics);

//! Kinematics on the 6-DOF PowerCube: forward kinematics, the tool Jacobian, the tool
//! Hessian, one damped-least-squares IK step, and the closed-form IK. A baseline of six
//! plain pose compositions is measured in the same run, so results can be reported as
//! ratios on noisy machines.
#![allow(missing_docs, clippy::panic)]

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use fmc_kinematics::{
    Chain, ChainData, IkOptions, PowerCubeIk, compute_hessian, compute_jacobian,
    forward_kinematics, ik_step,
};
use fmc_math::Pose;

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
    let mut data = ChainData::new(&chain);
    let q = [0.3, -0.4, 0.9, 0.2, 0.7, -0.5];

    let poses: Vec<Pose> = (0..6)
        .map(|i| Pose::from_fixed_angles(0.1 * i as f64, 0.2, 0.3, 0.4, 0.5 * i as f64, 0.6))
        .collect();
    c.bench_function("baseline/pose_compose_x6", |b| {
        b.iter(|| {
            let mut t = Pose::IDENTITY;
            for p in black_box(&poses) {
                t = t * *p;
            }
            t
        })
    });
    c.bench_function("kinematics/fk_powercube", |b| {
        b.iter(|| *forward_kinematics(&chain, &mut data, black_box(&q)))
    });
    c.bench_function("kinematics/fk_jacobian_powercube", |b| {
        b.iter(|| compute_jacobian(&chain, &mut data, black_box(&q))[(0, 0)])
    });
    c.bench_function("kinematics/fk_jacobian_hessian_powercube", |b| {
        b.iter(|| compute_hessian(&chain, &mut data, black_box(&q)).get(0, 0)[0])
    });
    let target = *forward_kinematics(&chain, &mut data, &[0.35, -0.45, 0.95, 0.25, 0.65, -0.45]);
    let options = IkOptions::default();
    c.bench_function("kinematics/ik_dls_step_powercube", |b| {
        b.iter(|| {
            let mut qi = q;
            ik_step(&chain, &mut data, &mut qi, black_box(&target), &options)
                .map(|r| r.position_error)
                .unwrap_or(f64::NAN)
        })
    });
    if let Ok(analytic) = PowerCubeIk::new(&chain) {
        c.bench_function("kinematics/ik_analytic_all_powercube", |b| {
            b.iter(|| analytic.solve_all(black_box(&target), &q).len())
        });
    }
}

criterion_group!(kinematics, benches);
criterion_main!(kinematics);

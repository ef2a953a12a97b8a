//! The force/motion actuator: the 10 s deburring run at 1 kHz with RK4 (reduced and coupled
//! models; aim: under 10 ms) and a torque–speed envelope sweep of 10⁶ operating points
//! (aim: under 2 s on 2 cores).
#![allow(missing_docs, clippy::panic)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use fmc_fma::classes::ActuatorClass;
use fmc_fma::control::{ControlConfig, DesignModel, Weighting};
use fmc_fma::sim::{AsBuilt, ModelKind, SimConfig};
use fmc_fma::task::DeburringTask;

fn benches(c: &mut Criterion) {
    let fma = match ActuatorClass::Fva.build() {
        Ok(a) => a,
        Err(e) => panic!("{e}"),
    };
    let task = DeburringTask::thesis();
    let built = AsBuilt::thesis();
    let design = DesignModel::thesis();
    let cfg = SimConfig {
        record: false,
        ..SimConfig::default()
    };
    let mut group = c.benchmark_group("fma");
    group.sample_size(20);
    for (name, model, control) in [
        (
            "fma/deburring_10s_1khz_rk4_reduced",
            ModelKind::Reduced,
            ControlConfig::thesis(),
        ),
        (
            "fma/deburring_10s_1khz_rk4_coupled",
            ModelKind::Coupled,
            ControlConfig::thesis_held(),
        ),
    ] {
        group.bench_function(name.trim_start_matches("fma/"), |b| {
            b.iter(|| {
                match fma.simulate(model, &built, &design, &control, black_box(&task), &cfg) {
                    Ok(r) => r.summary.all.pos_max,
                    Err(e) => panic!("{e}"),
                }
            })
        });
    }
    let spec = match fma.envelope_spec(1000, 1000) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    };
    group.sample_size(10);
    group.bench_function("envelope_sweep_1e6_points", |b| {
        b.iter(
            || match fma.envelope(black_box(&spec), &Weighting::thesis(), None) {
                Ok(g) => g.regions().len(),
                Err(e) => panic!("{e}"),
            },
        )
    });
    group.finish();
}

criterion_group!(fma, benches);
criterion_main!(fma);

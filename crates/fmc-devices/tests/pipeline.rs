//! The force/torque pipeline over fake sensors: bias, transform (power preserved),
//! filters, dead band, gravity compensation, staleness, tool identification.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)] // helpers outside #[test] fns

use std::f64::consts::PI;
use std::time::{Duration, Instant};

use fmc_devices::{
    Error, ErrorKind, ErrorType, ForceTorqueSensor, FtPipeline, PipelineError, SaturationPolicy,
    SensorCapacity, Smoothing, ToolLoad, WrenchFrame, WrenchSample, identify_tool,
};
use fmc_math::nalgebra::{Vector3, Vector6};
use fmc_math::{Pose, Twist, Wrench};
use fmc_signal::{DeadBand6, DeadBandMode};
use proptest::prelude::*;

/// A scripted sensor: returns `f(k)` for the k-th read, or times out when `f` says so.
struct Scripted<F: FnMut(u64) -> Option<Wrench>> {
    k: u64,
    f: F,
}

impl<F: FnMut(u64) -> Option<Wrench>> ErrorType for Scripted<F> {
    type Error = ErrorKind;
}

impl<F: FnMut(u64) -> Option<Wrench>> ForceTorqueSensor for Scripted<F> {
    fn read(&mut self) -> Result<WrenchSample, ErrorKind> {
        self.k += 1;
        match (self.f)(self.k) {
            Some(w) => Ok(WrenchSample::new(w, self.k)),
            None => {
                std::thread::sleep(Duration::from_millis(5));
                Err(ErrorKind::Timeout)
            }
        }
    }
}

fn scripted<F: FnMut(u64) -> Option<Wrench>>(f: F) -> FtPipeline<Scripted<F>> {
    FtPipeline::new(Scripted { k: 0, f })
}

fn w(v: [f64; 6]) -> Wrench {
    Wrench::from_vector(&Vector6::from(v))
}

#[test]
fn auto_bias_removes_the_tare_and_reports_spread() {
    let mut ft = scripted(|k| {
        Some(w([
            1.0 + 0.01 * ((k % 3) as f64 - 1.0),
            -2.0,
            3.0,
            0.1,
            0.2,
            0.3,
        ]))
    });
    let est = ft.auto_bias(99).unwrap();
    assert!((est.mean[0] - 1.0).abs() < 1e-9);
    assert!(est.is_steady(Vector6::repeat(0.02)));
    assert!(!est.is_steady(Vector6::repeat(0.001)));
    let s = ft.read().unwrap();
    assert!(s.wrench.to_vector().norm() < 0.02);
    assert!(matches!(ft.auto_bias(1), Err(PipelineError::Averaging(_))));
}

#[test]
fn auto_bias_with_a_tool_load_keeps_only_the_sensor_offset() {
    let tool = ToolLoad::new(2.0, Vector3::new(0.0, 0.0, 0.1)).unwrap();
    let g = Vector3::new(0.0, 0.0, -9.80665);
    let offset = w([0.5, 0.0, -1.0, 0.0, 0.02, 0.0]);
    let r = Pose::from_fixed_angles(0.0, 0.0, 0.0, 0.4, 0.3, 0.0).rotation;
    let reading = offset + tool.gravity_wrench(&r, &g);
    let mut ft = scripted(move |_| Some(reading));
    ft.processor_mut().set_tool_load(Some(tool));
    ft.processor_mut().set_tool_orientation(r).unwrap();
    ft.auto_bias(10).unwrap();
    assert!((ft.processor().bias() - offset).to_vector().norm() < 1e-9);
    assert!(ft.read().unwrap().wrench.to_vector().norm() < 1e-9);
}

#[test]
fn moving_average_and_low_pass_smooth_a_step() {
    let mut ft = scripted(|k| {
        Some(w([
            if k > 16 { 16.0 } else { 0.0 },
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ]))
    });
    ft.processor_mut()
        .set_smoothing(Smoothing::MovingAverage { points: 16 })
        .unwrap();
    let out: Vec<f64> = (0..40).map(|_| ft.read().unwrap().wrench.force.x).collect();
    assert_eq!(out[15], 0.0);
    assert_eq!(out[16], 1.0); // one of 16 points is new
    assert_eq!(out[31], 16.0);
    let mut lp = scripted(|_| Some(w([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])));
    lp.processor_mut()
        .set_smoothing(Smoothing::LowPass {
            cutoff_hz: 10.0,
            sample_rate_hz: 1000.0,
        })
        .unwrap();
    assert_eq!(lp.read().unwrap().wrench.force.x, 1.0);
    assert!(
        lp.processor_mut()
            .set_smoothing(Smoothing::MovingAverage { points: 0 })
            .is_err()
    );
    assert_eq!(
        lp.processor().smoothing(),
        Smoothing::LowPass {
            cutoff_hz: 10.0,
            sample_rate_hz: 1000.0
        }
    );
}

#[test]
fn dead_band_zeroes_small_components() {
    let mut ft = scripted(|_| Some(w([0.5, -2.0, 1.0, 0.01, -0.2, 0.0])));
    ft.processor_mut().set_dead_band(Some(
        DeadBand6::wrench(1.112, 0.05, DeadBandMode::PassThrough).unwrap(),
    ));
    let v = ft.read().unwrap().wrench.to_vector();
    assert_eq!(v, Vector6::new(0.0, -2.0, 0.0, 0.0, -0.2, 0.0));
}

#[test]
fn saturation_against_capacity() {
    let mut ft = scripted(|k| {
        Some(w([
            if k == 2 { 500.0 } else { 10.0 },
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ]))
    });
    ft.processor_mut().set_capacity(Some(
        SensorCapacity::new(Vector3::repeat(400.0), Vector3::repeat(20.0)).unwrap(),
    ));
    assert!(ft.read().is_ok());
    let e = ft.read().unwrap_err();
    assert_eq!(e.kind(), ErrorKind::Saturated);
    assert!(ft.read().is_ok());
    assert_eq!(ft.stats().saturated, 1);
    ft.processor_mut()
        .set_saturation_policy(SaturationPolicy::Flag);
}

#[test]
fn a_stall_is_stale_within_the_deadline() {
    // Healthy for 20 reads, then the sensor times out for good.
    let mut ft = scripted(|k| (k <= 20).then(|| w([1.0; 6])));
    let deadline = Duration::from_millis(100);
    ft.set_stale_after(Some(deadline));
    for _ in 0..20 {
        ft.read().unwrap();
    }
    let stalled_at = Instant::now();
    let mut kinds = Vec::new();
    let e = loop {
        let e = ft.read().unwrap_err();
        kinds.push(e.kind());
        if e.kind() == ErrorKind::Stale {
            break e;
        }
        assert!(
            stalled_at.elapsed() < Duration::from_secs(10),
            "never reported stale"
        );
    };
    // Timeouts until the deadline, then stale (and the age is past the deadline).
    assert!(
        kinds[..kinds.len() - 1]
            .iter()
            .all(|k| *k == ErrorKind::Timeout)
    );
    match e {
        PipelineError::Stale { age, deadline: d } => {
            assert!(age > d);
            assert_eq!(d, deadline);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn repeated_samples_are_not_fresh() {
    struct Stuck;
    impl ErrorType for Stuck {
        type Error = ErrorKind;
    }
    impl ForceTorqueSensor for Stuck {
        fn read(&mut self) -> Result<WrenchSample, ErrorKind> {
            std::thread::sleep(Duration::from_millis(2));
            Ok(WrenchSample::new(Wrench::ZERO, 7))
        }
    }
    let mut ft = FtPipeline::new(Stuck);
    ft.set_stale_after(Some(Duration::from_millis(30)));
    let mut stale = false;
    for _ in 0..200 {
        if let Err(e) = ft.read() {
            assert_eq!(e.kind(), ErrorKind::Stale);
            stale = true;
            break;
        }
    }
    assert!(stale);
    assert!(ft.stats().repeated > 0);
}

#[test]
fn gravity_compensation_in_random_orientations_reads_zero() {
    let tool = ToolLoad::new(1.3, Vector3::new(0.02, -0.01, 0.07)).unwrap();
    let mount = Pose::rot_z(-PI / 2.0) * Pose::rot_x(PI);
    let g = Vector3::new(0.0, 0.0, -9.80665);
    let mut rng = fmc_signal::SplitMix64::new(12345);
    let mut rnd = move || rng.uniform() * 2.0 * PI - PI;
    for _ in 0..10 {
        let tool_in_base =
            Pose::from_fixed_angles(0.0, 0.0, 0.0, rnd(), rnd() / 2.0, rnd()).rotation;
        let sensor_in_base = tool_in_base * mount.rotation;
        let reading = tool.gravity_wrench(&sensor_in_base, &g);
        let mut ft = scripted(move |_| Some(reading));
        ft.processor_mut().set_spatial_transform(mount).unwrap();
        ft.processor_mut()
            .set_tool_orientation(tool_in_base)
            .unwrap();
        let raw = ft.read().unwrap();
        assert!(raw.wrench.force.norm() > 12.0); // uncompensated: the weight
        ft.processor_mut().set_tool_load(Some(tool));
        ft.processor_mut().apply_transform(WrenchFrame::BaseAligned);
        assert!(ft.read().unwrap().wrench.to_vector().norm() < 1e-9);
    }
}

#[test]
fn identification_recovers_mass_com_and_offset_from_noisy_readings() {
    let tool = ToolLoad::new(0.85, Vector3::new(-0.005, 0.012, 0.094)).unwrap();
    let offset = w([1.5, -0.7, 4.0, 0.03, -0.05, 0.01]);
    let g = Vector3::new(0.0, 0.0, -9.80665);
    let mut k = 0u64;
    let obs: Vec<_> = (0..8)
        .map(|i| {
            let a = i as f64 * 0.8;
            let r = Pose::from_fixed_angles(0.0, 0.0, 0.0, a, 0.6 * a.sin(), 0.3 * a).rotation;
            k += 1;
            // Small deterministic "noise" on the averaged reading.
            let n = ((k * 7919) % 13) as f64 / 13.0 - 0.5;
            let reading = offset
                + tool.gravity_wrench(&r, &g)
                + w([0.01 * n, -0.01 * n, 0.01 * n, 1e-4 * n, 0.0, -1e-4 * n]);
            fmc_devices::ToolObservation {
                sensor_orientation: r,
                wrench: reading,
            }
        })
        .collect();
    let id = identify_tool(&obs, &g).unwrap();
    assert!((id.load.mass - 0.85).abs() < 0.005, "{}", id.load.mass);
    assert!((id.load.com - tool.com).norm() < 1e-3, "{:?}", id.load.com);
    assert!((id.offset.force - offset.force).norm() < 0.02);
    assert!(id.residual_rms.force.norm() < 0.02);
}

proptest! {
    /// The transform of eq. 3-7 / 4-1 changes components, not physics: the power of any
    /// tool twist against the measured wrench is the same in every frame.
    #[test]
    fn transform_preserves_twist_wrench_power(
        f in prop::array::uniform6(-50.0..50.0f64),
        v in prop::array::uniform6(-2.0..2.0f64),
        m in prop::array::uniform6(-1.0..1.0f64),
        o in prop::array::uniform3(-PI..PI),
    ) {
        let mount = Pose::from_fixed_angles(0.1 * m[0], 0.1 * m[1], 0.1 * m[2], 3.0 * m[3], 3.0 * m[4], 3.0 * m[5]);
        let tool_in_base = Pose::from_fixed_angles(0.0, 0.0, 0.0, o[0], o[1], o[2]);
        let ws = w(f);
        let mut ft = scripted(move |_| Some(ws));
        ft.processor_mut().set_spatial_transform(mount).unwrap();
        ft.processor_mut().set_tool_orientation(tool_in_base.rotation).unwrap();
        // A twist of the sensor body written in the sensor frame, then in tool and B frames.
        let ts = Twist::from_vector(&Vector6::from(v));
        let tt = mount.transform_twist(&ts);
        let tb = tool_in_base.transform_twist(&tt);
        let p_sensor = ts.power(&ws);
        ft.processor_mut().apply_transform(WrenchFrame::Tool);
        let p_tool = tt.power(&ft.read().unwrap().wrench);
        ft.processor_mut().apply_transform(WrenchFrame::BaseAligned);
        let p_base = tb.power(&ft.read().unwrap().wrench);
        prop_assert!((p_sensor - p_tool).abs() < 1e-9 * (1.0 + p_sensor.abs()));
        prop_assert!((p_sensor - p_base).abs() < 1e-9 * (1.0 + p_sensor.abs()));
    }
}

//! The current–torque procedure (thesis 3.1.1.1) on simulated PowerCube modules over the
//! virtual bus, through the `JointModule` trait only; identified dead band and slope
//! against the module file's true values.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::print_stderr
)] // helpers outside #[test] fns; results printed with --no-capture

use std::time::Duration;

use fmc_devices::{ErrorType, JointCommand, JointModule, JointState};
use fmc_ident::{
    BarLoad, CurrentTorquePlan, CurrentTorquePoint, IdentError, SplitMix64, StaticLimits, Sweep,
    fit_current_torque, run_current_torque,
};
use fmc_powercube::bus::{BitRate, ClockMode, VirtualBus};
use fmc_powercube::codec::ModuleId;
use fmc_powercube::sim::{Injection, ModuleSpec, SimArm};
use fmc_powercube::{CurrentTorqueMap, CurrentTorqueMapFile, ModuleConfig, PowerCube};

/// The unit map: effort = current (A), so the procedure's effort commands are currents.
const UNIT_MAP: CurrentTorqueMap = CurrentTorqueMap {
    dead_band: 0.0,
    torque_per_amp: 1.0,
};

/// Adds Gaussian noise of `sigma` rad to the angle read (the workspace's seeded generator).
struct NoisyAngle<J> {
    inner: J,
    sigma: f64,
    rng: SplitMix64,
}

impl<J: ErrorType> ErrorType for NoisyAngle<J> {
    type Error = J::Error;
}

impl<J: JointModule> JointModule for NoisyAngle<J> {
    fn state(&mut self) -> Result<JointState, Self::Error> {
        let mut s = self.inner.state()?;
        s.position += self.sigma * self.rng.gaussian();
        Ok(s)
    }
    fn command(&mut self, c: JointCommand) -> Result<(), Self::Error> {
        self.inner.command(c)
    }
    fn halt(&mut self) -> Result<(), Self::Error> {
        self.inner.halt()
    }
}

struct Rig {
    bus: VirtualBus,
    arm: SimArm,
    id: ModuleId,
}

fn rig(spec: ModuleSpec) -> Rig {
    let bus = VirtualBus::new(BitRate::M1, ClockMode::Simulated);
    let id = ModuleId::new(1).unwrap();
    let arm = SimArm::spawn(&bus, vec![(id, spec)]).unwrap();
    Rig { bus, arm, id }
}

/// Homes the module, then hangs the bar (as a user mounts it after homing).
fn open(r: &Rig, load: &BarLoad) -> PowerCube<fmc_powercube::bus::VirtualNode> {
    let cfg = ModuleConfig {
        torque_map: Some(UNIT_MAP),
        ..ModuleConfig::default()
    };
    let mut m = PowerCube::open(r.bus.node(), r.id, cfg).unwrap();
    m.home_and_wait(Duration::from_secs(30)).unwrap();
    assert!(r.arm.inject(
        r.id,
        Injection::GravityLoad {
            moment: load.moment(),
            vertical_at: 0.0,
        }
    ));
    m
}

struct Outcome {
    points: Vec<CurrentTorquePoint>,
    fit: fmc_ident::CurrentTorqueFit,
    true_dead_band: f64,
    true_slope: f64,
}

fn identify(spec: ModuleSpec, load: BarLoad, sigma: f64) -> Outcome {
    let true_dead_band = spec.dead_band;
    let true_slope = spec.torque_per_amp();
    let limits = StaticLimits::from_rated_current(spec.limits.max_current);
    let r = rig(spec);
    let m = open(&r, &load);
    let plan = CurrentTorquePlan::new(load, limits, limits.static_current_a, 20).unwrap();
    let mut joint = NoisyAngle {
        inner: m,
        sigma,
        rng: SplitMix64::new(7),
    };
    let mut pacer = r.bus.pacer();
    let points = run_current_torque(&mut joint, &mut pacer, &plan).unwrap();
    let fit = fit_current_torque(&points).unwrap();
    Outcome {
        points,
        fit,
        true_dead_band,
        true_slope,
    }
}

/// Angle noise of the thesis's reading: the angle was read off the PowerCube demo
/// interface by eye (section 3.1.1.1.1); the thesis states no figure, only the r² its
/// scatter gave (0.9806, 0.9948). 0.5° is the noise that, with the simulated friction,
/// gives an r² of that order (asserted below).
const THESIS_ANGLE_NOISE: f64 = 0.5 * std::f64::consts::PI / 180.0;

fn check(o: &Outcome, name: &str) {
    let f = &o.fit;
    let db_err = (f.dead_band_a - o.true_dead_band).abs() / o.true_dead_band;
    let k_err = (f.slope_nm_per_a - o.true_slope).abs() / o.true_slope;
    eprintln!(
        "{name}: dead band {:.4} A (true {}), slope {:.4} N*m/A (true {}), r2 {:.4}, \
         hysteresis mean {:.3} max {:.3} N*m, {} points",
        f.dead_band_a,
        o.true_dead_band,
        f.slope_nm_per_a,
        o.true_slope,
        f.r2,
        f.hysteresis_mean_nm,
        f.hysteresis_max_nm,
        o.points.len()
    );
    assert!(
        db_err < 0.05,
        "{name}: dead band off by {:.1} %",
        db_err * 100.0
    );
    assert!(k_err < 0.05, "{name}: slope off by {:.1} %", k_err * 100.0);
    assert!(f.r2 > 0.97 && f.r2 < 1.0, "{name}: r2 {}", f.r2);
    // Friction makes the down sweep sit above the up sweep.
    assert!(f.hysteresis_mean_nm > 0.0, "{name}: no hysteresis");
    assert_eq!(o.points.iter().filter(|p| p.sweep == Sweep::Up).count(), 21);
    assert_eq!(o.fit.residuals_nm.len(), o.points.len());
    // One up/down difference per level both sweeps visited (0 .. the top, 20 levels),
    // whose mean and largest magnitude are the summary values.
    let h = &o.fit.hysteresis_per_level;
    assert_eq!(h.len(), 20, "{name}");
    let mean = h.iter().map(|l| l.down_minus_up_nm).sum::<f64>() / h.len() as f64;
    assert!((mean - f.hysteresis_mean_nm).abs() < 1e-12);
    let max = h
        .iter()
        .map(|l| l.down_minus_up_nm.abs())
        .fold(0.0, f64::max);
    assert_eq!(max, f.hysteresis_max_nm);
    assert!(h.windows(2).all(|w| w[0].current_a < w[1].current_a));
}

#[test]
fn pr090_dead_band_and_slope_within_5_percent_at_the_thesis_noise() {
    // 0.6 m bar of 0.8 kg with a 2 kg weight: moment (0.24 + 1.2) g = 14.1 N*m.
    let load = BarLoad::new(0.6, 0.8, 2.0).unwrap();
    let o = identify(ModuleSpec::pr090().unwrap(), load, THESIS_ANGLE_NOISE);
    check(&o, "PR 090");
}

#[test]
fn pr110_dead_band_and_slope_within_5_percent_at_the_thesis_noise() {
    let load = BarLoad::new(0.8, 1.2, 5.0).unwrap();
    let o = identify(ModuleSpec::pr110().unwrap(), load, THESIS_ANGLE_NOISE);
    check(&o, "PR 110");
}

#[test]
fn a_plan_above_the_static_limit_is_refused_before_anything_moves() {
    let load = BarLoad::new(0.6, 0.8, 2.0).unwrap();
    let limits = StaticLimits::from_rated_current(6.0);
    let e = CurrentTorquePlan::new(load, limits, 2.5, 20).unwrap_err();
    assert_eq!(
        e,
        IdentError::ExceedsStaticLimit {
            requested_a: 2.5,
            limit_a: 2.0
        }
    );
    // A torque bound the bar cannot hold within 70°: 4.4 N*m/A x 2 A = 8.8 > 2.9 N*m.
    let light = BarLoad::new(0.3, 0.1, 1.0).unwrap();
    let limits = StaticLimits {
        slope_bound_nm_per_a: Some(4.4),
        ..limits
    };
    assert!(matches!(
        CurrentTorquePlan::new(light, limits, 2.0, 20),
        Err(IdentError::LoadTooLight { .. })
    ));
    assert!(BarLoad::new(f64::NAN, 1.0, 1.0).is_err());
    // The static limit can be lowered below MaxCur / 3, never raised above it.
    let e = StaticLimits::for_module(10.0, Some(50.0), None, 1.0).unwrap_err();
    assert!(matches!(
        e,
        IdentError::StaticLimitAboveRated { cap_a, .. } if (cap_a - 10.0 / 3.0).abs() < 1e-12
    ));
    assert!(e.to_string().contains("nothing was moved"), "{e}");
    let low = StaticLimits::for_module(10.0, Some(2.0), None, 1.0).unwrap();
    assert_eq!(low.static_current_a, 2.0);
    let third = StaticLimits::for_module(10.0, Some(10.0 / 3.0), None, 1.0).unwrap();
    assert_eq!(third.static_current_a, 10.0 / 3.0);
    assert_eq!(
        StaticLimits::for_module(10.0, None, None, 1.0)
            .unwrap()
            .static_current_a,
        10.0 / 3.0
    );
    assert!(BarLoad::new(0.5, 0.0, 0.0).is_err());
}

#[test]
fn the_angle_guard_halts_a_joint_that_rises_too_far() {
    // No slope bound, a light bar (moment 0.74 N*m): at 1.0 A the motor makes 1.8 N*m,
    // more than the bar can hold at any angle; the run stops at 70°.
    let spec = ModuleSpec::pr090().unwrap();
    let light = BarLoad::new(0.3, 0.1, 0.2).unwrap();
    let r = rig(spec);
    let mut m = open(&r, &light);
    let plan =
        CurrentTorquePlan::new(light, StaticLimits::from_rated_current(6.0), 2.0, 4).unwrap();
    let mut pacer = r.bus.pacer();
    let e = run_current_torque(&mut m, &mut pacer, &plan).unwrap_err();
    match e {
        IdentError::AngleExceeded {
            angle_rad,
            current_a,
            limit_rad,
        } => {
            assert_eq!(current_a, 1.0);
            assert!(
                angle_rad > limit_rad && angle_rad < limit_rad + 0.2,
                "{angle_rad}"
            );
        }
        e => panic!("{e}"),
    }
    // Halted: the brake holds the joint where the guard stopped it.
    let s1 = m.state().map(|s| s.position);
    let t = fmc_devices::Clock::now(&pacer) + Duration::from_secs(1);
    fmc_devices::Pacer::wait_until(&mut pacer, t).unwrap();
    let s2 = m.state().map(|s| s.position);
    if let (Ok(a), Ok(b)) = (s1, s2) {
        assert!((a - b).abs() < 1e-6);
    }
}

#[test]
fn the_written_map_file_drives_the_effort_command() {
    let load = BarLoad::new(0.6, 0.8, 2.0).unwrap();
    let o = identify(ModuleSpec::pr090().unwrap(), load, THESIS_ANGLE_NOISE);
    let dir = std::env::temp_dir().join(format!("fmc-ident-map-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("pr090-map.toml");
    let fitted = CurrentTorqueMap {
        dead_band: o.fit.dead_band_a,
        torque_per_amp: o.fit.slope_nm_per_a,
    };
    CurrentTorqueMapFile::new(fitted, None, Some(o.fit.r2), "fmc ident current-torque")
        .write_atomic(&path)
        .unwrap();
    assert!(!dir.join("pr090-map.toml.tmp").exists());
    let file = CurrentTorqueMapFile::load(&path).unwrap();
    assert_eq!(file.dead_band_a, o.fit.dead_band_a);
    assert_eq!(file.slope_nm_per_a, o.fit.slope_nm_per_a);
    // The driver with the identified map: an effort of 6 N*m lifts the bar to
    // asin(6 / moment) (within the friction band).
    let map = file.map();
    let r = rig(ModuleSpec::pr090().unwrap());
    let cfg = ModuleConfig {
        torque_map: Some(map),
        ..ModuleConfig::default()
    };
    let mut m = PowerCube::open(r.bus.node(), r.id, cfg).unwrap();
    m.home_and_wait(Duration::from_secs(30)).unwrap();
    r.arm.inject(
        r.id,
        Injection::GravityLoad {
            moment: load.moment(),
            vertical_at: 0.0,
        },
    );
    m.command(JointCommand::effort(6.0).unwrap()).unwrap();
    let _ = m.wait_motion(Duration::from_secs(5));
    let mut pacer = r.bus.pacer();
    use fmc_devices::{Clock, Pacer};
    let t = pacer.now() + Duration::from_secs(3);
    pacer.wait_until(t).unwrap();
    let s = m.state().unwrap();
    let torque = load.torque_at(s.position);
    assert!(
        (torque - 6.0).abs() < 0.7,
        "effort 6 N*m held the bar at {} rad = {torque} N*m",
        s.position
    );
    std::fs::remove_dir_all(&dir).ok();
}

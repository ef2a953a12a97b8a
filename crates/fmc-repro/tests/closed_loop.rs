//! Closed-loop behaviour of the chapter-4 laws on the simulated testbed (thesis parameters,
//! 1/75 SNR noise, 16-point moving average over a 240 Hz stream, position-servo plant).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use fmc_control::{
    Accommodation, CompliantControl, ForcePid, GuardedApproach, VirtualFixture, gains_mm_per_lbf,
};
use fmc_criteria::response::{overshoot_pct, settling_time, slope_through_origin};
use fmc_math::nalgebra::{Vector3, Vector6};
use fmc_math::units::{lbf_to_n, mm_per_lbf_to_m_per_n};
use fmc_sim::SplitMix64;

fn fz_ref() -> Vector6<f64> {
    Vector6::new(0.0, 0.0, lbf_to_n(5.0), 0.0, 0.0, 0.0)
}

/// Section 4.3: PID (0.1, 0.1, 0.01) at 15 Hz, 2.25 mm/s approach, 5 lb on the scale.
#[test]
fn pure_force_regulation_settles_at_5_lb_within_2_percent() {
    let mut cell = common::cell(Some("compliant-scale"), 11);
    let pid = ForcePid::new(
        gains_mm_per_lbf([0.0, 0.0, 0.1]),
        gains_mm_per_lbf([0.0, 0.0, 0.1]),
        gains_mm_per_lbf([0.0, 0.0, 0.01]),
        fz_ref(),
    )
    .unwrap();
    let law = GuardedApproach::new(-Vector3::z(), 2.25e-3, lbf_to_n(0.25), pid).unwrap();
    let mut ctl = common::controller(&cell, law, 15.0);
    let rec = common::run(&mut cell, &mut ctl, 15 * 25, |_| {});
    assert!(rec.run.stop.is_none(), "{:?}", rec.run.stop);
    let contact = ctl.law().contact_cycle().unwrap() as usize;
    // Contact about 4 s after the start, as in figure 4-9 (surface 9 mm below).
    let tc = rec.run.records[contact].t;
    assert!((3.5..4.5).contains(&tc), "contact at {tc}");
    let t: Vec<f64> = rec.run.records[contact..].iter().map(|r| r.t).collect();
    let f: Vec<f64> = rec.contact[contact..].iter().map(|c| c.z).collect();
    let target = lbf_to_n(5.0);
    let ts = settling_time(&t, &f, target, 0.02).expect("settles within 2 %");
    assert!(ts < 15.0, "settling {ts} s");
    let last = &f[f.len() - 30..];
    let mean = last.iter().sum::<f64>() / last.len() as f64;
    assert!((mean - target).abs() < 0.02 * target, "final {mean} N");
}

/// Section 4.2.1.2: under random pushes the tool stays on the virtual plane.
#[test]
fn virtual_fixture_keeps_the_tool_on_its_plane_under_random_pushes() {
    let mut cell = common::cell(None, 5);
    let p0 = cell.start_tool_pose().translation;
    // A plane through the start point, tilted 30 degrees about y (contains y).
    let (s, c) = 30f64.to_radians().sin_cos();
    let pts = [
        p0,
        p0 + Vector3::new(0.1 * c, 0.0, 0.1 * s),
        p0 + Vector3::new(0.0, 0.1, 0.0),
    ];
    let k = mm_per_lbf_to_m_per_n(3.5);
    let fixture = VirtualFixture::plane(pts, Vector3::new(k, k, 1.5 * k), lbf_to_n(0.25)).unwrap();
    let check = fixture.clone();
    let mut ctl = common::controller(&cell, fixture, 15.0);
    let mut rng = SplitMix64::new(99);
    let mut next = 0.0;
    let mut worst: f64 = 0.0;
    let rec = common::run(&mut cell, &mut ctl, 15 * 20, |c| {
        if c.t >= next {
            next += 1.0;
            let d = Vector3::new(rng.gaussian(), rng.gaussian(), rng.gaussian()).normalize();
            let p = d * lbf_to_n(0.5 + 1.5 * rng.uniform());
            common::push(c, Vector6::new(p.x, p.y, p.z, 0.0, 0.0, 0.0));
        }
        let pos = c.truth.as_ref().unwrap().tool_position();
        worst = worst.max(check.distance(&pos));
    });
    assert!(rec.run.stop.is_none(), "{:?}", rec.run.stop);
    let travelled = (rec.run.records.last().unwrap().position - p0).norm();
    assert!(travelled > 0.01, "the pushes moved the tool {travelled} m");
    assert!(worst < 0.5e-3, "left the plane by {} mm", worst * 1e3);
}

/// Section 4.2: velocity proportional to force per axis, slope K / T (K = 3.5, 5.25 mm/lbf).
/// Pushes stay below the supervisor's 50 mm/s rate limit.
#[test]
fn accommodation_velocity_is_proportional_to_force_per_axis() {
    let rate = 15.0;
    let mut slopes = [0.0; 2];
    for (n, axis) in [0usize, 2].into_iter().enumerate() {
        let mut cell = common::cell(None, 3 + n as u64);
        let mut ctl = common::controller(&cell, Accommodation::thesis(), rate);
        // Four pushes of 3 s each, one after the other.
        let pushes = [0.35, -0.5, 0.55, -0.45];
        let rec = common::run(&mut cell, &mut ctl, 45 * 4, |c| {
            if c.k.is_multiple_of(45) {
                let mut f = Vector6::zeros();
                f[axis] = lbf_to_n(pushes[(c.k / 45) as usize]);
                common::push(c, f);
            }
        });
        assert!(rec.run.stop.is_none(), "{:?}", rec.run.stop);
        let mut forces = Vec::new();
        let mut speeds = Vec::new();
        for (k, (hand, v)) in rec.hand.iter().zip(&rec.velocity).enumerate() {
            // Steady state: the last second of each push.
            if k % 45 >= 30 {
                forces.push(hand[axis]);
                speeds.push(v[axis]);
            }
        }
        slopes[n] = slope_through_origin(&forces, &speeds);
    }
    let kx = mm_per_lbf_to_m_per_n(3.5) * rate;
    let kz = mm_per_lbf_to_m_per_n(5.25) * rate;
    assert!(
        (slopes[0] / kx - 1.0).abs() < 0.05,
        "x: {} vs {}",
        slopes[0],
        kx
    );
    assert!(
        (slopes[1] / kz - 1.0).abs() < 0.05,
        "z: {} vs {}",
        slopes[1],
        kz
    );
    assert!((slopes[1] / slopes[0] - 1.5).abs() < 0.08);
}

/// Section 4.4: compliant control, K_P = 0.003 / 0.01 / 0.03: higher gain settles faster and
/// overshoots at least as much.
#[test]
fn compliant_control_trades_overshoot_for_settling_time() {
    let mut results = Vec::new();
    for kp in [0.003, 0.01, 0.03] {
        let mut cell = common::cell(Some("compliant-scale"), 21);
        let law = CompliantControl::new(gains_mm_per_lbf([0.0, 0.0, kp]), fz_ref()).unwrap();
        let law = GuardedApproach::new(-Vector3::z(), 2.5e-3, lbf_to_n(0.25), law).unwrap();
        let mut ctl = common::controller(&cell, law, 15.0);
        let rec = common::run(&mut cell, &mut ctl, 15 * 60, |_| {});
        assert!(rec.run.stop.is_none());
        let c = ctl.law().contact_cycle().unwrap() as usize;
        let t: Vec<f64> = rec.run.records[c..].iter().map(|r| r.t).collect();
        let f: Vec<f64> = rec.contact[c..].iter().map(|c| c.z).collect();
        let ts = settling_time(&t, &f, lbf_to_n(5.0), 0.02).unwrap_or(f64::INFINITY);
        results.push((kp, ts, overshoot_pct(&f, lbf_to_n(5.0))));
    }
    assert!(
        results[0].1 > results[1].1 && results[1].1 > results[2].1,
        "{results:?}"
    );
    assert!(
        results[2].2 >= results[1].2 && results[1].2 >= results[0].2,
        "{results:?}"
    );
}

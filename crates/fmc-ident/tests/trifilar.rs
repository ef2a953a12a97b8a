//! Trifilar pendulum (thesis 3.1.1.2, eq. 3-4, 3-5, appendix B, D) and knife edge.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::print_stderr
)] // helpers outside #[test] fns; results printed with --no-capture

use std::path::PathBuf;

use fmc_ident::{
    CalibrationRun, InertiaCorrection, Shape, SplitMix64, TrifilarPendulum, knife_edge_com,
};
use fmc_math::units::STANDARD_GRAVITY;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/ident")
        .join(name)
}

fn simple() -> TrifilarPendulum {
    TrifilarPendulum {
        string_length_m: 1.0,
        string_radius_m: 0.5,
        plate_mass_kg: 1.0,
        plate_inertia_kgm2: 0.1,
        period_resolution_s: 0.1,
        string_length_uncertainty_m: 0.0,
        string_radius_uncertainty_m: 0.0,
        mass_uncertainty_kg: 0.0,
        plate_inertia_uncertainty_kgm2: 0.0,
        plate_period: None,
    }
}

#[test]
fn the_formula_gives_the_hand_computed_inertia() {
    let p = simple();
    // J = M g r^2 T^2 / (4 pi^2 L) = 2 * 9.80665 * 0.25 * 4 / (4 pi^2) with M = 2 kg, T = 2 s.
    let want = 2.0 * STANDARD_GRAVITY * 0.25 * 4.0 / (4.0 * std::f64::consts::PI.powi(2));
    let r = p.measure(1.0, 2.0, 1, None).unwrap();
    assert!((r.total_kgm2 - want).abs() < 1e-12);
    assert!((r.object_kgm2 - (want - 0.1)).abs() < 1e-12);
    assert!((p.period_of(2.0, want) - 2.0).abs() < 1e-12);
    // eq. 3-5: a period to 0.1 s (dT = 0.05 s) gives dJ/J = 2 dT / T = 5 % at T = 2 s;
    // ten cycles timed make it ten times smaller.
    assert!((r.period_term - 0.05).abs() < 1e-12);
    assert!((r.total_relative_uncertainty - 0.05).abs() < 1e-12);
    let r10 = p.measure(1.0, 2.0, 10, None).unwrap();
    assert!((r10.period_term - 0.005).abs() < 1e-12);
    assert!(p.measure(-1.0, 2.0, 1, None).is_err());
    assert!(p.measure(1.0, f64::NAN, 1, None).is_err());
}

#[test]
fn appendix_b_loads_and_its_reading_is_consistent() {
    let p = TrifilarPendulum::load(&fixture("trifilar-appendix-b.toml")).unwrap();
    assert_eq!(p.string_length_m, 1.8288);
    assert_eq!(p.plate_mass_kg, 3.671);
    // The theoretical plate inertia as a solid disc gives the diameter the fixture reads.
    let d = (8.0 * p.plate_inertia_kgm2 / p.plate_mass_kg).sqrt();
    assert!((d - 0.7651).abs() < 1e-3, "{d}");
    // A 12.954 mm "diameter" would be 3500 times too small an inertia.
    let tiny = p.plate_mass_kg * 0.012954f64.powi(2) / 8.0;
    assert!(p.plate_inertia_kgm2 / tiny > 3000.0);
}

#[test]
fn the_appendix_d_correction_fitted_on_standard_shapes_removes_the_error() {
    let p = TrifilarPendulum::load(&fixture("trifilar-appendix-b.toml")).unwrap();
    let runs = InertiaCorrection::load_runs(&fixture("trifilar-calibration.toml")).unwrap();
    assert_eq!(runs.len(), 8);
    let (c, pts) = InertiaCorrection::fit(&p, &runs).unwrap();
    eprintln!(
        "e(x) = {:.4} + {:.4}/x, rms {:.4}",
        c.a, c.b, c.rms_residual
    );
    // The error grows as the ratio falls (thesis 3.1.1.2.2): b > 0.
    assert!(c.b > 0.05 && c.a > 0.0, "{c:?}");
    let small = pts
        .iter()
        .cloned()
        .fold((f64::INFINITY, 0.0), |m, q| if q.0 < m.0 { q } else { m });
    let large = pts
        .iter()
        .cloned()
        .fold((0.0, 0.0), |m, q| if q.0 > m.0 { q } else { m });
    assert!(small.1 > large.1);
    // A held-out object, made like the fixture's runs (k = 1.11581 over-reading, the
    // calculated plate inertia subtracted): a PR 090-sized block of 2.9 kg with the
    // appendix-C inertia 0.014914532 kg*m^2.
    let k = 0.299744 / 0.268634;
    let (m, j_true) = (2.9, 0.014914532);
    let t = p.period_of(p.plate_mass_kg + m, k * (p.plate_inertia_kgm2 + j_true));
    let t = (t * 100.0).round() / 100.0; // ten cycles to 0.1 s
    let raw = p.measure(m, t, 10, None).unwrap();
    let fixed = p.measure(m, t, 10, Some(&c)).unwrap();
    let raw_err = (raw.object_kgm2 - j_true).abs() / j_true;
    let fixed_err = (fixed.corrected_kgm2 - j_true).abs() / j_true;
    eprintln!(
        "held out: raw {:.6} ({:.1} %), corrected {:.6} ({:.1} %), +- {:.6}",
        raw.object_kgm2,
        raw_err * 100.0,
        fixed.corrected_kgm2,
        fixed_err * 100.0,
        fixed.object_uncertainty_kgm2
    );
    assert!(raw_err > 1.0, "uncorrected error only {raw_err}");
    assert!(fixed_err < raw_err / 4.0, "corrected error {fixed_err}");
    // And every calibration shape comes back close to its calculated inertia.
    for r in &runs {
        let got = p
            .measure(r.mass_kg, r.period_s, r.cycles, Some(&c))
            .unwrap();
        let calc = r.shape.inertia(r.mass_kg);
        assert!(
            (got.corrected_kgm2 - calc).abs() / calc < 0.05,
            "{}: {} vs {calc}",
            r.name,
            got.corrected_kgm2
        );
    }
}

#[test]
fn shapes_have_their_textbook_inertias() {
    assert!((Shape::Cylinder { radius_m: 0.1 }.inertia(2.0) - 0.01).abs() < 1e-15);
    let tube = Shape::Tube {
        outer_radius_m: 0.1,
        inner_radius_m: 0.1,
    };
    assert!((tube.inertia(2.0) - 0.02).abs() < 1e-15);
    let plate = Shape::Plate {
        length_m: 0.3,
        width_m: 0.4,
    };
    assert!((plate.inertia(12.0) - 0.25).abs() < 1e-15);
}

#[test]
fn knife_edge_gives_the_mean_balance_point_and_its_standard_error() {
    let k = knife_edge_com(&[
        [0.050, 0.055, 0.040],
        [0.052, 0.055, 0.042],
        [0.054, 0.055, 0.044],
    ])
    .unwrap();
    assert!((k.com_m[0] - 0.052).abs() < 1e-12);
    assert!((k.com_m[1] - 0.055).abs() < 1e-12);
    // sd 0.002, n 3: se = 0.002 / sqrt 3.
    assert!((k.standard_error_m[0] - 0.002 / 3f64.sqrt()).abs() < 1e-12);
    assert_eq!(k.standard_error_m[1], 0.0);
    assert!(knife_edge_com(&[]).is_err());
    assert!(knife_edge_com(&[[f64::NAN, 0.0, 0.0]]).is_err());
}

#[test]
fn the_mass_term_is_dm_over_m_and_the_plate_term_adds_in_quadrature() {
    // J = M g r^2 T^2 / (4 pi^2 L) is linear in M: dJ/J = dM/M, with M the plate's and
    // the object's weighings (dM = sqrt 2 dm).
    let p = TrifilarPendulum {
        mass_uncertainty_kg: 0.01,
        period_resolution_s: 0.0,
        ..simple()
    };
    let r = p.measure(1.0, 2.0, 1, None).unwrap();
    assert!((r.total_relative_uncertainty - 2f64.sqrt() * 0.01 / 2.0).abs() < 1e-15);
    assert_eq!(
        r.raw_object_uncertainty_kgm2,
        r.total_relative_uncertainty * r.total_kgm2
    );
    let p = TrifilarPendulum {
        plate_inertia_uncertainty_kgm2: 0.003,
        ..p
    };
    let r2 = p.measure(1.0, 2.0, 1, None).unwrap();
    let want = (r.raw_object_uncertainty_kgm2.powi(2) + 0.003f64.powi(2)).sqrt();
    assert!((r2.object_uncertainty_kgm2 - want).abs() < 1e-15);
    assert_eq!(r2.correction_term, 0.0);
    // A timed plate: its inertia from the period, its uncertainty from eq. 3-5.
    let t0 = p.period_of(p.plate_mass_kg, 0.1);
    let q = simple().with_plate_period(t0, 10).unwrap();
    assert!((q.plate_inertia_kgm2 - 0.1).abs() < 1e-12);
    assert!((q.plate_inertia_uncertainty_kgm2 - 0.1 * 2.0 * 0.005 / t0).abs() < 1e-12);
    assert!(simple().with_plate_period(0.0, 1).is_err());
}

/// The rig behind the Monte-Carlo runs: appendix B's pendulum as the truth.
const L_TRUE: f64 = 1.8288;
const R_TRUE: f64 = 0.3571;
const MP_TRUE: f64 = 3.671;
const JP_TRUE: f64 = 0.268634;

/// A reading of `cycles` periods on a stopwatch of `resolution` s.
fn timed(period: f64, cycles: u32, resolution: f64) -> f64 {
    let n = f64::from(cycles);
    (n * period / resolution).round() * resolution / n
}

/// The file a user writes for the rig: every length and mass read with its error.
fn measured_rig(rng: &mut SplitMix64, d_plate: f64) -> TrifilarPendulum {
    let (dl, dr, dm) = (0.002, 0.001, 0.005);
    TrifilarPendulum {
        string_length_m: L_TRUE + dl * rng.gaussian(),
        string_radius_m: R_TRUE + dr * rng.gaussian(),
        plate_mass_kg: MP_TRUE + dm * rng.gaussian(),
        plate_inertia_kgm2: JP_TRUE + d_plate * rng.gaussian(),
        period_resolution_s: 0.1,
        string_length_uncertainty_m: dl,
        string_radius_uncertainty_m: dr,
        mass_uncertainty_kg: dm,
        plate_inertia_uncertainty_kgm2: d_plate,
        plate_period: None,
    }
}

fn truth() -> TrifilarPendulum {
    TrifilarPendulum {
        string_length_m: L_TRUE,
        string_radius_m: R_TRUE,
        plate_mass_kg: MP_TRUE,
        plate_inertia_kgm2: JP_TRUE,
        ..simple()
    }
}

#[test]
fn the_stated_uncertainty_covers_the_true_inertia_in_a_seeded_monte_carlo() {
    let true_rig = truth();
    let mut rng = SplitMix64::new(0x3_1_1_2);
    let runs = 4000;
    let (mut covered, mut covered_timed, mut old_covered) = (0, 0, 0);
    for _ in 0..runs {
        let (m, j) = (rng.uniform_in(2.0, 10.0), rng.uniform_in(0.02, 0.3));
        let t = timed(true_rig.period_of(MP_TRUE + m, JP_TRUE + j), 10, 0.1);
        let m_read = m + 0.005 * rng.gaussian();
        // The plate inertia from a file (known to 5e-3 kg*m^2) ...
        let p = measured_rig(&mut rng, 0.005);
        let r = p.measure(m_read, t, 10, None).unwrap();
        if (r.object_kgm2 - j).abs() <= r.object_uncertainty_kgm2 {
            covered += 1;
        }
        // ... what the statement without the plate term would have said ...
        if (r.object_kgm2 - j).abs() <= r.total_relative_uncertainty * r.total_kgm2 {
            old_covered += 1;
        }
        // ... and timed on the same pendulum (`--plate-period-s`, ten cycles).
        let t0 = timed(true_rig.period_of(MP_TRUE, JP_TRUE), 10, 0.1);
        let q = p.with_plate_period(t0, 10).unwrap();
        let r = q.measure(m_read, t, 10, None).unwrap();
        if (r.object_kgm2 - j).abs() <= r.object_uncertainty_kgm2 {
            covered_timed += 1;
        }
    }
    let f = |n: usize| n as f64 / runs as f64;
    eprintln!(
        "1-sigma coverage over {runs} runs: {:.3} (plate from file), {:.3} (plate timed), \
         {:.3} (without the plate term)",
        f(covered),
        f(covered_timed),
        f(old_covered)
    );
    assert!(f(covered) >= 0.68, "coverage {}", f(covered));
    assert!(f(covered_timed) >= 0.68, "coverage {}", f(covered_timed));
    assert!(
        f(old_covered) < 0.68,
        "the plate term should matter: {}",
        f(old_covered)
    );
}

#[test]
fn the_corrected_uncertainty_covers_the_true_inertia_in_a_seeded_monte_carlo() {
    // The rig of the calibration fixture: the formula over-reads every total inertia by
    // k (an effective string radius smaller than the one measured), the calculated plate
    // inertia is subtracted; the appendix-D correction is fitted afresh on each run from
    // the fixture's eight standard shapes (masses re-drawn within 10 %).
    let shapes = InertiaCorrection::load_runs(&fixture("trifilar-calibration.toml")).unwrap();
    let k = 0.299744 / 0.268634;
    let true_rig = truth();
    let mut rng = SplitMix64::new(0xD);
    let runs = 1500;
    let (mut covered, mut old_covered) = (0, 0);
    let mut worst_rel = 0.0f64;
    for _ in 0..runs {
        let p = measured_rig(&mut rng, 0.0);
        let cal: Vec<CalibrationRun> = shapes
            .iter()
            .map(|s| {
                let m = s.mass_kg * rng.uniform_in(0.9, 1.1);
                let jt = s.shape.inertia(m);
                let t = true_rig.period_of(MP_TRUE + m, k * (JP_TRUE + jt));
                CalibrationRun {
                    mass_kg: m + 0.005 * rng.gaussian(),
                    period_s: timed(t, 10, 0.1),
                    cycles: 10,
                    ..s.clone()
                }
            })
            .collect();
        let (c, _) = InertiaCorrection::fit(&p, &cal).unwrap();
        let (m, j) = (rng.uniform_in(2.0, 10.0), rng.uniform_in(0.015, 0.3));
        let t = timed(true_rig.period_of(MP_TRUE + m, k * (JP_TRUE + j)), 10, 0.1);
        let r = p
            .measure(m + 0.005 * rng.gaussian(), t, 10, Some(&c))
            .unwrap();
        let err = (r.corrected_kgm2 - j).abs();
        worst_rel = worst_rel.max(err / j);
        if err <= r.object_uncertainty_kgm2 {
            covered += 1;
        }
        // The former statement: the total's terms only, scaled to the corrected value.
        if err <= r.total_relative_uncertainty * r.total_kgm2 * r.corrected_kgm2 / r.object_kgm2 {
            old_covered += 1;
        }
    }
    let f = |n: usize| n as f64 / runs as f64;
    eprintln!(
        "corrected, 1-sigma coverage over {runs} runs: {:.3} (former statement {:.3}); \
         worst error {:.1} %",
        f(covered),
        f(old_covered),
        worst_rel * 100.0
    );
    assert!(f(covered) >= 0.68, "coverage {}", f(covered));
    assert!(f(old_covered) < f(covered));
}

#[test]
fn a_session_report_evaluates_each_part_given_and_serializes_its_keys() {
    let p = TrifilarPendulum::load(&fixture("trifilar-appendix-b.toml")).unwrap();
    let runs = InertiaCorrection::load_runs(&fixture("trifilar-calibration.toml")).unwrap();
    let object = fmc_ident::TimedObject {
        mass_kg: 5.0,
        period_s: 1.9,
        cycles: 10,
    };
    let trials = [[0.05, 0.055, 0.04], [0.052, 0.055, 0.042]];
    let r = fmc_ident::TrifilarReport::evaluate(p, Some(&runs), Some(object), &trials).unwrap();
    let c = r.correction.as_ref().unwrap();
    assert_eq!(c.points.len(), runs.len());
    let m = r.measurement.unwrap();
    assert!(m.corrected_kgm2 < m.object_kgm2);
    assert!((r.knife_edge.unwrap().com_m[0] - 0.051).abs() < 1e-12);
    let v = serde_json::to_value(&r).unwrap();
    assert_eq!(v["plate_inertia_kgm2"], p.plate_inertia_kgm2);
    assert_eq!(v["correction"]["runs"], runs.len());
    assert!(v["correction"].get("covariance").is_none(), "{v}");
    assert!(v["correction"]["points"][0]["ratio"].is_number());
    assert_eq!(v["measurement"]["corrected_kgm2"], m.corrected_kgm2);
    let text = r.to_string();
    assert_eq!(text.lines().count(), 1 + 1 + runs.len() + 1 + 1, "{text}");
    assert!(text.ends_with("from 2 trial(s)\n"), "{text}");
    // Only what was measured is reported.
    let bare = fmc_ident::TrifilarReport::evaluate(p, None, None, &[]).unwrap();
    assert_eq!(bare.to_string().lines().count(), 1);
    let v = serde_json::to_value(&bare).unwrap();
    assert!(v["correction"].is_null() && v["measurement"].is_null() && v["knife_edge"].is_null());
}

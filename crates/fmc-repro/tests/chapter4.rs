//! The physics behind the chapter-4 report's conclusions, checked on fmc's own runs: the
//! compliant law's first-order approach (which decides the gain unit), the integral term
//! behind the regulation overshoot, the contact-transition zone, the signed lag, and the
//! comparisons the report's verdict cites.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::OnceLock;

use fmc_repro::experiments::{Experiment, GainReading};
use fmc_repro::force_control::{self, CHAPTER_4, Closer, TABLE_6_3, ThesisRow};

fn exps() -> &'static [Experiment] {
    static EXPS: OnceLock<Vec<Experiment>> = OnceLock::new();
    EXPS.get_or_init(|| {
        force_control::run(
            &fmc_testkit::fixture("robots/powercube.toml"),
            &fmc_testkit::fixture("environments"),
        )
        .unwrap()
    })
}

fn find(name: &str) -> &'static Experiment {
    exps().iter().find(|e| e.name == name).unwrap()
}

fn m(name: &str, key: &str) -> Option<f64> {
    force_control::metric(exps(), name, key)
}

fn col(e: &Experiment, c: &str) -> Vec<f64> {
    let k = e.columns.iter().position(|x| *x == c).unwrap();
    e.series.iter().map(|r| r[k]).collect()
}

/// Compliant control (eq. 4-11) on the scale is a first-order delta law: each cycle the
/// force error shrinks by `1 − K k`. From the force at detection, the band is entered after
/// `ln(band F_ref / (F_ref − F_0)) / ln(1 − K k)` cycles; fmc's runs agree within 6 % and
/// five cycles (the hand-over at contact, when the averaged force lags the true one) under
/// both readings, and K = 0.003 under mm/lbf (85 s predicted) does not settle in the run.
#[test]
fn compliant_control_settles_as_the_first_order_delta_law_predicts() {
    let k = fmc_sim::series_stiffness(1.75e7, f64::INFINITY, fmc_sim::COMPLIANT_SCALE_N_PER_M);
    let target = fmc_math::units::lbf_to_n(5.0);
    let mut checked = 0;
    for gain in ["0.003", "0.01", "0.03"] {
        for r in GainReading::ALL {
            let name = format!("compliant-kp-{gain}{}", r.suffix());
            let e = find(&name);
            let kp = m(&name, "kp_m_per_N_per_cycle").unwrap();
            let period = 1.0 / m(&name, "control_rate_Hz").unwrap();
            let tc = m(&name, "contact_time_s").unwrap();
            let t = col(e, "t_s");
            let f = col(e, "force_N");
            let i = t.iter().position(|&x| x >= tc).unwrap();
            let remaining = t.last().unwrap() - tc;
            for (band, key) in [(0.02, "settling_time_s"), (0.05, "settling_time_5pct_s")] {
                let cycles = (band * target / (target - f[i])).ln() / (1.0 - kp * k).ln();
                let predicted = cycles * period;
                match m(&name, key) {
                    Some(ts) => {
                        assert!(
                            (ts - predicted).abs() <= 0.06 * predicted + 5.0 * period,
                            "{name} {key}: {ts} s, first order {predicted} s"
                        );
                        checked += 1;
                    }
                    None => assert!(predicted > remaining, "{name} {key}: {predicted} s"),
                }
            }
        }
    }
    assert!(checked >= 10);
}

/// The per-cycle integral term makes the PID regulation overshoot: with it more than
/// 10 %, without it (K_I = 0) under 2 %, under both readings; and it also lengthens the
/// settling.
#[test]
fn the_integral_term_causes_the_regulation_overshoot() {
    for r in GainReading::ALL {
        let with = format!("force-regulation-compliant{}", r.suffix());
        let without = format!("force-regulation-compliant-ki-0{}", r.suffix());
        let o1 = m(&with, "overshoot_pct").unwrap();
        let o0 = m(&without, "overshoot_pct").unwrap();
        assert!(
            o1 > 10.0 && o0 < 2.0,
            "{}: {o1} % with K_I, {o0} % without",
            r.label()
        );
        assert!(m(&with, "settling_time_s").unwrap() > m(&without, "settling_time_s").unwrap());
    }
    // mm/lbf: the 34 % of the report.
    let o = m("force-regulation-compliant", "overshoot_pct").unwrap();
    assert!((30.0..38.0).contains(&o), "{o}");
}

/// The contact-transition zone starts at the first touch: the scale's plane is 9 mm below
/// the tool, so the touch comes 9 mm / v after the start (4.0 s at 2.25 mm/s, 3.6 s at
/// 2.5 mm/s, 7.2 s at 1.25 mm/s), before the detection; its impulse is at most its peak
/// force times its length.
#[test]
fn the_transition_zone_starts_at_the_touch() {
    for (name, v) in [
        ("force-regulation-compliant", 2.25e-3),
        ("compliant-kp-0.03", 2.5e-3),
        ("force-tracking-pure", 1.25e-3),
        ("force-tracking-compliant-mm-per-n", 1.25e-3),
    ] {
        let e = find(name);
        let (start, end) = fmc_repro::plot::contact_zone(e).unwrap();
        let touch = 9e-3 / v;
        assert!(
            (start - touch).abs() < 0.1,
            "{name}: touch at {start} s, expected {touch}"
        );
        let tc = m(name, "contact_time_s").unwrap();
        assert!(start < tc && end > start, "{name}");
        let (j, p, w) = (
            m(name, "contact_impulse_Ns").unwrap(),
            m(name, "contact_peak_force_N").unwrap(),
            m(name, "contact_window_s").unwrap(),
        );
        assert!((w - (end - start)).abs() < 1e-9);
        assert!(
            j > 0.0 && j <= p * w,
            "{name}: {j} N·s, peak {p} N over {w} s"
        );
    }
}

/// The lag is signed: compliant control trails the reference (positive, and more with the
/// smaller gain), while the PID's integral term tracks the 50 s sine to within 0.5 % of
/// its period either way.
#[test]
fn tracking_lags_are_signed_and_ordered_by_gain() {
    let lag = |n: &str| m(n, "lag_pct_period").unwrap();
    let (a, b, c) = (
        lag("force-tracking-compliant"),
        lag("force-tracking-compliant-mm-per-n"),
        lag("force-tracking-compliant-kp-0.03"),
    );
    assert!(a > b && b > c && c > 0.0, "{a} {b} {c}");
    for n in ["force-tracking-pure", "force-tracking-pure-mm-per-n"] {
        assert!(lag(n).abs() < 0.5, "{n}: {}", lag(n));
    }
    let s = m("force-tracking-compliant", "lag_s").unwrap();
    assert!((s / 50.0 * 100.0 - a).abs() < 1e-9);
}

fn row(rows: &'static [ThesisRow], experiment: &str, metric: &str) -> &'static ThesisRow {
    rows.iter()
        .find(|r| r.experiment == experiment && r.metric == metric)
        .unwrap()
}

/// The comparisons the report's verdict rests on hold for the runs it prints.
#[test]
fn the_verdict_follows_from_the_rows() {
    let e = exps();
    let closer = |r: &ThesisRow| r.closer(e).map(|c| c.0);
    let lbf = Some(Closer::MmPerLbf);
    let n = Some(Closer::MmPerN);
    assert_eq!(
        closer(row(
            TABLE_6_3,
            "force-regulation-compliant",
            "time_to_target_s"
        )),
        lbf
    );
    assert_eq!(
        closer(row(TABLE_6_3, "compliant-kp-0.03", "settling_time_s")),
        lbf
    );
    assert_eq!(
        closer(row(TABLE_6_3, "compliant-kp-0.03", "settling_time_5pct_s")),
        lbf
    );
    assert_eq!(
        closer(row(CHAPTER_4, "compliant-kp-0.003", "settling_time_s")),
        lbf
    );
    assert_eq!(
        closer(row(CHAPTER_4, "compliant-kp-0.003", "settling_time_5pct_s")),
        lbf
    );
    assert_eq!(
        closer(row(
            CHAPTER_4,
            "force-tracking-compliant-kp-0.03",
            "lag_pct_period"
        )),
        lbf
    );
    // The rows the verdict names as favouring mm/N.
    assert_eq!(
        closer(row(
            TABLE_6_3,
            "force-regulation-compliant",
            "settling_time_s"
        )),
        n
    );
    assert_eq!(
        closer(row(TABLE_6_3, "force-tracking-compliant", "lag_pct_period")),
        n
    );
    // The impulses and the 14 % overshoot: far under both readings.
    for r in [
        row(
            TABLE_6_3,
            "force-regulation-compliant",
            "contact_impulse_Ns",
        ),
        row(CHAPTER_4, "compliant-kp-0.03", "overshoot_pct"),
    ] {
        assert!(r.closer(e).unwrap().1, "{}", r.quantity);
    }
}

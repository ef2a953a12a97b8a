//! Conversions between the thesis's units and SI.
//!
//! fmc computes in SI only. The thesis reports forces in pound-force (lbf, often written
//! "lb"), lengths in inches and millimetres, moments in inch-pounds, and compliance gains in
//! millimetres per pound-force; these helpers are the only place such numbers are turned
//! into SI and back, at file loaders, command-line flags and reports.
//!
//! All factors are exact by definition (international inch and pound, standard gravity).
//!
//! ```
//! use fmc_math::units;
//! // The thesis's 0.25 lb dead band and 5 lb force target, in newtons.
//! assert!((units::lbf_to_n(0.25) - 1.112055).abs() < 1e-6);
//! assert!((units::n_to_lbf(units::lbf_to_n(5.0)) - 5.0).abs() < 1e-12);
//! ```

/// Metres per inch.
pub const M_PER_IN: f64 = 0.0254;
/// Metres per millimetre.
pub const M_PER_MM: f64 = 1.0e-3;
/// Kilograms per (avoirdupois) pound.
pub const KG_PER_LB: f64 = 0.453_592_37;
/// Standard gravity, m/s², the g of the pound-force.
pub const STANDARD_GRAVITY: f64 = 9.806_65;
/// Newtons per pound-force.
pub const N_PER_LBF: f64 = KG_PER_LB * STANDARD_GRAVITY;
/// Newton-metres per inch-pound(-force).
pub const NM_PER_INLB: f64 = N_PER_LBF * M_PER_IN;
/// Metres per newton in one millimetre per pound-force.
pub const M_PER_N_PER_MM_PER_LBF: f64 = M_PER_MM / N_PER_LBF;
/// Newtons per metre in one pound-force per inch.
pub const N_PER_M_PER_LBF_PER_IN: f64 = N_PER_LBF / M_PER_IN;
/// Radians per second in one revolution per minute.
pub const RAD_PER_S_PER_RPM: f64 = core::f64::consts::TAU / 60.0;

/// Inches to metres.
#[inline]
pub fn in_to_m(x: f64) -> f64 {
    x * M_PER_IN
}
/// Metres to inches.
#[inline]
pub fn m_to_in(x: f64) -> f64 {
    x / M_PER_IN
}
/// Millimetres to metres.
#[inline]
pub fn mm_to_m(x: f64) -> f64 {
    x * M_PER_MM
}
/// Metres to millimetres.
#[inline]
pub fn m_to_mm(x: f64) -> f64 {
    x / M_PER_MM
}
/// Pounds (mass) to kilograms.
#[inline]
pub fn lb_to_kg(x: f64) -> f64 {
    x * KG_PER_LB
}
/// Kilograms to pounds (mass).
#[inline]
pub fn kg_to_lb(x: f64) -> f64 {
    x / KG_PER_LB
}
/// Pound-force to newtons.
#[inline]
pub fn lbf_to_n(x: f64) -> f64 {
    x * N_PER_LBF
}
/// Newtons to pound-force.
#[inline]
pub fn n_to_lbf(x: f64) -> f64 {
    x / N_PER_LBF
}
/// Inch-pounds(-force) to newton-metres.
#[inline]
pub fn inlb_to_nm(x: f64) -> f64 {
    x * NM_PER_INLB
}
/// Newton-metres to inch-pounds(-force).
#[inline]
pub fn nm_to_inlb(x: f64) -> f64 {
    x / NM_PER_INLB
}
/// A compliance gain in mm/lbf (as the thesis's accommodation and spring gains,
/// section 4.2) to m/N.
#[inline]
pub fn mm_per_lbf_to_m_per_n(x: f64) -> f64 {
    x * M_PER_N_PER_MM_PER_LBF
}
/// A compliance gain in m/N to mm/lbf.
#[inline]
pub fn m_per_n_to_mm_per_lbf(x: f64) -> f64 {
    x / M_PER_N_PER_MM_PER_LBF
}
/// A stiffness in lbf/in (as eq. 3-6) to N/m.
#[inline]
pub fn lbf_per_in_to_n_per_m(x: f64) -> f64 {
    x * N_PER_M_PER_LBF_PER_IN
}
/// A stiffness in N/m to lbf/in.
#[inline]
pub fn n_per_m_to_lbf_per_in(x: f64) -> f64 {
    x / N_PER_M_PER_LBF_PER_IN
}
/// A rotational stiffness in in-lb/rad (as eq. 3-6) to N·m/rad.
#[inline]
pub fn inlb_per_rad_to_nm_per_rad(x: f64) -> f64 {
    x * NM_PER_INLB
}
/// Degrees to radians.
#[inline]
pub fn deg_to_rad(x: f64) -> f64 {
    x.to_radians()
}
/// Radians to degrees.
#[inline]
pub fn rad_to_deg(x: f64) -> f64 {
    x.to_degrees()
}
/// Revolutions per minute to rad/s.
#[inline]
pub fn rpm_to_rad_per_s(x: f64) -> f64 {
    x * RAD_PER_S_PER_RPM
}
/// rad/s to revolutions per minute.
#[inline]
pub fn rad_per_s_to_rpm(x: f64) -> f64 {
    x / RAD_PER_S_PER_RPM
}
/// A viscous damping constant given per RPM (N·m/RPM, as table 5-4) to N·m·s/rad.
#[inline]
pub fn nm_per_rpm_to_nm_s_per_rad(x: f64) -> f64 {
    x / RAD_PER_S_PER_RPM
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        assert!((lbf_to_n(1.0) - 4.448_221_615_260_5).abs() < 1e-12);
        assert!((inlb_to_nm(1.0) - 0.112_984_829_027_6).abs() < 1e-12);
        assert!((in_to_m(12.0) - 0.3048).abs() < 1e-15);
        // Eq. 3-6: 50e3 lb/in is about 8.7563e6 N/m (the fixture's value).
        assert!((lbf_per_in_to_n_per_m(50e3) - 8.7563e6).abs() < 50.0);
        // 90e3 in-lb/rad is about 1.01686e4 N·m/rad.
        assert!((inlb_per_rad_to_nm_per_rad(90e3) - 1.01686e4).abs() < 1.0);
        assert!((rpm_to_rad_per_s(60.0) - core::f64::consts::TAU).abs() < 1e-12);
    }

    #[test]
    fn round_trips() {
        for x in [-3.5, 0.0, 1.0, 123.456] {
            assert!((m_to_in(in_to_m(x)) - x).abs() < 1e-12);
            assert!((m_to_mm(mm_to_m(x)) - x).abs() < 1e-12);
            assert!((kg_to_lb(lb_to_kg(x)) - x).abs() < 1e-12);
            assert!((n_to_lbf(lbf_to_n(x)) - x).abs() < 1e-12);
            assert!((nm_to_inlb(inlb_to_nm(x)) - x).abs() < 1e-12);
            assert!((m_per_n_to_mm_per_lbf(mm_per_lbf_to_m_per_n(x)) - x).abs() < 1e-12);
            assert!((n_per_m_to_lbf_per_in(lbf_per_in_to_n_per_m(x)) - x).abs() < 1e-9);
            assert!((rad_to_deg(deg_to_rad(x)) - x).abs() < 1e-12);
            assert!((rad_per_s_to_rpm(rpm_to_rad_per_s(x)) - x).abs() < 1e-12);
        }
        // 1 N·m/RPM of damping is 60/(2π) N·m·s/rad.
        assert!((nm_per_rpm_to_nm_s_per_rad(1.0) - 60.0 / core::f64::consts::TAU).abs() < 1e-12);
    }
}

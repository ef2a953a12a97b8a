//! The checks of the settings of [`crate::identify_dynamics`]: each out-of-range setting is
//! a [`SettingError`] naming the [`Setting`] and the [`Rule`] it breaks, so a caller (the
//! CLI) can name its own spelling of the setting (a flag) in the message.

use crate::procedure::{DynamicsIdentOptions, SimulationOptions};

/// The largest fraction of a recorded run held out of the fit (exclusive): the fit keeps
/// at least a tenth of the run.
pub const MAX_HOLD_OUT: f64 = 0.9;

/// A setting of [`DynamicsIdentOptions`], [`SimulationOptions`] or a recorded run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Setting {
    /// [`crate::ExcitationDesign::base_frequency_hz`].
    BaseFrequencyHz,
    /// [`crate::ExcitationDesign::max_velocity_rad_s`].
    MaxVelocityRadS,
    /// [`crate::ExcitationDesign::max_acceleration_rad_s2`].
    MaxAccelerationRadS2,
    /// [`crate::ExcitationDesign::margin_rad`].
    MarginRad,
    /// [`crate::ExcitationDesign::harmonics`].
    Harmonics,
    /// [`crate::ExcitationDesign::samples`].
    Samples,
    /// [`crate::FilterOptions::cutoff_hz`].
    CutoffHz,
    /// [`crate::FilterOptions::torque_cutoff_hz`].
    TorqueCutoffHz,
    /// [`crate::FilterOptions::trim_s`].
    TrimS,
    /// [`crate::FrictionTerms::regularisation`], rad/s.
    Regularisation,
    /// The rate of [`crate::FrictionTerms::exponential_drop`], s/rad.
    FrictionRate,
    /// [`crate::SensorNoise::torque`] of the simulated run.
    NoiseTorque,
    /// [`crate::SensorNoise::position`] of the simulated run.
    NoisePosition,
    /// [`crate::CompletionOptions::max_iterations`].
    MaxProjectionRounds,
    /// The held-out fraction of a recorded run ([`crate::RunSource::Recorded`]).
    HoldOut,
}

impl Setting {
    /// The setting's name in the library (its field).
    pub fn name(self) -> &'static str {
        match self {
            Setting::BaseFrequencyHz => "base_frequency_hz",
            Setting::MaxVelocityRadS => "max_velocity_rad_s",
            Setting::MaxAccelerationRadS2 => "max_acceleration_rad_s2",
            Setting::MarginRad => "margin_rad",
            Setting::Harmonics => "harmonics",
            Setting::Samples => "samples",
            Setting::CutoffHz => "cutoff_hz",
            Setting::TorqueCutoffHz => "torque_cutoff_hz",
            Setting::TrimS => "trim_s",
            Setting::Regularisation => "regularisation_rad_s",
            Setting::FrictionRate => "exponential_drop rate_s_per_rad",
            Setting::NoiseTorque => "noise torque",
            Setting::NoisePosition => "noise position",
            Setting::MaxProjectionRounds => "completion max_iterations",
            Setting::HoldOut => "hold_out",
        }
    }
}

/// The rule a setting breaks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, thiserror::Error)]
pub enum Rule {
    /// A finite number > 0.
    #[error("expected a positive number")]
    Positive,
    /// A finite number >= 0.
    #[error("expected a non-negative number")]
    NonNegative,
    /// A count >= 1.
    #[error("must be positive")]
    PositiveCount,
    /// A fraction `0 < f <` [`MAX_HOLD_OUT`].
    #[error("expected 0 < fraction < 0.9")]
    HoldOutFraction,
}

/// A setting out of its range; nothing was run.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("{} {value}: {rule}", setting.name())]
pub struct SettingError {
    /// The setting.
    pub setting: Setting,
    /// Its value (a count as a number).
    pub value: f64,
    /// The rule it breaks.
    pub rule: Rule,
}

fn check(setting: Setting, value: f64, rule: Rule) -> Result<(), SettingError> {
    let ok = match rule {
        Rule::Positive | Rule::PositiveCount => value.is_finite() && value > 0.0,
        Rule::NonNegative => value.is_finite() && value >= 0.0,
        Rule::HoldOutFraction => value > 0.0 && value < MAX_HOLD_OUT,
    };
    if ok {
        Ok(())
    } else {
        Err(SettingError {
            setting,
            value,
            rule,
        })
    }
}

/// Checks the held-out fraction of a recorded run: `0 < hold_out <` [`MAX_HOLD_OUT`].
///
/// # Errors
/// [`SettingError`] for [`Setting::HoldOut`].
pub fn check_hold_out(hold_out: f64) -> Result<(), SettingError> {
    check(Setting::HoldOut, hold_out, Rule::HoldOutFraction)
}

impl DynamicsIdentOptions {
    /// Checks the filters, the friction columns and the completion: the cut-offs and the
    /// smooth sign's speed (and the eq. 5-29 drop's rate, when the columns have it)
    /// positive, the trim non-negative, at least one projection round.
    ///
    /// # Errors
    /// The first [`SettingError`] found.
    pub fn validate(&self) -> Result<(), SettingError> {
        let f = &self.filter;
        check(Setting::CutoffHz, f.cutoff_hz, Rule::Positive)?;
        check(Setting::TorqueCutoffHz, f.torque_cutoff_hz, Rule::Positive)?;
        check(
            Setting::Regularisation,
            self.terms.regularisation,
            Rule::Positive,
        )?;
        if let Some(rate) = self.terms.exponential_drop {
            check(Setting::FrictionRate, rate, Rule::Positive)?;
        }
        let rounds = self.completion.max_iterations as f64;
        check(Setting::MaxProjectionRounds, rounds, Rule::PositiveCount)?;
        check(Setting::TrimS, f.trim_s, Rule::NonNegative)
    }
}

impl SimulationOptions {
    /// Checks the excitation and the sensor noise: frequency, speed and acceleration
    /// positive, margin and noise non-negative, at least one harmonic and one sample.
    ///
    /// # Errors
    /// The first [`SettingError`] found.
    pub fn validate(&self) -> Result<(), SettingError> {
        let e = &self.excitation;
        check(
            Setting::BaseFrequencyHz,
            e.base_frequency_hz,
            Rule::Positive,
        )?;
        check(
            Setting::MaxVelocityRadS,
            e.max_velocity_rad_s,
            Rule::Positive,
        )?;
        let acc = e.max_acceleration_rad_s2;
        check(Setting::MaxAccelerationRadS2, acc, Rule::Positive)?;
        check(Setting::NoiseTorque, self.noise.torque, Rule::NonNegative)?;
        check(
            Setting::NoisePosition,
            self.noise.position,
            Rule::NonNegative,
        )?;
        check(Setting::Harmonics, e.harmonics as f64, Rule::PositiveCount)?;
        check(Setting::Samples, e.samples as f64, Rule::PositiveCount)?;
        check(Setting::MarginRad, e.margin_rad, Rule::NonNegative)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sim() -> SimulationOptions {
        SimulationOptions {
            excitation: crate::ExcitationDesign::default(),
            noise: crate::SensorNoise {
                position: 1e-5,
                torque: 0.02,
            },
            friction: None,
            friction_rate_s_per_rad: 2.0,
        }
    }

    #[test]
    fn the_defaults_pass() {
        assert_eq!(DynamicsIdentOptions::default().validate(), Ok(()));
        assert_eq!(sim().validate(), Ok(()));
        assert_eq!(check_hold_out(0.25), Ok(()));
    }

    #[test]
    fn each_setting_names_itself_and_its_rule() {
        let mut s = sim();
        s.excitation.base_frequency_hz = -1.0;
        let e = s.validate().unwrap_err();
        assert_eq!(
            (e.setting, e.rule),
            (Setting::BaseFrequencyHz, Rule::Positive)
        );
        assert_eq!(
            e.to_string(),
            "base_frequency_hz -1: expected a positive number"
        );
        let mut s = sim();
        s.noise.position = f64::NAN;
        let e = s.validate().unwrap_err();
        assert_eq!(
            (e.setting, e.rule),
            (Setting::NoisePosition, Rule::NonNegative)
        );
        let mut s = sim();
        s.excitation.samples = 0;
        let e = s.validate().unwrap_err();
        assert_eq!((e.setting, e.rule), (Setting::Samples, Rule::PositiveCount));

        let o = DynamicsIdentOptions {
            terms: crate::FrictionTerms::exponential_drop(0.0),
            ..DynamicsIdentOptions::default()
        };
        let e = o.validate().unwrap_err();
        assert_eq!((e.setting, e.rule), (Setting::FrictionRate, Rule::Positive));
        let mut o = DynamicsIdentOptions::default();
        o.completion.max_iterations = 0;
        let e = o.validate().unwrap_err();
        assert_eq!(e.setting, Setting::MaxProjectionRounds);
        let mut o = DynamicsIdentOptions::default();
        o.filter.trim_s = -0.5;
        let e = o.validate().unwrap_err();
        assert_eq!((e.setting, e.rule), (Setting::TrimS, Rule::NonNegative));
    }

    #[test]
    fn the_hold_out_is_a_fraction_below_nine_tenths() {
        for bad in [0.0, 0.9, 1.5, f64::NAN, -0.1] {
            let e = check_hold_out(bad).unwrap_err();
            assert_eq!(
                (e.setting, e.rule),
                (Setting::HoldOut, Rule::HoldOutFraction)
            );
        }
        assert_eq!(
            check_hold_out(0.9).unwrap_err().to_string(),
            "hold_out 0.9: expected 0 < fraction < 0.9"
        );
    }
}

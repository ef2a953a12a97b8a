//! Calibration data: counts per force and per torque unit, the units, the rated capacity;
//! always configuration or read from the device, never a constant (reference 1.3, 2.5).

use fmc_devices::SensorCapacity;
use fmc_math::Wrench;
use fmc_math::nalgebra::Vector3;
use fmc_math::units::{M_PER_IN, N_PER_LBF, STANDARD_GRAVITY};
use serde::{Deserialize, Serialize};

use crate::error::AtiError;

/// The force unit a calibration's counts refer to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ForceUnit {
    /// Newton.
    #[serde(rename = "N")]
    Newton,
    /// Pound-force.
    #[serde(rename = "lbf")]
    PoundForce,
    /// Kilopound-force.
    #[serde(rename = "klbf")]
    KiloPoundForce,
    /// Kilonewton.
    #[serde(rename = "kN")]
    KiloNewton,
    /// Kilogram-force.
    #[serde(rename = "kgf")]
    KilogramForce,
    /// Gram-force.
    #[serde(rename = "g")]
    GramForce,
}

/// The torque unit a calibration's counts refer to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum TorqueUnit {
    /// Newton metre.
    #[serde(rename = "N-m", alias = "Nm")]
    NewtonMetre,
    /// Pound-force inch.
    #[serde(rename = "lbf-in")]
    PoundForceInch,
    /// Pound-force foot.
    #[serde(rename = "lbf-ft")]
    PoundForceFoot,
    /// Newton millimetre.
    #[serde(rename = "N-mm", alias = "Nmm")]
    NewtonMillimetre,
    /// Kilogram-force centimetre.
    #[serde(rename = "kgf-cm")]
    KilogramForceCentimetre,
    /// Kilonewton metre.
    #[serde(rename = "kN-m", alias = "kNm")]
    KiloNewtonMetre,
}

fn normalise(text: &str) -> String {
    text.chars()
        .filter(|c| !matches!(c, '-' | ' ' | '.' | '·' | '*' | '_'))
        .flat_map(char::to_lowercase)
        .collect()
}

impl ForceUnit {
    /// Newtons in one unit.
    pub fn in_newtons(self) -> f64 {
        match self {
            Self::Newton => 1.0,
            Self::PoundForce => N_PER_LBF,
            Self::KiloPoundForce => 1000.0 * N_PER_LBF,
            Self::KiloNewton => 1000.0,
            Self::KilogramForce => STANDARD_GRAVITY,
            Self::GramForce => 1e-3 * STANDARD_GRAVITY,
        }
    }

    /// From the Net F/T READCALINFO code (reference 2.5: 1 = lbf, 2 = N, 3 = klbf, 4 = kN,
    /// 5 = kgf, 6 = g; not the Axia console's 0-based numbering).
    pub fn from_netft_code(code: u8) -> Option<Self> {
        Some(match code {
            1 => Self::PoundForce,
            2 => Self::Newton,
            3 => Self::KiloPoundForce,
            4 => Self::KiloNewton,
            5 => Self::KilogramForce,
            6 => Self::GramForce,
            _ => return None,
        })
    }

    /// The READCALINFO code.
    pub fn netft_code(self) -> u8 {
        match self {
            Self::PoundForce => 1,
            Self::Newton => 2,
            Self::KiloPoundForce => 3,
            Self::KiloNewton => 4,
            Self::KilogramForce => 5,
            Self::GramForce => 6,
        }
    }

    /// From unit text as `netftapi2.xml`'s `scfgfu` gives it (`N`, `lbf`, `kgf`, ...).
    pub fn from_text(text: &str) -> Option<Self> {
        Some(match normalise(text).as_str() {
            "n" => Self::Newton,
            "lbf" | "lb" => Self::PoundForce,
            "klbf" | "klb" => Self::KiloPoundForce,
            "kn" => Self::KiloNewton,
            "kgf" | "kg" => Self::KilogramForce,
            "g" | "gf" => Self::GramForce,
            _ => return None,
        })
    }

    /// The text form (`N`, `lbf`, ...).
    pub fn text(self) -> &'static str {
        match self {
            Self::Newton => "N",
            Self::PoundForce => "lbf",
            Self::KiloPoundForce => "klbf",
            Self::KiloNewton => "kN",
            Self::KilogramForce => "kgf",
            Self::GramForce => "g",
        }
    }
}

impl TorqueUnit {
    /// Newton metres in one unit.
    pub fn in_newton_metres(self) -> f64 {
        match self {
            Self::NewtonMetre => 1.0,
            Self::PoundForceInch => N_PER_LBF * M_PER_IN,
            Self::PoundForceFoot => N_PER_LBF * 12.0 * M_PER_IN,
            Self::NewtonMillimetre => 1e-3,
            Self::KilogramForceCentimetre => STANDARD_GRAVITY * 0.01,
            Self::KiloNewtonMetre => 1000.0,
        }
    }

    /// From the Net F/T READCALINFO code (1 = lbf·in, 2 = lbf·ft, 3 = N·m, 4 = N·mm,
    /// 5 = kgf·cm, 6 = kN·m).
    pub fn from_netft_code(code: u8) -> Option<Self> {
        Some(match code {
            1 => Self::PoundForceInch,
            2 => Self::PoundForceFoot,
            3 => Self::NewtonMetre,
            4 => Self::NewtonMillimetre,
            5 => Self::KilogramForceCentimetre,
            6 => Self::KiloNewtonMetre,
            _ => return None,
        })
    }

    /// The READCALINFO code.
    pub fn netft_code(self) -> u8 {
        match self {
            Self::PoundForceInch => 1,
            Self::PoundForceFoot => 2,
            Self::NewtonMetre => 3,
            Self::NewtonMillimetre => 4,
            Self::KilogramForceCentimetre => 5,
            Self::KiloNewtonMetre => 6,
        }
    }

    /// From unit text as `netftapi2.xml`'s `scfgtu` gives it (`Nm`, `lbf-in`, ...).
    pub fn from_text(text: &str) -> Option<Self> {
        Some(match normalise(text).as_str() {
            "nm" => Self::NewtonMetre,
            "lbfin" | "inlb" | "inlbf" | "lbin" => Self::PoundForceInch,
            "lbfft" | "ftlb" | "ftlbf" | "lbft" => Self::PoundForceFoot,
            "nmm" => Self::NewtonMillimetre,
            "kgfcm" | "kgcm" => Self::KilogramForceCentimetre,
            "knm" => Self::KiloNewtonMetre,
            _ => return None,
        })
    }

    /// The text form (`Nm`, `lbf-in`, ...).
    pub fn text(self) -> &'static str {
        match self {
            Self::NewtonMetre => "Nm",
            Self::PoundForceInch => "lbf-in",
            Self::PoundForceFoot => "lbf-ft",
            Self::NewtonMillimetre => "Nmm",
            Self::KilogramForceCentimetre => "kgf-cm",
            Self::KiloNewtonMetre => "kNm",
        }
    }
}

/// A transducer calibration as the host needs it: engineering value = counts / counts per
/// unit, in the calibration's units, converted here to SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// Counts per force unit (`cfgcpf` on a Net F/T; from the certificate on the serial
    /// controller).
    pub counts_per_force: f64,
    /// Counts per torque unit (`cfgcpt`).
    pub counts_per_torque: f64,
    /// The force unit.
    pub force_unit: ForceUnit,
    /// The torque unit.
    pub torque_unit: TorqueUnit,
}

impl Calibration {
    /// A checked calibration.
    ///
    /// # Errors
    /// [`AtiError::Config`] if a count factor is not finite and positive.
    pub fn new(
        counts_per_force: f64,
        counts_per_torque: f64,
        force_unit: ForceUnit,
        torque_unit: TorqueUnit,
    ) -> Result<Self, AtiError> {
        let c = Self {
            counts_per_force,
            counts_per_torque,
            force_unit,
            torque_unit,
        };
        c.validate()?;
        Ok(c)
    }

    /// Checks the count factors.
    ///
    /// # Errors
    /// [`AtiError::Config`] if a count factor is not finite and positive.
    pub fn validate(&self) -> Result<(), AtiError> {
        for (name, v) in [
            ("counts_per_force", self.counts_per_force),
            ("counts_per_torque", self.counts_per_torque),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(AtiError::Config(format!(
                    "{name} = {v} must be finite and > 0"
                )));
            }
        }
        Ok(())
    }

    /// The Net F/T default: 1,000,000 counts per N and per N·m (reference 2.5 \[H\]; only
    /// typical — prefer the device's own values).
    pub fn netft_default() -> Self {
        Self {
            counts_per_force: 1.0e6,
            counts_per_torque: 1.0e6,
            force_unit: ForceUnit::Newton,
            torque_unit: TorqueUnit::NewtonMetre,
        }
    }

    /// The simulator's serial calibration for a thesis-like Gamma with a US calibration:
    /// 80 counts/lbf and 40 counts/(lbf·in), so the thesis's rated capacity (300 lbf axial,
    /// 600 lbf·in) maps to 24,000 counts, inside the 16-bit record fields. Not ATI data:
    /// set your transducer's certificate values.
    pub fn serial_simulator_default() -> Self {
        Self {
            counts_per_force: 80.0,
            counts_per_torque: 40.0,
            force_unit: ForceUnit::PoundForce,
            torque_unit: TorqueUnit::PoundForceInch,
        }
    }

    /// Newtons per count.
    pub fn newtons_per_count(&self) -> f64 {
        self.force_unit.in_newtons() / self.counts_per_force
    }

    /// Newton metres per count.
    pub fn newton_metres_per_count(&self) -> f64 {
        self.torque_unit.in_newton_metres() / self.counts_per_torque
    }

    /// The SI wrench of six counts `[Fx Fy Fz Tx Ty Tz]`.
    pub fn to_si(&self, counts: &[i32; 6]) -> Wrench {
        let f = self.newtons_per_count();
        let t = self.newton_metres_per_count();
        Wrench::new(
            Vector3::new(
                f64::from(counts[0]),
                f64::from(counts[1]),
                f64::from(counts[2]),
            ) * f,
            Vector3::new(
                f64::from(counts[3]),
                f64::from(counts[4]),
                f64::from(counts[5]),
            ) * t,
        )
    }

    /// The (real-valued) counts of an SI wrench; the inverse of [`Calibration::to_si`]
    /// before rounding.
    pub fn to_counts(&self, w: &Wrench) -> [f64; 6] {
        let f = 1.0 / self.newtons_per_count();
        let t = 1.0 / self.newton_metres_per_count();
        [
            w.force.x * f,
            w.force.y * f,
            w.force.z * f,
            w.torque.x * t,
            w.torque.y * t,
            w.torque.z * t,
        ]
    }
}

/// The rated capacity as written in a configuration file, SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CapacityConfig {
    /// `[Fx, Fy, Fz]` limits, N.
    pub force: [f64; 3],
    /// `[Tx, Ty, Tz]` limits, N·m.
    pub torque: [f64; 3],
}

impl CapacityConfig {
    /// The checked capacity.
    ///
    /// # Errors
    /// [`AtiError::Config`] for a limit that is not finite and positive.
    pub fn to_capacity(&self) -> Result<SensorCapacity, AtiError> {
        SensorCapacity::new(Vector3::from(self.force), Vector3::from(self.torque))
            .map_err(|e| AtiError::Config(e.to_string()))
    }

    /// From a capacity.
    pub fn from_capacity(c: &SensorCapacity) -> Self {
        Self {
            force: [c.force.x, c.force.y, c.force.z],
            torque: [c.torque.x, c.torque.y, c.torque.z],
        }
    }
}

/// A sensor configuration file (TOML, unknown keys refused):
///
/// ```toml
/// [calibration]
/// counts_per_force = 80.0
/// counts_per_torque = 40.0
/// force_unit = "lbf"
/// torque_unit = "lbf-in"
///
/// [capacity]            # optional, SI
/// force = [667.2, 667.2, 1334.4]
/// torque = [67.8, 67.8, 67.8]
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// The calibration.
    pub calibration: Calibration,
    /// The rated capacity, if known.
    pub capacity: Option<CapacityConfig>,
}

impl SensorConfig {
    /// Parses and validates a TOML configuration.
    ///
    /// # Errors
    /// [`AtiError::Config`] naming the problem (syntax, unknown key, bad value).
    pub fn from_toml(text: &str) -> Result<Self, AtiError> {
        let c: Self = toml::from_str(text).map_err(|e| AtiError::Config(e.to_string()))?;
        c.calibration.validate()?;
        if let Some(cap) = &c.capacity {
            cap.to_capacity()?;
        }
        Ok(c)
    }

    /// The largest sensor configuration file [`SensorConfig::load`] reads: 64 KiB (a
    /// configuration is a few hundred bytes).
    pub const MAX_FILE_BYTES: u64 = 64 * 1024;

    /// Reads and validates a configuration file through the bounded reader
    /// ([`fmc_math::files::read_to_string_bounded`], at most
    /// [`SensorConfig::MAX_FILE_BYTES`]).
    ///
    /// # Errors
    /// [`AtiError::Config`] naming the file: unreadable, larger than the limit (named),
    /// or invalid as [`SensorConfig::from_toml`].
    pub fn load(path: &std::path::Path) -> Result<Self, AtiError> {
        let text = fmc_math::files::read_to_string_bounded(path, Self::MAX_FILE_BYTES)
            .map_err(|e| AtiError::Config(format!("{}: cannot read: {e}", path.display())))?;
        Self::from_toml(&text).map_err(|e| AtiError::Config(format!("{}: {}", path.display(), e)))
    }

    /// The TOML text.
    ///
    /// # Errors
    /// [`AtiError::Config`] if serialisation fails.
    pub fn to_toml(&self) -> Result<String, AtiError> {
        toml::to_string(self).map_err(|e| AtiError::Config(e.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_config_file_over_the_limit_is_refused_naming_file_and_limit() {
        let path = std::env::temp_dir().join(format!("fmc-ati-big-{}.toml", std::process::id()));
        std::fs::write(&path, vec![b'#'; 64 * 1024 + 1]).unwrap();
        let e = SensorConfig::load(&path).unwrap_err().to_string();
        assert!(
            e.contains(&path.display().to_string())
                && e.contains("larger than the input limit of 64 KiB (65536 bytes)"),
            "{e}"
        );
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn counts_convert_to_si() {
        let c = Calibration::serial_simulator_default();
        let w = c.to_si(&[80, 0, -160, 40, 0, 0]);
        assert!((w.force.x - N_PER_LBF).abs() < 1e-12);
        assert!((w.force.z + 2.0 * N_PER_LBF).abs() < 1e-12);
        assert!((w.torque.x - N_PER_LBF * M_PER_IN).abs() < 1e-12);
        let back = c.to_counts(&w);
        assert!((back[2] + 160.0).abs() < 1e-9);
        assert!(Calibration::new(0.0, 1.0, ForceUnit::Newton, TorqueUnit::NewtonMetre).is_err());
        assert!(
            Calibration::new(f64::NAN, 1.0, ForceUnit::Newton, TorqueUnit::NewtonMetre).is_err()
        );
    }

    #[test]
    fn unit_codes_and_texts_round_trip() {
        for code in 1..=6 {
            assert_eq!(ForceUnit::from_netft_code(code).unwrap().netft_code(), code);
            assert_eq!(
                TorqueUnit::from_netft_code(code).unwrap().netft_code(),
                code
            );
            let f = ForceUnit::from_netft_code(code).unwrap();
            assert_eq!(ForceUnit::from_text(f.text()), Some(f));
            let t = TorqueUnit::from_netft_code(code).unwrap();
            assert_eq!(TorqueUnit::from_text(t.text()), Some(t));
        }
        assert_eq!(ForceUnit::from_netft_code(0), None);
        assert_eq!(TorqueUnit::from_text("N-m"), Some(TorqueUnit::NewtonMetre));
        assert_eq!(
            TorqueUnit::from_text("Lbf-in"),
            Some(TorqueUnit::PoundForceInch)
        );
        assert_eq!(ForceUnit::from_text("furlong"), None);
    }

    #[test]
    fn config_file_round_trips_and_refuses_unknown_keys() {
        let text = r#"
            [calibration]
            counts_per_force = 80.0
            counts_per_torque = 40.0
            force_unit = "lbf"
            torque_unit = "lbf-in"
            [capacity]
            force = [667.2, 667.2, 1334.4]
            torque = [67.8, 67.8, 67.8]
        "#;
        let c = SensorConfig::from_toml(text).unwrap();
        assert_eq!(c.calibration, Calibration::serial_simulator_default());
        assert_eq!(SensorConfig::from_toml(&c.to_toml().unwrap()).unwrap(), c);
        let bad = text.replace("counts_per_torque", "counts_per_tork");
        assert!(SensorConfig::from_toml(&bad).is_err());
        let neg = text.replace("67.8, 67.8, 67.8", "67.8, -1.0, 67.8");
        assert!(SensorConfig::from_toml(&neg).is_err());
    }
}

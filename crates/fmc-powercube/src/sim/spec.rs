//! Module parameters of the simulator, loaded from TOML (`fixtures/modules/*.toml`; SI
//! units; unknown keys are errors).

use std::path::Path;

use fmc_dynamics::{DcMotor, Friction, FrictionLaw};
use serde::Deserialize;
use thiserror::Error;

/// A module specification could not be loaded.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum SpecError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The TOML is malformed or has unknown keys.
    #[error("{path}: {message}")]
    Toml {
        /// The file (or `<builtin>`).
        path: String,
        /// The parser's message (with line and column).
        message: String,
    },
    /// A value is out of range.
    #[error("{path}: `{field}` {reason}")]
    Invalid {
        /// The file.
        path: String,
        /// The field.
        field: &'static str,
        /// Why.
        reason: &'static str,
    },
}

impl fmc_devices::Error for SpecError {
    fn kind(&self) -> fmc_devices::ErrorKind {
        fmc_devices::ErrorKind::Configuration
    }
}

/// Rotary or linear module (config bit `0x00020000`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModuleKind {
    /// Rotary: rad, rad/s.
    Rotary,
    /// Linear: m, m/s.
    Linear,
}

/// The motor (fmc-dynamics' [`DcMotor`], eq. 5-14), at the motor shaft.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorSpec {
    /// Rotor inertia, kg·m².
    pub rotor_inertia: f64,
    /// Viscous damping at the shaft, N·m·s/rad.
    pub damping: f64,
    /// Torque constant, N·m/A.
    pub torque_constant: f64,
    /// Back-EMF constant, V·s/rad.
    pub back_emf_constant: f64,
    /// Armature resistance, Ω.
    pub resistance: f64,
    /// Motor supply voltage, V (limits the current at speed).
    pub supply_voltage: f64,
}

/// Soft limits and maxima (parameters `0x45`/`0x46`/`0x48`/`0x4A`/`0x4C`/`0x40`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitSpec {
    /// MinPos, rad.
    pub min_position: f64,
    /// MaxPos, rad.
    pub max_position: f64,
    /// MaxVel, rad/s.
    pub max_velocity: f64,
    /// MaxAcc, rad/s².
    pub max_acceleration: f64,
    /// MaxCur, A.
    pub max_current: f64,
    /// MaxDeltaPos (largest following error), rad.
    pub max_following_error: f64,
}

/// Homing (parameters `0x0F`/`0x10`/`0x59`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HomingSpec {
    /// Homing velocity, rad/s; the sign is the direction.
    pub velocity: f64,
    /// Homing acceleration, rad/s².
    pub acceleration: f64,
    /// Where the home switch is, rad, relative to the joint angle at power-on.
    pub switch_position: f64,
    /// HomeOffset, rad: position 0 is this far beyond the switch.
    pub offset: f64,
}

/// The module's internal control loops.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControlSpec {
    /// Position loop gain, 1/s.
    pub position_gain: f64,
    /// Velocity loop bandwidth, rad/s (the gains follow from the inertia).
    pub velocity_bandwidth: f64,
    /// Current loop bandwidth, rad/s (first-order lag).
    pub current_bandwidth: f64,
}

/// Everything the simulator needs to know about one module type.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModuleSpec {
    /// Type name, e.g. `"PR 110"`.
    pub name: String,
    /// Rotary or linear.
    pub kind: ModuleKind,
    /// Firmware version answered on `0x1D` (hex-coded, e.g. `0x4638`).
    pub firmware: u16,
    /// Serial number of the module at address 1; a simulated module at address `N`
    /// answers it plus `N − 1` on `0x1A` ([`crate::sim::SimModule::serial_number`]).
    pub serial_number: u32,
    /// Gear ratio `n` (motor turns per output turn).
    pub gear_ratio: f64,
    /// Load inertia at the output, kg·m² (what the joint moves besides the rotor).
    pub load_inertia: f64,
    /// Current–torque dead band, A (thesis section 3.1.1.1): currents below this make no
    /// output torque.
    pub dead_band: f64,
    /// Encoder increments per output turn.
    pub increments_per_turn: u32,
    /// Whether a brake is fitted.
    pub brake: bool,
    /// Comm watchdog time-out, ms (used when the host enables the watchdog).
    pub watchdog_timeout_ms: u32,
    /// Motor.
    pub motor: MotorSpec,
    /// Output friction (the `[friction]` table: fmc-dynamics' [`FrictionLaw`] tagged by
    /// `law`, `none`, `coulomb_viscous` or `stribeck`).
    pub friction: FrictionLaw,
    /// Limits.
    pub limits: LimitSpec,
    /// Homing.
    pub homing: HomingSpec,
    /// Internal loops.
    pub control: ControlSpec,
}

const PR110: &str = include_str!("../../../../fixtures/modules/pr110.toml");
const PR090: &str = include_str!("../../../../fixtures/modules/pr090.toml");
const PW090: &str = include_str!("../../../../fixtures/modules/pw090.toml");

impl ModuleSpec {
    /// Parses and validates TOML text; `path` names it in errors.
    ///
    /// # Errors
    /// [`SpecError`] naming the file, line and field.
    pub fn from_toml(text: &str, path: &str) -> Result<ModuleSpec, SpecError> {
        let spec: ModuleSpec = toml::from_str(text).map_err(|e| SpecError::Toml {
            path: path.to_string(),
            message: e.to_string(),
        })?;
        spec.validate(path)?;
        Ok(spec)
    }

    /// The largest module file [`ModuleSpec::load`] reads: 64 KiB (a module file is
    /// about one kilobyte).
    pub const MAX_FILE_BYTES: u64 = 64 * 1024;

    /// Loads a module file (at most [`ModuleSpec::MAX_FILE_BYTES`]).
    ///
    /// # Errors
    /// [`SpecError`].
    pub fn load(path: &Path) -> Result<ModuleSpec, SpecError> {
        let p = path.display().to_string();
        // Bounded as every fmc loader (fmc_math::files::read_bounded, which this crate
        // does not depend on): at most MAX_FILE_BYTES, an endless file included.
        let text = {
            use std::io::Read as _;
            let mut text = String::new();
            std::fs::File::open(path)
                .and_then(|f| f.take(Self::MAX_FILE_BYTES + 1).read_to_string(&mut text))
                .and_then(|n| {
                    if n as u64 > Self::MAX_FILE_BYTES {
                        Err(std::io::Error::new(
                            std::io::ErrorKind::FileTooLarge,
                            format!(
                                "larger than the input limit of {} KiB ({} bytes)",
                                Self::MAX_FILE_BYTES / 1024,
                                Self::MAX_FILE_BYTES
                            ),
                        ))
                    } else {
                        Ok(())
                    }
                })
                .map_err(|source| SpecError::Io {
                    path: p.clone(),
                    source,
                })?;
            text
        };
        ModuleSpec::from_toml(&text, &p)
    }

    /// The PR 110 rotary module (`fixtures/modules/pr110.toml`).
    ///
    /// # Errors
    /// Only if the built-in fixture is broken (a test checks it is not).
    pub fn pr110() -> Result<ModuleSpec, SpecError> {
        ModuleSpec::from_toml(PR110, "fixtures/modules/pr110.toml")
    }

    /// The PR 090 rotary module (`fixtures/modules/pr090.toml`).
    ///
    /// # Errors
    /// Only if the built-in fixture is broken.
    pub fn pr090() -> Result<ModuleSpec, SpecError> {
        ModuleSpec::from_toml(PR090, "fixtures/modules/pr090.toml")
    }

    /// One axis of the PW 090 wrist (`fixtures/modules/pw090.toml`); the wrist is two
    /// modules on the bus, one per axis (reference §2 \[M\]).
    ///
    /// # Errors
    /// Only if the built-in fixture is broken.
    pub fn pw090() -> Result<ModuleSpec, SpecError> {
        ModuleSpec::from_toml(PW090, "fixtures/modules/pw090.toml")
    }

    /// The thesis's arm (section 3.1.1): PR 110, PR 110, PR 090, PR 090, PW 090 × 2.
    ///
    /// # Errors
    /// Only if a built-in fixture is broken.
    pub fn thesis_arm() -> Result<Vec<ModuleSpec>, SpecError> {
        Ok(vec![
            ModuleSpec::pr110()?,
            ModuleSpec::pr110()?,
            ModuleSpec::pr090()?,
            ModuleSpec::pr090()?,
            ModuleSpec::pw090()?,
            ModuleSpec::pw090()?,
        ])
    }

    fn validate(&self, path: &str) -> Result<(), SpecError> {
        let bad = |field, reason| SpecError::Invalid {
            path: path.to_string(),
            field,
            reason,
        };
        let positive = [
            ("gear_ratio", self.gear_ratio),
            ("limits.max_velocity", self.limits.max_velocity),
            ("limits.max_acceleration", self.limits.max_acceleration),
            ("limits.max_current", self.limits.max_current),
            (
                "limits.max_following_error",
                self.limits.max_following_error,
            ),
            ("homing.acceleration", self.homing.acceleration),
            ("control.position_gain", self.control.position_gain),
            (
                "control.velocity_bandwidth",
                self.control.velocity_bandwidth,
            ),
            ("control.current_bandwidth", self.control.current_bandwidth),
            ("motor.supply_voltage", self.motor.supply_voltage),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(field, "must be finite and positive"));
            }
        }
        for (field, v) in [
            ("load_inertia", self.load_inertia),
            ("dead_band", self.dead_band),
            ("homing.switch_position", self.homing.switch_position.abs()),
            ("homing.offset", self.homing.offset.abs()),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(field, "must be finite and non-negative"));
            }
        }
        if !(self.homing.velocity.is_finite() && self.homing.velocity != 0.0) {
            return Err(bad("homing.velocity", "must be finite and non-zero"));
        }
        if self
            .limits
            .min_position
            .partial_cmp(&self.limits.max_position)
            != Some(std::cmp::Ordering::Less)
        {
            return Err(bad("limits.min_position", "must be below max_position"));
        }
        if self.dead_band >= self.limits.max_current {
            return Err(bad("dead_band", "must be below limits.max_current"));
        }
        if self.increments_per_turn == 0 {
            return Err(bad("increments_per_turn", "must be positive"));
        }
        self.dc_motor()
            .validate()
            .map_err(|_| bad("motor", "needs positive inertia, constants and resistance"))?;
        self.output_friction()
            .map_err(|_| bad("friction", "has an invalid parameter"))?;
        Ok(())
    }

    /// The motor as an fmc-dynamics [`DcMotor`] (no friction at the shaft: the module's
    /// friction is at the output, [`ModuleSpec::output_friction`]).
    pub fn dc_motor(&self) -> DcMotor {
        DcMotor {
            rotor_inertia: self.motor.rotor_inertia,
            damping: self.motor.damping,
            torque_constant: self.motor.torque_constant,
            back_emf_constant: self.motor.back_emf_constant,
            resistance: self.motor.resistance,
            inductance: 0.0,
            gear_ratio: self.gear_ratio,
            friction: Friction::none(),
        }
    }

    /// The output friction model.
    ///
    /// # Errors
    /// An invalid friction parameter.
    pub fn output_friction(&self) -> Result<Friction, fmc_dynamics::DynamicsError> {
        Friction::new(self.friction)?.with_regularisation(1e-2)
    }

    /// Output torque per ampere above the dead band, N·m/A (`n · K_t`).
    pub fn torque_per_amp(&self) -> f64 {
        self.gear_ratio * self.motor.torque_constant
    }

    /// Total inertia at the output, `J_load + n² J_rotor`, kg·m².
    pub fn output_inertia(&self) -> f64 {
        self.load_inertia + self.dc_motor().reflected_inertia()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixtures_load_and_carry_the_thesis_dead_bands() {
        let pr110 = ModuleSpec::pr110().unwrap();
        let pr090 = ModuleSpec::pr090().unwrap();
        let pw090 = ModuleSpec::pw090().unwrap();
        assert_eq!(pr110.dead_band, 0.8);
        assert_eq!(pr090.dead_band, 0.55);
        assert_eq!(pr110.name, "PR 110");
        assert!(pw090.firmware >= 0x4601);
        assert_eq!(ModuleSpec::thesis_arm().unwrap().len(), 6);
        assert!(pr110.torque_per_amp() > pr090.torque_per_amp());
    }

    #[test]
    fn unknown_keys_and_bad_values_are_errors_naming_the_field() {
        let text = PR110.replace("brake = true", "brake = true\nbrakes = 2");
        let e = ModuleSpec::from_toml(&text, "x.toml").unwrap_err();
        assert!(e.to_string().contains("brakes"), "{e}");
        let text = PR110.replace("dead_band = 0.8", "dead_band = -0.8");
        let e = ModuleSpec::from_toml(&text, "x.toml").unwrap_err();
        assert!(e.to_string().contains("dead_band"), "{e}");
    }

    #[test]
    fn friction_laws_load_and_bad_ones_are_errors_naming_the_law() {
        // The `[friction]` table is fmc-dynamics' `FrictionLaw` through serde; these are the
        // module-file format and its messages.
        assert!(matches!(
            ModuleSpec::pr110().unwrap().friction,
            FrictionLaw::Stribeck { .. }
        ));
        assert!(matches!(
            ModuleSpec::pw090().unwrap().friction,
            FrictionLaw::CoulombViscous { .. }
        ));
        let friction = |block: &str| {
            let start = PR110.find("[friction]").unwrap();
            let end = PR110.find("[limits]").unwrap();
            let text = format!("{}{block}\n{}", &PR110[..start], &PR110[end..]);
            ModuleSpec::from_toml(&text, "x.toml").map(|s| s.friction)
        };
        assert_eq!(
            friction("[friction]\nlaw = \"none\"\n").unwrap(),
            FrictionLaw::None
        );
        for (block, message) in [
            (
                "[friction]\nlaw = \"sticky\"\n",
                "unknown variant `sticky`, expected one of `none`, `coulomb_viscous`, `stribeck`",
            ),
            (
                "[friction]\nlaw = \"exponential_drop\"\nbreakaway = 0.2\nviscous = 1.5\ndrop = 0.9\nrate = 0.005\n",
                "unknown variant `exponential_drop`, expected one of `none`, `coulomb_viscous`, `stribeck`",
            ),
            (
                "[friction]\nlaw = \"coulomb_viscous\"\ncoulomb = 0.3\n",
                "missing field `viscous`",
            ),
            (
                "[friction]\nlaw = \"coulomb_viscous\"\ncoulomb = 0.3\nviscous = 0.5\nstatic = 1.0\n",
                "unknown field `static`, expected `coulomb` or `viscous`",
            ),
            (
                "[friction]\ncoulomb = 0.3\nviscous = 0.5\n",
                "missing field `law`",
            ),
        ] {
            let e = friction(block).unwrap_err().to_string();
            assert!(e.starts_with("x.toml: TOML parse error at line 3"), "{e}");
            assert!(e.contains(message), "{e}");
        }
    }
}

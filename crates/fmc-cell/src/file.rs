//! Cell files (`docs/cell-format.md`, `fixtures/cells/*.toml`) and the built-in presets:
//! what a cell is made of, in SI, checked.

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

use fmc_control::{JointLimitPolicy, SafetyLimits};
use fmc_math::nalgebra::{Vector3, Vector6};
use serde::Deserialize;
use toml::Spanned;

use crate::error::{CellError, FileReason, Unsupported};

/// Where the F/T sensor's calibration comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CalibrationSource {
    /// Read from the device (Net F/T: `netftapi2.xml` over HTTP on this port).
    Device {
        /// The HTTP port of the side channel (80 on a real Net F/T).
        http_port: u16,
    },
    /// A sensor configuration file (`[calibration]`, optional `[capacity]`; the format of
    /// `fmc ft --config`).
    File(PathBuf),
}

/// The force/torque sensor of a cell.
#[derive(Debug, Clone, PartialEq)]
pub enum SensorSpec {
    /// The simulated sensor of a simulated plant: readings from the simulated world
    /// (appendix-E mount, tool weight, bias, seeded noise) streamed at `rate_hz`.
    Simulated {
        /// Stream rate, Hz.
        rate_hz: f64,
    },
    /// The Net F/T simulator on the cell's simulated clock, speaking RDT to the real
    /// driver (the `hil` preset).
    SimulatedNetFt {
        /// RDT stream rate, Hz.
        rate_hz: f64,
    },
    /// An ATI Net F/T (RDT over UDP).
    NetFt {
        /// The box's RDT address (port 49152).
        address: SocketAddr,
        /// The calibration.
        calibration: CalibrationSource,
        /// How long a read waits for a datagram.
        timeout: Duration,
    },
    /// An ATI serial F/T controller, streaming.
    Serial {
        /// The serial port (`/dev/ttyUSB0`).
        port: String,
        /// Baud rate.
        baud: u32,
        /// The sensor configuration file (serial controllers do not report their
        /// calibration).
        config: PathBuf,
    },
}

/// The arm of a cell.
#[derive(Debug, Clone, PartialEq)]
pub enum ArmSpec {
    /// The modules' position servo as a plant (fmc-sim), simulated time.
    ServoPlant,
    /// Rigid-body dynamics driven by an inner computed-torque loop (fmc-sim), simulated
    /// time.
    RigidPlant {
        /// The inner loop's natural frequency, rad/s.
        omega_rad_per_s: f64,
    },
    /// Simulated PowerCube modules (the thesis's six) on a virtual CAN bus on the cell's
    /// simulated clock, driven over M5 frames by the real chain driver.
    SimulatedPowerCube,
    /// PowerCube modules on a CAN bus (`socketcan:can0`, `socketcand:HOST:PORT/BUS`).
    PowerCube {
        /// The bus spec.
        bus: String,
        /// Home every module before the run.
        home: bool,
        /// How long one cycle's exchange may take before it is a fault.
        cycle_deadline: Duration,
    },
}

/// Sensor processing (thesis section 3.1.2): bias, smoothing, staleness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Processing {
    /// Readings averaged for the bias at the start pose (the thesis: about 100).
    pub bias_samples: usize,
    /// Moving-average length over the sensor's stream (the thesis: 16; 0 or 1: none).
    pub moving_average: usize,
    /// No new sample for this long is a stale sensor (`None`: the supervisor's
    /// stale-cycle count only).
    pub stale_after: Option<Duration>,
}

impl Default for Processing {
    fn default() -> Self {
        Processing {
            bias_samples: 100,
            moving_average: 16,
            stale_after: None,
        }
    }
}

/// The safety limits of a cell file (SI); unset keys keep
/// [`SafetyLimits::thesis_defaults`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SafetySpec {
    /// Per-axis force limit, N.
    pub max_force_n: Option<[f64; 3]>,
    /// Per-axis moment limit, N·m.
    pub max_torque_nm: Option<[f64; 3]>,
    /// Largest tool speed, m/s.
    pub max_speed_m_per_s: Option<f64>,
    /// Largest tool angular speed, rad/s.
    pub max_angular_speed_rad_per_s: Option<f64>,
    /// Largest joint speed, rad/s.
    pub max_joint_speed_rad_per_s: Option<f64>,
    /// Consecutive stale cycles that stop the arm.
    pub stale_cycles: Option<u32>,
    /// Largest following error, rad.
    pub following_error_rad: Option<f64>,
    /// Longest time out of contact in a contact phase before a stop, s (the contact
    /// time-out, [`fmc_control::StabilityLimits::regain_contact_s`]).
    pub contact_timeout_s: Option<f64>,
    /// Margin inside the joint limits, rad.
    pub joint_margin_rad: Option<f64>,
    /// Refuse (stop) rather than clamp at a joint limit.
    pub refuse_joint_limits: bool,
    /// Workspace box (min, max), m, base frame.
    pub workspace_m: Option<([f64; 3], [f64; 3])>,
}

impl SafetySpec {
    /// The supervisor's limits for a chain with these joint limits.
    pub fn limits(&self, joint_limits: Vec<(f64, f64)>) -> SafetyLimits {
        let mut l = SafetyLimits::thesis_defaults(joint_limits);
        if let Some(f) = self.max_force_n {
            l.wrench.fixed_rows_mut::<3>(0).copy_from(&Vector3::from(f));
        }
        if let Some(t) = self.max_torque_nm {
            l.wrench.fixed_rows_mut::<3>(3).copy_from(&Vector3::from(t));
        }
        if let Some(v) = self.max_speed_m_per_s {
            l.max_linear_speed = v;
        }
        if let Some(v) = self.max_angular_speed_rad_per_s {
            l.max_angular_speed = v;
        }
        if let Some(v) = self.max_joint_speed_rad_per_s {
            l.max_joint_speed = v;
        }
        if let Some(n) = self.stale_cycles {
            l.stale_cycles = n;
        }
        if let Some(e) = self.following_error_rad {
            l.following_error = Some(e);
        }
        if let (Some(t), Some(st)) = (self.contact_timeout_s, l.stability.as_mut()) {
            st.regain_contact_s = t;
        }
        if let Some(m) = self.joint_margin_rad {
            l.joint_margin = m;
        }
        if self.refuse_joint_limits {
            l.joint_policy = JointLimitPolicy::Refuse;
        }
        if let Some((lo, hi)) = self.workspace_m {
            l.workspace = Some((Vector3::from(lo), Vector3::from(hi)));
        }
        let _: Vector6<f64> = l.wrench;
        l
    }
}

/// A cell: what it is made of (SI, checked). Build it with [`crate::Cell::build`].
#[derive(Debug, Clone, PartialEq)]
pub struct CellSpec {
    /// Name.
    pub name: String,
    /// The robot file (`None`: the task's).
    pub robot: Option<PathBuf>,
    /// The tip and the locked joints of the cell's `robot` (a URDF's; the keys `tip` and
    /// `[lock]`). A cell file gives them only together with `robot`; [`crate::Cell::build`]
    /// loads the robot with them.
    pub robot_options: fmc_model::LoadOptions,
    /// The sensor.
    pub sensor: SensorSpec,
    /// Sensor processing.
    pub processing: Processing,
    /// The arm.
    pub arm: ArmSpec,
    /// A PowerCube arm's current–torque maps (`[arm] torque_maps`), read and checked when
    /// the file is loaded; modules without one take parameter `0x07` (empty for every
    /// other arm).
    pub torque_maps: Vec<fmc_powercube::ModuleTorqueMap>,
    /// Where the runs start, rad (`start_deg`; `None`: [`CellSpec::start_pose`], or where
    /// a hardware arm is).
    pub start_q: Option<Vec<f64>>,
    /// Where the runs of a simulated cell start when `start_q` is not given: a tool pose,
    /// solved by inverse kinematics within the joint limits (simulated cells:
    /// [`crate::nominal_tool_pose`], the testbed's pose above its surfaces; ignored on
    /// hardware, which starts where the arm is).
    pub start_pose: Option<fmc_math::Pose>,
    /// For simulated cells: the contact environment (`None`: the task's).
    pub environment: Option<PathBuf>,
    /// The safety limits.
    pub safety: SafetySpec,
    /// The highest loop rate this cell runs, Hz (a task asking more is refused).
    pub max_rate_hz: f64,
    /// Real-time settings of the loop on a hardware cell (`[realtime]`; `None`: none).
    pub realtime: Option<fmc_rt::RtConfig>,
}

/// The names of the built-in presets.
pub const PRESETS: [&str; 2] = ["sim", "hil"];

impl CellSpec {
    /// A built-in preset:
    ///
    /// * `sim` — the simulated testbed: the position-servo plant and the simulated sensor
    ///   streaming at 240 Hz into the thesis's pipeline (bias over 100 readings, 16-point
    ///   moving average), simulated time.
    /// * `hil` — the same task through the wire protocols on simulated time: the six
    ///   simulated PowerCube modules on a virtual 1 Mbit/s CAN bus driven by the real
    ///   chain driver (M5 frames), and the Net F/T simulator streaming RDT records at
    ///   240 Hz to the real Net F/T driver, all on one simulated clock.
    ///
    /// # Errors
    /// [`CellError::Unsupported`] ([`Unsupported::NoPreset`]) for another name.
    pub fn preset(name: &str) -> Result<CellSpec, CellError> {
        let (sensor, arm) = match name {
            "sim" => (
                SensorSpec::Simulated { rate_hz: 240.0 },
                ArmSpec::ServoPlant,
            ),
            "hil" => (
                SensorSpec::SimulatedNetFt { rate_hz: 240.0 },
                ArmSpec::SimulatedPowerCube,
            ),
            other => {
                return Err(Unsupported::NoPreset {
                    name: other.to_string(),
                }
                .into());
            }
        };
        Ok(CellSpec {
            name: name.to_string(),
            robot: None,
            robot_options: fmc_model::LoadOptions::default(),
            sensor,
            processing: Processing::default(),
            arm,
            torque_maps: Vec::new(),
            start_q: None,
            start_pose: Some(crate::cell::nominal_tool_pose()),
            environment: None,
            safety: SafetySpec::default(),
            max_rate_hz: 1000.0,
            realtime: None,
        })
    }

    /// Whether the cell runs on simulated time (every backend but hardware).
    pub fn is_simulated(&self) -> bool {
        !matches!(self.arm, ArmSpec::PowerCube { .. })
    }

    /// The largest cell file [`CellSpec::load`] reads: 1 MiB (a cell file is a few
    /// kilobytes).
    pub const MAX_FILE_BYTES: u64 = 1024 * 1024;

    /// Loads and checks a cell file (at most [`CellSpec::MAX_FILE_BYTES`]).
    ///
    /// # Errors
    /// [`CellError::Io`] if it cannot be read; [`CellError::File`] naming the file, line
    /// and key of a malformed or invalid value.
    pub fn load(path: &Path) -> Result<CellSpec, CellError> {
        // The one bounded reader: at most MAX_FILE_BYTES; the error names the limit.
        let text = fmc_math::files::read_to_string_bounded(path, Self::MAX_FILE_BYTES).map_err(
            |source| CellError::Io {
                path: path.to_path_buf(),
                source,
            },
        )?;
        CellSpec::parse(&text, path)
    }

    /// Parses a cell file's text; `path` names it in errors and anchors relative paths.
    ///
    /// # Errors
    /// As [`CellSpec::load`].
    pub fn parse(text: &str, path: &Path) -> Result<CellSpec, CellError> {
        let raw: RawCell = toml::from_str(text).map_err(|e: toml::de::Error| {
            let key = e.message().split('`').nth(1).unwrap_or("").to_string();
            CellError::in_file(path, text, e.span(), &key, FileReason::Syntax(Box::new(e)))
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        let resolve = |p: &str| base.join(p);
        let bad = |span: core::ops::Range<usize>, key: &str, reason: FileReason| {
            CellError::in_file(path, text, Some(span), key, reason)
        };
        let sensor_span = raw.sensor.span();
        let rs = raw.sensor.into_inner();
        let sensor = match rs.kind.get_ref().as_str() {
            "sim" => SensorSpec::Simulated {
                rate_hz: positive(rs.rate_hz, 240.0, "sensor.rate_hz", &bad)?,
            },
            "sim-netft" => SensorSpec::SimulatedNetFt {
                rate_hz: positive(rs.rate_hz, 240.0, "sensor.rate_hz", &bad)?,
            },
            "netft" => {
                let a = rs.address.ok_or_else(|| {
                    bad(
                        sensor_span.clone(),
                        "sensor.address",
                        FileReason::Missing {
                            needs: "a Net F/T needs `address = \"HOST:PORT\"`",
                        },
                    )
                })?;
                let address: SocketAddr = a.get_ref().parse().map_err(|e| {
                    bad(
                        a.span(),
                        "sensor.address",
                        FileReason::NotAddress {
                            value: a.get_ref().clone(),
                            error: e,
                        },
                    )
                })?;
                let calibration = match &rs.calibration {
                    None => CalibrationSource::Device { http_port: 80 },
                    Some(c) if c.get_ref() == "device" => CalibrationSource::Device {
                        http_port: rs.http_port.map_or(80, |p| *p.get_ref()),
                    },
                    Some(c) => CalibrationSource::File(resolve(c.get_ref())),
                };
                let timeout_ms = positive(rs.timeout_ms, 100.0, "sensor.timeout_ms", &bad)?;
                SensorSpec::NetFt {
                    address,
                    calibration,
                    timeout: Duration::from_secs_f64(timeout_ms * 1e-3),
                }
            }
            "serial" => {
                let port = rs.port.ok_or_else(|| {
                    bad(
                        sensor_span.clone(),
                        "sensor.port",
                        FileReason::Missing {
                            needs: "a serial controller needs `port`",
                        },
                    )
                })?;
                let config = rs.calibration.ok_or_else(|| {
                    bad(
                        sensor_span.clone(),
                        "sensor.calibration",
                        FileReason::Missing {
                            needs: "a serial controller needs `calibration = \"FILE\"` (it cannot report its own)",
                        },
                    )
                })?;
                if config.get_ref() == "device" {
                    return Err(bad(
                        config.span(),
                        "sensor.calibration",
                        FileReason::SerialCalibrationFromDevice,
                    ));
                }
                SensorSpec::Serial {
                    port: port.into_inner(),
                    baud: rs.baud.map_or(38_400, |b| *b.get_ref()),
                    config: resolve(config.get_ref()),
                }
            }
            other => {
                return Err(bad(
                    rs.kind.span(),
                    "sensor.kind",
                    FileReason::UnknownSensorKind {
                        value: other.to_string(),
                    },
                ));
            }
        };
        let processing = Processing {
            bias_samples: match rs.bias_samples {
                Some(n) if *n.get_ref() < 2 => {
                    return Err(bad(
                        n.span(),
                        "sensor.bias_samples",
                        FileReason::TooSmall { min: 2 },
                    ));
                }
                Some(n) => *n.get_ref(),
                None => 100,
            },
            moving_average: rs.moving_average.map_or(16, |n| *n.get_ref()),
            stale_after: match rs.stale_after_ms {
                Some(ms) if !(ms.get_ref().is_finite() && *ms.get_ref() > 0.0) => {
                    return Err(bad(
                        ms.span(),
                        "sensor.stale_after_ms",
                        FileReason::NotPositiveDuration,
                    ));
                }
                Some(ms) => Some(Duration::from_secs_f64(ms.get_ref() * 1e-3)),
                None => None,
            },
        };
        let arm_span = raw.arm.span();
        let ra = raw.arm.into_inner();
        let arm = match ra.kind.get_ref().as_str() {
            "servo-plant" => ArmSpec::ServoPlant,
            "rigid-plant" => ArmSpec::RigidPlant {
                omega_rad_per_s: positive(ra.omega_rad_per_s, 60.0, "arm.omega_rad_per_s", &bad)?,
            },
            "sim-powercube" => ArmSpec::SimulatedPowerCube,
            "powercube" => {
                let bus = ra.bus.ok_or_else(|| {
                    bad(
                        arm_span.clone(),
                        "arm.bus",
                        FileReason::Missing {
                            needs: "a PowerCube arm needs `bus` (socketcan:IF or socketcand:HOST:PORT/BUS)",
                        },
                    )
                })?;
                if !(bus.get_ref().starts_with("socketcan:")
                    || bus.get_ref().starts_with("socketcand:"))
                {
                    return Err(bad(
                        bus.span(),
                        "arm.bus",
                        FileReason::NotHardwareBus {
                            value: bus.get_ref().clone(),
                        },
                    ));
                }
                ArmSpec::PowerCube {
                    bus: bus.into_inner(),
                    home: ra.home.is_none_or(|h| *h.get_ref()),
                    cycle_deadline: Duration::from_secs_f64(
                        positive(ra.cycle_deadline_ms, 20.0, "arm.cycle_deadline_ms", &bad)? * 1e-3,
                    ),
                }
            }
            other => {
                return Err(bad(
                    ra.kind.span(),
                    "arm.kind",
                    FileReason::UnknownArmKind {
                        value: other.to_string(),
                    },
                ));
            }
        };
        let torque_maps = match ra.torque_maps {
            None => Vec::new(),
            Some(t) if !matches!(arm, ArmSpec::PowerCube { .. }) => {
                return Err(bad(
                    t.span(),
                    "arm.torque_maps",
                    FileReason::TorqueMapsNeedPowerCube,
                ));
            }
            Some(t) => {
                let mut maps = Vec::new();
                for (key, file) in t.into_inner() {
                    let name = format!("arm.torque_maps.{key}");
                    let id = key
                        .parse::<u8>()
                        .ok()
                        .and_then(|n| fmc_powercube::ModuleId::new(n).ok())
                        .ok_or_else(|| {
                            bad(
                                file.span(),
                                &name,
                                FileReason::NotModuleAddress { key: key.clone() },
                            )
                        })?;
                    let map = fmc_powercube::ModuleTorqueMap::load(id, &resolve(file.get_ref()))
                        .map_err(|e| bad(file.span(), &name, FileReason::TorqueMap(Box::new(e))))?;
                    maps.push(map);
                }
                maps
            }
        };
        let start_q = match ra.start_deg {
            Some(q) if !q.get_ref().iter().all(|x| x.is_finite()) => {
                return Err(bad(q.span(), "arm.start_deg", FileReason::NotFinite));
            }
            Some(q) => Some(q.get_ref().iter().map(|d| d.to_radians()).collect()),
            None => None,
        };
        let s = raw.safety.unwrap_or_default();
        let safety = SafetySpec {
            max_force_n: finite3(s.max_force_n, "safety.max_force_n", &bad)?,
            max_torque_nm: finite3(s.max_torque_nm, "safety.max_torque_nm", &bad)?,
            max_speed_m_per_s: opt_positive(s.max_speed_m_per_s, "safety.max_speed_m_per_s", &bad)?,
            max_angular_speed_rad_per_s: opt_positive(
                s.max_angular_speed_rad_per_s,
                "safety.max_angular_speed_rad_per_s",
                &bad,
            )?,
            max_joint_speed_rad_per_s: opt_positive(
                s.max_joint_speed_rad_per_s,
                "safety.max_joint_speed_rad_per_s",
                &bad,
            )?,
            stale_cycles: match s.stale_cycles {
                Some(n) if *n.get_ref() == 0 => {
                    return Err(bad(
                        n.span(),
                        "safety.stale_cycles",
                        FileReason::TooSmall { min: 1 },
                    ));
                }
                Some(n) => Some(*n.get_ref()),
                None => None,
            },
            following_error_rad: opt_positive(
                s.following_error_deg,
                "safety.following_error_deg",
                &bad,
            )?
            .map(f64::to_radians),
            contact_timeout_s: opt_positive(s.contact_timeout_s, "safety.contact_timeout_s", &bad)?,
            joint_margin_rad: opt_positive(s.joint_margin_deg, "safety.joint_margin_deg", &bad)?
                .map(f64::to_radians),
            refuse_joint_limits: match s.joint_limit {
                None => false,
                Some(p) => match p.get_ref().as_str() {
                    "clamp" => false,
                    "refuse" => true,
                    other => {
                        return Err(bad(
                            p.span(),
                            "safety.joint_limit",
                            FileReason::NotAChoice {
                                value: other.to_string(),
                                expected: "clamp or refuse",
                            },
                        ));
                    }
                },
            },
            workspace_m: match (s.workspace_min_m, s.workspace_max_m) {
                (None, None) => None,
                (Some(lo), Some(hi)) => {
                    let ok = (0..3).all(|i| {
                        lo.get_ref()[i].is_finite()
                            && hi.get_ref()[i].is_finite()
                            && lo.get_ref()[i] < hi.get_ref()[i]
                    });
                    if !ok {
                        return Err(bad(
                            lo.span(),
                            "safety.workspace_min_m",
                            FileReason::Workspace,
                        ));
                    }
                    Some((*lo.get_ref(), *hi.get_ref()))
                }
                (Some(x), None) | (None, Some(x)) => {
                    return Err(bad(
                        x.span(),
                        "safety.workspace_min_m",
                        FileReason::WorkspaceCorner,
                    ));
                }
            },
        };
        let mut robot_options = fmc_model::LoadOptions {
            tip: raw.tip.as_ref().map(|t| t.get_ref().clone()),
            ..fmc_model::LoadOptions::default()
        };
        if let Some(lock) = &raw.lock {
            for (name, value) in lock.get_ref() {
                if !value.get_ref().is_finite() {
                    return Err(bad(
                        value.span(),
                        &format!("lock.{name}"),
                        FileReason::LockNotFinite {
                            value: *value.get_ref(),
                        },
                    ));
                }
                robot_options.lock.insert(name.clone(), *value.get_ref());
            }
        }
        if raw.robot.is_none() {
            let given = raw
                .tip
                .as_ref()
                .map(|t| ("tip", t.span()))
                .or_else(|| raw.lock.as_ref().map(|l| ("lock", l.span())));
            if let Some((key, span)) = given {
                return Err(bad(span, key, FileReason::NeedsRobot));
            }
        }
        let spec = CellSpec {
            name: raw.name.unwrap_or_else(|| {
                path.file_stem()
                    .map_or_else(|| "cell".to_string(), |s| s.to_string_lossy().into_owned())
            }),
            robot: raw.robot.map(|r| resolve(r.get_ref())),
            robot_options,
            sensor,
            processing,
            arm,
            torque_maps,
            start_q,
            // A simulated cell starts on the testbed's pose; hardware where its arm is.
            start_pose: Some(crate::cell::nominal_tool_pose()),
            environment: raw.environment.map(|e| resolve(e.get_ref())),
            safety,
            max_rate_hz: positive(raw.max_rate_hz, 1000.0, "max_rate_hz", &bad)?,
            realtime: match raw.realtime {
                None => None,
                Some(r) => {
                    let span = r.span();
                    let r = r.into_inner();
                    if let Some(p) = &r.priority
                        && !(1..=99).contains(p.get_ref())
                    {
                        return Err(bad(
                            p.span(),
                            "realtime.priority",
                            FileReason::Priority {
                                value: *p.get_ref(),
                            },
                        ));
                    }
                    let policy = match r.policy.as_ref().map(|p| p.get_ref().as_str()) {
                        None | Some("enforce") => fmc_rt::RtPolicy::Enforce,
                        Some("ignore") => fmc_rt::RtPolicy::Ignore,
                        Some(other) => {
                            return Err(bad(
                                r.policy.as_ref().map_or(span.clone(), Spanned::span),
                                "realtime.policy",
                                FileReason::NotAChoice {
                                    value: other.to_string(),
                                    expected: "expected `enforce` or `ignore`",
                                },
                            ));
                        }
                    };
                    let spin = r.spin_us.as_ref().map_or(100, |s| *s.get_ref());
                    if spin > 10_000 {
                        return Err(bad(
                            r.spin_us.as_ref().map_or(span, Spanned::span),
                            "realtime.spin_us",
                            FileReason::Spin { spin_us: spin },
                        ));
                    }
                    Some(fmc_rt::RtConfig {
                        priority: r.priority.map(Spanned::into_inner),
                        lock_memory: r.lock_memory,
                        cpu: r.cpu,
                        spin_margin: Duration::from_micros(spin),
                        policy,
                    })
                }
            },
        };
        spec.check_pairing()
            .map_err(|m| CellError::in_file(path, text, Some(arm_span), "arm.kind", m))?;
        Ok(spec)
    }

    /// Which sensors go with which arms: a simulated plant has the simulated sensor, the
    /// simulated PowerCube the simulated Net F/T, hardware a hardware sensor.
    fn check_pairing(&self) -> Result<(), FileReason> {
        let ok = matches!(
            (&self.arm, &self.sensor),
            (
                ArmSpec::ServoPlant | ArmSpec::RigidPlant { .. },
                SensorSpec::Simulated { .. }
            ) | (
                ArmSpec::SimulatedPowerCube,
                SensorSpec::SimulatedNetFt { .. }
            ) | (
                ArmSpec::PowerCube { .. },
                SensorSpec::NetFt { .. } | SensorSpec::Serial { .. }
            )
        );
        if ok { Ok(()) } else { Err(FileReason::Pairing) }
    }
}

type Bad<'a> = dyn Fn(core::ops::Range<usize>, &str, FileReason) -> CellError + 'a;

fn positive(
    v: Option<Spanned<f64>>,
    default: f64,
    key: &str,
    bad: &Bad<'_>,
) -> Result<f64, CellError> {
    match v {
        None => Ok(default),
        Some(x) if x.get_ref().is_finite() && *x.get_ref() > 0.0 => Ok(*x.get_ref()),
        Some(x) => Err(bad(
            x.span(),
            key,
            FileReason::NotPositive {
                value: *x.get_ref(),
            },
        )),
    }
}

fn opt_positive(
    v: Option<Spanned<f64>>,
    key: &str,
    bad: &Bad<'_>,
) -> Result<Option<f64>, CellError> {
    match v {
        None => Ok(None),
        Some(x) => positive(Some(x), 0.0, key, bad).map(Some),
    }
}

fn finite3(
    v: Option<Spanned<[f64; 3]>>,
    key: &str,
    bad: &Bad<'_>,
) -> Result<Option<[f64; 3]>, CellError> {
    match v {
        None => Ok(None),
        Some(x) if x.get_ref().iter().all(|a| a.is_finite() && *a > 0.0) => Ok(Some(*x.get_ref())),
        Some(x) => Err(bad(x.span(), key, FileReason::LimitsNotPositive)),
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCell {
    name: Option<String>,
    #[serde(default)]
    #[allow(dead_code)] // documentation for the reader of the file
    description: Option<String>,
    robot: Option<Spanned<String>>,
    tip: Option<Spanned<String>>,
    lock: Option<Spanned<BTreeMap<String, Spanned<f64>>>>,
    environment: Option<Spanned<String>>,
    max_rate_hz: Option<Spanned<f64>>,
    sensor: Spanned<RawSensor>,
    arm: Spanned<RawArm>,
    safety: Option<RawSafety>,
    realtime: Option<Spanned<RawRealtime>>,
}

/// `[realtime]`: the loop's real-time settings on a hardware cell (`fmc_rt`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRealtime {
    priority: Option<Spanned<u8>>,
    #[serde(default)]
    lock_memory: bool,
    cpu: Option<usize>,
    spin_us: Option<Spanned<u64>>,
    policy: Option<Spanned<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSensor {
    kind: Spanned<String>,
    rate_hz: Option<Spanned<f64>>,
    address: Option<Spanned<String>>,
    calibration: Option<Spanned<String>>,
    http_port: Option<Spanned<u16>>,
    timeout_ms: Option<Spanned<f64>>,
    port: Option<Spanned<String>>,
    baud: Option<Spanned<u32>>,
    bias_samples: Option<Spanned<usize>>,
    moving_average: Option<Spanned<usize>>,
    stale_after_ms: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawArm {
    kind: Spanned<String>,
    bus: Option<Spanned<String>>,
    home: Option<Spanned<bool>>,
    cycle_deadline_ms: Option<Spanned<f64>>,
    omega_rad_per_s: Option<Spanned<f64>>,
    start_deg: Option<Spanned<Vec<f64>>>,
    torque_maps: Option<Spanned<BTreeMap<String, Spanned<String>>>>,
}

#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawSafety {
    max_force_n: Option<Spanned<[f64; 3]>>,
    /// Also spelled `max_moment_nm`, as in a task's `[limits]`.
    #[serde(alias = "max_moment_nm")]
    max_torque_nm: Option<Spanned<[f64; 3]>>,
    max_speed_m_per_s: Option<Spanned<f64>>,
    max_angular_speed_rad_per_s: Option<Spanned<f64>>,
    max_joint_speed_rad_per_s: Option<Spanned<f64>>,
    stale_cycles: Option<Spanned<u32>>,
    following_error_deg: Option<Spanned<f64>>,
    contact_timeout_s: Option<Spanned<f64>>,
    joint_margin_deg: Option<Spanned<f64>>,
    joint_limit: Option<Spanned<String>>,
    workspace_min_m: Option<Spanned<[f64; 3]>>,
    workspace_max_m: Option<Spanned<[f64; 3]>>,
}

#[cfg(test)]
mod tests {
    use super::*;

    const NETFT: &str = r#"
name = "bench"
robot = "../robots/powercube.toml"

[sensor]
kind = "netft"
address = "127.0.0.1:49152"
calibration = "device"
http_port = 8080

[arm]
kind = "powercube"
bus = "socketcand:127.0.0.1:29536/can0"

[safety]
max_force_n = [100.0, 100.0, 200.0]
following_error_deg = 5.0
"#;

    #[test]
    fn a_hardware_cell_parses_into_si() {
        let c = CellSpec::parse(NETFT, Path::new("fixtures/cells/x.toml")).unwrap();
        assert_eq!(c.name, "bench");
        assert_eq!(
            c.robot,
            Some(PathBuf::from("fixtures/cells/../robots/powercube.toml"))
        );
        assert!(matches!(
            c.sensor,
            SensorSpec::NetFt {
                calibration: CalibrationSource::Device { http_port: 8080 },
                ..
            }
        ));
        assert!(!c.is_simulated());
        let l = c.safety.limits(vec![(-1.0, 1.0)]);
        assert_eq!(l.wrench[2], 200.0);
        assert!((l.following_error.unwrap() - 5f64.to_radians()).abs() < 1e-15);
        // The task's spelling of the moment limit, and the contact time-out.
        let text = NETFT.replace(
            "following_error_deg = 5.0",
            "max_moment_nm = [4.0, 5.0, 6.0]\ncontact_timeout_s = 1.5",
        );
        let c = CellSpec::parse(&text, Path::new("x.toml")).unwrap();
        let l = c.safety.limits(vec![(-1.0, 1.0)]);
        assert_eq!([l.wrench[3], l.wrench[4], l.wrench[5]], [4.0, 5.0, 6.0]);
        assert_eq!(l.stability.unwrap().regain_contact_s, 1.5);
        let e = CellSpec::parse(
            &NETFT.replace("following_error_deg = 5.0", "contact_timeout_s = 0"),
            Path::new("x.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("x.toml:17: safety.contact_timeout_s"), "{e}");
    }

    #[test]
    fn a_realtime_table_sets_the_loops_settings_and_bad_values_name_their_key() {
        let text = format!(
            "{NETFT}\n[realtime]\npriority = 80\nlock_memory = true\ncpu = 1\nspin_us = 150\npolicy = \"ignore\"\n"
        );
        let c = CellSpec::parse(&text, Path::new("x.toml")).unwrap();
        let rt = c.realtime.unwrap();
        assert_eq!(rt.priority, Some(80));
        assert!(rt.lock_memory);
        assert_eq!(rt.cpu, Some(1));
        assert_eq!(rt.spin_margin, Duration::from_micros(150));
        assert_eq!(rt.policy, fmc_rt::RtPolicy::Ignore);
        assert!(
            CellSpec::parse(NETFT, Path::new("x.toml"))
                .unwrap()
                .realtime
                .is_none()
        );
        let bad = text.replace("priority = 80", "priority = 0");
        let e = CellSpec::parse(&bad, Path::new("x.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("realtime.priority") && e.contains("1..=99"),
            "{e}"
        );
        let bad = text.replace("\"ignore\"", "\"maybe\"");
        let e = CellSpec::parse(&bad, Path::new("x.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("realtime.policy"), "{e}");
    }

    #[test]
    fn errors_name_file_line_and_key() {
        let text = NETFT.replace("127.0.0.1:49152", "not-an-address");
        let e = CellSpec::parse(&text, Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("c.toml:7: sensor.address:"), "{e}");

        let text = NETFT.replace("http_port = 8080", "http_prot = 8080");
        let e = CellSpec::parse(&text, Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("c.toml:9:"), "{e}");
        assert!(e.contains("http_prot"), "{e}");

        let text = NETFT.replace("following_error_deg = 5.0", "following_error_deg = -5.0");
        let e = CellSpec::parse(&text, Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("c.toml:17: safety.following_error_deg:"),
            "{e}"
        );

        let text = NETFT.replace("kind = \"netft\"", "kind = \"sim\"");
        let e = CellSpec::parse(&text, Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("arm.kind") && e.contains("do not make a cell"),
            "{e}"
        );

        let text = NETFT.replace("socketcand:127.0.0.1:29536/can0", "virtual");
        let e = CellSpec::parse(&text, Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("c.toml:13: arm.bus:"), "{e}");
    }

    #[test]
    fn torque_maps_are_read_relative_to_the_cell_file_and_bad_ones_name_line_and_key() {
        let dir = std::env::temp_dir().join(format!("fmc-cell-maps-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("maps")).unwrap();
        std::fs::write(
            dir.join("maps/2.toml"),
            "module_id = 2\nserial = 1002\ndead_band_A = 0.55\nslope_Nm_per_A = 4.0\n",
        )
        .unwrap();
        std::fs::write(
            dir.join("maps/bad.toml"),
            "dead_band_A = -0.5\nslope_Nm_per_A = 4.0\n",
        )
        .unwrap();
        let cell = dir.join("c.toml");
        let with = |maps: &str| {
            NETFT.replace(
                "bus = \"socketcand:127.0.0.1:29536/can0\"\n",
                &format!("bus = \"socketcand:127.0.0.1:29536/can0\"\ntorque_maps = {maps}\n"),
            )
        };
        let c = CellSpec::parse(&with("{ 2 = \"maps/2.toml\" }"), &cell).unwrap();
        assert_eq!(c.torque_maps.len(), 1);
        assert_eq!(c.torque_maps[0].id.get(), 2);
        assert_eq!(c.torque_maps[0].file.dead_band_a, 0.55);
        assert_eq!(c.torque_maps[0].path, dir.join("maps/2.toml"));
        assert!(
            CellSpec::parse(NETFT, &cell)
                .unwrap()
                .torque_maps
                .is_empty()
        );
        let err = |maps: &str| CellSpec::parse(&with(maps), &cell).unwrap_err().to_string();
        let c = cell.display();
        // The map file's own line and key, behind the cell file's.
        let e = err("{ 1 = \"maps/bad.toml\" }");
        assert!(
            e.starts_with(&format!("{c}:14: arm.torque_maps.1: ")),
            "{e}"
        );
        assert!(e.contains("bad.toml:1: dead_band_A:"), "{e}");
        let e = err("{ 3 = \"maps/2.toml\" }");
        assert!(
            e.starts_with(&format!("{c}:14: arm.torque_maps.3: ")),
            "{e}"
        );
        assert!(e.contains("measured on module 2"), "{e}");
        let e = err("{ 40 = \"maps/2.toml\" }");
        assert!(
            e.contains("arm.torque_maps.40") && e.contains("1..31"),
            "{e}"
        );
        let e = err("{ 1 = \"maps/none.toml\" }");
        assert!(
            e.contains("arm.torque_maps.1") && e.contains("none.toml"),
            "{e}"
        );
        let e = CellSpec::parse(
            "[sensor]\nkind = \"sim\"\n[arm]\nkind = \"servo-plant\"\ntorque_maps = { 1 = \"maps/2.toml\" }\n",
            &cell,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains(":5: arm.torque_maps:") && e.contains("powercube"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn tip_and_lock_go_with_the_cells_robot() {
        let text = NETFT.replace(
            "robot = \"../robots/powercube.toml\"\n",
            "robot = \"../robots/panda.urdf\"\ntip = \"panda_hand_tcp\"\n\
             lock = { panda_finger_joint1 = 0.02 }\n",
        );
        let c = CellSpec::parse(&text, Path::new("fixtures/cells/x.toml")).unwrap();
        assert_eq!(
            c.robot_options,
            fmc_model::LoadOptions::default()
                .with_tip("panda_hand_tcp")
                .with_lock("panda_finger_joint1", 0.02)
        );
        // The same as a `[lock]` table at the end of the file.
        let text = NETFT.replace(
            "robot = \"../robots/powercube.toml\"\n",
            "robot = \"../robots/panda.urdf\"\n",
        ) + "\n[lock]\npanda_finger_joint1 = 0.02\n";
        let c = CellSpec::parse(&text, Path::new("c.toml")).unwrap();
        assert_eq!(c.robot_options.lock["panda_finger_joint1"], 0.02);
        assert!(c.robot_options.tip.is_none());
        // Without options, the defaults.
        let c = CellSpec::parse(NETFT, Path::new("c.toml")).unwrap();
        assert!(c.robot_options.is_default());
    }

    #[test]
    fn tip_and_lock_errors_name_line_and_key() {
        let text = NETFT.replace(
            "robot = \"../robots/powercube.toml\"\n",
            "tip = \"tool0\"\n",
        );
        let e = CellSpec::parse(&text, Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("c.toml:3: tip: "), "{e}");
        assert!(e.contains("give `robot` too"), "{e}");
        let text = format!("{NETFT}\n[lock]\nfinger = nan\n");
        let e = CellSpec::parse(&text, Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("c.toml:20: lock.finger: NaN is not a finite number"),
            "{e}"
        );
        let text = format!("{NETFT}\n[lock]\nfinger = \"open\"\n");
        let e = CellSpec::parse(&text, Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("c.toml:20:"), "{e}");
    }

    #[test]
    fn presets_exist_and_others_are_refused() {
        assert!(CellSpec::preset("sim").unwrap().is_simulated());
        assert!(CellSpec::preset("hil").unwrap().is_simulated());
        assert!(CellSpec::preset("lab").is_err());
    }
}

//! The per-sample force/torque processing of OSCAR's `RRATISensor` (thesis table 3-1 and
//! section 3.1.2): bias, tool gravity compensation, smoothing, the spatial transform of
//! eq. 3-7 / 4-1, dead band, and saturation against the rated capacity.

use fmc_math::nalgebra::{Rotation3, Vector3, Vector6};
use fmc_math::units::STANDARD_GRAVITY;
use fmc_math::{Pose, Wrench, wrench_sensor_to_base_aligned};
use fmc_signal::{DeadBand6, LowPass6, MovingAverage6, SignalError};
use thiserror::Error;

use crate::error::{Error, ErrorKind};
use crate::sample::{StatusFlags, WrenchFrame, WrenchSample};

/// The rated capacity of a transducer, per axis, SI (N on the force axes, N·m on the
/// torque axes). A reading whose magnitude reaches it on any axis is saturated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorCapacity {
    /// Limits on |Fx|, |Fy|, |Fz|, N.
    pub force: Vector3<f64>,
    /// Limits on |τx|, |τy|, |τz|, N·m.
    pub torque: Vector3<f64>,
}

impl SensorCapacity {
    /// A capacity from per-axis limits.
    ///
    /// # Errors
    /// [`ConfigError::Capacity`] if a limit is not finite and positive.
    pub fn new(force: Vector3<f64>, torque: Vector3<f64>) -> Result<Self, ConfigError> {
        let c = Self { force, torque };
        match c
            .as_vector()
            .iter()
            .position(|v| !(v.is_finite() && *v > 0.0))
        {
            Some(axis) => Err(ConfigError::Capacity { axis }),
            None => Ok(c),
        }
    }

    /// The thesis's ATI Gamma FT 30/100 (section 3.1.2): axial (Fz) 300 lbf, transverse
    /// (Fx, Fy) 150 lbf, torsion 600 lbf·in (taken for all three moments), in SI.
    pub fn thesis_gamma() -> Self {
        use fmc_math::units::{inlb_to_nm, lbf_to_n};
        let t = inlb_to_nm(600.0);
        Self {
            force: Vector3::new(lbf_to_n(150.0), lbf_to_n(150.0), lbf_to_n(300.0)),
            torque: Vector3::new(t, t, t),
        }
    }

    /// The limits as `[Fx Fy Fz τx τy τz]`.
    pub fn as_vector(&self) -> Vector6<f64> {
        Wrench::new(self.force, self.torque).to_vector()
    }

    /// The first axis (0..6) where `|w| >= limit`, with the value and the limit.
    pub fn exceeded_by(&self, w: &Wrench) -> Option<(usize, f64, f64)> {
        let v = w.to_vector();
        let l = self.as_vector();
        (0..6)
            .find(|&i| v[i].abs() >= l[i])
            .map(|i| (i, v[i], l[i]))
    }
}

/// The load a tool puts on the sensor under gravity: its mass and its centre of mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ToolLoad {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the sensor frame *S*, m.
    pub com: Vector3<f64>,
}

impl ToolLoad {
    /// A tool of `mass >= 0` kg with its centre of mass at `com` (sensor frame, m).
    ///
    /// # Errors
    /// [`ConfigError::ToolLoad`] for a negative or non-finite mass or a non-finite COM.
    pub fn new(mass: f64, com: Vector3<f64>) -> Result<Self, ConfigError> {
        if !(mass.is_finite() && mass >= 0.0 && com.iter().all(|x| x.is_finite())) {
            return Err(ConfigError::ToolLoad);
        }
        Ok(Self { mass, com })
    }

    /// The wrench the tool's weight puts on the sensor, in the sensor frame about its
    /// origin: `f = m R_Sᴮᵀ g`, `τ = c × f`, where `sensor_in_base` is `R_Sᴮ` and
    /// `gravity` the gravity vector in the base frame (m/s²).
    pub fn gravity_wrench(
        &self,
        sensor_in_base: &Rotation3<f64>,
        gravity: &Vector3<f64>,
    ) -> Wrench {
        let f = sensor_in_base.inverse_transform_vector(&(gravity * self.mass));
        Wrench::new(f, self.com.cross(&f))
    }
}

/// The smoothing filter of the pipeline (thesis section 3.1.2.2 uses a 16-point moving
/// average).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Smoothing {
    /// No smoothing.
    #[default]
    None,
    /// N-point moving average.
    MovingAverage {
        /// Points averaged (16 in the thesis).
        points: usize,
    },
    /// First-order low-pass.
    LowPass {
        /// Cut-off frequency, Hz.
        cutoff_hz: f64,
        /// The sensor's sample rate, Hz.
        sample_rate_hz: f64,
    },
}

#[derive(Debug, Clone)]
enum FilterState {
    None,
    MovingAverage(MovingAverage6),
    LowPass(LowPass6),
}

impl FilterState {
    fn new(s: Smoothing) -> Result<Self, SignalError> {
        Ok(match s {
            Smoothing::None => Self::None,
            Smoothing::MovingAverage { points } => {
                Self::MovingAverage(MovingAverage6::new(points)?)
            }
            Smoothing::LowPass {
                cutoff_hz,
                sample_rate_hz,
            } => Self::LowPass(LowPass6::new(cutoff_hz, sample_rate_hz)?),
        })
    }

    fn push(&mut self, x: Vector6<f64>) -> Result<Vector6<f64>, SignalError> {
        match self {
            Self::None => Ok(x),
            Self::MovingAverage(f) => f.push(x),
            Self::LowPass(f) => f.push(x),
        }
    }

    fn reset(&mut self) {
        match self {
            Self::None => {}
            Self::MovingAverage(f) => f.reset(),
            Self::LowPass(f) => f.reset(),
        }
    }
}

/// What the processor does with a saturated reading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SaturationPolicy {
    /// Refuse it with [`ProcessError::Saturated`] (the default: a saturated value is not a
    /// measurement, and a force controller must not act on it).
    #[default]
    Reject,
    /// Process it and set [`StatusFlags::SATURATED`] on the output.
    Flag,
}

/// A pipeline setting is invalid.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// A filter or dead-band parameter (from `fmc-signal`).
    #[error("filter parameter: {0}")]
    Signal(#[from] SignalError),
    /// A capacity limit is not finite and positive.
    #[error("rated capacity axis {} must be finite and > 0", wrench_axis(*.axis))]
    Capacity {
        /// Axis index 0..6 (`[Fx Fy Fz τx τy τz]`).
        axis: usize,
    },
    /// The tool mass is negative or not finite, or its centre of mass is not finite.
    #[error("tool load must have a finite mass >= 0 and a finite centre of mass")]
    ToolLoad,
    /// A pose, rotation, bias or gravity vector holds NaN or an infinity.
    #[error("{what} is not finite")]
    NotFinite {
        /// Which setting.
        what: &'static str,
    },
}

impl Error for ConfigError {
    fn kind(&self) -> ErrorKind {
        ErrorKind::Configuration
    }
}

/// The name of wrench axis `i` (`[Fx Fy Fz Tx Ty Tz]`) in error messages.
fn wrench_axis(i: usize) -> String {
    ["Fx", "Fy", "Fz", "Tx", "Ty", "Tz"]
        .get(i)
        .map_or_else(|| format!("{}", i + 1), |n| (*n).to_string())
}

/// A sample could not be processed.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[non_exhaustive]
pub enum ProcessError {
    /// The reading has a NaN or infinite component.
    #[error("reading axis {} is not finite ({value})", wrench_axis(*.axis))]
    NonFinite {
        /// Axis index 0..6.
        axis: usize,
        /// The value.
        value: f64,
    },
    /// The reading reaches the rated capacity on an axis, or the device flagged
    /// saturation (then `limit` is NaN when no capacity is configured).
    #[error(
        "saturated: axis {} reads {value}, rated capacity {limit}",
        wrench_axis(*.axis)
    )]
    Saturated {
        /// Axis index 0..6 (`[Fx Fy Fz τx τy τz]`), 0 when only the device flagged it.
        axis: usize,
        /// The raw reading on that axis (sensor frame, SI).
        value: f64,
        /// The rated capacity of that axis.
        limit: f64,
    },
}

impl Error for ProcessError {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::NonFinite { .. } => ErrorKind::Protocol,
            Self::Saturated { .. } => ErrorKind::Saturated,
        }
    }
}

/// The per-sample processing chain of the force/torque pipeline, without I/O; see
/// [`crate::FtPipeline`] for the version that wraps a sensor.
///
/// Order, for a raw sample `W_S` in the sensor frame *S*:
///
/// 1. refuse non-finite readings; check saturation of the raw reading (the transducer's
///    load, tool weight included) against the rated capacity and the device's flag;
/// 2. subtract the bias `b` (thesis section 3.1.2.2: the tare, or the sensor offset when a
///    tool load is compensated);
/// 3. subtract the tool's gravity wrench `[m R_Sᴮᵀ g; c × (m R_Sᴮᵀ g)]` at the current
///    orientation `R_Sᴮ = R_Tᴮ R_Sᵀ` ([`ToolLoad::gravity_wrench`]);
/// 4. smooth in *S* (moving average or low-pass, [`Smoothing`]);
/// 5. re-express in the output frame: *S*, the tool frame *T* (`X_Sᵀ`, eq. 3-7) or the
///    base-aligned frame *B* (`X_Tᴮ X_Sᵀ`, eq. 4-1) — `X_Sᵀ` is the static mount (appendix
///    E's rotation in the thesis), `R_Tᴮ` the current tool orientation from kinematics;
/// 6. dead band per axis in the output frame (section 4.2's 0.25 lbf).
///
/// Nothing here allocates after construction (filters are sized when set).
///
/// ```
/// use fmc_devices::{WrenchProcessor, WrenchSample, WrenchFrame, ToolLoad};
/// use fmc_math::{Pose, Wrench};
/// use fmc_math::nalgebra::Vector3;
///
/// let mut p = WrenchProcessor::new();
/// // A 1 kg tool, COM 0.1 m along the sensor's z axis, sensor z pointing down.
/// p.set_tool_load(Some(ToolLoad::new(1.0, Vector3::new(0.0, 0.0, 0.1))?));
/// p.set_tool_orientation(Pose::rot_x(std::f64::consts::PI).rotation)?;
/// // What such a sensor reads: the weight along +z of the sensor (gravity is −z in base).
/// let raw = WrenchSample::new(Wrench::new(Vector3::new(0.0, 0.0, 9.80665), Vector3::zeros()), 1);
/// let out = p.process(&raw)?;
/// assert!(out.wrench.to_vector().norm() < 1e-9);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct WrenchProcessor {
    bias: Wrench,
    tool_from_sensor: Pose,
    frame: WrenchFrame,
    tool_orientation: Rotation3<f64>,
    gravity: Vector3<f64>,
    tool_load: Option<ToolLoad>,
    smoothing: Smoothing,
    filter: FilterState,
    dead_band: Option<DeadBand6>,
    capacity: Option<SensorCapacity>,
    saturation: SaturationPolicy,
}

impl Default for WrenchProcessor {
    fn default() -> Self {
        Self::new()
    }
}

fn finite_pose(p: &Pose) -> bool {
    p.is_finite()
}

impl WrenchProcessor {
    /// The identity processor: zero bias, identity transform, sensor-frame output, no
    /// filter, no dead band, no capacity, gravity `(0, 0, −9.80665)` m/s² in the base.
    pub fn new() -> Self {
        Self {
            bias: Wrench::ZERO,
            tool_from_sensor: Pose::IDENTITY,
            frame: WrenchFrame::Sensor,
            tool_orientation: Rotation3::identity(),
            gravity: Vector3::new(0.0, 0.0, -STANDARD_GRAVITY),
            tool_load: None,
            smoothing: Smoothing::None,
            filter: FilterState::None,
            dead_band: None,
            capacity: None,
            saturation: SaturationPolicy::Reject,
        }
    }

    /// Sets the bias (sensor frame, SI), subtracted from every reading (table 3-1
    /// `SetBias`; zero by default). Resets the filter so no old offset lingers in it.
    ///
    /// # Errors
    /// [`ConfigError::NotFinite`].
    pub fn set_bias(&mut self, bias: Wrench) -> Result<(), ConfigError> {
        if !bias.is_finite() {
            return Err(ConfigError::NotFinite { what: "bias" });
        }
        self.bias = bias;
        self.filter.reset();
        Ok(())
    }

    /// The bias (table 3-1 `GetBias`).
    pub fn bias(&self) -> Wrench {
        self.bias
    }

    /// Sets the static pose of the sensor frame in the tool frame, `X_Sᵀ` of eq. 3-7
    /// (table 3-1 `SetSpatialXform`; identity by default). Appendix E's mount is
    /// `Pose::rot_z(-π/2) * Pose::rot_x(π)` (see `fmc_math`).
    ///
    /// # Errors
    /// [`ConfigError::NotFinite`].
    pub fn set_spatial_transform(&mut self, tool_from_sensor: Pose) -> Result<(), ConfigError> {
        if !finite_pose(&tool_from_sensor) {
            return Err(ConfigError::NotFinite {
                what: "spatial transform",
            });
        }
        self.tool_from_sensor = tool_from_sensor;
        Ok(())
    }

    /// The sensor's pose in the tool frame (table 3-1 `GetSpatialXform`).
    pub fn spatial_transform(&self) -> Pose {
        self.tool_from_sensor
    }

    /// Chooses the output frame (table 3-1 `ApplyTransform`: `Sensor` is "false", `Tool`
    /// "true"; `BaseAligned` adds eq. 4-1's rotation to the base directions).
    pub fn apply_transform(&mut self, frame: WrenchFrame) {
        self.frame = frame;
    }

    /// The output frame.
    pub fn output_frame(&self) -> WrenchFrame {
        self.frame
    }

    /// Sets the current orientation `R_Tᴮ` of the tool frame in the base (from forward
    /// kinematics, every cycle); used by the base-aligned output and by gravity
    /// compensation.
    ///
    /// # Errors
    /// [`ConfigError::NotFinite`].
    pub fn set_tool_orientation(
        &mut self,
        tool_in_base: Rotation3<f64>,
    ) -> Result<(), ConfigError> {
        if !tool_in_base.matrix().iter().all(|x| x.is_finite()) {
            return Err(ConfigError::NotFinite {
                what: "tool orientation",
            });
        }
        self.tool_orientation = tool_in_base;
        Ok(())
    }

    /// The current tool orientation `R_Tᴮ`.
    pub fn tool_orientation(&self) -> Rotation3<f64> {
        self.tool_orientation
    }

    /// The current orientation of the sensor in the base, `R_Sᴮ = R_Tᴮ R_Sᵀ`.
    pub fn sensor_orientation(&self) -> Rotation3<f64> {
        self.tool_orientation * self.tool_from_sensor.rotation
    }

    /// Sets the gravity vector in the base frame (m/s²; default `(0, 0, −9.80665)`).
    ///
    /// # Errors
    /// [`ConfigError::NotFinite`].
    pub fn set_gravity(&mut self, gravity: Vector3<f64>) -> Result<(), ConfigError> {
        if !gravity.iter().all(|x| x.is_finite()) {
            return Err(ConfigError::NotFinite { what: "gravity" });
        }
        self.gravity = gravity;
        Ok(())
    }

    /// The gravity vector in the base frame, m/s².
    pub fn gravity(&self) -> Vector3<f64> {
        self.gravity
    }

    /// Sets (or clears) the tool load whose weight is compensated. With a load set, the
    /// bias should be the sensor's offset alone ([`crate::ToolIdentification`] gives it,
    /// and [`crate::FtPipeline::auto_bias`] computes it so).
    pub fn set_tool_load(&mut self, load: Option<ToolLoad>) {
        self.tool_load = load;
        self.filter.reset();
    }

    /// The compensated tool load.
    pub fn tool_load(&self) -> Option<ToolLoad> {
        self.tool_load
    }

    /// The tool's gravity wrench on the sensor at the current orientation (zero without a
    /// tool load), sensor frame.
    pub fn tool_gravity_wrench(&self) -> Wrench {
        match &self.tool_load {
            Some(l) => l.gravity_wrench(&self.sensor_orientation(), &self.gravity),
            None => Wrench::ZERO,
        }
    }

    /// Sets the smoothing filter (allocates its buffer here, not per sample).
    ///
    /// # Errors
    /// [`ConfigError::Signal`] for an invalid length or frequency; the old filter stays.
    pub fn set_smoothing(&mut self, smoothing: Smoothing) -> Result<(), ConfigError> {
        self.filter = FilterState::new(smoothing)?;
        self.smoothing = smoothing;
        Ok(())
    }

    /// The smoothing filter.
    pub fn smoothing(&self) -> Smoothing {
        self.smoothing
    }

    /// Sets (or clears) the per-axis dead band, applied in the output frame.
    pub fn set_dead_band(&mut self, dead_band: Option<DeadBand6>) {
        self.dead_band = dead_band;
    }

    /// The dead band.
    pub fn dead_band(&self) -> Option<DeadBand6> {
        self.dead_band
    }

    /// Sets (or clears) the rated capacity checked on every raw reading.
    pub fn set_capacity(&mut self, capacity: Option<SensorCapacity>) {
        self.capacity = capacity;
    }

    /// The rated capacity.
    pub fn capacity(&self) -> Option<SensorCapacity> {
        self.capacity
    }

    /// Sets what happens to saturated readings.
    pub fn set_saturation_policy(&mut self, policy: SaturationPolicy) {
        self.saturation = policy;
    }

    /// Clears the filter's memory (after a bias change or a gap in the data).
    pub fn reset_filter(&mut self) {
        self.filter.reset();
    }

    /// Processes one raw sensor-frame sample (see the type's doc for the order). The output
    /// keeps the sample's sequence, timestamp and device status, and names its frame.
    ///
    /// # Errors
    /// [`ProcessError::NonFinite`]; [`ProcessError::Saturated`] under
    /// [`SaturationPolicy::Reject`]. The filter's state is then unchanged.
    pub fn process(&mut self, raw: &WrenchSample) -> Result<WrenchSample, ProcessError> {
        let v = raw.wrench.to_vector();
        if let Some(axis) = v.iter().position(|x| !x.is_finite()) {
            return Err(ProcessError::NonFinite {
                axis,
                value: v[axis],
            });
        }
        let mut status = raw.status;
        let exceeded = self.capacity.and_then(|c| c.exceeded_by(&raw.wrench));
        if exceeded.is_some() || status.contains(StatusFlags::SATURATED) {
            if self.saturation == SaturationPolicy::Reject {
                let (axis, value, limit) = exceeded.unwrap_or((0, v[0], f64::NAN));
                return Err(ProcessError::Saturated { axis, value, limit });
            }
            status.insert(StatusFlags::SATURATED);
        }
        let compensated = raw.wrench - self.bias - self.tool_gravity_wrench();
        let smoothed = match self.filter.push(compensated.to_vector()) {
            Ok(s) => Wrench::from_vector(&s),
            // Unreachable: the input was checked finite and the bias and load are finite.
            Err(_) => compensated,
        };
        let out = match self.frame {
            WrenchFrame::Sensor => smoothed,
            WrenchFrame::Tool => self.tool_from_sensor.transform_wrench(&smoothed),
            WrenchFrame::BaseAligned => wrench_sensor_to_base_aligned(
                &self.tool_orientation,
                &self.tool_from_sensor,
                &smoothed,
            ),
        };
        let out = match &self.dead_band {
            Some(d) => d
                .apply(out.to_vector())
                .map(|x| Wrench::from_vector(&x))
                .unwrap_or(out),
            None => out,
        };
        Ok(WrenchSample {
            wrench: out,
            frame: self.frame,
            status,
            ..*raw
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;
    use fmc_signal::DeadBandMode;

    fn sample(v: [f64; 6]) -> WrenchSample {
        WrenchSample::new(Wrench::from_vector(&Vector6::from(v)), 1)
    }

    #[test]
    fn bias_is_subtracted_and_resets_the_filter() {
        let mut p = WrenchProcessor::new();
        p.set_smoothing(Smoothing::MovingAverage { points: 4 })
            .unwrap();
        for _ in 0..4 {
            p.process(&sample([10.0, 0.0, 0.0, 0.0, 0.0, 0.0])).unwrap();
        }
        p.set_bias(Wrench::from_vector(&Vector6::new(
            10.0, 0.0, 0.0, 0.0, 0.0, 0.0,
        )))
        .unwrap();
        let out = p.process(&sample([10.0, 0.0, 0.0, 0.0, 0.0, 0.0])).unwrap();
        // Had the filter kept the unbiased history, the mean would be 7.5.
        assert_eq!(out.wrench.force.x, 0.0);
        assert!(
            p.set_bias(Wrench::from_vector(&Vector6::repeat(f64::NAN)))
                .is_err()
        );
    }

    #[test]
    fn saturation_is_rejected_or_flagged() {
        let mut p = WrenchProcessor::new();
        let cap = SensorCapacity::new(Vector3::repeat(100.0), Vector3::repeat(5.0)).unwrap();
        p.set_capacity(Some(cap));
        let e = p
            .process(&sample([0.0, 0.0, 0.0, 0.0, -5.0, 0.0]))
            .unwrap_err();
        assert_eq!(
            e,
            ProcessError::Saturated {
                axis: 4,
                value: -5.0,
                limit: 5.0
            }
        );
        assert_eq!(e.kind(), ErrorKind::Saturated);
        p.set_saturation_policy(SaturationPolicy::Flag);
        let out = p.process(&sample([0.0, 0.0, 0.0, 0.0, -5.0, 0.0])).unwrap();
        assert!(out.status.contains(StatusFlags::SATURATED));
        assert!(!out.is_healthy());
        assert!(
            p.process(&sample([0.0, 0.0, 0.0, 0.0, -4.9, 0.0]))
                .unwrap()
                .is_healthy()
        );
        assert!(SensorCapacity::new(Vector3::repeat(1.0), Vector3::new(1.0, 0.0, 1.0)).is_err());
    }

    #[test]
    fn device_saturation_flag_is_honoured_without_capacity() {
        let mut p = WrenchProcessor::new();
        let mut s = sample([1.0; 6]);
        s.status = StatusFlags::SATURATED;
        assert!(matches!(p.process(&s), Err(ProcessError::Saturated { .. })));
    }

    #[test]
    fn non_finite_is_refused_and_does_not_poison_the_filter() {
        let mut p = WrenchProcessor::new();
        p.set_smoothing(Smoothing::MovingAverage { points: 2 })
            .unwrap();
        p.process(&sample([1.0; 6])).unwrap();
        let e = p
            .process(&sample([1.0, f64::NAN, 1.0, 1.0, 1.0, 1.0]))
            .unwrap_err();
        assert!(matches!(e, ProcessError::NonFinite { axis: 1, .. }));
        let out = p.process(&sample([1.0; 6])).unwrap();
        assert_eq!(out.wrench.to_vector(), Vector6::repeat(1.0));
    }

    #[test]
    fn frames_follow_eq_3_7_and_4_1() {
        let mut p = WrenchProcessor::new();
        let mount = Pose::new(
            (Pose::rot_z(-PI / 2.0) * Pose::rot_x(PI)).rotation,
            Vector3::new(0.0, 0.0, 0.12),
        );
        p.set_spatial_transform(mount).unwrap();
        let tool = Pose::from_fixed_angles(0.0, 0.0, 0.0, 0.3, -0.2, 1.1).rotation;
        p.set_tool_orientation(tool).unwrap();
        let raw = sample([1.0, -2.0, 3.0, 0.1, 0.2, -0.3]);
        p.apply_transform(WrenchFrame::Tool);
        let t = p.process(&raw).unwrap();
        assert_eq!(t.frame, WrenchFrame::Tool);
        assert!(
            (t.wrench.to_vector() - mount.transform_wrench(&raw.wrench).to_vector()).norm() < 1e-12
        );
        p.apply_transform(WrenchFrame::BaseAligned);
        let b = p.process(&raw).unwrap();
        let expected = fmc_math::force_transform(&Pose::from_rotation(tool))
            * fmc_math::force_transform(&mount)
            * raw.wrench.to_vector();
        assert!((b.wrench.to_vector() - expected).norm() < 1e-12);
    }

    #[test]
    fn dead_band_acts_in_the_output_frame() {
        let mut p = WrenchProcessor::new();
        p.set_spatial_transform(Pose::rot_z(PI / 2.0)).unwrap();
        p.apply_transform(WrenchFrame::Tool);
        p.set_dead_band(Some(
            DeadBand6::wrench(1.0, 0.1, DeadBandMode::PassThrough).unwrap(),
        ));
        // 0.5 N along sensor x is 0.5 N along tool y: inside the band.
        let out = p.process(&sample([0.5, 3.0, 0.0, 0.0, 0.0, 0.05])).unwrap();
        let v = out.wrench.to_vector();
        assert!((v[0] + 3.0).abs() < 1e-12, "{v}");
        assert_eq!(v[1], 0.0);
        assert_eq!(v[5], 0.0);
    }

    #[test]
    fn thesis_gamma_capacity_in_si() {
        let c = SensorCapacity::thesis_gamma();
        assert!((c.force.z - 1334.466).abs() < 1e-2);
        assert!((c.torque.x - 67.791).abs() < 1e-2);
    }
}

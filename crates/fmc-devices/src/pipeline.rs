//! The force/torque sensor pipeline over any [`ForceTorqueSensor`]: OSCAR's `RRATISensor`
//! (thesis table 3-1) plus auto-bias, staleness detection and tool observation.

use std::time::Duration;

use fmc_math::Wrench;
use fmc_signal::{BiasEstimate6, BiasEstimator6, BiasProgress, SignalError};
use thiserror::Error;

use crate::error::{Error, ErrorKind, ErrorType};
use crate::processor::{ProcessError, WrenchProcessor};
use crate::sample::WrenchSample;
use crate::time::{AnyClock, Clock, Timestamp};
use crate::tool_id::ToolObservation;
use crate::traits::ForceTorqueSensor;

/// A pipeline read failed.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum PipelineError<E: Error + 'static> {
    /// The sensor failed; its own error.
    #[error("sensor: {0}")]
    Sensor(#[source] E),
    /// No new sample for longer than the staleness deadline.
    #[error("stale: no new sample for {age:?} (deadline {deadline:?})")]
    Stale {
        /// Time since the last new sample (or since the pipeline was built).
        age: Duration,
        /// The deadline.
        deadline: Duration,
    },
    /// The sample could not be processed (non-finite, saturated).
    #[error(transparent)]
    Process(#[from] ProcessError),
    /// A bias or observation over fewer than 2 samples was asked for.
    #[error("averaging: {0}")]
    Averaging(#[source] SignalError),
}

impl<E: Error + 'static> Error for PipelineError<E> {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Sensor(e) => e.kind(),
            Self::Stale { .. } => ErrorKind::Stale,
            Self::Process(e) => e.kind(),
            Self::Averaging(_) => ErrorKind::Configuration,
        }
    }
}

/// The force/torque pipeline: a [`ForceTorqueSensor`] whose samples go through a
/// [`WrenchProcessor`] (bias, tool gravity compensation, smoothing, the spatial transform
/// of eq. 3-7 / 4-1, dead band, saturation), with staleness detection on top. It is itself
/// a [`ForceTorqueSensor`], so control code takes either a raw driver or a pipeline.
///
/// * **Table 3-1**: `SetBias`/`GetBias`, `SetSpatialXform`/`GetSpatialXform` and
///   `ApplyTransform` are on [`FtPipeline::processor_mut`]; `Read` is
///   [`ForceTorqueSensor::read`]; `Initialize`/`Close` are the driver's constructor and
///   drop.
/// * **Auto-bias** ([`FtPipeline::auto_bias`]): the mean of N readings (the thesis uses
///   about 100) minus the tool's gravity wrench at the current orientation, so with a
///   tool load set the bias is the sensor offset alone.
/// * **Staleness** ([`FtPipeline::set_stale_after`]): a sample is *new* when its
///   sequence number is above the last one. When the sensor times out, or repeats an old
///   sample, and the last new sample is older than the deadline, `read` fails with
///   [`PipelineError::Stale`]. Set the driver's read timeout below the deadline so a stall
///   is reported within deadline + one driver timeout.
///
/// ```
/// use fmc_devices::{ErrorKind, ErrorType, ForceTorqueSensor, FtPipeline, WrenchSample, Smoothing};
/// use fmc_math::Wrench;
/// use fmc_math::nalgebra::Vector3;
///
/// /// A sensor that always reads a 2 N offset plus 5 N along x after the 100th sample.
/// struct Fake(u64);
/// impl ErrorType for Fake { type Error = ErrorKind; }
/// impl ForceTorqueSensor for Fake {
///     fn read(&mut self) -> Result<WrenchSample, ErrorKind> {
///         self.0 += 1;
///         let push = if self.0 > 100 { 5.0 } else { 0.0 };
///         Ok(WrenchSample::new(Wrench::new(Vector3::new(2.0 + push, 0.0, 0.0), Vector3::zeros()), self.0))
///     }
/// }
///
/// let mut ft = FtPipeline::new(Fake(0));
/// let estimate = ft.auto_bias(100)?;
/// assert_eq!(estimate.mean[0], 2.0);
/// ft.processor_mut().set_smoothing(Smoothing::MovingAverage { points: 16 })?;
/// let s = ft.read()?;
/// assert!((s.wrench.force.x - 5.0).abs() < 1e-12);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct FtPipeline<S> {
    sensor: S,
    processor: WrenchProcessor,
    clock: AnyClock,
    stale_after: Option<Duration>,
    last_sequence: Option<u64>,
    last_fresh: Timestamp,
    last_raw: Option<WrenchSample>,
    stats: PipelineStats,
}

/// Counters of a pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PipelineStats {
    /// Samples processed and returned.
    pub delivered: u64,
    /// Samples that repeated an old sequence number.
    pub repeated: u64,
    /// Reads that failed as stale.
    pub stale: u64,
    /// Readings refused as saturated.
    pub saturated: u64,
    /// Sensor errors passed on.
    pub sensor_errors: u64,
}

impl<S: ForceTorqueSensor> FtPipeline<S> {
    /// A pipeline with the identity [`WrenchProcessor`], no staleness deadline, on the
    /// wall clock.
    pub fn new(sensor: S) -> Self {
        Self::with_processor(sensor, WrenchProcessor::new())
    }

    /// A pipeline with a configured processor, on the wall clock.
    pub fn with_processor(sensor: S, processor: WrenchProcessor) -> Self {
        Self::with_clock(sensor, processor, AnyClock::wall())
    }

    /// A pipeline on `clock` (the cell's clock; give a simulated cell its
    /// [`crate::SimClock`] so that staleness is judged in simulated time).
    pub fn with_clock(sensor: S, processor: WrenchProcessor, clock: AnyClock) -> Self {
        let last_fresh = clock.now();
        Self {
            sensor,
            processor,
            clock,
            stale_after: None,
            last_sequence: None,
            last_fresh,
            last_raw: None,
            stats: PipelineStats::default(),
        }
    }

    /// The clock staleness is judged on.
    pub fn clock(&self) -> &AnyClock {
        &self.clock
    }

    /// Sets the rotation of the tool frame in the base frame, `R_T^B` of eq. 4-1 (the
    /// controller's forward kinematics, once per cycle), as
    /// [`WrenchProcessor::set_tool_orientation`].
    ///
    /// # Errors
    /// A non-finite rotation; the previous one is kept.
    pub fn set_tool_orientation(
        &mut self,
        rotation: fmc_math::nalgebra::Rotation3<f64>,
    ) -> Result<(), crate::ConfigError> {
        self.processor.set_tool_orientation(rotation)
    }

    /// The processing settings.
    pub fn processor(&self) -> &WrenchProcessor {
        &self.processor
    }

    /// The processing settings, mutable (bias, transform, filter, tool, orientation).
    pub fn processor_mut(&mut self) -> &mut WrenchProcessor {
        &mut self.processor
    }

    /// The wrapped sensor.
    pub fn sensor(&self) -> &S {
        &self.sensor
    }

    /// The wrapped sensor, mutable (driver-specific commands).
    pub fn sensor_mut(&mut self) -> &mut S {
        &mut self.sensor
    }

    /// Unwraps the sensor.
    pub fn into_inner(self) -> S {
        self.sensor
    }

    /// Sets (or clears) the staleness deadline. The age restarts now.
    pub fn set_stale_after(&mut self, deadline: Option<Duration>) {
        self.stale_after = deadline;
        self.last_fresh = self.clock.now();
    }

    /// Time since the last new sample (or since the deadline was set).
    pub fn age(&self) -> Duration {
        self.clock.now() - self.last_fresh
    }

    /// The counters.
    pub fn stats(&self) -> PipelineStats {
        self.stats
    }

    fn stale_check(&mut self) -> Option<PipelineError<S::Error>> {
        let deadline = self.stale_after?;
        let age = self.age();
        if age > deadline {
            self.stats.stale += 1;
            Some(PipelineError::Stale { age, deadline })
        } else {
            None
        }
    }

    /// The next raw (unprocessed, sensor-frame) sample, with staleness tracking.
    ///
    /// # Errors
    /// [`PipelineError::Sensor`], [`PipelineError::Stale`].
    pub fn read_raw(&mut self) -> Result<WrenchSample, PipelineError<S::Error>> {
        let r = self.sensor.read();
        self.track(r)
    }

    /// Staleness bookkeeping of one sensor result.
    fn track(
        &mut self,
        r: Result<WrenchSample, S::Error>,
    ) -> Result<WrenchSample, PipelineError<S::Error>> {
        match r {
            Ok(s) => {
                if self.is_fresh(&s) {
                    self.last_sequence = Some(s.sequence);
                    self.last_fresh = self.clock.now();
                    self.last_raw = Some(s);
                } else {
                    self.stats.repeated += 1;
                    if let Some(e) = self.stale_check() {
                        return Err(e);
                    }
                }
                Ok(s)
            }
            Err(e) => {
                if e.kind() == ErrorKind::Timeout
                    && let Some(stale) = self.stale_check()
                {
                    return Err(stale);
                }
                self.stats.sensor_errors += 1;
                Err(PipelineError::Sensor(e))
            }
        }
    }

    fn is_fresh(&self, s: &WrenchSample) -> bool {
        self.last_sequence.is_none_or(|last| s.sequence > last)
    }

    /// Processes one raw sample, counting it.
    fn process_counted(
        &mut self,
        raw: &WrenchSample,
    ) -> Result<WrenchSample, PipelineError<S::Error>> {
        match self.processor.process(raw) {
            Ok(s) => {
                self.stats.delivered += 1;
                Ok(s)
            }
            Err(e) => {
                if matches!(e, ProcessError::Saturated { .. }) {
                    self.stats.saturated += 1;
                }
                Err(e.into())
            }
        }
    }

    /// The newest fresh sample as the sensor sent it (sensor frame, before bias, filters
    /// and transform), for recordings; `None` before the first.
    pub fn last_raw(&self) -> Option<&WrenchSample> {
        self.last_raw.as_ref()
    }

    /// The newest processed sample, with every sample queued since the last call passed
    /// through the processor first (so a moving average runs over the sensor's stream,
    /// not over control cycles): the control loop's read.
    ///
    /// Drains [`ForceTorqueSensor::try_read`]; when nothing was queued, waits for the
    /// next sample with [`ForceTorqueSensor::read`]. A repeated (old) sample is returned
    /// as it is read, so the caller can tell by its sequence number that nothing new came.
    ///
    /// # Errors
    /// As [`ForceTorqueSensor::read`] on the pipeline; a failure of any queued sample
    /// ends the drain with that error (the samples before it have updated the filters).
    pub fn read_latest(&mut self) -> Result<WrenchSample, PipelineError<S::Error>> {
        let mut latest = None;
        loop {
            match self.sensor.try_read() {
                Ok(Some(s)) => {
                    let fresh = self.is_fresh(&s);
                    let raw = self.track(Ok(s))?;
                    if fresh {
                        latest = Some(self.process_counted(&raw)?);
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    self.track(Err(e))?;
                }
            }
        }
        match latest {
            Some(s) => Ok(s),
            None => self.read(),
        }
    }

    fn mean_raw(&mut self, samples: usize) -> Result<BiasEstimate6, PipelineError<S::Error>> {
        let mut est = BiasEstimator6::new(samples).map_err(PipelineError::Averaging)?;
        loop {
            let s = self.read_raw()?;
            if let Some(axis) = s.wrench.to_vector().iter().position(|x| !x.is_finite()) {
                let value = s.wrench.to_vector()[axis];
                return Err(ProcessError::NonFinite { axis, value }.into());
            }
            if let Some((axis, value, limit)) = self
                .processor
                .capacity()
                .and_then(|c| c.exceeded_by(&s.wrench))
            {
                return Err(ProcessError::Saturated { axis, value, limit }.into());
            }
            if let BiasProgress::Complete(e) = est
                .push(s.wrench.to_vector())
                .map_err(PipelineError::Averaging)?
            {
                return Ok(e);
            }
        }
    }

    /// Measures and sets the bias from `samples` readings (>= 2; the thesis uses about
    /// 100): bias = mean − tool gravity wrench at the current orientation. Returns the
    /// raw estimate (mean and spread per axis), so the caller can reject a bias taken
    /// while the sensor moved ([`fmc_signal::BiasEstimate::is_steady`]).
    ///
    /// # Errors
    /// A sensor, staleness or saturation error (the bias is then unchanged);
    /// [`PipelineError::Averaging`] for `samples < 2`.
    pub fn auto_bias(&mut self, samples: usize) -> Result<BiasEstimate6, PipelineError<S::Error>> {
        let est = self.mean_raw(samples)?;
        // The mean of finite readings minus a finite wrench is finite.
        let bias = self
            .set_bias_from_mean(Wrench::from_vector(&est.mean))
            .map_err(|_| ProcessError::NonFinite {
                axis: 0,
                value: f64::NAN,
            })?;
        tracing::debug!(samples, ?bias, "auto-bias set");
        Ok(est)
    }

    /// Sets the bias from the mean of raw readings taken at rest, as
    /// [`FtPipeline::auto_bias`] does: bias = mean − the tool's gravity wrench at the
    /// current orientation (for callers that collect the readings themselves, e.g. while
    /// pacing a simulated cell). Returns the bias set.
    ///
    /// # Errors
    /// A non-finite mean; the bias is then unchanged.
    pub fn set_bias_from_mean(&mut self, mean: Wrench) -> Result<Wrench, crate::ConfigError> {
        let bias = mean - self.processor.tool_gravity_wrench();
        self.processor.set_bias(bias)?;
        Ok(bias)
    }

    /// Averages `samples` raw readings at the current sensor orientation into an
    /// observation for tool identification ([`crate::identify_tool`]). Hold the robot
    /// still and set the orientation first ([`WrenchProcessor::set_tool_orientation`]).
    ///
    /// # Errors
    /// As [`FtPipeline::auto_bias`].
    pub fn observe_tool(
        &mut self,
        samples: usize,
    ) -> Result<ToolObservation, PipelineError<S::Error>> {
        let est = self.mean_raw(samples)?;
        Ok(ToolObservation {
            sensor_orientation: self.processor.sensor_orientation(),
            wrench: Wrench::from_vector(&est.mean),
        })
    }
}

impl<S: ForceTorqueSensor> ErrorType for FtPipeline<S>
where
    S::Error: 'static,
{
    type Error = PipelineError<S::Error>;
}

impl<S: ForceTorqueSensor> ForceTorqueSensor for FtPipeline<S>
where
    S::Error: 'static,
{
    /// The next processed sample (in the processor's output frame).
    fn read(&mut self) -> Result<WrenchSample, Self::Error> {
        let raw = self.read_raw()?;
        self.process_counted(&raw)
    }
}

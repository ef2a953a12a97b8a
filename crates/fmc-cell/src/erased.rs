//! Devices whose driver type is chosen at run time (a cell file says which): the
//! [`DeviceError`] every erased device reports, and [`Erased`], the adapter that puts any
//! sensor, arm or pacer behind it.

use fmc_devices::{
    Arm, Clock, Error, ErrorKind, ErrorType, ForceTorqueSensor, JointCommands, JointStates, Pacer,
    Timestamp, WrenchSample,
};

/// A device error whose driver type was erased: its [`ErrorKind`] and the driver's own
/// error as the source (so the message names the module, the port, the packet).
#[derive(Debug, thiserror::Error)]
#[error("{source}")]
pub struct DeviceError {
    kind: ErrorKind,
    #[source]
    source: Box<dyn std::error::Error + Send + Sync>,
}

impl DeviceError {
    /// Wraps a driver's error (allocates: error path only).
    pub fn new<E: Error + Send + Sync + 'static>(e: E) -> DeviceError {
        DeviceError {
            kind: e.kind(),
            source: Box::new(e),
        }
    }

    /// The driver's error.
    pub fn source_error(&self) -> &(dyn std::error::Error + Send + Sync + 'static) {
        self.source.as_ref()
    }
}

impl Error for DeviceError {
    fn kind(&self) -> ErrorKind {
        self.kind
    }
}

/// A force/torque sensor of any driver.
pub type DynSensor = Box<dyn ForceTorqueSensor<Error = DeviceError>>;
/// An arm of any driver.
pub type DynArm = Box<dyn Arm<Error = DeviceError>>;
/// The pacer of any cell (wall clock, a simulated plant, a simulated bus).
pub type DynPacer = Box<dyn Pacer<Error = DeviceError>>;

/// Puts a device behind [`DeviceError`]: `Box::new(Erased(driver))` is a [`DynSensor`],
/// [`DynArm`] or [`DynPacer`]. Values pass through untouched; only errors are boxed.
#[derive(Debug)]
pub struct Erased<T>(pub T);

impl<T> ErrorType for Erased<T> {
    type Error = DeviceError;
}

impl<S> ForceTorqueSensor for Erased<S>
where
    S: ForceTorqueSensor,
    S::Error: Send + Sync + 'static,
{
    fn read(&mut self) -> Result<WrenchSample, DeviceError> {
        self.0.read().map_err(DeviceError::new)
    }

    fn try_read(&mut self) -> Result<Option<WrenchSample>, DeviceError> {
        self.0.try_read().map_err(DeviceError::new)
    }
}

impl<A> Arm for Erased<A>
where
    A: Arm,
    A::Error: Send + Sync + 'static,
{
    fn dof(&self) -> usize {
        self.0.dof()
    }

    fn read(&mut self, states: &mut JointStates) -> Result<(), DeviceError> {
        self.0.read(states).map_err(DeviceError::new)
    }

    fn write(&mut self, commands: &JointCommands) -> Result<(), DeviceError> {
        self.0.write(commands).map_err(DeviceError::new)
    }

    fn exchange(
        &mut self,
        commands: &JointCommands,
        states: &mut JointStates,
    ) -> Result<(), DeviceError> {
        self.0.exchange(commands, states).map_err(DeviceError::new)
    }
}

impl<P: Clock> Clock for Erased<P> {
    fn now(&self) -> Timestamp {
        self.0.now()
    }
}

impl<P> Pacer for Erased<P>
where
    P: Pacer,
    P::Error: Send + Sync + 'static,
{
    fn wait_until(&mut self, deadline: Timestamp) -> Result<(), DeviceError> {
        self.0.wait_until(deadline).map_err(DeviceError::new)
    }
}

//! How RDT datagrams reach the [`super::NetFt`] driver: the [`RdtTransport`] trait, UDP
//! ([`UdpTransport`], the hardware path) and, with the `sim` feature, the in-process link
//! to a simulated-time box (`InProcessLink`).
//!
//! A transport moves whole datagrams, never allocates per datagram, and waits on a time
//! base of its own ([`RdtTransport::now`]): the host's monotonic clock for UDP (OS
//! timeouts), simulated time for the in-process link. The driver's deadlines are taken on
//! that time base; the timestamps it puts on samples come from its configured clock
//! ([`super::NetFtConfig::clock`]).

use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::time::Duration;

use fmc_devices::{Clock, Timestamp, WallClock};

/// A datagram channel to one Net F/T box.
///
/// Errors are `std::io` errors; a wait that ends without a datagram is an error of kind
/// [`io::ErrorKind::TimedOut`] or [`io::ErrorKind::WouldBlock`].
pub trait RdtTransport {
    /// Sends one datagram (an 8-byte RDT request) to the box.
    ///
    /// # Errors
    /// The OS error (UDP), or a failed simulator (in process).
    fn send(&mut self, datagram: &[u8]) -> io::Result<()>;

    /// Receives one datagram into `buf`, waiting up to `timeout` on [`RdtTransport::now`]'s
    /// time base; returns its length. A datagram longer than `buf` is truncated, as UDP
    /// truncates it.
    ///
    /// # Errors
    /// [`io::ErrorKind::TimedOut`] / [`io::ErrorKind::WouldBlock`] if none arrived in
    /// time; [`io::ErrorKind::Interrupted`] (retry); any other error is fatal.
    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize>;

    /// Receives one datagram into `buf` if one is already there, without waiting:
    /// `Ok(None)` if none is.
    ///
    /// # Errors
    /// As [`RdtTransport::recv`], without the timeout kinds.
    fn try_recv(&mut self, buf: &mut [u8]) -> io::Result<Option<usize>>;

    /// The time base of [`RdtTransport::recv`]'s timeout.
    fn now(&self) -> Timestamp;

    /// Lets datagrams already on their way arrive (after a stop command, before the queue
    /// is emptied): UDP waits 5 ms; the in-process link has nothing in flight.
    fn settle(&mut self);
}

impl<T: RdtTransport + ?Sized> RdtTransport for &mut T {
    fn send(&mut self, datagram: &[u8]) -> io::Result<()> {
        T::send(self, datagram)
    }
    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        T::recv(self, buf, timeout)
    }
    fn try_recv(&mut self, buf: &mut [u8]) -> io::Result<Option<usize>> {
        T::try_recv(self, buf)
    }
    fn now(&self) -> Timestamp {
        T::now(self)
    }
    fn settle(&mut self) {
        T::settle(self);
    }
}

/// RDT over a connected UDP socket (the hardware path).
///
/// The socket stays in whichever mode the last call needed (blocking with a read timeout
/// for [`RdtTransport::recv`], non-blocking for [`RdtTransport::try_recv`]) and changes
/// mode or timeout only when a call needs a different one, so a loop that keeps calling
/// the same kind of receive makes one system call per datagram.
#[derive(Debug)]
pub struct UdpTransport {
    socket: UdpSocket,
    wall: WallClock,
    nonblocking: bool,
    timeout: Option<Duration>,
}

impl UdpTransport {
    /// Wraps a socket that is already connected to the box (blocking, no read timeout).
    pub fn new(socket: UdpSocket) -> Self {
        Self {
            socket,
            wall: WallClock::new(),
            nonblocking: false,
            timeout: None,
        }
    }

    /// The socket (for diagnostics and socket options; leave its blocking mode and read
    /// timeout to the transport).
    pub fn socket(&self) -> &UdpSocket {
        &self.socket
    }

    /// The local address.
    ///
    /// # Errors
    /// The OS error.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Waits up to `timeout` (wall clock) until a datagram is queued, without taking it:
    /// `true` if one is. A test's proof that a datagram is in the socket before the
    /// driver reads it.
    ///
    /// # Errors
    /// The OS error.
    pub fn wait_readable(&mut self, timeout: Duration) -> io::Result<bool> {
        self.blocking(timeout)?;
        let mut b = [0u8; 1];
        match self.socket.peek(&mut b) {
            Ok(_) => Ok(true),
            Err(e) if is_timeout(&e) => Ok(false),
            Err(e) => Err(e),
        }
    }

    fn blocking(&mut self, timeout: Duration) -> io::Result<()> {
        if self.nonblocking {
            self.socket.set_nonblocking(false)?;
            self.nonblocking = false;
        }
        // A zero read timeout means "block forever" to the OS: wait at least 1 ms.
        let t = timeout.max(Duration::from_millis(1));
        if self.timeout != Some(t) {
            self.socket.set_read_timeout(Some(t))?;
            self.timeout = Some(t);
        }
        Ok(())
    }
}

pub(crate) fn is_timeout(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
    )
}

impl RdtTransport for UdpTransport {
    fn send(&mut self, datagram: &[u8]) -> io::Result<()> {
        self.socket.send(datagram).map(|_| ())
    }

    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        self.blocking(timeout)?;
        self.socket.recv(buf)
    }

    fn try_recv(&mut self, buf: &mut [u8]) -> io::Result<Option<usize>> {
        if !self.nonblocking {
            self.socket.set_nonblocking(true)?;
            self.nonblocking = true;
        }
        match self.socket.recv(buf) {
            Ok(n) => Ok(Some(n)),
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => Ok(None),
            Err(e) => Err(e),
        }
    }

    fn now(&self) -> Timestamp {
        self.wall.now()
    }

    fn settle(&mut self) {
        std::thread::sleep(Duration::from_millis(5));
    }
}

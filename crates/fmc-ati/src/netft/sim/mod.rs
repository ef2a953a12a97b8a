//! Simulated Net F/T boxes (feature `sim`), fed by any [`WrenchSource`], in two modes that
//! make the same RDT bytes:
//!
//! * [`NetFtSimulator`] — **wall clock**: a box on real UDP (RDT), HTTP (`netftapi2.xml`,
//!   `comm.cgi`) and TCP (READCALINFO) sockets, served by its own threads and paced with
//!   the host's clock. For hardware-like use: a client in another thread or process, the
//!   CLI's `fmc sim netft`.
//! * [`SimTimeNetFtSimulator`] — **simulated time**: a box on a [`fmc_devices::SimClock`],
//!   reached through an in-process datagram link ([`InProcessLink`], an
//!   [`super::RdtTransport`]) by the same [`super::NetFt`] driver. Record k of a stream
//!   (k = 1, 2, …) is due at stream start + k / rate on that clock and carries the source
//!   evaluated at that time; the box makes the records due up to the clock's time when
//!   the driver reads (no thread, no pump), so a whole run is deterministic and as fast
//!   as the CPU allows.
//!
//! Why an in-process link rather than UDP on loopback for simulated time: a datagram
//! handed to the kernel with `sendto` is not necessarily in the receiver's socket when
//! `sendto` returns (Linux may defer loopback delivery to `ksoftirqd` under load), so a
//! reader at simulated time t could miss a record due at t on a loaded machine. The link
//! has no such gap: a record due by t is in the driver's queue before the driver's read at
//! t returns, whatever the load.

mod sim_time;
mod wall;

pub use sim_time::{InProcessLink, SimTimeNetFtSimulator, SimTimeStats};
pub use wall::NetFtSimulator;

use std::net::{Ipv4Addr, SocketAddr};

use fmc_devices::SensorCapacity;
use fmc_math::Wrench;
use fmc_math::nalgebra::Vector6;

use super::codec::{RdtRecord, StatusLayout};
use crate::calibration::Calibration;
use crate::error::AtiError;
use crate::sim::{NoiseModel, WireFaults, WrenchSource};

/// Settings of the simulated box (both modes; the socket addresses are used by
/// [`NetFtSimulator`] only).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NetFtSimConfig {
    /// UDP address for RDT (the device uses port 49152; tests use port 0).
    pub bind: SocketAddr,
    /// TCP address for HTTP (`None`: no HTTP server).
    pub http_bind: Option<SocketAddr>,
    /// TCP address for READCALINFO (`None`: none).
    pub calinfo_bind: Option<SocketAddr>,
    /// The RDT output rate, Hz (`comrdtrate`, 1..=7000 on a Net F/T).
    pub rate_hz: u32,
    /// Records per datagram in buffered mode (1..=250).
    pub buffer_records: u32,
    /// Counts per unit (default 1e6 per N and N·m).
    pub calibration: Calibration,
    /// Rated capacity (SI): beyond it the axis is clamped and the saturation status set.
    pub capacity: SensorCapacity,
    /// Signal-to-noise ratio (thesis: 75).
    pub snr: f64,
    /// Noise seed.
    pub seed: u64,
    /// Status-bit table.
    pub layout: StatusLayout,
}

impl NetFtSimConfig {
    /// On `bind` (no side channels), 7000 Hz, 40 records per buffered datagram, the
    /// default calibration, the thesis's capacity and SNR.
    pub fn new(bind: SocketAddr) -> Self {
        Self {
            bind,
            http_bind: None,
            calinfo_bind: None,
            rate_hz: 7000,
            buffer_records: 40,
            calibration: Calibration::netft_default(),
            capacity: SensorCapacity::thesis_gamma(),
            snr: NoiseModel::THESIS_SNR,
            seed: 1,
            layout: StatusLayout::NetFt,
        }
    }

    /// Checks the rate, the buffer size and the signal-to-noise ratio.
    fn validate(&self) -> Result<(), AtiError> {
        if !(1..=7000).contains(&self.rate_hz) || !(1..=250).contains(&self.buffer_records) {
            return Err(AtiError::Config(
                "simulator rate must be 1..=7000 Hz and buffer 1..=250 records".into(),
            ));
        }
        NoiseModel::check_snr(self.snr)?;
        self.calibration.validate()
    }
}

impl Default for NetFtSimConfig {
    /// [`NetFtSimConfig::new`] on the device's port, 0.0.0.0:49152.
    fn default() -> Self {
        Self::new((Ipv4Addr::UNSPECIFIED, 49152).into())
    }
}

/// What the box measures: the source, noise, saturation against the rated capacity, the
/// box's own bias (0x0042), the threshold-monitor latch, injected status words, and
/// `ft_sequence` (one per internal sample, never restarting). Shared by both modes.
struct RecordMaker {
    calibration: Calibration,
    capacity: Vector6<f64>,
    layout: StatusLayout,
    source: Box<dyn WrenchSource>,
    noise: NoiseModel,
    faults: WireFaults,
    ft_sequence: u32,
    latched: bool,
    bias: Option<Wrench>,
}

impl RecordMaker {
    fn new(config: &NetFtSimConfig, source: Box<dyn WrenchSource>, faults: WireFaults) -> Self {
        Self {
            calibration: config.calibration,
            capacity: config.capacity.as_vector(),
            layout: config.layout,
            source,
            noise: NoiseModel::from_snr(&config.capacity, config.snr, config.seed),
            faults,
            ft_sequence: 0,
            latched: false,
            bias: None,
        }
    }

    /// The record of the next internal sample, taken at `t_s` (seconds).
    fn record(&mut self, t_s: f64, rdt_sequence: u32) -> RdtRecord {
        self.ft_sequence = self.ft_sequence.wrapping_add(1);
        let truth = self.source.wrench(t_s);
        let mut v = self.noise.apply(&truth).to_vector();
        let tv = truth.to_vector();
        let cap = self.capacity;
        let mut status = 0u32;
        for i in 0..6 {
            if !tv[i].is_finite() || tv[i].abs() >= cap[i] {
                v[i] = cap[i].copysign(tv[i]);
                status = self.layout.saturation_word();
                self.latched = true;
            }
        }
        if let Some(b) = self.bias {
            v -= b.to_vector();
        }
        let counts = self.calibration.to_counts(&Wrench::from_vector(&v));
        let counts =
            counts.map(|c| c.round().clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32);
        if let Some(code) = self.faults.take_status() {
            status = code;
        }
        if self.latched && status == 0 {
            status = 0x8001_0000;
        }
        RdtRecord {
            rdt_sequence,
            ft_sequence: self.ft_sequence,
            status,
            counts,
        }
    }

    /// Software bias (0x0042): tares to the true load at `t_s`.
    fn bias_at(&mut self, t_s: f64) {
        self.bias = Some(self.source.wrench(t_s));
    }

    /// Latch reset (0x0041).
    fn reset_latch(&mut self) {
        self.latched = false;
    }

    /// Bytes to cut from a garbled datagram: 1..=35, so its length is no multiple of 36.
    fn garble_cut(&mut self) -> usize {
        1 + self.noise.rng().below(35) as usize
    }
}

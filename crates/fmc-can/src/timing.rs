//! CAN 2.0A bit timing: frame lengths with worst-case bit stuffing, bit rates, and the
//! bus-limited rate of a cycle of frames (a PowerCube chain's update, a CANopen SYNC
//! cycle).
//!
//! A standard data frame with `n` data bytes has `44 + 8n` bits from start-of-frame to
//! end-of-frame (SOF 1, identifier 11, RTR 1, IDE 1, r0 1, DLC 4, data 8n, CRC 15, CRC
//! delimiter 1, ACK 2, EOF 7), plus the 3-bit intermission before the next frame can
//! start. Bit stuffing applies to the `34 + 8n` bits from SOF to the end of the CRC; in
//! the worst case one stuff bit follows the first five equal bits and then every four
//! more, so at most `⌊(34 + 8n − 1) / 4⌋` stuff bits. Worst case on the bus:
//! `8n + 47 + ⌊(33 + 8n) / 4⌋` bits: 65 bits for 1 byte, 75 for 2, 115 for 6, 135 for 8.

use std::time::Duration;

use serde::{Deserialize, Serialize};

/// A CAN bit rate: the four rates every CAN device of the project supports (PowerCube
/// modules: `shared/protocols/powercube-can.md` §1 \[H\]; device crates map them to their
/// own rate codes). Serialised as `125k`, `250k`, `500k`, `1M`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum BitRate {
    /// 125 kbit/s.
    #[serde(rename = "125k")]
    K125,
    /// 250 kbit/s (LIBM5's default).
    #[serde(rename = "250k")]
    K250,
    /// 500 kbit/s.
    #[serde(rename = "500k")]
    K500,
    /// 1 Mbit/s.
    #[serde(rename = "1M")]
    M1,
}

impl BitRate {
    /// Every supported rate, slowest first.
    pub const ALL: [BitRate; 4] = [BitRate::K125, BitRate::K250, BitRate::K500, BitRate::M1];

    /// Bits per second.
    pub const fn bits_per_second(self) -> u32 {
        match self {
            BitRate::K125 => 125_000,
            BitRate::K250 => 250_000,
            BitRate::K500 => 500_000,
            BitRate::M1 => 1_000_000,
        }
    }

    /// Nanoseconds per bit.
    pub const fn bit_time_ns(self) -> u64 {
        1_000_000_000 / self.bits_per_second() as u64
    }

    /// Parses `125k`, `250k`, `500k`, `1M` (also `1000k`, plain bits per second).
    pub fn parse(s: &str) -> Option<BitRate> {
        let t = s.trim().to_ascii_lowercase();
        let bps: u32 = if let Some(k) = t.strip_suffix('k') {
            k.parse::<u32>().ok()?.checked_mul(1000)?
        } else if let Some(m) = t.strip_suffix('m') {
            m.parse::<u32>().ok()?.checked_mul(1_000_000)?
        } else {
            t.parse().ok()?
        };
        BitRate::ALL
            .into_iter()
            .find(|r| r.bits_per_second() == bps)
    }
}

impl core::fmt::Display for BitRate {
    /// `125k`, `250k`, `500k`, `1M` (what [`BitRate::parse`] and serde take).
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            BitRate::K125 => "125k",
            BitRate::K250 => "250k",
            BitRate::K500 => "500k",
            BitRate::M1 => "1M",
        })
    }
}

/// Worst-case bits a standard data frame with `data_len` bytes (0..=8) occupies on the
/// bus, including worst-case stuffing and the 3-bit intermission.
///
/// ```
/// use fmc_can::frame_bits;
/// assert_eq!(frame_bits(0), 55);
/// assert_eq!(frame_bits(8), 135);
/// ```
pub const fn frame_bits(data_len: usize) -> u32 {
    let n = if data_len > 8 { 8 } else { data_len } as u32;
    let stuffed_region = 34 + 8 * n;
    8 * n + 47 + (stuffed_region - 1) / 4
}

/// Bus time of one frame of `data_len` bytes at `rate` (worst case).
pub fn frame_time(data_len: usize, rate: BitRate) -> Duration {
    Duration::from_nanos(u64::from(frame_bits(data_len)) * rate.bit_time_ns())
}

/// The bus-limited rate, in cycles per second, of a cycle made of frames with the given
/// data lengths (worst-case stuffing, back-to-back frames).
///
/// ```
/// use fmc_can::{BitRate, timing::cycle_rate};
/// // Six modules, FVEL_EXT command (6 bytes) and extended ack (8 bytes) each:
/// // 6 × (115 + 135) = 1500 bits → 666.7 Hz at 1 Mbit/s.
/// let lens = [6, 8].repeat(6);
/// assert!((cycle_rate(&lens, BitRate::M1) - 666.666).abs() < 0.01);
/// ```
pub fn cycle_rate(data_lens: &[usize], rate: BitRate) -> f64 {
    let bits: u32 = data_lens.iter().map(|&n| frame_bits(n)).sum();
    if bits == 0 {
        return f64::INFINITY;
    }
    f64::from(rate.bits_per_second()) / f64::from(bits)
}

/// Bus time of a cycle made of frames with the given data lengths, back to back at
/// `rate` (worst-case stuffing): the shortest time the cycle can take on the bus.
///
/// ```
/// use std::time::Duration;
/// use fmc_can::{BitRate, timing::cycle_time};
/// assert_eq!(cycle_time(&[6, 8].repeat(6), BitRate::M1), Duration::from_micros(1500));
/// ```
pub fn cycle_time(data_lens: &[usize], rate: BitRate) -> Duration {
    let bits: u64 = data_lens.iter().map(|&n| u64::from(frame_bits(n))).sum();
    Duration::from_nanos(bits * rate.bit_time_ns())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_lengths_match_the_textbook_worst_case() {
        // 8n + 47 + floor((34 + 8n - 1) / 4), e.g. Tindell's 135 bits for 8 bytes.
        let expected = [55u32, 65, 75, 85, 95, 105, 115, 125, 135];
        for (n, e) in expected.iter().enumerate() {
            assert_eq!(frame_bits(n), *e, "{n} bytes");
        }
        assert_eq!(frame_bits(9), 135);
        assert_eq!(frame_time(8, BitRate::M1), Duration::from_micros(135));
        assert_eq!(frame_time(8, BitRate::K125), Duration::from_micros(1080));
    }

    #[test]
    fn rates_parse_and_map_to_codes() {
        assert_eq!(BitRate::parse("1M"), Some(BitRate::M1));
        assert_eq!(BitRate::parse("1000k"), Some(BitRate::M1));
        assert_eq!(BitRate::parse("250000"), Some(BitRate::K250));
        assert_eq!(BitRate::parse("300k"), None);
        assert_eq!(BitRate::parse("k"), None);
        assert_eq!(BitRate::parse(""), None);
        for r in BitRate::ALL {
            assert_eq!(BitRate::parse(&r.to_string()), Some(r));
        }
        assert_eq!(BitRate::M1.bit_time_ns(), 1000);
        assert_eq!(BitRate::K125.bit_time_ns(), 8000);
    }
}

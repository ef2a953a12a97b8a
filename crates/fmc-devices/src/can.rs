//! CAN 2.0A frames for [`crate::CanBus`]: an 11-bit identifier and up to 8 data bytes.

use thiserror::Error;

use crate::error::{Error, ErrorKind};

/// A frame could not be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[non_exhaustive]
pub enum CanFrameError {
    /// The identifier does not fit in 11 bits.
    #[error("CAN identifier 0x{0:x} does not fit in 11 bits (max 0x7ff)")]
    IdOutOfRange(u16),
    /// More than 8 data bytes.
    #[error("CAN frame with {0} data bytes (at most 8)")]
    TooLong(usize),
}

impl Error for CanFrameError {
    fn kind(&self) -> ErrorKind {
        ErrorKind::InvalidCommand
    }
}

/// A standard (11-bit) CAN identifier, checked at construction.
///
/// ```
/// use fmc_devices::CanId;
/// assert_eq!(CanId::new(0x7ff).unwrap().raw(), 0x7ff);
/// assert!(CanId::new(0x800).is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct CanId(u16);

impl CanId {
    /// The largest standard identifier.
    pub const MAX: u16 = 0x7ff;

    /// An identifier `<= 0x7ff`.
    ///
    /// # Errors
    /// [`CanFrameError::IdOutOfRange`] otherwise.
    pub const fn new(raw: u16) -> Result<Self, CanFrameError> {
        if raw <= Self::MAX {
            Ok(Self(raw))
        } else {
            Err(CanFrameError::IdOutOfRange(raw))
        }
    }

    /// The 11-bit value.
    pub const fn raw(self) -> u16 {
        self.0
    }
}

/// A CAN data frame: an 11-bit identifier and 0..=8 data bytes. `Copy`, no heap.
///
/// ```
/// use fmc_devices::{CanFrame, CanId};
/// let f = CanFrame::new(CanId::new(0x0e1)?, &[0x0a, 0x01])?;
/// assert_eq!(f.data(), &[0x0a, 0x01]);
/// assert!(CanFrame::new(CanId::new(1)?, &[0; 9]).is_err());
/// # Ok::<(), fmc_devices::CanFrameError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct CanFrame {
    id: CanId,
    len: u8,
    data: [u8; 8],
}

impl CanFrame {
    /// A data frame with `data` (at most 8 bytes).
    ///
    /// # Errors
    /// [`CanFrameError::TooLong`] for more than 8 bytes.
    pub fn new(id: CanId, data: &[u8]) -> Result<Self, CanFrameError> {
        if data.len() > 8 {
            return Err(CanFrameError::TooLong(data.len()));
        }
        let mut buf = [0u8; 8];
        buf[..data.len()].copy_from_slice(data);
        Ok(Self {
            id,
            // `data.len() <= 8` was checked above.
            len: data.len() as u8,
            data: buf,
        })
    }

    /// The identifier.
    pub fn id(&self) -> CanId {
        self.id
    }

    /// The data bytes (length = DLC).
    pub fn data(&self) -> &[u8] {
        &self.data[..usize::from(self.len)]
    }

    /// The data length code, 0..=8.
    pub fn dlc(&self) -> usize {
        usize::from(self.len)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_checked() {
        assert_eq!(CanId::new(0x800), Err(CanFrameError::IdOutOfRange(0x800)));
        let id = CanId::new(0x123).unwrap();
        let f = CanFrame::new(id, &[1, 2, 3, 4, 5, 6, 7, 8]).unwrap();
        assert_eq!(f.dlc(), 8);
        assert_eq!(f.id().raw(), 0x123);
        assert_eq!(CanFrame::new(id, &[]).unwrap().data(), &[] as &[u8]);
        let e = CanFrame::new(id, &[0; 9]).unwrap_err();
        assert_eq!(e.kind(), ErrorKind::InvalidCommand);
    }
}

//! A fixed-capacity ring buffer, allocated once.

use crate::{Sample, SignalError};

/// Fixed-capacity FIFO of the last `capacity` samples. The storage is allocated once, in
/// [`Ring::new`]; pushing never allocates.
#[derive(Debug, Clone)]
pub(crate) struct Ring<T> {
    buf: Box<[T]>,
    /// Index the next sample is written to.
    head: usize,
    /// Number of valid samples, `<= buf.len()`.
    len: usize,
}

impl<T: Sample> Ring<T> {
    /// A ring of `capacity >= 1` samples; `name` is the parameter reported on failure.
    pub(crate) fn new(
        name: &'static str,
        capacity: usize,
        min: usize,
    ) -> Result<Self, SignalError> {
        if capacity < min.max(1) {
            return Err(SignalError::LengthTooSmall {
                name,
                value: capacity,
                min: min.max(1),
            });
        }
        let mut v = Vec::new();
        v.try_reserve_exact(capacity)
            .map_err(|_| SignalError::LengthTooLarge {
                name,
                value: capacity,
            })?;
        v.resize(capacity, T::zero());
        Ok(Self {
            buf: v.into_boxed_slice(),
            head: 0,
            len: 0,
        })
    }

    #[inline]
    pub(crate) fn capacity(&self) -> usize {
        self.buf.len()
    }

    #[inline]
    pub(crate) fn len(&self) -> usize {
        self.len
    }

    #[inline]
    pub(crate) fn is_full(&self) -> bool {
        self.len == self.buf.len()
    }

    /// Appends `x`; returns the sample it evicted when the ring was full.
    #[inline]
    pub(crate) fn push(&mut self, x: T) -> Option<T> {
        let cap = self.buf.len();
        let evicted = if self.len == cap {
            Some(self.buf[self.head])
        } else {
            self.len += 1;
            None
        };
        self.buf[self.head] = x;
        self.head += 1;
        if self.head == cap {
            self.head = 0;
        }
        evicted
    }

    /// The valid samples, oldest first.
    #[inline]
    pub(crate) fn iter(&self) -> impl Iterator<Item = T> + '_ {
        let (a, b) = if self.is_full() {
            let (first, second) = self.buf.split_at(self.head);
            (second, first)
        } else {
            (&self.buf[..self.len], &self.buf[..0])
        };
        a.iter().chain(b.iter()).copied()
    }

    /// Forgets every sample (keeps the storage).
    pub(crate) fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifo_order_and_eviction() {
        let mut r = Ring::<f64>::new("window", 3, 1).unwrap();
        assert_eq!(r.capacity(), 3);
        assert_eq!(r.push(1.0), None);
        assert_eq!(r.push(2.0), None);
        assert_eq!(r.iter().collect::<Vec<_>>(), vec![1.0, 2.0]);
        assert_eq!(r.push(3.0), None);
        assert!(r.is_full());
        assert_eq!(r.push(4.0), Some(1.0));
        assert_eq!(r.push(5.0), Some(2.0));
        assert_eq!(r.iter().collect::<Vec<_>>(), vec![3.0, 4.0, 5.0]);
        r.clear();
        assert_eq!(r.len(), 0);
        assert_eq!(r.iter().count(), 0);
    }

    #[test]
    fn bad_capacity() {
        assert!(matches!(
            Ring::<f64>::new("window", 0, 1),
            Err(SignalError::LengthTooSmall {
                value: 0,
                min: 1,
                ..
            })
        ));
        assert!(matches!(
            Ring::<f64>::new("window", usize::MAX, 1),
            Err(SignalError::LengthTooLarge { .. })
        ));
    }
}

//! The [`Sample`] trait: what a filter needs from the values it filters.

use core::fmt::Debug;
use core::ops::{Add, Mul, Neg, Sub};

use nalgebra::SVector;

/// A value a filter can process: a scalar `f64` or a fixed-size vector of `f64`
/// (`nalgebra::SVector<f64, N>`; `Vector6<f64>` is the six-axis wrench `[f; τ]`, which the
/// `Wrench` type of `fmc-math` converts to and from).
///
/// The arithmetic is the vector-space one (add, subtract, scale by `f64`); the nonlinear
/// operations a dead band or a standard deviation needs are applied per component through
/// [`Sample::map`] and [`Sample::zip_map`]. Implementations must not allocate.
pub trait Sample:
    Copy
    + Debug
    + PartialEq
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<f64, Output = Self>
    + Neg<Output = Self>
    + 'static
{
    /// The additive identity (all components zero).
    fn zero() -> Self;

    /// A value with every component equal to `v`.
    fn splat(v: f64) -> Self;

    /// Applies `f` to every component.
    fn map(self, f: impl FnMut(f64) -> f64) -> Self;

    /// Applies `f` to matching components of `self` and `other`.
    fn zip_map(self, other: Self, f: impl FnMut(f64, f64) -> f64) -> Self;

    /// The components, axis 0 first.
    fn components(&self) -> impl Iterator<Item = f64>;

    /// The first component (index and value) satisfying `pred`, if any.
    fn find_component(&self, mut pred: impl FnMut(f64) -> bool) -> Option<(usize, f64)> {
        self.components().enumerate().find(|&(_, v)| pred(v))
    }

    /// Whether `pred` holds for every pair of matching components of `self` and `other`.
    fn all_with(&self, other: &Self, mut pred: impl FnMut(f64, f64) -> bool) -> bool {
        self.components()
            .zip(other.components())
            .all(|(a, b)| pred(a, b))
    }

    /// Whether every component is finite (neither NaN nor infinite).
    fn is_finite(&self) -> bool {
        self.find_component(|v| !v.is_finite()).is_none()
    }

    /// Per-component absolute value.
    fn abs(self) -> Self {
        self.map(f64::abs)
    }

    /// Per-component product (Hadamard product).
    fn component_mul(self, other: Self) -> Self {
        self.zip_map(other, |a, b| a * b)
    }

    /// Per-component clamp of `self` into `[-limit, limit]` (`limit` taken by absolute
    /// value). Never panics: a NaN limit leaves that component unchanged, a NaN component
    /// stays NaN.
    fn clamp_abs(self, limit: Self) -> Self {
        self.zip_map(limit, |v, l| {
            let l = l.abs();
            if v > l {
                l
            } else if v < -l {
                -l
            } else {
                v
            }
        })
    }
}

impl Sample for f64 {
    #[inline]
    fn zero() -> Self {
        0.0
    }
    #[inline]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline]
    fn map(self, mut f: impl FnMut(f64) -> f64) -> Self {
        f(self)
    }
    #[inline]
    fn zip_map(self, other: Self, mut f: impl FnMut(f64, f64) -> f64) -> Self {
        f(self, other)
    }
    #[inline]
    fn components(&self) -> impl Iterator<Item = f64> {
        core::iter::once(*self)
    }
}

impl<const N: usize> Sample for SVector<f64, N> {
    #[inline]
    fn zero() -> Self {
        Self::zeros()
    }
    #[inline]
    fn splat(v: f64) -> Self {
        Self::repeat(v)
    }
    #[inline]
    fn map(self, f: impl FnMut(f64) -> f64) -> Self {
        nalgebra::Matrix::map(&self, f)
    }
    #[inline]
    fn zip_map(self, other: Self, f: impl FnMut(f64, f64) -> f64) -> Self {
        nalgebra::Matrix::zip_map(&self, &other, f)
    }
    #[inline]
    fn components(&self) -> impl Iterator<Item = f64> {
        self.iter().copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Vector3, Vector6};

    #[test]
    fn scalar_ops() {
        assert_eq!(<f64 as Sample>::zero(), 0.0);
        assert_eq!(<f64 as Sample>::splat(2.5), 2.5);
        assert_eq!(Sample::abs(-3.0_f64), 3.0);
        assert_eq!(Sample::clamp_abs(5.0_f64, -2.0), 2.0);
        assert_eq!((-1.0_f64).component_mul(4.0), -4.0);
        assert_eq!(Sample::clamp_abs(5.0_f64, f64::NAN), 5.0);
        assert!(Sample::clamp_abs(f64::NAN, 1.0).is_nan());
        assert!(Sample::is_finite(&1.0_f64));
        assert_eq!(
            f64::NAN.find_component(|v| v.is_nan()).map(|(i, _)| i),
            Some(0)
        );
    }

    #[test]
    fn vector_ops() {
        let v = Vector3::new(1.0, -2.0, 3.0);
        assert_eq!(Sample::abs(v), Vector3::new(1.0, 2.0, 3.0));
        assert_eq!(
            v.clamp_abs(Vector3::repeat(1.5)),
            Vector3::new(1.0, -1.5, 1.5)
        );
        assert_eq!(
            v.component_mul(Vector3::new(2.0, 2.0, -1.0)),
            Vector3::new(2.0, -4.0, -3.0)
        );
        assert_eq!(<Vector6<f64> as Sample>::zero(), Vector6::zeros());
        let mut w = Vector6::<f64>::zeros();
        w[4] = f64::INFINITY;
        assert!(!Sample::is_finite(&w));
        assert_eq!(
            w.find_component(|x| !x.is_finite()),
            Some((4, f64::INFINITY))
        );
        assert!(v.all_with(&Vector3::repeat(3.0), |a, b| a <= b));
        assert!(!v.all_with(&Vector3::repeat(2.0), |a, b| a <= b));
    }
}

//! The floating-point types the pair physics of [`crate::gravity::kernel`] is written for.
//!
//! The kernel functions are generic over [`Real`] so that one formula serves both precisions:
//! `f64` everywhere a result is kept, and `f32` in the TreePM short-range lanes
//! (`gravity/tree/lanes.rs`), where eight single-precision entries fit one AVX2 instruction instead
//! of four. Constants enter through [`Real::c`], which the compiler folds, so the `f64` versions do
//! exactly the operations they did before the functions became generic.
//!
//! Written by hand rather than taken from `num-traits`: the kernels need a dozen operations and a
//! per-type table, and the trait keeps exactly those (and nothing that could hide a conversion).

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

/// A floating-point type the gravity kernels are evaluated in (`f32` or `f64`).
pub trait Real:
    Copy
    + Default
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + Send
    + Sync
    + 'static
{
    /// The constant `x` in this type (rounded to nearest).
    fn c(x: f64) -> Self;
    /// Square root (IEEE, correctly rounded).
    fn sqrt(self) -> Self;
    /// The larger of two values (the other one if either is NaN).
    fn max(self, o: Self) -> Self;
    /// `self` clamped to `lo..=hi` (NaN stays NaN).
    fn clamp(self, lo: Self, hi: Self) -> Self;
    /// Truncation towards zero to an index (saturating; NaN gives 0).
    fn to_index(self) -> usize;
    /// An index as this type.
    fn from_index(i: usize) -> Self;
    /// Widened (or kept) to `f64`.
    fn to_f64(self) -> f64;
}

macro_rules! real {
    ($t:ty) => {
        impl Real for $t {
            #[inline(always)]
            fn c(x: f64) -> Self {
                x as $t
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline(always)]
            fn max(self, o: Self) -> Self {
                <$t>::max(self, o)
            }
            #[inline(always)]
            fn clamp(self, lo: Self, hi: Self) -> Self {
                <$t>::clamp(self, lo, hi)
            }
            #[inline(always)]
            fn to_index(self) -> usize {
                self as usize
            }
            #[inline(always)]
            fn from_index(i: usize) -> Self {
                i as $t
            }
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self as f64
            }
        }
    };
}

real!(f32);
real!(f64);

#[cfg(test)]
mod tests {
    use super::*;

    /// The generic operations are the types' own (a constant rounds to nearest; indices truncate).
    #[test]
    fn operations_are_the_types_own() {
        assert_eq!(<f32 as Real>::c(0.1), 0.1f32);
        assert_eq!(<f64 as Real>::c(0.1), 0.1f64);
        assert_eq!(Real::sqrt(2.0f32), 2.0f32.sqrt());
        assert_eq!(Real::to_index(3.99f32), 3);
        assert_eq!(Real::to_index(f32::NAN), 0);
        assert_eq!(Real::clamp(7.0f64, 0.0, 6.0), 6.0);
        assert_eq!(<f32 as Real>::from_index(5), 5.0);
        assert_eq!(Real::to_f64(0.5f32), 0.5);
    }
}

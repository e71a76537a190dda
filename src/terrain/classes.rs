//! The grounds a monitor tells apart: a short user-set list of rolling-resistance ranges.
//!
//! ```text
//! class k:  low_k ≤ f < high_k         (k = 0 … len − 1, len ≤ MAX_CLASSES = 4)
//! rules:    low_k < high_k              (an empty range is refused, naming "class_k")
//!           high_k ≤ low_(k+1)          (sorted, no overlap; refused naming "class_(k+1)")
//!           the first low may be −∞, the last high +∞; NaN is refused
//! boundary between k and k+1:  b_k = (high_k + low_(k+1)) / 2
//! design shift across it:      Δ_k = max(low_(k+1) − high_k, min_shift)
//! ```
//!
//! A gap between two ranges (the paper's 0.06–0.12) is a band no verdict is taken in: the
//! detector's boundary sits in its middle and its design shift is the gap's width.

use crate::error::Error;
use crate::real::{Real, c};

/// The most classes a [`TerrainClasses`] holds.
pub const MAX_CLASSES: usize = 4;

const NAMES: [&str; MAX_CLASSES] = ["class_0", "class_1", "class_2", "class_3"];

/// One class: the rolling-resistance coefficients `low ≤ f < high` (dimensionless).
///
/// ```
/// use terrain_observer::terrain::ClassRange;
/// let firm = ClassRange { low: f64::NEG_INFINITY, high: 0.06 };
/// assert!(firm.contains(0.015) && !firm.contains(0.06));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ClassRange<T> {
    /// Lowest f of the class (−∞ allowed for the first class).
    pub low: T,
    /// f above which the class ends (+∞ allowed for the last class).
    pub high: T,
}

impl<T: Real> ClassRange<T> {
    /// Whether `low ≤ f < high`.
    pub fn contains(&self, f: T) -> bool {
        f >= self.low && f < self.high
    }
}

/// A validated list of up to [`MAX_CLASSES`] sorted, non-overlapping ranges of f (see the
/// [module docs](self)).
///
/// ```
/// use terrain_observer::Error;
/// use terrain_observer::terrain::{ClassRange, TerrainClasses};
/// let c = TerrainClasses::<f64>::with_medium();
/// assert_eq!(c.len(), 3);
/// assert_eq!(c.nearest(0.07), 1);
/// // overlapping ranges are refused, naming the second one
/// let r = [ClassRange { low: 0.0, high: 0.1 }, ClassRange { low: 0.05, high: 0.3 }];
/// assert!(matches!(TerrainClasses::new(&r), Err(Error::OutOfRange { name: "class_1", .. })));
/// # Ok::<(), Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TerrainClasses<T> {
    ranges: [ClassRange<T>; MAX_CLASSES],
    len: u8,
}

impl<T: Real> TerrainClasses<T> {
    /// Validates `ranges` (1 to [`MAX_CLASSES`], see the [module docs](self)).
    ///
    /// # Errors
    /// [`Error::OutOfRange`] naming `"classes"` for none or more than four;
    /// [`Error::NonFinite`] naming `"class_k"` for a NaN bound (or an infinite one other than
    /// the first low and the last high); [`Error::OutOfRange`] naming `"class_k"` for an
    /// empty range or one that overlaps or precedes the range before it.
    pub fn new(ranges: &[ClassRange<T>]) -> Result<Self, Error> {
        if ranges.is_empty() || ranges.len() > MAX_CLASSES {
            return Err(Error::OutOfRange {
                name: "classes",
                expected: "one to four ranges",
            });
        }
        let last = ranges.len() - 1;
        for (k, r) in ranges.iter().enumerate() {
            let name = NAMES[k];
            let low_ok = r.low.is_finite() || (k == 0 && r.low == -T::one() / T::zero());
            let high_ok = r.high.is_finite() || (k == last && r.high == T::one() / T::zero());
            if !(low_ok && high_ok) {
                return Err(Error::NonFinite { name });
            }
            if r.low >= r.high {
                return Err(Error::OutOfRange {
                    name,
                    expected: "a range with low < high",
                });
            }
            if k > 0 && ranges[k - 1].high > r.low {
                return Err(Error::OutOfRange {
                    name,
                    expected: "above the range before it, not overlapping it",
                });
            }
        }
        let mut out = [ClassRange {
            low: T::zero(),
            high: T::zero(),
        }; MAX_CLASSES];
        out[..ranges.len()].copy_from_slice(ranges);
        Ok(Self {
            ranges: out,
            len: ranges.len() as u8,
        })
    }

    /// The paper's two classes: firm below f = 0.06, loose from 0.12 (the band between is
    /// no class).
    ///
    /// ```
    /// use terrain_observer::terrain::TerrainClasses;
    /// let c = TerrainClasses::<f64>::paper();
    /// assert_eq!(c.boundary(0), 0.09);
    /// ```
    pub fn paper() -> Self {
        Self {
            ranges: [
                ClassRange {
                    low: -T::one() / T::zero(),
                    high: c(0.06),
                },
                ClassRange {
                    low: c(0.12),
                    high: T::one() / T::zero(),
                },
                ClassRange {
                    low: T::zero(),
                    high: T::zero(),
                },
                ClassRange {
                    low: T::zero(),
                    high: T::zero(),
                },
            ],
            len: 2,
        }
    }

    /// Three classes for a robot that meets grass or gravel too: firm below 0.04 (cement,
    /// asphalt, packed gravel), medium 0.04–0.125 (short grass, loose gravel), loose from
    /// 0.125 (sand).
    ///
    /// ```
    /// use terrain_observer::terrain::TerrainClasses;
    /// let c = TerrainClasses::<f64>::with_medium();
    /// assert_eq!(c.range(1).low, 0.04);
    /// assert_eq!(c.range(2).low, 0.125);
    /// ```
    pub fn with_medium() -> Self {
        let inf = T::one() / T::zero();
        let mut r = Self::paper();
        r.ranges[0] = ClassRange {
            low: -inf,
            high: c(0.04),
        };
        r.ranges[1] = ClassRange {
            low: c(0.04),
            high: c(0.125),
        };
        r.ranges[2] = ClassRange {
            low: c(0.125),
            high: inf,
        };
        r.len = 3;
        r
    }

    /// How many classes.
    #[allow(clippy::len_without_is_empty)] // never empty: `new` refuses none
    pub fn len(&self) -> usize {
        usize::from(self.len)
    }

    /// Class `k`'s range (`k` < [`len`](Self::len); the last class for a larger `k`).
    pub fn range(&self, k: usize) -> ClassRange<T> {
        self.ranges[k.min(self.len() - 1)]
    }

    /// The ranges in use.
    pub fn ranges(&self) -> &[ClassRange<T>] {
        &self.ranges[..self.len()]
    }

    /// The boundary b_k between class `k` and `k + 1`, the middle of any gap between them.
    pub fn boundary(&self, k: usize) -> T {
        let k = k.min(self.len().saturating_sub(2));
        (self.ranges[k].high + self.ranges[k + 1].low) * c(0.5)
    }

    /// The gap low_(k+1) − high_k between class `k` and `k + 1` (0 for adjacent ranges).
    pub fn gap(&self, k: usize) -> T {
        let k = k.min(self.len().saturating_sub(2));
        self.ranges[k + 1].low - self.ranges[k].high
    }

    /// The class whose range holds `f`, or in a gap or outside every range the nearest one
    /// (the boundaries decide).
    pub fn nearest(&self, f: T) -> usize {
        let n = self.len();
        let mut k = 0;
        while k + 1 < n && f >= self.boundary(k) {
            k += 1;
        }
        k
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(low: f64, high: f64) -> ClassRange<f64> {
        ClassRange { low, high }
    }

    #[test]
    fn empty_overlapping_and_too_many_ranges_are_refused_by_name() {
        assert!(matches!(
            TerrainClasses::<f64>::new(&[]),
            Err(Error::OutOfRange {
                name: "classes",
                ..
            })
        ));
        let five = [
            r(0.0, 0.1),
            r(0.1, 0.2),
            r(0.2, 0.3),
            r(0.3, 0.4),
            r(0.4, 0.5),
        ];
        assert!(matches!(
            TerrainClasses::new(&five),
            Err(Error::OutOfRange {
                name: "classes",
                ..
            })
        ));
        assert!(matches!(
            TerrainClasses::new(&[r(0.0, 0.1), r(0.2, 0.2)]),
            Err(Error::OutOfRange {
                name: "class_1",
                ..
            })
        ));
        assert!(matches!(
            TerrainClasses::new(&[r(0.0, 0.1), r(0.3, 0.4), r(0.35, 0.5)]),
            Err(Error::OutOfRange {
                name: "class_2",
                ..
            })
        ));
        assert_eq!(
            TerrainClasses::new(&[r(f64::NAN, 0.1)]),
            Err(Error::NonFinite { name: "class_0" })
        );
        assert_eq!(
            TerrainClasses::new(&[r(0.0, f64::INFINITY), r(1.0, 2.0)]),
            Err(Error::NonFinite { name: "class_0" })
        );
    }

    #[test]
    fn the_presets_pass_their_own_validation() {
        for c in [
            TerrainClasses::<f64>::paper(),
            TerrainClasses::with_medium(),
        ] {
            assert_eq!(TerrainClasses::new(c.ranges()), Ok(c));
        }
        let c32 = TerrainClasses::<f32>::with_medium();
        assert_eq!(TerrainClasses::new(c32.ranges()), Ok(c32));
    }

    #[test]
    fn the_nearest_class_is_decided_at_the_middle_of_a_gap() {
        let c = TerrainClasses::<f64>::paper();
        assert_eq!(c.nearest(-1.0), 0);
        assert_eq!(c.nearest(0.089), 0);
        assert_eq!(c.nearest(0.09), 1);
        assert_eq!(c.nearest(5.0), 1);
        assert!((c.gap(0) - 0.06).abs() < 1e-15);
        let one = TerrainClasses::new(&[r(0.0, 1.0)]).unwrap();
        assert_eq!(one.nearest(3.0), 0);
    }
}

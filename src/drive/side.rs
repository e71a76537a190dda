//! Which side the ground changed under, named by the wheels of a side that disagree (several
//! axles; beyond the paper).
//!
//! On a skid-steer robot the torque difference between the sides does not name the side that
//! meets sand: the scrub's yaw moment holds the robot, the firm side pushes and drags the sand
//! side, whose contacts then run at nearly the firm side's speed, at too little slip for the
//! sand to give back its resistance, and the sand side's reaction torque can fall below the
//! firm side's. A correction put on the side the difference names then confirms itself either
//! way (speeding up either side makes that side's wheels pull more), so the side the
//! difference points to while the excess first shows decides the outcome, and a heading loop
//! hunting against the scrub makes that a coin flip. What a turn does not change is the
//! agreement of one side's wheels among themselves: they share the side's rim speed and its
//! contact speed, so they slip alike, and a wheel that meets sand while its neighbour is still
//! on firm ground stands out from its side's mean whichever way the robot turns. Every side
//! layout starts that way (the front wheel enters first), and so does a patch under one wheel.
//!
//! ```text
//! standout:   d_ks = T̂_ks − T̄_s                          (wheel k of side s, over the side's mean)
//! offset:     o_ks[k+1] = o_ks[k] + α_o (d_ks − o_ks[k]),  α_o = Ts/(τ_o + Ts)
//!             (τ_o = offset_time; 2·filter_time while the baselines learn: the motors'
//!              differences, and how they change with the speed, are not ground)
//! deviation:  e_ks[k+1] = e_ks[k] + α_e (d_ks − o_ks[k] − e_ks[k]),  α_e = Ts/(τ_e + Ts)
//! unevenness: u_s = max_k |e_ks|
//! memory:     side s  if u_s > u_min and u_s > ρ·u_other;  otherwise unchanged (none at first)
//! both:       w = clamp(u_other/u_b − 1/2, 0, 1)   (other: the side the memory does not
//!             hold; u_b = both_threshold; 0 without a side held: w rises from 0 to 1 as
//!             u_other passes from u_b/2 to 3u_b/2)
//! ```
//!
//! The controller (several axles, robust mode) then applies the excess E of the sides' sum
//! whenever it is above the noise band b, on the side the memory holds (on the side the
//! filtered difference points to until a side has stood out), and nothing to the other side:
//! E = S, the sum's excess, where the other side is even (w = 0). Where the other side stands out
//! too (w > 0), the one-side comparison is in doubt: had only the held side met loose
//! ground, the other side's own residual r_o = (S − d_s)/2 (d_s: the filtered difference
//! taken toward the held side) would be near zero. Positive, that side carries loose ground
//! of its own, as where a band crosses the robot's path; negative, it is dragged by a
//! correction larger than the ground asks for. Either way the held side gets
//!
//! ```text
//! S − 2·w·|r_o|
//! ```
//!
//! (E; the held side gets E where E > b, else nothing), which is d_s, the sides compared as
//! on two wheels, where w = 1 and r_o ≥ 0, and continuous in every input while the held side
//! stays the same (a switch would flicker with the noise). Booked on one side,
//! both sides' excess would slow the other side until the held one drags it, and
//! the drag then keeps the torque difference, and the correction, standing.

use crate::error::{Error, finite, positive};
use crate::geometry::Side;
use crate::real::{Real, c, clamp, finite_fast};
use crate::step::TwoPhase;

/// Settings of the side memory (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SideParams<T> {
    /// The unevenness u_min a side must exceed to be named, N·m at the motor.
    ///
    /// A wheel that meets weak sand while its neighbour is still on firm ground stands out by
    /// less than the grounds' resistances differ (the firm wheel pushes it), while a side
    /// named late is the side the difference points to, which the correction then confirms
    /// either way: too high a u_min costs more than the standouts of start-up and cement it
    /// keeps out, which a later entry renames.
    pub threshold: T,
    /// The factor ρ ≥ 1 by which it must exceed the other side's.
    pub dominance: T,
    /// The deviations' low-pass time constant τ_e, s.
    pub filter_time: T,
    /// The offsets' time constant τ_o once the baselines have learned, s.
    pub offset_time: T,
    /// The unevenness u_b of the side the memory does not hold at which that side's weight
    /// w is ½, the middle of its ramp from u_b/2 (w = 0) to 3u_b/2 (w = 1), N·m at the motor
    /// (`None`: w = 0 always, which a parameters file without the field gives; see the
    /// [module docs](self)).
    pub both_threshold: Option<T>,
}

impl<T: Real> SideParams<T> {
    /// The values of [`DriveParams::side_default`](crate::DriveParams::side_default).
    pub(crate) fn defaults() -> Self {
        Self {
            threshold: c(1.6e-3),
            dominance: c(2.0),
            filter_time: c(0.1),
            offset_time: c(2.0),
            both_threshold: Some(c(0.8e-3)),
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::NonPositive`] naming `"threshold"`,
    /// `"both_threshold"`, `"filter_time"` or `"offset_time"`; [`Error::NonFinite`] or
    /// [`Error::OutOfRange`] naming
    /// `"dominance"` (below 1).
    ///
    /// ```
    /// use terrain_observer::{DriveParams, Error, SideParams};
    /// let p = SideParams { dominance: 0.5, ..DriveParams::<f64>::platform().side_default() };
    /// assert!(matches!(p.validate(), Err(Error::OutOfRange { name: "dominance", .. })));
    /// ```
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.threshold, "threshold")?;
        positive(self.filter_time, "filter_time")?;
        positive(self.offset_time, "offset_time")?;
        if let Some(u) = self.both_threshold {
            positive(u, "both_threshold")?;
        }
        if finite(self.dominance, "dominance")? < T::one() {
            return Err(Error::OutOfRange {
                name: "dominance",
                expected: "at least 1",
            });
        }
        Ok(())
    }
}

/// One period of a [`SideMemory`], computed but not yet taken in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SideStep<T, const N: usize> {
    /// The offsets after this period, `[axle][side]`, N·m.
    pub offset: [[T; 2]; N],
    /// The filtered deviations after this period, `[axle][side]`, N·m.
    pub deviation: [[T; 2]; N],
    /// Each side's unevenness u_s, (left, right), N·m.
    pub unevenness: [T; 2],
    /// The side the memory holds after this period.
    pub side: Option<Side>,
    /// How far the side it does not hold is uneven too, the weight w in [0, 1] (see the
    /// [module docs](self); above 0, both sides may meet loose ground).
    pub both_weight: T,
}

/// The running state of a [`SideMemory`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SideState<T, const N: usize> {
    /// The offsets o_ks, `[axle][side]`, N·m.
    pub offset: [[T; 2]; N],
    /// The filtered deviations e_ks, `[axle][side]`, N·m.
    pub deviation: [[T; 2]; N],
    /// The side the memory holds.
    pub side: Option<Side>,
}

/// The side memory (see the [module docs](self)).
///
/// ```
/// use terrain_observer::{DriveParams, Side, SideMemory, SideParams};
/// let mut m = SideMemory::<f64, 2>::new(DriveParams::platform().side_default(), 1e-3)?;
/// // uniform ground: every wheel draws its side's mean
/// for _ in 0..1000 {
///     m.step(&[[0.01, 0.01], [0.01, 0.01]], false)?;
/// }
/// assert_eq!(m.side(), None);
/// // the front-left wheel meets sand: it draws 8 mN·m less than the rear-left
/// for _ in 0..300 {
///     m.step(&[[0.006, 0.01], [0.014, 0.01]], false)?;
/// }
/// assert_eq!(m.side(), Some(Side::Left));
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SideMemory<T, const N: usize> {
    params: SideParams<T>,
    alpha_filter: T,
    alpha_offset: T,
    alpha_learning: T,
    /// 1/N, for the sides' means
    inv_axles: T,
    /// 1/u_b (`None`: no weight)
    inv_both: Option<T>,
    offset: [[T; 2]; N],
    deviation: [[T; 2]; N],
    side: Option<Side>,
}

impl<T: Real, const N: usize> SideMemory<T, N> {
    /// Validates the settings at `sample_time` (s); no offsets, no side.
    ///
    /// # Errors
    /// See [`SideParams::validate`]; [`Error::NonFinite`] or [`Error::NonPositive`] naming
    /// `"sample_time"`.
    pub fn new(params: SideParams<T>, sample_time: T) -> Result<Self, Error> {
        params.validate()?;
        let ts = positive(sample_time, "sample_time")?;
        let two: T = c(2.0);
        Ok(Self {
            params,
            alpha_filter: ts / (params.filter_time + ts),
            alpha_offset: ts / (params.offset_time + ts),
            alpha_learning: ts / (two * params.filter_time + ts),
            inv_axles: T::one() / c::<T>(N.max(1) as f64),
            inv_both: match params.both_threshold {
                Some(u) => Some(finite(T::one() / u, "both_threshold")?),
                None => None,
            },
            offset: [[T::zero(); 2]; N],
            deviation: [[T::zero(); 2]; N],
            side: None,
        })
    }

    /// One period, all or nothing, from every wheel's reaction torque `torque`
    /// (`[axle][side]`, N·m); `learning`: the baselines are still learning (the offsets then
    /// track faster).
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"torque"` if a torque is not finite (or an offset or
    /// deviation overflows); the state is then unchanged.
    pub fn step(&mut self, torque: &[[T; 2]; N], learning: bool) -> Result<SideStep<T, N>, Error> {
        TwoPhase::step(self, &(*torque, learning))
    }

    /// The period's arithmetic of [`step`](Self::step) without its check or any state change.
    #[inline(always)]
    pub fn compute(&self, torque: &[[T; 2]; N], learning: bool) -> SideStep<T, N> {
        let alpha_o = if learning {
            self.alpha_learning
        } else {
            self.alpha_offset
        };
        let mut offset = self.offset;
        let mut deviation = self.deviation;
        let mut unevenness = [T::zero(); 2];
        for s in 0..2 {
            let mut mean = T::zero();
            for axle in torque {
                mean += axle[s];
            }
            mean *= self.inv_axles;
            for k in 0..N {
                let d = torque[k][s] - mean;
                let e = self.deviation[k][s]
                    + self.alpha_filter * (d - self.offset[k][s] - self.deviation[k][s]);
                deviation[k][s] = e;
                offset[k][s] = self.offset[k][s] + alpha_o * (d - self.offset[k][s]);
                if e.abs() > unevenness[s] {
                    unevenness[s] = e.abs();
                }
            }
        }
        let (p, [l, r]) = (&self.params, unevenness);
        let side = if l > p.threshold && l > p.dominance * r {
            Some(Side::Left)
        } else if r > p.threshold && r > p.dominance * l {
            Some(Side::Right)
        } else {
            self.side
        };
        let other = match side {
            Some(Side::Left) => r,
            Some(Side::Right) => l,
            None => T::zero(),
        };
        let both_weight = match (side, self.inv_both) {
            (Some(_), Some(inv)) => clamp(other * inv - c(0.5), T::zero(), T::one()),
            _ => T::zero(),
        };
        SideStep {
            offset,
            deviation,
            unevenness,
            side,
            both_weight,
        }
    }

    /// Takes in a period from [`compute`](Self::compute) (after the check of
    /// [`step`](Self::step), which a drive makes in its own).
    #[inline(always)]
    pub fn commit(&mut self, step: &SideStep<T, N>) {
        self.offset = step.offset;
        self.deviation = step.deviation;
        self.side = step.side;
    }

    /// The side the memory holds.
    pub fn side(&self) -> Option<Side> {
        self.side
    }

    /// The running state.
    pub fn state(&self) -> SideState<T, N> {
        SideState {
            offset: self.offset,
            deviation: self.deviation,
            side: self.side,
        }
    }

    /// Back to no offsets and no side.
    pub fn reset(&mut self) {
        self.offset = [[T::zero(); 2]; N];
        self.deviation = [[T::zero(); 2]; N];
        self.side = None;
    }

    /// The settings.
    pub fn params(&self) -> &SideParams<T> {
        &self.params
    }
}

/// The memory's [`step`](SideMemory::step) in [`TwoPhase`] form: input the torques and the
/// learning flag, evaluation and output the [`SideStep`].
///
/// ```text
/// check: Σ_ks (o_ks[k+1] + e_ks[k+1]) finite     (u_s is a max, which passes NaN by)
/// ```
///
/// ```
/// use terrain_observer::{DriveParams, Error, SideMemory, TwoPhase};
/// let m = SideMemory::<f64, 2>::new(DriveParams::<f64>::platform().side_default(), 1e-3)?;
/// let input = ([[0.006, 0.01], [0.014, 0.01]], false);
/// let s = TwoPhase::compute(&m, &input);
/// // from rest the deviation is α_e·d = (1e-3/0.101)·(−4 mN·m)
/// approx::assert_relative_eq!(s.deviation[0][0], -0.004 / 101.0, max_relative = 1e-12);
/// let bad = ([[f64::NAN, 0.01], [0.014, 0.01]], false);
/// assert_eq!(m.check(&bad, &TwoPhase::compute(&m, &bad)), Err(Error::NonFinite { name: "torque" }));
/// # Ok::<(), Error>(())
/// ```
impl<T: Real, const N: usize> TwoPhase for SideMemory<T, N> {
    type Input = ([[T; 2]; N], bool);
    type Eval = SideStep<T, N>;
    type Output = SideStep<T, N>;
    type State = SideState<T, N>;

    #[inline(always)]
    fn compute(&self, (torque, learning): &([[T; 2]; N], bool)) -> SideStep<T, N> {
        SideMemory::compute(self, torque, *learning)
    }

    #[inline(always)]
    fn check(&self, _: &([[T; 2]; N], bool), step: &SideStep<T, N>) -> Result<(), Error> {
        let mut sum = T::zero();
        for (o, e) in step.offset.iter().zip(&step.deviation) {
            sum += (o[0] + o[1]) + (e[0] + e[1]);
        }
        if finite_fast(sum) {
            Ok(())
        } else {
            Err(Error::NonFinite { name: "torque" })
        }
    }

    #[inline(always)]
    fn commit(&mut self, step: &SideStep<T, N>) {
        SideMemory::commit(self, step);
    }

    #[inline(always)]
    fn output(step: &SideStep<T, N>) -> SideStep<T, N> {
        *step
    }

    fn state(&self) -> SideState<T, N> {
        SideMemory::state(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run<T: Real>(m: &mut SideMemory<T, 2>, torque: [[f64; 2]; 2], periods: usize) {
        learn(m, torque, periods, false);
    }

    fn learn<T: Real>(
        m: &mut SideMemory<T, 2>,
        torque: [[f64; 2]; 2],
        periods: usize,
        learning: bool,
    ) {
        let t = torque.map(|a| a.map(c::<T>));
        for _ in 0..periods {
            let s = m.compute(&t, learning);
            m.commit(&s);
        }
    }

    fn a_side_whose_wheels_disagree_is_named_and_kept_body<T: Real>() {
        let mut m = SideMemory::<T, 2>::new(SideParams::defaults(), c(1e-3)).unwrap();
        // unequal motors: the rear-right wheel always draws 5 mN·m more than the front-right,
        // which the offsets take in while the baselines learn
        learn(&mut m, [[0.01, 0.0075], [0.01, 0.0125]], 1000, true);
        run(&mut m, [[0.01, 0.0075], [0.01, 0.0125]], 20_000);
        assert_eq!(m.side(), None);
        // the right side pushes 10 mN·m harder than the left (a turn's scrub): no side named
        run(&mut m, [[0.005, 0.0125], [0.005, 0.0175]], 2000);
        assert_eq!(m.side(), None);
        // the front-right wheel meets sand: named at once
        run(&mut m, [[0.005, 0.0065], [0.005, 0.0175]], 300);
        assert_eq!(m.side(), Some(Side::Right));
        // both right wheels on sand, the sides equal again: kept
        run(&mut m, [[0.01, 0.0075], [0.01, 0.0125]], 10_000);
        assert_eq!(m.side(), Some(Side::Right));
        m.reset();
        assert_eq!(m.side(), None);
    }

    fn a_faint_standout_past_the_threshold_names_its_side_body<T: Real>() {
        let mut m = SideMemory::<T, 2>::new(SideParams::defaults(), c(1e-3)).unwrap();
        run(&mut m, [[0.01, 0.01], [0.01, 0.01]], 5000);
        assert_eq!(m.side(), None);
        // the front-left wheel meets weak sand: it draws 4.2 mN·m less than the rear-left,
        // 2.1 mN·m from its side's mean; the filtered deviation peaks at about 0.85 of that
        // (τ_e = 0.1 s against the offset's τ_o = 2 s), 1.8 mN·m: above u_min = 1.6 mN·m,
        // below 2 mN·m
        run(&mut m, [[0.0079, 0.01], [0.0121, 0.01]], 400);
        assert_eq!(m.side(), Some(Side::Left));
        // 1.7 mN·m from the mean (a peak of about 1.45 mN·m) is not enough
        let mut m = SideMemory::<T, 2>::new(SideParams::defaults(), c(1e-3)).unwrap();
        run(&mut m, [[0.01, 0.01], [0.01, 0.01]], 5000);
        run(&mut m, [[0.0083, 0.01], [0.0117, 0.01]], 400);
        assert_eq!(m.side(), None);
    }

    fn a_standout_on_the_other_side_too_marks_both_sides_body<T: Real>() {
        let mut m = SideMemory::<T, 2>::new(SideParams::defaults(), c(1e-3)).unwrap();
        run(&mut m, [[0.01, 0.01], [0.01, 0.01]], 5000);
        // the front-right wheel meets sand: the right side is named, the left is even
        let mut step = m.compute(&[[0.01, 0.02], [0.01, 0.01]].map(|a| a.map(c::<T>)), false);
        for _ in 0..300 {
            m.commit(&step);
            step = m.compute(&[[0.01, 0.02], [0.01, 0.01]].map(|a| a.map(c::<T>)), false);
        }
        assert_eq!(step.side, Some(Side::Right));
        assert_eq!(step.both_weight, T::zero());
        // then the front-left wheel too, 3 mN·m over its neighbour (1.5 from the side's mean,
        // below u_min: the memory keeps the right side; past 3u_b/2 = 1.2 mN·m: w = 1)
        for _ in 0..200 {
            m.commit(&step);
            step = m.compute(&[[0.013, 0.02], [0.01, 0.01]].map(|a| a.map(c::<T>)), false);
        }
        assert_eq!(step.side, Some(Side::Right));
        assert_eq!(step.both_weight, T::one(), "{:?}", step.unevenness);
        // without u_b the same run never marks both sides
        let mut m = SideMemory::<T, 2>::new(
            SideParams {
                both_threshold: None,
                ..SideParams::defaults()
            },
            c(1e-3),
        )
        .unwrap();
        run(&mut m, [[0.01, 0.01], [0.01, 0.01]], 5000);
        run(&mut m, [[0.01, 0.02], [0.01, 0.01]], 300);
        let mut both = T::zero();
        for _ in 0..200 {
            let s = m.compute(&[[0.013, 0.02], [0.01, 0.01]].map(|a| a.map(c::<T>)), false);
            both += s.both_weight;
            m.commit(&s);
        }
        assert_eq!(both, T::zero());
    }

    #[test]
    fn a_standout_on_the_other_side_too_marks_both_sides() {
        a_standout_on_the_other_side_too_marks_both_sides_body::<f32>();
        a_standout_on_the_other_side_too_marks_both_sides_body::<f64>();
    }

    #[test]
    fn a_faint_standout_past_the_threshold_names_its_side() {
        a_faint_standout_past_the_threshold_names_its_side_body::<f32>();
        a_faint_standout_past_the_threshold_names_its_side_body::<f64>();
    }

    #[test]
    fn a_side_whose_wheels_disagree_is_named_and_kept() {
        a_side_whose_wheels_disagree_is_named_and_kept_body::<f32>();
        a_side_whose_wheels_disagree_is_named_and_kept_body::<f64>();
    }

    #[test]
    fn bad_settings_are_refused_by_name() {
        let p = SideParams::<f64>::defaults();
        for (bad, name) in [
            (
                SideParams {
                    threshold: 0.0,
                    ..p
                },
                "threshold",
            ),
            (
                SideParams {
                    filter_time: -1.0,
                    ..p
                },
                "filter_time",
            ),
            (
                SideParams {
                    offset_time: 0.0,
                    ..p
                },
                "offset_time",
            ),
            (
                SideParams {
                    both_threshold: Some(0.0),
                    ..p
                },
                "both_threshold",
            ),
        ] {
            assert_eq!(bad.validate(), Err(Error::NonPositive { name }));
        }
        let nan = SideParams {
            threshold: f64::NAN,
            ..p
        };
        assert_eq!(nan.validate(), Err(Error::NonFinite { name: "threshold" }));
        assert_eq!(
            SideParams {
                dominance: f64::NAN,
                ..p
            }
            .validate(),
            Err(Error::NonFinite { name: "dominance" })
        );
        assert!(matches!(
            SideParams {
                dominance: 0.9,
                ..p
            }
            .validate(),
            Err(Error::OutOfRange {
                name: "dominance",
                ..
            })
        ));
        assert_eq!(
            SideMemory::<f64, 2>::new(p, 0.0),
            Err(Error::NonPositive {
                name: "sample_time"
            })
        );
    }
}

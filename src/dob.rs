//! The disturbance observer (Ohnishi) in derivative-free form (paper section 2.5, Fig. 3).
//!
//! ```text
//! plant:      J dω/dt = Kt i − T_dis,        T_dis = T_load + B ω (+ C sgn ω)   (N·m)
//! observer:   T̂_dis = Q(s)·(Kt_n i − J_n s ω)                  Q(s) = G/(s+G)
//!                   = Q(s)·(Kt_n i + J_n G ω) − J_n G ω        (derivative-free form)
//! discrete:   u[k] = Kt_n i[k] + J_n G ω[k]
//!             y[k] = a y[k−1] + b0 u[k] + b1 u[k−1]            (see `lowpass`)
//!             T̂[k] = y[k] − J_n G ω[k]
//! ```
//!
//! The identity `Q(s)·(−J_n s ω) = Q(s)·J_n G ω − J_n G ω` removes the derivative: the speed
//! is never differentiated numerically, so encoder quantisation is not amplified by 1/Ts.
//! Sign: the estimate is positive when the load brakes positive rotation.
//!
//! # Which current
//! Pass the measured armature current when there is a current sensor (the paper's case): the
//! estimate then also contains the effect of a current loop that does not track. Passing the
//! current reference (`i_ref`, from the controller) avoids sensor noise but includes the
//! current loop's tracking error in the estimate. Both are used in practice.
//!
//! # Nominal-parameter mismatch
//! With plant constants Kt, J and nominal Kt_n, J_n, the observer sees
//! `Kt_n i − J_n ω̇ = (Kt_n/Kt)·T_dis + ((Kt_n/Kt)·J − J_n)·ω̇`. Hence
//!
//! ```text
//! constant speed:         T̂ → (Kt_n/Kt)·T_dis                    a wrong Kt_n scales it
//! constant acceleration α: T̂ → (Kt_n/Kt)·(T_dis + J α) − κ J_n α  a wrong J_n leaks (J − J_n)·α
//! κ = G·Ts·(a + b1)/(1 − a):  1 for Tustin and backward Euler, e^(−x)·x/(1 − e^(−x)) ≈ 1 − x/2
//!     for the zero-order hold and 1 − x for forward Euler (x = G·Ts), the discrete filter's
//!     effective gain on J_n G ω's ramp
//! ```
//!
//! and the error settles with the filter's time constant 1/G.

use crate::lowpass::LowPass;
use crate::motor::MotorParams;
use crate::real::{Real, finite, finite_fast, positive};
use crate::{Discretisation, Error};

/// Settings of a disturbance or rolling-torque observer.
///
/// | field | symbol | unit |
/// |---|---|---|
/// | `torque_constant` | Kt_n (nominal) | N·m/A |
/// | `inertia` | J_n (nominal) | kg·m² |
/// | `cutoff` | G | rad/s |
/// | `sample_time` | Ts | s |
/// | `method` | discretisation of G/(s+G) | – |
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ObserverParams<T> {
    /// Nominal torque constant Kt_n, N·m/A.
    pub torque_constant: T,
    /// Nominal inertia J_n, kg·m².
    pub inertia: T,
    /// Cut-off G of the low-pass Q-filter, rad/s.
    pub cutoff: T,
    /// Sample time Ts, s.
    pub sample_time: T,
    /// How G/(s+G) is discretised.
    pub method: Discretisation,
}

impl<T: Real> ObserverParams<T> {
    /// The nominal constants of `motor` with the given filter settings.
    ///
    /// ```
    /// use terrain_observer::{Discretisation, MotorParams, ObserverParams};
    /// let p = ObserverParams::from_motor(&MotorParams::<f64>::paper_motor_1(), 500.0, 1e-4, Discretisation::ZeroOrderHold);
    /// assert_eq!(p.inertia, 6.1016e-4);
    /// ```
    pub fn from_motor(
        motor: &MotorParams<T>,
        cutoff: T,
        sample_time: T,
        method: Discretisation,
    ) -> Self {
        Self {
            torque_constant: motor.torque_constant,
            inertia: motor.inertia,
            cutoff,
            sample_time,
            method,
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::NonPositive`] naming the field;
    /// [`Error::Unstable`] for forward Euler with `G·Ts ≥ 2`.
    pub fn validate(&self) -> Result<(), Error> {
        self.filter().map(|_| ())
    }

    pub(crate) fn filter(&self) -> Result<LowPass<T>, Error> {
        positive(self.torque_constant, "torque_constant")?;
        positive(self.inertia, "inertia")?;
        let f = LowPass::new(self.cutoff, self.sample_time, self.method)?;
        finite(self.inertia * self.cutoff, "inertia")?;
        Ok(f)
    }
}

/// Everything one observer step computed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ObserverOutput<T> {
    /// The estimated torque, N·m: T̂_dis for the disturbance observer, the rolling torque for
    /// the rolling torque observer.
    pub torque: T,
    /// The filter's input `u = Kt_n i + J_n G ω` (minus the friction model for the rolling
    /// torque observer), N·m.
    pub filter_input: T,
    /// The filter's output `y`, N·m.
    pub filtered: T,
    /// `J_n G ω`, N·m.
    pub inertia_term: T,
    /// Friction removed inside the filter, `B_n ω + C_n sgn_ε(ω)`, N·m (0 for the plain
    /// disturbance observer).
    pub friction: T,
}

/// The derivative-free disturbance observer (see the [module docs](self)).
///
/// 56 bytes for `f64` (seven words: the filter's a, b0, b1, y, u[k−1], then Kt_n and J_n·G).
///
/// ```
/// use terrain_observer::{DisturbanceObserver, Discretisation, ObserverParams};
/// let p = ObserverParams { torque_constant: 0.1_f64, inertia: 1e-3, cutoff: 100.0, sample_time: 1e-3, method: Discretisation::Tustin };
/// let mut dob = DisturbanceObserver::new(p)?;
/// // standing still with 0.2 A: the whole motor torque Kt i = 0.02 N·m is disturbance
/// let mut out = dob.step(0.2, 0.0)?;
/// for _ in 0..400 { out = dob.step(0.2, 0.0)?; }
/// approx::assert_relative_eq!(out.torque, 0.02, max_relative = 1e-12);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisturbanceObserver<T> {
    core: ObserverCore<T>,
}

/// The part both observers share: the Q-filter, Kt_n and J_n·G, and the derivative-free
/// recurrence with a friction term removed inside the filter (0 for the plain observer).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ObserverCore<T> {
    filter: LowPass<T>,
    kt: T,
    jg: T,
}

impl<T: Real> ObserverCore<T> {
    pub(crate) fn new(params: &ObserverParams<T>) -> Result<Self, Error> {
        Ok(Self {
            filter: params.filter()?,
            kt: params.torque_constant,
            jg: params.inertia * params.cutoff,
        })
    }

    /// The step's arithmetic without the check; the output may be committed only if its
    /// `torque` is finite.
    #[inline(always)]
    pub(crate) fn compute(&self, current: T, speed: T, friction: T) -> ObserverOutput<T> {
        self.compute_with::<true>(current, speed, friction)
    }

    /// [`compute`](Self::compute); `PREV = false` is only for a filter without a u[k−1] term.
    #[inline(always)]
    fn compute_with<const PREV: bool>(
        &self,
        current: T,
        speed: T,
        friction: T,
    ) -> ObserverOutput<T> {
        let inertia_term = self.jg * speed;
        let u = self.kt * current + (inertia_term - friction);
        let y = if PREV {
            self.filter.peek(u)
        } else {
            self.filter.peek_without_prev(u)
        };
        ObserverOutput {
            torque: y - inertia_term,
            filter_input: u,
            filtered: y,
            inertia_term,
            friction,
        }
    }

    /// [`compute`](Self::compute), refused unless the torque is finite. One test covers all: a
    /// non-finite current or speed, or an overflow in u or y, makes the torque non-finite
    /// (b0 > 0 is guaranteed by the filter's validation).
    #[inline(always)]
    pub(crate) fn evaluate(
        &self,
        current: T,
        speed: T,
        friction: T,
    ) -> Result<ObserverOutput<T>, Error> {
        // the public single steps: in a loop the compiler hoists this choice out of it
        let out = if self.filter.has_prev() {
            self.compute_with::<true>(current, speed, friction)
        } else {
            self.compute_with::<false>(current, speed, friction)
        };
        if finite_fast(out.torque) {
            Ok(out)
        } else {
            Err(refusal(current, speed))
        }
    }

    #[inline(always)]
    pub(crate) fn commit(&mut self, out: &ObserverOutput<T>) {
        self.filter.commit(out.filter_input, out.filtered);
    }

    pub(crate) fn estimate(&self, speed: T) -> T {
        self.filter.output() - self.jg * speed
    }

    pub(crate) fn set_estimate(&mut self, torque: T, speed: T) -> Result<(), Error> {
        finite(torque, "torque")?;
        finite(speed, "speed")?;
        self.filter
            .set_output(torque + self.jg * speed)
            .map_err(|_| Error::NonFinite { name: "torque" })
    }

    pub(crate) fn reset(&mut self) {
        self.filter.reset();
    }

    pub(crate) fn filter(&self) -> &LowPass<T> {
        &self.filter
    }
}

impl<T: Real> DisturbanceObserver<T> {
    /// Validates `params` and starts from a zero estimate.
    ///
    /// # Errors
    /// See [`ObserverParams::validate`].
    pub fn new(params: ObserverParams<T>) -> Result<Self, Error> {
        Ok(Self {
            core: ObserverCore::new(&params)?,
        })
    }

    /// Takes one sample of armature current `current` (A) and shaft speed `speed` (rad/s).
    ///
    /// # Errors
    /// A sample that is not finite, or that would make the estimate overflow, is refused with
    /// [`Error::NonFinite`] naming `"current"`, `"speed"` or `"estimate"`; the state keeps its
    /// last good value and the next good sample continues from there.
    #[inline]
    pub fn step(&mut self, current: T, speed: T) -> Result<ObserverOutput<T>, Error> {
        let out = self.core.evaluate(current, speed, T::zero())?;
        self.core.commit(&out);
        Ok(out)
    }

    /// The last estimate, N·m (the output of the last accepted step).
    pub fn estimate(&self, speed: T) -> T {
        self.core.estimate(speed)
    }

    /// Starts bumplessly at a known disturbance `torque` (N·m) while turning at `speed`
    /// (rad/s): the state is set to the steady state of that operating point.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"torque"` or `"speed"`.
    pub fn set_estimate(&mut self, torque: T, speed: T) -> Result<(), Error> {
        self.core.set_estimate(torque, speed)
    }

    /// Back to a zero estimate at standstill.
    pub fn reset(&mut self) {
        self.core.reset();
    }

    /// The discretised Q-filter.
    pub fn filter(&self) -> &LowPass<T> {
        self.core.filter()
    }
}

/// `N` disturbance observers with the same settings, stepped in lockstep over arrays (struct
/// of arrays): the same recurrence as [`DisturbanceObserver`], per lane, written so that the
/// compiler vectorises it. For fleets of identical motors, test benches, and parameter sweeps.
///
/// A lane whose sample is refused (non-finite, or overflowing) keeps its state and reports the
/// non-finite value as its estimate; [`step`](Self::step) returns whether all lanes were
/// accepted.
///
/// Layout, for speed: the state is double-buffered. A step reads one buffer and writes every
/// lane's new state into the other unconditionally, while adding the lanes' estimates into
/// eight independent accumulators (a non-finite estimate makes its sum non-finite). Only
/// when a sum is not finite does a second, cold pass check each lane exactly and put the
/// refused lanes' old state back (finite estimates whose sum overflows are accepted there).
/// So the hot loop has no per-lane select and one extra add per lane. The buffers are
/// separated by a cache line of padding so that equal indices are never 4 KiB apart
/// (store-to-load aliasing). The bank holds 4·N values (the ZOH and Euler methods touch 2·N).
///
/// ```
/// use terrain_observer::{DisturbanceObserver, DisturbanceObserverBank, Discretisation, ObserverParams};
/// let p = ObserverParams { torque_constant: 0.1_f64, inertia: 1e-3, cutoff: 100.0, sample_time: 1e-3, method: Discretisation::ZeroOrderHold };
/// let mut bank = DisturbanceObserverBank::<f64, 4>::new(p)?;
/// let mut one = DisturbanceObserver::new(p)?;
/// let (i, w) = ([0.1, 0.2, f64::NAN, 0.4], [1.0, 2.0, 3.0, 4.0]);
/// let mut torque = [0.0; 4];
/// assert!(!bank.step(&i, &w, &mut torque)); // lane 2 refused
/// assert!(torque[2].is_nan());
/// assert_eq!(torque[1], one.step(0.2, 2.0)?.torque);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy)]
#[repr(C)]
pub struct DisturbanceObserverBank<T, const N: usize> {
    a: T,
    b0: T,
    b1: T,
    kt: T,
    jg: T,
    /// which buffer holds the current state: `y1`/`u1` if set
    flip: bool,
    y0: [T; N],
    _pad0: [T; 8],
    y1: [T; N],
    _pad1: [T; 8],
    u0: [T; N],
    _pad2: [T; 8],
    u1: [T; N],
}

impl<T: Real, const N: usize> DisturbanceObserverBank<T, N> {
    /// `N` observers with settings `params`, all starting from a zero estimate.
    ///
    /// # Errors
    /// See [`ObserverParams::validate`].
    pub fn new(params: ObserverParams<T>) -> Result<Self, Error> {
        let (a, b0, b1) = params.filter()?.coefficients();
        let z = [T::zero(); N];
        Ok(Self {
            a,
            b0,
            b1,
            kt: params.torque_constant,
            jg: params.inertia * params.cutoff,
            flip: false,
            y0: z,
            _pad0: [T::zero(); 8],
            y1: z,
            _pad1: [T::zero(); 8],
            u0: z,
            _pad2: [T::zero(); 8],
            u1: z,
        })
    }

    /// Steps every lane with its current (A) and speed (rad/s) and writes the estimates
    /// (N·m) into `torque`. Returns `true` if every lane was accepted; a refused lane keeps
    /// its state and its `torque` entry is the non-finite value that caused the refusal.
    #[inline]
    pub fn step(&mut self, current: &[T; N], speed: &[T; N], torque: &mut [T; N]) -> bool {
        let c = Coefficients {
            na: -self.a,
            b0: self.b0,
            b1: self.b1,
            kt: self.kt,
            jg: self.jg,
        };
        let prev = c.b1 != T::zero();
        let (y_old, y_new, u_old, u_new) = self.buffers(self.flip);
        let all_ok = if prev {
            lanes::<T, N, true>(&c, current, speed, y_old, y_new, u_old, u_new, torque)
        } else {
            // zero-order hold and the Euler methods: u[k−1] is not needed
            lanes::<T, N, false>(&c, current, speed, y_old, y_new, u_old, u_new, torque)
        };
        self.flip = !self.flip;
        all_ok || self.restore_refused(torque, prev)
    }

    /// After a step whose quick check failed: puts the old state back in every lane whose
    /// estimate is not finite, and returns whether there was none.
    #[cold]
    #[inline(never)]
    fn restore_refused(&mut self, torque: &[T; N], prev: bool) -> bool {
        // the step has flipped: the old state is in the buffers it read
        let (y_old, y_new, u_old, u_new) = self.buffers(!self.flip);
        let mut all_ok = true;
        for m in 0..N {
            if !finite_fast(torque[m]) {
                y_new[m] = y_old[m];
                if prev {
                    u_new[m] = u_old[m];
                }
                all_ok = false;
            }
        }
        all_ok
    }

    /// The filter state y (N·m) of every lane: a lane's estimate at speed ω is y − J_n·G·ω.
    pub fn states(&self) -> &[T; N] {
        self.current().0
    }

    /// (y read, y written, u read, u written) of a step taken with `flip`: the buffers marked
    /// by `flip` are read.
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn buffers(&mut self, flip: bool) -> (&[T; N], &mut [T; N], &[T; N], &mut [T; N]) {
        if flip {
            (&self.y1, &mut self.y0, &self.u1, &mut self.u0)
        } else {
            (&self.y0, &mut self.y1, &self.u0, &mut self.u1)
        }
    }

    /// The buffers that hold the present state (y, u[k−1]).
    fn current(&self) -> (&[T; N], &[T; N]) {
        if self.flip {
            (&self.y1, &self.u1)
        } else {
            (&self.y0, &self.u0)
        }
    }

    /// All lanes back to a zero estimate.
    pub fn reset(&mut self) {
        let z = [T::zero(); N];
        (self.y0, self.y1, self.u0, self.u1) = (z, z, z, z);
    }
}

impl<T: Real, const N: usize> PartialEq for DisturbanceObserverBank<T, N> {
    /// Equal settings and equal current states (whichever buffer holds them).
    fn eq(&self, other: &Self) -> bool {
        (self.a, self.b0, self.b1, self.kt, self.jg)
            == (other.a, other.b0, other.b1, other.kt, other.jg)
            && self.current() == other.current()
    }
}

/// A bank's coefficients, with −a (see [`LowPass`]'s note on the SLP vectoriser).
struct Coefficients<T> {
    na: T,
    b0: T,
    b1: T,
    kt: T,
    jg: T,
}

/// The bank's hot loop: every lane's new state into `y_new`/`u_new`, estimates into `torque`;
/// returns whether every estimate is finite. A free function so that its slices are known
/// not to overlap.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn lanes<T: Real, const N: usize, const PREV: bool>(
    c: &Coefficients<T>,
    current: &[T; N],
    speed: &[T; N],
    y_old: &[T; N],
    y_new: &mut [T; N],
    u_old: &[T; N],
    u_new: &mut [T; N],
    torque: &mut [T; N],
) -> bool {
    const ACC: usize = 8;
    // one lane m: its new state into the buffers, its estimate into `torque` and the value
    // of the expression (a macro, not a function: the loop then vectorises)
    macro_rules! lane {
        ($m:expr) => {{
            let m = $m;
            let jw = c.jg * speed[m];
            let u = c.kt * current[m] + jw;
            let y = if PREV {
                (c.b1 * u_old[m] + c.b0 * u) - c.na * y_old[m]
            } else {
                c.b0 * u - c.na * y_old[m]
            };
            let t = y - jw;
            y_new[m] = y;
            if PREV {
                u_new[m] = u;
            }
            torque[m] = t;
            t
        }};
    }
    let mut acc = [T::zero(); ACC];
    for k in 0..N / ACC {
        #[allow(clippy::needless_range_loop)] // the indexed form is the one LLVM vectorises
        for j in 0..ACC {
            acc[j] += lane!(k * ACC + j);
        }
    }
    for m in N - N % ACC..N {
        acc[0] += lane!(m);
    }
    // a non-finite estimate makes its accumulator non-finite; a finite sum that overflows
    // only sends the step to the exact lane-by-lane check
    acc.iter().all(|&a| finite_fast(a))
}

/// The error for a refused sample: the first non-finite input, else the estimate overflowed.
#[cold]
pub(crate) fn refusal<T: Real>(current: T, speed: T) -> Error {
    if !current.is_finite() {
        Error::NonFinite { name: "current" }
    } else if !speed.is_finite() {
        Error::NonFinite { name: "speed" }
    } else {
        Error::NonFinite { name: "estimate" }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn params(method: Discretisation) -> ObserverParams<f64> {
        ObserverParams::from_motor(&MotorParams::paper_motor_1(), 500.0, 1e-4, method)
    }

    #[test]
    fn the_observer_fits_in_64_bytes() {
        assert_eq!(core::mem::size_of::<DisturbanceObserver<f64>>(), 56);
        assert_eq!(core::mem::size_of::<DisturbanceObserver<f32>>(), 28);
    }

    #[test]
    fn a_bad_sample_is_refused_and_the_next_good_one_continues() {
        let mut p = params(Discretisation::Tustin);
        p.torque_constant = 4.0; // 4·f64::MAX overflows
        let mut dob = DisturbanceObserver::new(p).unwrap();
        let mut twin = dob;
        dob.step(1.0, 2.0).unwrap();
        twin.step(1.0, 2.0).unwrap();
        assert_eq!(
            dob.step(f64::NAN, 2.0),
            Err(Error::NonFinite { name: "current" })
        );
        assert_eq!(
            dob.step(1.0, f64::INFINITY),
            Err(Error::NonFinite { name: "speed" })
        );
        assert_eq!(
            dob.step(f64::MAX, 0.0),
            Err(Error::NonFinite { name: "estimate" })
        );
        assert_eq!(dob, twin);
        assert_eq!(dob.step(1.5, 2.5), twin.step(1.5, 2.5));
    }

    #[test]
    fn set_estimate_starts_without_a_bump() {
        for m in Discretisation::ALL {
            let mut dob = DisturbanceObserver::new(params(m)).unwrap();
            let (kt, w, t) = (0.1196, 30.0, 0.04);
            dob.set_estimate(t, w).unwrap();
            let out = dob.step(t / kt, w).unwrap();
            assert_relative_eq!(out.torque, t, max_relative = 1e-9);
            assert_relative_eq!(dob.estimate(w), t, max_relative = 1e-9);
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        let mut p = params(Discretisation::ZeroOrderHold);
        p.inertia = 0.0;
        assert_eq!(
            DisturbanceObserver::new(p),
            Err(Error::NonPositive { name: "inertia" })
        );
        let mut p = params(Discretisation::ZeroOrderHold);
        p.torque_constant = f64::NAN;
        assert_eq!(
            DisturbanceObserver::new(p),
            Err(Error::NonFinite {
                name: "torque_constant"
            })
        );
        let mut p = params(Discretisation::ForwardEuler);
        p.cutoff = 2.5e4;
        assert_eq!(
            DisturbanceObserver::new(p),
            Err(Error::Unstable {
                method: Discretisation::ForwardEuler
            })
        );
    }

    /// Lanes of a bank against one observer each, for every method: bit-identical estimates,
    /// refused lanes (NaN, infinity, overflow) left as they were, the others stepped, and the
    /// bank's answer equal to "every lane accepted". 37 lanes: four blocks of 8 and a rest.
    fn bank_follows_single_observers<T: Real>() {
        const N: usize = 37;
        for method in Discretisation::ALL {
            let p: ObserverParams<T> = ObserverParams::from_motor(
                &MotorParams::<f64>::paper_motor_1().map(nalgebra::convert),
                nalgebra::convert(300.0),
                nalgebra::convert(1e-4),
                method,
            );
            let mut bank = DisturbanceObserverBank::<T, N>::new(p).unwrap();
            let mut single = [DisturbanceObserver::new(p).unwrap(); N];
            let max: T = T::max_value().unwrap();
            let big = max * nalgebra::convert(0.5);
            for k in 0..60usize {
                let mut i: [T; N] = core::array::from_fn(|m| {
                    nalgebra::convert(((k * 7 + m * 3) % 11) as f64 * 0.1 - 0.4)
                });
                let w: [T; N] =
                    core::array::from_fn(|m| nalgebra::convert(((k + m) % 13) as f64 - 6.0));
                // bad samples on some steps, in the blocks and in the rest
                if k % 10 == 3 {
                    i[k % N] = nalgebra::convert(f64::NAN);
                    i[35] = nalgebra::convert(f64::NAN);
                }
                if k % 10 == 6 {
                    i[(k * 5) % N] = big; // kt·i + J·G·ω stays finite, the filter overflows or not
                    i[0] = max;
                }
                let mut torque = [T::zero(); N];
                let ok = bank.step(&i, &w, &mut torque);
                let mut all = true;
                for m in 0..N {
                    match single[m].step(i[m], w[m]) {
                        Ok(out) => {
                            assert_eq!(torque[m], out.torque, "{method:?} step {k} lane {m}")
                        }
                        Err(_) => {
                            all = false;
                            assert!(!finite_fast(torque[m]), "{method:?} step {k} lane {m}");
                        }
                    }
                    let y = single[m].core.filter().output();
                    assert_eq!(bank.states()[m], y, "{method:?} step {k} lane {m}");
                }
                assert_eq!(ok, all, "{method:?} step {k}");
            }
        }
    }

    #[test]
    fn every_lane_of_a_bank_follows_its_own_observer_bit_for_bit() {
        bank_follows_single_observers::<f64>();
        bank_follows_single_observers::<f32>();
    }

    #[test]
    fn finite_estimates_whose_sum_overflows_are_all_accepted() {
        // each lane's estimate is finite near f64::MAX / 4, but eight of them add up past MAX
        let p = ObserverParams {
            torque_constant: 1.0,
            inertia: 1e-3,
            cutoff: 2e4, // G·Ts = 20: b0 = 1 − e⁻²⁰, the estimate is the input
            sample_time: 1e-3,
            method: Discretisation::ZeroOrderHold,
        };
        let mut bank = DisturbanceObserverBank::<f64, 64>::new(p).unwrap();
        let mut one = DisturbanceObserver::new(p).unwrap();
        let i = [f64::MAX / 4.0; 64];
        let w = [0.0; 64];
        let mut torque = [0.0; 64];
        assert!(bank.step(&i, &w, &mut torque));
        let t = one.step(f64::MAX / 4.0, 0.0).unwrap().torque;
        assert!(t.is_finite() && t > f64::MAX / 5.0);
        assert!(torque.iter().all(|&x| x == t));
        assert!(bank.states().iter().all(|&y| y == t));
    }
}

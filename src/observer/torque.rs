//! The recurrence both torque observers share: a Q-filter over `Kt_n i + J_n G ω` minus a
//! friction model, with the inertia term taken off after the filter.
//!
//! ```text
//! u[k] = Kt_n i[k] + J_n G ω[k] − T_f(ω[k])        T_f: the friction removed (N·m)
//! y[k] = a y[k−1] + b0 u[k] + b1 u[k−1]            (see `lowpass`)
//! T̂[k] = y[k] − J_n G ω[k]                          (N·m)
//! ```
//!
//! [`TorqueObserver`] holds it once, generic over the friction model: with [`NoFriction`]
//! it is the [`DisturbanceObserver`](super::DisturbanceObserver), with a
//! [`FrictionCurve`] the [`RollingTorqueObserver`](super::RollingTorqueObserver).

use crate::discretise::Discretisation;
use crate::error::{Error, finite, positive};
use crate::friction::FrictionCurve;
use crate::motor::MotorParams;
use crate::observer::lowpass::{AnyForm, FilterForm, LowPass, LowPassState};
use crate::real::{Real, finite_fast};
use crate::step::TwoPhase;

/// Settings of a disturbance or rolling-torque observer: the nominal motor constants it
/// believes and its filter.
///
/// | field | symbol | unit |
/// |---|---|---|
/// | `torque_constant` | Kt_n (nominal) | N·m/A |
/// | `inertia` | J_n (nominal) | kg·m² |
/// | `cutoff` | G | rad/s |
/// | `method` | discretisation of G/(s+G) | – |
///
/// The sample time is given to the observer's `new`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ObserverParams<T> {
    /// Nominal torque constant Kt_n, N·m/A.
    pub torque_constant: T,
    /// Nominal inertia J_n, kg·m².
    pub inertia: T,
    /// Cut-off G of the low-pass Q-filter, rad/s.
    pub cutoff: T,
    /// How G/(s+G) is discretised.
    pub method: Discretisation,
}

impl<T: Real> ObserverParams<T> {
    /// The nominal constants of `motor` with the given filter settings.
    ///
    /// ```
    /// use terrain_observer::{Discretisation, MotorParams, ObserverParams};
    /// let p = ObserverParams::from_motor(&MotorParams::<f64>::paper_motor_1(), 500.0, Discretisation::ZeroOrderHold);
    /// assert_eq!(p.inertia, 6.1016e-4);
    /// ```
    pub fn from_motor(motor: &MotorParams<T>, cutoff: T, method: Discretisation) -> Self {
        Self {
            torque_constant: motor.torque_constant,
            inertia: motor.inertia,
            cutoff,
            method,
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::NonPositive`] naming the field (`"inertia"` also
    /// when J_n·G overflows).
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.torque_constant, "torque_constant")?;
        positive(self.inertia, "inertia")?;
        positive(self.cutoff, "cutoff")?;
        finite(self.inertia * self.cutoff, "inertia")?;
        Ok(())
    }

    /// The validated filter at `sample_time`.
    pub(crate) fn filter(&self, sample_time: T) -> Result<LowPass<T>, Error> {
        self.validate()?;
        LowPass::new(self.cutoff, sample_time, self.method)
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

impl<T: Real> ObserverOutput<T> {
    /// The value whose finiteness tells whether the output may be committed:
    ///
    /// ```text
    /// check = T̂     (N·m; a non-finite current or speed, or an overflow of u or y, makes it non-finite)
    /// ```
    ///
    /// Add it to other parts' check values and test the sum once per loop iteration.
    ///
    /// ```
    /// use terrain_observer::ObserverOutput;
    /// let out = ObserverOutput { torque: 0.02_f64, ..Default::default() };
    /// assert_eq!(out.check_value(), 0.02);
    /// ```
    #[inline(always)]
    pub fn check_value(&self) -> T {
        self.torque
    }

    /// Whether [`check_value`](Self::check_value) is finite: the output may be committed.
    ///
    /// ```
    /// use terrain_observer::ObserverOutput;
    /// assert!(ObserverOutput { torque: 0.02_f64, ..Default::default() }.is_finite());
    /// assert!(!ObserverOutput { torque: f64::NAN, ..Default::default() }.is_finite());
    /// ```
    #[inline(always)]
    pub fn is_finite(&self) -> bool {
        finite_fast(self.torque)
    }
}

/// The friction a torque observer removes inside its filter, T_f(ω) in N·m.
///
/// Implemented by [`NoFriction`] (the disturbance observer) and [`FrictionCurve`] (the
/// rolling torque observer); a user may implement it for a friction model of their own (it
/// should be odd in ω, finite for finite ω, and cheap: it runs on every step).
pub trait FrictionModel<T>: Copy {
    /// T_f(ω), N·m, at shaft speed `speed` (rad/s).
    fn torque(&self, speed: T) -> T;
}

/// No friction removed: T_f = 0 (the plain disturbance observer).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct NoFriction;

impl<T: Real> FrictionModel<T> for NoFriction {
    #[inline(always)]
    fn torque(&self, _speed: T) -> T {
        T::zero()
    }
}

impl<T: Real> FrictionModel<T> for FrictionCurve<T> {
    #[inline(always)]
    fn torque(&self, speed: T) -> T {
        FrictionCurve::torque(self, speed)
    }
}

/// A derivative-free torque observer removing the friction model `F` (see the
/// [module docs](self)); use it through [`DisturbanceObserver`](super::DisturbanceObserver)
/// or [`RollingTorqueObserver`](super::RollingTorqueObserver), or with a friction model of
/// your own through [`with_friction`](Self::with_friction).
///
/// ```
/// use terrain_observer::{Discretisation, FrictionModel, ObserverParams, TorqueObserver};
/// // a quadratic (fan-like) drag as the friction to remove: T_f = k·ω·|ω|
/// #[derive(Clone, Copy)]
/// struct Drag(f64);
/// impl FrictionModel<f64> for Drag {
///     fn torque(&self, w: f64) -> f64 { self.0 * w * w.abs() }
/// }
/// let p = ObserverParams { torque_constant: 0.1, inertia: 1e-3, cutoff: 100.0, method: Discretisation::Tustin };
/// let mut obs = TorqueObserver::with_friction(p, Drag(1e-5), 1e-3)?;
/// // 20 rad/s with 0.05 A: Kt i = 5 mN·m, of which k ω² = 4 mN·m is drag
/// let mut out = obs.step(0.05, 20.0)?;
/// for _ in 0..500 { out = obs.step(0.05, 20.0)?; }
/// approx::assert_relative_eq!(out.torque, 1e-3, max_relative = 1e-9);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
///
/// The third parameter fixes the Q-filter's [`FilterForm`] by type; the default,
/// [`AnyForm`], decides it each step (see [`with_form`](Self::with_form)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueObserver<T, F, M = AnyForm> {
    filter: LowPass<T>,
    kt: T,
    jg: T,
    friction: F,
    form: M,
}

impl<T: Real, F: FrictionModel<T>> TorqueObserver<T, F> {
    /// An observer that removes `friction` inside its filter, with `params` at `sample_time`
    /// (s), starting from a zero estimate.
    ///
    /// # Errors
    /// See [`ObserverParams::validate`]; [`Error::NonPositive`] or [`Error::NonFinite`]
    /// naming `"sample_time"`; [`Error::Unstable`] for forward Euler with `G·Ts ≥ 2`.
    pub fn with_friction(
        params: ObserverParams<T>,
        friction: F,
        sample_time: T,
    ) -> Result<Self, Error> {
        Ok(Self {
            filter: params.filter(sample_time)?,
            kt: params.torque_constant,
            jg: params.inertia * params.cutoff,
            friction,
            form: AnyForm,
        })
    }

    /// The same observer with its Q-filter's form fixed by type, so that its step has no
    /// branch: [`OnePole`](crate::observer::lowpass::OnePole) for the zero-order hold and the
    /// Euler methods, [`PoleZero`](crate::observer::lowpass::PoleZero) for Tustin. Every
    /// result is the same bit for bit.
    ///
    /// ```
    /// use terrain_observer::{Discretisation, DisturbanceObserver, ObserverParams, OnePole};
    /// let p = ObserverParams { torque_constant: 0.1, inertia: 1e-3, cutoff: 100.0, method: Discretisation::ZeroOrderHold };
    /// let mut any = DisturbanceObserver::new(p, 1e-3)?;
    /// let mut fixed = any.with_form::<OnePole>()?;
    /// assert_eq!(fixed.step(0.2, 5.0)?, any.step(0.2, 5.0)?);
    /// // a Tustin filter does not have the one-pole form
    /// let tustin = ObserverParams { method: Discretisation::Tustin, ..p };
    /// assert!(DisturbanceObserver::new(tustin, 1e-3)?.with_form::<OnePole>().is_err());
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::OutOfRange`] naming `"method"` when the filter does not have the form `M`.
    pub fn with_form<M: FilterForm>(self) -> Result<TorqueObserver<T, F, M>, Error> {
        if !self.filter.fits::<M>() {
            return Err(Error::OutOfRange {
                name: "method",
                expected: M::NAME,
            });
        }
        Ok(TorqueObserver {
            filter: self.filter,
            kt: self.kt,
            jg: self.jg,
            friction: self.friction,
            form: M::default(),
        })
    }
}

impl<T: Real, F: FrictionModel<T>, M: FilterForm> TorqueObserver<T, F, M> {
    /// Takes one sample of armature current `current` (A) and shaft speed `speed` (rad/s):
    /// [`evaluate`](Self::evaluate), one check of [`ObserverOutput::check_value`], then
    /// [`commit`](Self::commit).
    ///
    /// # Errors
    /// A sample that is not finite, or that would make the estimate overflow, is refused with
    /// [`Error::NonFinite`] naming `"current"`, `"speed"` or `"estimate"`; the state keeps its
    /// last good value and the next good sample continues from there.
    #[inline]
    pub fn step(&mut self, current: T, speed: T) -> Result<ObserverOutput<T>, Error> {
        TwoPhase::step(self, &(current, speed))
    }

    /// The arithmetic of [`step`](Self::step) without its check and without changing the
    /// state, for a loop that checks once per iteration (see the [module docs](self)):
    ///
    /// ```text
    /// u = Kt_n i + (J_n G ω − T_f(ω)),   y = a y[k−1] + b0 u + b1 u[k−1],   T̂ = y − J_n G ω
    /// ```
    ///
    /// Contract: [`commit`](Self::commit) only an output whose terms are finite;
    /// [`ObserverOutput::is_finite`] or a sum of [`ObserverOutput::check_value`] with other
    /// parts' check values tells. Committing a non-finite output poisons the filter's state
    /// (every later estimate is non-finite until [`set_estimate`](Self::set_estimate) or
    /// [`reset`](Self::reset)) but cannot cause undefined behaviour or a panic.
    ///
    /// ```
    /// use terrain_observer::{Discretisation, DisturbanceObserver, ObserverParams};
    /// let p = ObserverParams { torque_constant: 0.1_f64, inertia: 1e-3, cutoff: 100.0, method: Discretisation::Tustin };
    /// let mut dob = DisturbanceObserver::new(p, 1e-3)?;
    /// let mut twin = dob;
    /// let mut out = dob.evaluate(0.2, 0.0);
    /// for _ in 0..400 {
    ///     out = dob.evaluate(0.2, 0.0);
    ///     assert!(out.is_finite());
    ///     dob.commit(&out);
    ///     assert_eq!(out, twin.step(0.2, 0.0)?); // bit for bit
    /// }
    /// // standing still with 0.2 A: the whole motor torque Kt i = 0.02 N·m is disturbance
    /// approx::assert_relative_eq!(out.torque, 0.02, max_relative = 1e-12);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    #[inline(always)]
    pub fn evaluate(&self, current: T, speed: T) -> ObserverOutput<T> {
        // the form: fixed by M at compile time, or chosen from b1 (a single observer's step in
        // a loop has this choice hoisted out of it; several in one loop compute both forms)
        let prev = match M::PREVIOUS_INPUT {
            Some(prev) => prev,
            None => self.filter.has_prev(),
        };
        if prev {
            self.compute_with::<true>(current, speed)
        } else {
            self.compute_with::<false>(current, speed)
        }
    }

    /// The step's arithmetic without the check, the u[k−1] term always included (equal to
    /// [`evaluate`](Self::evaluate) but for the sign of a zero); the output may be committed
    /// only if its `torque` is finite.
    #[inline(always)]
    pub(crate) fn compute(&self, current: T, speed: T) -> ObserverOutput<T> {
        self.compute_with::<true>(current, speed)
    }

    /// [`compute`](Self::compute); `PREV = false` is only for a filter without a u[k−1] term.
    #[inline(always)]
    fn compute_with<const PREV: bool>(&self, current: T, speed: T) -> ObserverOutput<T> {
        let friction = self.friction.torque(speed);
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

    /// Takes in an output computed by [`evaluate`](Self::evaluate) on the current state:
    ///
    /// ```text
    /// y[k−1] ← y,   u[k−1] ← u                         (N·m)
    /// ```
    ///
    /// Contract: commit only an output whose terms are finite ([`ObserverOutput::is_finite`],
    /// or a sum of check values that is finite); a non-finite one poisons the state but
    /// cannot cause undefined behaviour or a panic. See [`evaluate`](Self::evaluate) for an
    /// example.
    #[inline(always)]
    pub fn commit(&mut self, out: &ObserverOutput<T>) {
        self.filter.commit(out.filter_input, out.filtered);
    }

    /// The last estimate at `speed` (rad/s), N·m: the output of the last accepted step.
    pub fn estimate(&self, speed: T) -> T {
        self.filter.output() - self.jg * speed
    }

    /// Starts bumplessly at a known `torque` (N·m) while turning at `speed` (rad/s): the
    /// state is set to the steady state of that operating point.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"torque"` or `"speed"`.
    pub fn set_estimate(&mut self, torque: T, speed: T) -> Result<(), Error> {
        finite(torque, "torque")?;
        finite(speed, "speed")?;
        self.filter
            .set_output(torque + self.jg * speed)
            .map_err(|_| Error::NonFinite { name: "torque" })
    }

    /// Back to a zero estimate at standstill.
    pub fn reset(&mut self) {
        self.filter.reset();
    }

    /// The running state: the Q-filter's last output y (N·m) and input u.
    pub fn state(&self) -> LowPassState<T> {
        self.filter.state()
    }

    /// The discretised Q-filter.
    pub fn filter(&self) -> &LowPass<T> {
        &self.filter
    }

    /// The friction model removed inside the filter.
    pub fn friction_model(&self) -> &F {
        &self.friction
    }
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

/// The observer's [`step`](TorqueObserver::step) in [`TwoPhase`] form: input `(i, ω)` (A,
/// rad/s), evaluation and output the [`ObserverOutput`], state the Q-filter's.
///
/// ```text
/// u = Kt_n i + (J_n G ω − T_f(ω)),   y = a y[k−1] + b0 u + b1 u[k−1],   T̂ = y − J_n G ω;   check: T̂ finite
/// ```
///
/// ```
/// use terrain_observer::{Discretisation, DisturbanceObserver, Error, ObserverParams, TwoPhase};
/// let p = ObserverParams { torque_constant: 0.1_f64, inertia: 1e-3, cutoff: 100.0, method: Discretisation::Tustin };
/// let mut dob = DisturbanceObserver::new(p, 1e-3)?;
/// for _ in 0..400 {
///     TwoPhase::step(&mut dob, &(0.2, 0.0))?;
/// }
/// // standing still with 0.2 A: the whole motor torque Kt i = 0.02 N·m is disturbance
/// approx::assert_relative_eq!(dob.compute(&(0.2, 0.0)).torque, 0.02, max_relative = 1e-12);
/// let bad = (f64::NAN, 0.0);
/// assert_eq!(dob.check(&bad, &dob.compute(&bad)), Err(Error::NonFinite { name: "current" }));
/// # Ok::<(), Error>(())
/// ```
impl<T: Real, F: FrictionModel<T>, M: FilterForm> TwoPhase for TorqueObserver<T, F, M> {
    type Input = (T, T);
    type Eval = ObserverOutput<T>;
    type Output = ObserverOutput<T>;
    type State = LowPassState<T>;

    #[inline(always)]
    fn compute(&self, &(current, speed): &(T, T)) -> ObserverOutput<T> {
        self.evaluate(current, speed)
    }

    #[inline(always)]
    fn check(&self, &(current, speed): &(T, T), out: &ObserverOutput<T>) -> Result<(), Error> {
        // one test covers all: a non-finite current or speed, or an overflow in u or y,
        // makes the torque non-finite (b0 > 0 is guaranteed by the filter's validation)
        if finite_fast(out.check_value()) {
            Ok(())
        } else {
            Err(refusal(current, speed))
        }
    }

    #[inline(always)]
    fn commit(&mut self, out: &ObserverOutput<T>) {
        TorqueObserver::commit(self, out);
    }

    #[inline(always)]
    fn output(out: &ObserverOutput<T>) -> ObserverOutput<T> {
        *out
    }

    fn state(&self) -> LowPassState<T> {
        TorqueObserver::state(self)
    }
}

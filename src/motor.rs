//! The permanent-magnet DC motor (paper sections 2.1–2.4, Table 1) as a discretised
//! state-space model.
//!
//! ```text
//! V = R i + L di/dt + Kv ω                  (electrical, eq. 5)
//! Kt i = T_load + J dω/dt + B ω             (mechanical, eq. 7)
//!
//! state x = [i, ω] (A, rad/s),  input u = [V, T_load] (V, N·m)
//! A = [[−R/L, −Kv/L], [Kt/J, −B/J]],  B = [[1/L, 0], [0, −1/J]],  C = I,  D = 0
//! ```
//!
//! Sign convention: positive `T_load` opposes positive rotation (it is subtracted from the
//! motor torque `Kt i`). Coulomb friction `C·sgn(ω)` is not part of the linear model; a
//! simulation adds `C·sgn_ε(ω)` to the load (only the Coulomb part: the linear model
//! already holds B ω); [`MotorParams::friction`] gives the whole curve.

use nalgebra::Matrix2;

use crate::discretise::{ContinuousStateSpace, DiscreteStateSpace, Discretisation};
use crate::error::{Error, finite, non_negative, positive};
use crate::friction::Friction;
#[cfg(feature = "fma")]
use crate::real::mul_add;
use crate::real::{Real, c, finite_fast};
use crate::step::TwoPhase;

/// Physical parameters of a permanent-magnet DC motor, SI units.
///
/// | field | symbol | unit |
/// |---|---|---|
/// | `resistance` | R | Ω |
/// | `inductance` | L | H |
/// | `back_emf_constant` | Kv (= Ke) | V/(rad/s) |
/// | `torque_constant` | Kt | N·m/A |
/// | `viscous_friction` | B | N·m/(rad/s) |
/// | `coulomb_friction` | C | N·m |
/// | `inertia` | J (rotor + load) | kg·m² |
///
/// ```
/// use terrain_observer::MotorParams;
/// let p = MotorParams::<f64>::paper_motor_1();
/// assert_eq!(p.inductance, 51.13e-3);
/// assert!(p.validate().is_ok());
/// // the platform reading of the same motor: B in mN·m·s/rad
/// assert_eq!(MotorParams::<f64>::platform_motor_1().viscous_friction, 0.3711e-3);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MotorParams<T> {
    /// Armature resistance R, Ω.
    pub resistance: T,
    /// Armature inductance L, H.
    pub inductance: T,
    /// Back-EMF constant Kv, V/(rad/s).
    pub back_emf_constant: T,
    /// Torque constant Kt, N·m/A.
    pub torque_constant: T,
    /// Viscous friction coefficient B, N·m/(rad/s).
    pub viscous_friction: T,
    /// Coulomb friction torque C, N·m.
    pub coulomb_friction: T,
    /// Inertia J of rotor and load, kg·m².
    pub inertia: T,
}

impl<T: Real> MotorParams<T> {
    fn from_f64(r: f64, l: f64, kv: f64, kt: f64, b: f64, cf: f64, j: f64) -> Self {
        Self {
            resistance: c(r),
            inductance: c(l),
            back_emf_constant: c(kv),
            torque_constant: c(kt),
            viscous_friction: c(b),
            coulomb_friction: c(cf),
            inertia: c(j),
        }
    }

    /// Motor 1 of the paper's Table 1, exactly as printed (B = 0.3711 N·m·s/rad).
    ///
    /// The printed B is almost certainly in mN·m·s/rad: with it the motor reaches only
    /// 0.48 rad/s free-running at 12 V and its mechanical time constant J/B = 1.6 ms is shorter than the
    /// electrical one L/R = 6.3 ms. Use [`platform_motor_1`](Self::platform_motor_1) for a
    /// simulated robot. This preset is what the golden data of `tests/data/` are computed for.
    pub fn paper_motor_1() -> Self {
        Self::from_f64(8.062, 51.13e-3, 0.1196, 0.1196, 0.3711, 0.01901, 6.1016e-4)
    }

    /// Motor 2 of the paper's Table 1, exactly as printed (B = 0.5943 N·m·s/rad); see
    /// [`paper_motor_1`](Self::paper_motor_1) for the unit problem.
    pub fn paper_motor_2() -> Self {
        Self::from_f64(8.099, 45.6e-3, 0.1192, 0.1192, 0.5943, 0.01573, 6.0825e-4)
    }

    /// Motor 1 with B read as mN·m·s/rad (B = 0.3711e-3): the documented reading used by the
    /// simulated platform (about 83 rad/s free-running at 12 V without Coulomb friction).
    pub fn platform_motor_1() -> Self {
        Self {
            viscous_friction: c(0.3711e-3),
            ..Self::paper_motor_1()
        }
    }

    /// Motor 2 with B read as mN·m·s/rad (B = 0.5943e-3).
    pub fn platform_motor_2() -> Self {
        Self {
            viscous_friction: c(0.5943e-3),
            ..Self::paper_motor_2()
        }
    }

    /// Applies `f` to every field, e.g. to convert an `f64` preset to `f32`.
    ///
    /// ```
    /// use terrain_observer::MotorParams;
    /// let p: MotorParams<f32> = MotorParams::<f64>::paper_motor_1().map(|x| x as f32);
    /// assert_eq!(p.resistance, 8.062_f32);
    /// ```
    pub fn map<U>(self, mut f: impl FnMut(T) -> U) -> MotorParams<U> {
        MotorParams {
            resistance: f(self.resistance),
            inductance: f(self.inductance),
            back_emf_constant: f(self.back_emf_constant),
            torque_constant: f(self.torque_constant),
            viscous_friction: f(self.viscous_friction),
            coulomb_friction: f(self.coulomb_friction),
            inertia: f(self.inertia),
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`] for NaN or infinite values; [`Error::NonPositive`] for a
    /// resistance, inductance, back-EMF constant, torque constant or inertia that is not
    /// positive; [`Error::Negative`] for negative friction. Each names its field.
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.resistance, "resistance")?;
        positive(self.inductance, "inductance")?;
        positive(self.back_emf_constant, "back_emf_constant")?;
        positive(self.torque_constant, "torque_constant")?;
        non_negative(self.viscous_friction, "viscous_friction")?;
        non_negative(self.coulomb_friction, "coulomb_friction")?;
        positive(self.inertia, "inertia")?;
        Ok(())
    }

    /// The continuous model (A, B, C = I, D = 0) of the [module docs](self).
    pub fn continuous(&self) -> ContinuousStateSpace<T, 2, 2, 2> {
        let (r, l, kv, kt, b, j) = (
            self.resistance,
            self.inductance,
            self.back_emf_constant,
            self.torque_constant,
            self.viscous_friction,
            self.inertia,
        );
        ContinuousStateSpace::new(
            Matrix2::new(-r / l, -kv / l, kt / j, -b / j),
            Matrix2::new(T::one() / l, T::zero(), T::zero(), -T::one() / j),
            Matrix2::identity(),
            Matrix2::zeros(),
        )
    }

    /// The closed-form steady state for constant voltage `voltage` (V) and load
    /// `load_torque` (N·m), Coulomb friction excluded:
    ///
    /// ```text
    /// i_ss = (B V + Kv T_load) / (R B + Kt Kv)
    /// ω_ss = (Kt V − R T_load) / (R B + Kt Kv)
    /// ```
    ///
    /// ```
    /// use terrain_observer::MotorParams;
    /// let s = MotorParams::<f64>::paper_motor_1().steady_state(12.0, 0.05);
    /// approx::assert_relative_eq!(s.current, 1.4833710340753865, max_relative = 1e-15);
    /// approx::assert_relative_eq!(s.speed, 0.3433338067243768, max_relative = 1e-15);
    /// ```
    pub fn steady_state(&self, voltage: T, load_torque: T) -> MotorState<T> {
        let den =
            self.resistance * self.viscous_friction + self.torque_constant * self.back_emf_constant;
        MotorState {
            current: (self.viscous_friction * voltage + self.back_emf_constant * load_torque) / den,
            speed: (self.torque_constant * voltage - self.resistance * load_torque) / den,
        }
    }

    /// The motor's friction `B ω + C sgn_ε(ω)` with a smooth sign of half-width `epsilon`
    /// (rad/s; 0 for the hard sign): the model a rolling torque observer removes.
    ///
    /// ```
    /// use terrain_observer::MotorParams;
    /// let f = MotorParams::<f64>::platform_motor_1().friction(0.5);
    /// assert_eq!((f.viscous, f.coulomb, f.epsilon), (0.3711e-3, 0.01901, 0.5));
    /// approx::assert_relative_eq!(f.torque(2.0), 0.3711e-3 * 2.0 + 0.01901);
    /// ```
    pub fn friction(&self, epsilon: T) -> Friction<T> {
        Friction {
            viscous: self.viscous_friction,
            coulomb: self.coulomb_friction,
            epsilon,
        }
    }
}

/// The motor's state: armature current (A) and shaft speed (rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MotorState<T> {
    /// Armature current i, A.
    pub current: T,
    /// Shaft speed ω, rad/s (positive forward).
    pub speed: T,
}

impl<T: Real> MotorState<T> {
    /// The value whose finiteness tells whether the state may be committed:
    ///
    /// ```text
    /// check = i + ω          (finite exactly when both are, short of an overflow of the sum)
    /// ```
    ///
    /// Add it to other parts' check values and test the sum once per loop iteration.
    ///
    /// ```
    /// use terrain_observer::MotorState;
    /// assert_eq!(MotorState { current: 1.5, speed: 2.0 }.check_value(), 3.5);
    /// assert!(!MotorState { current: f64::NAN, speed: 2.0 }.check_value().is_finite());
    /// ```
    #[inline(always)]
    pub fn check_value(&self) -> T {
        self.current + self.speed
    }

    /// Whether [`check_value`](Self::check_value) is finite: the state may be committed.
    ///
    /// ```
    /// use terrain_observer::MotorState;
    /// assert!(MotorState { current: 1.5, speed: 2.0 }.is_finite());
    /// assert!(!MotorState { current: 0.0, speed: f64::INFINITY }.is_finite());
    /// ```
    #[inline(always)]
    pub fn is_finite(&self) -> bool {
        finite_fast(self.check_value())
    }
}

/// A PMDC motor discretised at a fixed sample time: the plant of a simulation.
///
/// ```text
/// [i, ω][k+1] = Ad [i, ω][k] + Bd [V, T_load][k]      (inputs held over the sample)
/// ```
///
/// ```
/// use terrain_observer::{Discretisation, Motor, MotorParams};
/// let mut m = Motor::new(MotorParams::<f64>::paper_motor_1(), 1e-4, Discretisation::ZeroOrderHold)?;
/// for _ in 0..2000 {
///     m.step(12.0, 0.05)?;
/// }
/// // 0.2 s: at its steady state (scipy: i = 1.48337 A, ω = 0.343334 rad/s)
/// approx::assert_relative_eq!(m.state().current, 1.4833710340753619, max_relative = 1e-9);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motor<T: Real> {
    params: Option<MotorParams<T>>,
    model: DiscreteStateSpace<T, 2, 2, 2>,
    /// [Ad | Bd] row by row, [a11, a12, b11, b12], [a21, a22, b21, b22]: a copy of `model`'s
    /// matrices (nalgebra keeps them column by column) laid out for the step; with the `fma`
    /// feature the vectoriser packs the column-major layout into a slower form (see
    /// `benches/README.md`)
    rows: [[T; 4]; 2],
    state: MotorState<T>,
}

/// [Ad | Bd] row by row.
fn rows<T: Real>(m: &DiscreteStateSpace<T, 2, 2, 2>) -> [[T; 4]; 2] {
    let (a, b) = (&m.a, &m.b);
    [[a.m11, a.m12, b.m11, b.m12], [a.m21, a.m22, b.m21, b.m22]]
}

impl<T: Real> Motor<T> {
    /// Validates `params`, discretises the model and starts at rest.
    ///
    /// # Errors
    /// Any error of [`MotorParams::validate`] or [`ContinuousStateSpace::discretise`]
    /// (a bad `sample_time`, or forward Euler with `Ts` too long for the motor's fastest pole).
    pub fn new(
        params: MotorParams<T>,
        sample_time: T,
        method: Discretisation,
    ) -> Result<Self, Error> {
        params.validate()?;
        let model = params.continuous().discretise(sample_time, method)?;
        Ok(Self {
            params: Some(params),
            rows: rows(&model),
            model,
            state: MotorState {
                current: T::zero(),
                speed: T::zero(),
            },
        })
    }

    /// A motor from given discrete matrices (from a datasheet tool, scipy's `cont2discrete`,
    /// or an identification), starting at rest; `model.method` is kept as a label of how
    /// they were obtained, and `Cd`, `Dd` are not used (the output is the state).
    ///
    /// ```text
    /// [i, ω][k+1] = Ad [i, ω][k] + Bd [V, T_load][k]      (i in A, ω in rad/s, V in V, T_load in N·m)
    /// ```
    ///
    /// ```
    /// use nalgebra::Matrix2;
    /// use terrain_observer::{DiscreteStateSpace, Discretisation, Motor};
    /// // Table 1 motor 1 at Ts = 1 ms, zero-order hold, as scipy's cont2discrete gives it
    /// let model = DiscreteStateSpace {
    ///     a: Matrix2::new(0.8539566052083747, -0.0016083509151334594, 0.13477609527136125, 0.5441833286415168),
    ///     b: Matrix2::new(0.018092824240482516, 0.0014970381676859335, 0.0014970381676859335, -1.2278028175522178),
    ///     c: Matrix2::identity(),
    ///     d: Matrix2::zeros(),
    ///     sample_time: 1e-3,
    ///     method: Discretisation::ZeroOrderHold,
    /// };
    /// let mut m = Motor::from_discrete(model)?;
    /// let s = m.step(12.0, 0.0)?;
    /// assert_eq!(s.current, 0.018092824240482516 * 12.0);
    /// assert!(m.params().is_none());
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::NonPositive`] or [`Error::NonFinite`] naming `"sample_time"`;
    /// [`Error::NonFinite`] naming `"Ad"` or `"Bd"`; [`Error::OutOfRange`] naming `"Ad"` when
    /// a pole of `Ad` lies on or outside the unit circle.
    pub fn from_discrete(model: DiscreteStateSpace<T, 2, 2, 2>) -> Result<Self, Error> {
        positive(model.sample_time, "sample_time")?;
        if !model.a.iter().all(|x| x.is_finite()) {
            return Err(Error::NonFinite { name: "Ad" });
        }
        if !model.b.iter().all(|x| x.is_finite()) {
            return Err(Error::NonFinite { name: "Bd" });
        }
        if !model.is_stable() {
            return Err(Error::OutOfRange {
                name: "Ad",
                expected: "its eigenvalues inside the unit circle (a stable motor)",
            });
        }
        Ok(Self {
            params: None,
            rows: rows(&model),
            model,
            state: MotorState {
                current: T::zero(),
                speed: T::zero(),
            },
        })
    }

    /// Advances one sample with voltage `voltage` (V) and load torque `load_torque` (N·m)
    /// held over it, and returns the new state: [`evaluate`](Self::evaluate), one check of
    /// [`MotorState::check_value`], then [`commit`](Self::commit).
    ///
    /// # Errors
    /// A non-finite input, or an input so large that the state would overflow, is refused
    /// with [`Error::NonFinite`] naming `"voltage"`, `"load_torque"` or `"state"`; the state
    /// is then unchanged.
    #[inline]
    pub fn step(&mut self, voltage: T, load_torque: T) -> Result<MotorState<T>, Error> {
        TwoPhase::step(self, &(voltage, load_torque))
    }

    /// The arithmetic of [`step`](Self::step) without its check and without changing the
    /// state: the state one sample on, for a loop that checks once per iteration.
    ///
    /// ```text
    /// [i, ω][k+1] = Ad [i, ω][k] + Bd [V, T_load][k]      (i in A, ω in rad/s, V in V, T_load in N·m)
    /// ```
    ///
    /// Contract: [`commit`](Self::commit) only a state whose terms are finite;
    /// [`MotorState::is_finite`] or a sum of [`MotorState::check_value`] with other parts'
    /// check values tells. Committing a non-finite state poisons the motor's state (every
    /// later step is refused until [`set_state`](Self::set_state) or [`reset`](Self::reset))
    /// but cannot cause undefined behaviour or a panic.
    ///
    /// ```
    /// use terrain_observer::{Discretisation, Motor, MotorParams};
    /// let mut m = Motor::new(MotorParams::<f64>::paper_motor_1(), 1e-3, Discretisation::ZeroOrderHold)?;
    /// let mut twin = m;
    /// let next = m.evaluate(12.0, 0.0);
    /// assert_eq!(m.state().current, 0.0); // not taken in yet
    /// assert!(next.is_finite());
    /// m.commit(&next);
    /// // the same bits as one step: from rest, i = Bd[0][0]·V
    /// assert_eq!(m.state(), twin.step(12.0, 0.0)?);
    /// approx::assert_relative_eq!(next.current, 0.018092824240482516 * 12.0, max_relative = 1e-12);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    #[inline(always)]
    pub fn evaluate(&self, voltage: T, load_torque: T) -> MotorState<T> {
        let [r1, r2] = &self.rows;
        let (x0, x1) = (self.state.current, self.state.speed);
        #[cfg(not(feature = "fma"))]
        let (i, w) = (
            (r1[0] * x0 + r1[1] * x1) + (r1[2] * voltage + r1[3] * load_torque),
            (r2[0] * x0 + r2[1] * x1) + (r2[2] * voltage + r2[3] * load_torque),
        );
        // fused: the input part first (off the state's chain), then the diagonal state term,
        // then the off-diagonal one: the state passes through at most two fused multiply-adds
        // per step, and where the vectoriser packs both rows into one register, the swap of
        // [i, ω] that the off-diagonal terms need feeds only the last of them
        #[cfg(feature = "fma")]
        let (i, w) = (
            mul_add(
                r1[1],
                x1,
                mul_add(r1[0], x0, mul_add(r1[2], voltage, r1[3] * load_torque)),
            ),
            mul_add(
                r2[0],
                x0,
                mul_add(r2[1], x1, mul_add(r2[2], voltage, r2[3] * load_torque)),
            ),
        );
        MotorState {
            current: i,
            speed: w,
        }
    }

    /// Takes in a state computed by [`evaluate`](Self::evaluate) on the current state:
    ///
    /// ```text
    /// [i, ω][k] ← next                                   (A, rad/s)
    /// ```
    ///
    /// Contract: commit only a state whose terms are finite ([`MotorState::is_finite`], or a
    /// sum of check values that is finite); a non-finite one poisons the state but cannot
    /// cause undefined behaviour or a panic. See [`evaluate`](Self::evaluate) for an example.
    #[inline(always)]
    pub fn commit(&mut self, next: &MotorState<T>) {
        self.state = *next;
    }

    /// The current state.
    pub fn state(&self) -> MotorState<T> {
        self.state
    }

    /// Sets the state (e.g. to start at a known speed).
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"current"` or `"speed"`; the state is then unchanged.
    pub fn set_state(&mut self, state: MotorState<T>) -> Result<(), Error> {
        finite(state.current, "current")?;
        finite(state.speed, "speed")?;
        self.state = state;
        Ok(())
    }

    /// Back to rest (zero current and speed).
    pub fn reset(&mut self) {
        self.state = MotorState {
            current: T::zero(),
            speed: T::zero(),
        };
    }

    /// The physical parameters it was built from; `None` for a motor built
    /// [`from_discrete`](Self::from_discrete) matrices.
    pub fn params(&self) -> Option<&MotorParams<T>> {
        self.params.as_ref()
    }

    /// The discrete model (Ad, Bd, Cd, Dd, Ts, method).
    pub fn model(&self) -> &DiscreteStateSpace<T, 2, 2, 2> {
        &self.model
    }

    /// The steady state for a constant `voltage` (V) and `load_torque` (N·m): the closed
    /// form of [`MotorParams::steady_state`] (which the discrete model's steady state equals
    /// for ZOH and Tustin), or for a motor built [`from_discrete`](Self::from_discrete)
    /// matrices the discrete one, `(I − Ad)⁻¹ Bd u` (which a stable `Ad` always has).
    pub fn steady_state(&self, voltage: T, load_torque: T) -> MotorState<T> {
        match &self.params {
            Some(p) => p.steady_state(voltage, load_torque),
            None => {
                let x = self
                    .model
                    .steady_state(&nalgebra::Vector2::new(voltage, load_torque))
                    .unwrap_or_else(|| nalgebra::Vector2::repeat(c(f64::NAN)));
                MotorState {
                    current: x[0],
                    speed: x[1],
                }
            }
        }
    }
}

/// The motor's step in [`TwoPhase`] form: input `(V, T_load)` (V, N·m), evaluation, output
/// and state all the next [`MotorState`].
///
/// ```text
/// [i, ω][k+1] = Ad [i, ω][k] + Bd [V, T_load][k];   check: i + ω finite
/// ```
///
/// ```
/// use terrain_observer::{Discretisation, Error, Motor, MotorParams, TwoPhase};
/// let m = Motor::new(MotorParams::<f64>::paper_motor_1(), 1e-3, Discretisation::ZeroOrderHold)?;
/// let next = m.compute(&(12.0, 0.0));
/// approx::assert_relative_eq!(next.current, 0.018092824240482516 * 12.0, max_relative = 1e-12);
/// assert_eq!(m.check(&(0.0, f64::NAN), &m.compute(&(0.0, f64::NAN))), Err(Error::NonFinite { name: "load_torque" }));
/// # Ok::<(), Error>(())
/// ```
impl<T: Real> TwoPhase for Motor<T> {
    type Input = (T, T);
    type Eval = MotorState<T>;
    type Output = MotorState<T>;
    type State = MotorState<T>;

    #[inline(always)]
    fn compute(&self, &(voltage, load_torque): &(T, T)) -> MotorState<T> {
        self.evaluate(voltage, load_torque)
    }

    #[inline(always)]
    fn check(&self, &(voltage, load_torque): &(T, T), next: &MotorState<T>) -> Result<(), Error> {
        // i + ω is finite exactly when both are (short of an overflow of the sum itself,
        // which is refused too): one test on the hot path
        if finite_fast(next.check_value()) {
            Ok(())
        } else {
            finite(voltage, "voltage")?;
            finite(load_torque, "load_torque")?;
            Err(Error::NonFinite { name: "state" })
        }
    }

    #[inline(always)]
    fn commit(&mut self, next: &MotorState<T>) {
        Motor::commit(self, next);
    }

    #[inline(always)]
    fn output(next: &MotorState<T>) -> MotorState<T> {
        *next
    }

    fn state(&self) -> MotorState<T> {
        self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn platform_motor_runs_at_a_useful_speed_at_twelve_volts() {
        let s = MotorParams::<f64>::platform_motor_1().steady_state(12.0, 0.0);
        assert!(s.speed > 82.0 && s.speed < 84.0, "{}", s.speed);
        let s = MotorParams::<f64>::paper_motor_1().steady_state(12.0, 0.0);
        assert!(s.speed < 0.5, "{}", s.speed);
    }

    #[test]
    fn a_non_finite_input_is_refused_by_name() {
        let mut m = Motor::new(
            MotorParams::<f64>::paper_motor_2(),
            1e-3,
            Discretisation::Tustin,
        )
        .unwrap();
        m.step(5.0, 0.0).unwrap();
        assert_eq!(
            m.step(f64::NAN, 0.0),
            Err(Error::NonFinite { name: "voltage" })
        );
        assert_eq!(
            m.step(1.0, f64::NEG_INFINITY),
            Err(Error::NonFinite {
                name: "load_torque"
            })
        );
    }

    #[test]
    fn friction_opposes_motion_on_both_sides() {
        let p = MotorParams::<f64>::paper_motor_1();
        let f = p.friction(0.01);
        assert!(f.torque(2.0) > 0.0);
        assert!(f.torque(-2.0) < 0.0);
        assert_eq!(f.torque(0.0), 0.0);
        let coulomb = Friction { viscous: 0.0, ..f };
        assert_relative_eq!(coulomb.torque(0.005), 0.5 * 0.01901);
        assert_eq!(coulomb.torque(0.02), 0.01901);
    }

    #[test]
    fn reset_and_set_state_round_trip() {
        let mut m = Motor::new(
            MotorParams::<f32>::paper_motor_1(),
            1e-3,
            Discretisation::ZeroOrderHold,
        )
        .unwrap();
        let s = MotorState {
            current: 1.0,
            speed: 2.0,
        };
        m.set_state(s).unwrap();
        assert_eq!(m.state(), s);
        assert_eq!(
            m.set_state(MotorState {
                current: f32::NAN,
                speed: 0.0
            }),
            Err(Error::NonFinite { name: "current" })
        );
        m.reset();
        assert_eq!(m.state(), MotorState::default());
    }

    #[test]
    fn a_motor_from_its_own_discrete_matrices_steps_bit_for_bit_like_it() {
        let p = MotorParams::<f64>::platform_motor_1();
        let mut a = Motor::new(p, 1e-3, Discretisation::ZeroOrderHold).unwrap();
        let mut b = Motor::from_discrete(*a.model()).unwrap();
        for k in 0..200 {
            let v = if k < 100 { 12.0 } else { -6.0 };
            assert_eq!(a.step(v, 0.01).unwrap(), b.step(v, 0.01).unwrap());
        }
        assert!(b.params().is_none());
        // the discrete steady state equals the closed form for ZOH
        let (sa, sb) = (a.steady_state(12.0, 0.01), b.steady_state(12.0, 0.01));
        assert_relative_eq!(sa.current, sb.current, max_relative = 1e-9);
        assert_relative_eq!(sa.speed, sb.speed, max_relative = 1e-9);
    }

    #[test]
    fn given_matrices_that_are_unstable_or_not_finite_are_refused_by_name() {
        let good = *Motor::new(
            MotorParams::<f64>::platform_motor_1(),
            1e-3,
            Discretisation::ZeroOrderHold,
        )
        .unwrap()
        .model();
        let mut unstable = good;
        unstable.a[(1, 1)] = 1.5;
        assert!(matches!(
            Motor::from_discrete(unstable),
            Err(Error::OutOfRange { name: "Ad", .. })
        ));
        let mut nan = good;
        nan.b[(0, 1)] = f64::NAN;
        assert_eq!(
            Motor::from_discrete(nan),
            Err(Error::NonFinite { name: "Bd" })
        );
        let mut ts = good;
        ts.sample_time = 0.0;
        assert_eq!(
            Motor::from_discrete(ts),
            Err(Error::NonPositive {
                name: "sample_time"
            })
        );
    }
}

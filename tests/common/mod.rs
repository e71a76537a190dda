//! What several integration tests share.

/// The simulator's sand and cement curves (`sim::ground::slip_params`), written out: this
/// test builds without the simulator.
pub fn sand_and_cement<T: terrain_observer::Real>() -> terrain_observer::SlipParams<T> {
    terrain_observer::SlipParams::<f64> {
        loose: terrain_observer::TractionCurve { c1: 0.56, c2: 4.0 },
        firm: terrain_observer::TractionCurve {
            c1: 0.84,
            c2: 25.168,
        },
        firm_resistance: 0.015,
        max_slip: 0.5,
    }
    .map(nalgebra::convert)
}

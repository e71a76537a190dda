//! Which surface each wheel is on: a terrain map of the plane.

use super::ground::Ground;

/// Where the surfaces are. A wheel's contact point `(x, y)` (m, world frame, the desired line
/// is the x axis, left is +y) is looked up at every plant sub-step.
pub trait TerrainMap {
    /// The surface at `(x, y)`.
    fn ground_at(&self, x: f64, y: f64) -> &Ground;
}

/// The same surface everywhere.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Uniform(pub Ground);

impl TerrainMap for Uniform {
    fn ground_at(&self, _x: f64, _y: f64) -> &Ground {
        &self.0
    }
}

/// A patch of `patch` over `base`: the region `x_from ≤ x < x_to`, `y_from ≤ y < y_to`.
///
/// ```
/// use terrain_observer::sim::{Ground, Patch, TerrainMap};
/// // sand under the left wheel (left of the line) from x = 0.5 m to 3.5 m
/// let map = Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.5, 3.5);
/// assert_eq!(map.ground_at(1.0, 0.1).name, "sand");
/// assert_eq!(map.ground_at(1.0, -0.1).name, "cement");
/// assert_eq!(map.ground_at(4.0, 0.1).name, "cement");
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Patch {
    /// The surface outside the patch.
    pub base: Ground,
    /// The surface inside.
    pub patch: Ground,
    /// Start of the patch along x, m.
    pub x_from: f64,
    /// End of the patch along x, m.
    pub x_to: f64,
    /// Lower y edge, m.
    pub y_from: f64,
    /// Upper y edge, m.
    pub y_to: f64,
}

impl Patch {
    /// `strip` on the left of the line (y ≥ 0) from `x_from` to `x_to`: under the left wheel
    /// of a robot that keeps the line.
    pub fn left_strip(base: Ground, strip: Ground, x_from: f64, x_to: f64) -> Self {
        Self {
            base,
            patch: strip,
            x_from,
            x_to,
            y_from: 0.0,
            y_to: f64::INFINITY,
        }
    }

    /// The mirror: `strip` on the right of the line (y < 0).
    pub fn right_strip(base: Ground, strip: Ground, x_from: f64, x_to: f64) -> Self {
        Self {
            base,
            patch: strip,
            x_from,
            x_to,
            y_from: f64::NEG_INFINITY,
            y_to: 0.0,
        }
    }

    /// A whole-run split: `left` everywhere left of the line, `right` right of it.
    pub fn split(left: Ground, right: Ground) -> Self {
        Self {
            base: right,
            patch: left,
            x_from: f64::NEG_INFINITY,
            x_to: f64::INFINITY,
            y_from: 0.0,
            y_to: f64::INFINITY,
        }
    }
}

impl TerrainMap for Patch {
    fn ground_at(&self, x: f64, y: f64) -> &Ground {
        if x >= self.x_from && x < self.x_to && y >= self.y_from && y < self.y_to {
            &self.patch
        } else {
            &self.base
        }
    }
}

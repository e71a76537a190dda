//! What the sand/cement and replay examples share: the parameters file and the figures' font
//! and axis ranges (a module of both examples, not an example of its own).

#![allow(dead_code)] // each example uses what it needs

use std::fs;
use std::path::Path;

use plotters::style::FontStyle;
use terrain_observer::DriveParams;

/// A parameters file: `DriveParams<f64>` as JSON, validated.
pub fn load_params(path: &Path) -> Result<DriveParams<f64>, String> {
    let text =
        fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let p: DriveParams<f64> = serde_json::from_str(&text)
        .map_err(|e| format!("{} is not a parameters file: {e}", path.display()))?;
    p.validate()
        .map_err(|e| format!("{}: refused setting: {e}", path.display()))?;
    Ok(p)
}

/// Registers DejaVu Sans, embedded by the `dejavu` crate, as plotters' "sans-serif", so the
/// figures do not depend on the machine's fonts.
pub fn register_font() -> Result<(), &'static str> {
    plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
        .map_err(|_| "the embedded DejaVu Sans font could not be parsed")
}

/// The range of `values` with 5 % of it as a margin on each side.
pub fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::MAX, f64::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let pad = 0.05 * (hi - lo).max(1e-9);
    (lo - pad, hi + pad)
}

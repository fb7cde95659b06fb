//! Unit-carrying scalar types used at API boundaries, so that a rate cannot be passed where a
//! duration is expected. Arrays of samples stay plain `f64`/`Vec3` with the unit documented on
//! the field.

use serde::{Deserialize, Serialize};

/// A frequency in hertz.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Default, Serialize, Deserialize)]
pub struct Hz(pub f64);

/// A time or duration in seconds.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Default, Serialize, Deserialize)]
pub struct Seconds(pub f64);

/// A force in newtons.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Default, Serialize, Deserialize)]
pub struct Newtons(pub f64);

/// A mass in kilograms.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Default, Serialize, Deserialize)]
pub struct Kilograms(pub f64);

/// A length in metres.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Default, Serialize, Deserialize)]
pub struct Metres(pub f64);

impl Seconds {
    /// Nanoseconds, rounded to the nearest integer (negative times saturate at `i64::MIN`).
    pub fn as_nanos(self) -> i64 {
        (self.0 * 1e9).round() as i64
    }
}

/// Scale factor from a length unit string (as found in C3D POINT:UNITS, TRC headers, CSV unit
/// rows) to metres. `None` for strings that are not a length unit.
pub fn length_scale(unit: &str) -> Option<f64> {
    let u: String = unit.trim().to_ascii_lowercase().chars().filter(|c| !c.is_whitespace()).collect();
    match u.as_str() {
        "mm" | "millimeter" | "millimeters" | "millimetre" | "millimetres" => Some(1e-3),
        "cm" | "centimeter" | "centimeters" | "centimetre" | "centimetres" => Some(1e-2),
        // "mete" is "meters" truncated to a 4-character C3D string (c3d.org sample15).
        "m" | "mete" | "meter" | "meters" | "metre" | "metres" => Some(1.0),
        "in" | "inch" | "inches" => Some(0.0254),
        "ft" | "feet" => Some(0.3048),
        _ => None,
    }
}

/// Scale factor to N·m from a moment unit string (`Nmm`, `N.mm`, `ntmm`, `Nm`, `N-M`, …), with
/// any `/kg` suffix kept aside: returns (scale, per_kg).
pub fn moment_scale(unit: &str) -> Option<(f64, bool)> {
    let u: String = unit.trim().to_ascii_lowercase().chars().filter(|c| !c.is_whitespace()).collect();
    let (base, per_kg) = match u.strip_suffix("/kg") {
        Some(b) => (b.to_string(), true),
        None => (u, false),
    };
    let base: String = base.chars().filter(|c| !matches!(c, '.' | '-' | '*' | '·')).collect();
    let scale = match base.as_str() {
        "nmm" | "ntmm" => 1e-3,
        "nm" | "ntm" => 1.0,
        "ncm" => 1e-2,
        _ => return None,
    };
    Some((scale, per_kg))
}

/// Normalises a unit string for display (`nt` → `N`, `ntmm` → `N.mm`, Latin-1 squares, …).
pub fn normalise_unit(unit: &str) -> String {
    let t = unit.trim();
    match t.to_ascii_lowercase().as_str() {
        "nt" | "newtons" | "newton" => "N".to_string(),
        "ntmm" | "nmm" | "n.mm" | "n-mm" => "N.mm".to_string(),
        "nm" | "n-m" | "n.m" => "N.m".to_string(),
        "volts" | "volt" => "V".to_string(),
        _ => t.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn length_units() {
        assert_eq!(length_scale("mm"), Some(1e-3));
        assert_eq!(length_scale(" m "), Some(1.0));
        assert_eq!(length_scale("mete"), Some(1.0));
        assert_eq!(length_scale("deg"), None);
    }

    #[test]
    fn moment_units() {
        assert_eq!(moment_scale("Nmm"), Some((1e-3, false)));
        assert_eq!(moment_scale("N.mm/kg"), Some((1e-3, true)));
        assert_eq!(moment_scale("N-M"), Some((1.0, false)));
        assert_eq!(moment_scale("ntmm"), Some((1e-3, false)));
        assert_eq!(moment_scale("V"), None);
    }
}

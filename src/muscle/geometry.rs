//! Musculotendon geometry from a validated model (METHODS.md §5 step 2, issue 14): per model
//! muscle a polynomial surrogate `l_MT(q)` of the coordinates it crosses, fitted to the model's
//! own path lengths (wrapping included) by `scripts/opensim-geometry.py` (van den Bogert et al.
//! 2013; Falisse et al. 2019), and moment arms `r_j(q) = −∂l_MT/∂q_j` of the same polynomial
//! (OpenSim's convention: positive when tension increases the coordinate).
//!
//! The tables live in `models/opensim/` (JSON, lengths in m, coordinates in rad in the model's
//! own convention, e.g. Rajagopal's `knee_angle_r` is positive in flexion). Each states the model
//! and OpenSim version, the coordinate ranges sampled, the fit errors, and per muscle the
//! Hill parameters of the same model (F_max, l0, ls, α0).
//!
//! **Validity.** A table with a non-finite number, a coordinate without a range, terms that do
//! not match the coordinates, or a muscle asked for that it lacks is refused with the file, the
//! muscle and the field or coordinate named. A posture outside the fitted ranges is never
//! extrapolated: [`ModelMuscle::evaluate`] returns [`Evaluation::OutOfRange`] naming the
//! coordinate, and [`ModelMuscle::check_coverage`] turns a trial's worst excursion into a
//! [`GeometryError::RangeNotCovering`].

use std::collections::BTreeMap;
#[cfg(test)]
use std::path::Path;

use serde::Deserialize;

/// The Rajagopal 2016 lower-limb table (right side; the left is its mirror).
pub const RAJAGOPAL2016: &str = include_str!("../../models/opensim/rajagopal2016-geometry.json");
/// The arm26 table (biceps, triceps, brachialis).
pub const ARM26: &str = include_str!("../../models/opensim/arm26-geometry.json");
/// Names the built-in tables are reported under.
pub const RAJAGOPAL2016_NAME: &str = "models/opensim/rajagopal2016-geometry.json";
pub const ARM26_NAME: &str = "models/opensim/arm26-geometry.json";

/// Why a geometry table or a trial's coordinates cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GeometryError {
    #[error("{file}: {message}")]
    Read { file: String, message: String },
    #[error("{file}: muscle {muscle}: {field} is not a finite number ({value})")]
    NotFinite { file: String, muscle: String, field: String, value: f64 },
    #[error("{file}: muscle {muscle}: coordinate {coordinate} has no range in coordinate_ranges_rad")]
    UnknownCoordinate { file: String, muscle: String, coordinate: String },
    #[error("{file}: muscle {muscle}: {message}")]
    Terms { file: String, muscle: String, message: String },
    #[error("{file}: muscle {muscle} is not in the table")]
    MissingMuscle { file: String, muscle: String },
    #[error(
        "{file}: muscle {muscle}: coordinate {coordinate} reaches {reached:.4} rad on {frames} frames, outside the fitted range [{low:.4}, {high:.4}] rad (those frames are invalid)"
    )]
    RangeNotCovering {
        file: String,
        muscle: String,
        coordinate: String,
        low: f64,
        high: f64,
        reached: f64,
        frames: usize,
    },
}

/// A number that may be written as a bare `NaN`/`Infinity` (Python's `json`) or `null`: read as
/// NaN/∞ so that the check names the muscle and the field instead of failing as bad JSON.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(from = "Option<f64>")]
struct Num(f64);

impl From<Option<f64>> for Num {
    fn from(v: Option<f64>) -> Self {
        Num(v.unwrap_or(f64::NAN))
    }
}

/// `text` with the bare tokens `NaN`, `Infinity`, `-Infinity` outside strings replaced by `null`.
fn non_finite_to_null(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut in_string = false;
    let mut escaped = false;
    let mut rest = text;
    while let Some(c) = rest.chars().next() {
        if in_string {
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_string = false;
            }
        } else if c == '"' {
            in_string = true;
        } else if let Some(token) = ["-Infinity", "Infinity", "NaN"].iter().find(|t| rest.starts_with(**t)) {
            out.push_str("null");
            rest = &rest[token.len()..];
            continue;
        }
        out.push(c);
        rest = &rest[c.len_utf8()..];
    }
    out
}

#[derive(Debug, Deserialize)]
struct FileTable {
    model: String,
    opensim_version: String,
    mass_kg: Num,
    coordinate_ranges_rad: BTreeMap<String, [Num; 2]>,
    segment_lengths_m: BTreeMap<String, Num>,
    muscles: Vec<FileMuscle>,
}

#[derive(Debug, Deserialize)]
struct FileMuscle {
    name: String,
    max_isometric_force_n: Num,
    optimal_fiber_length_m: Num,
    tendon_slack_length_m: Num,
    pennation_angle_at_optimal_rad: Num,
    #[serde(default)]
    segments: Vec<String>,
    coordinates: Vec<String>,
    terms: Vec<Vec<u8>>,
    coefficients: Vec<Num>,
    holdout_rms_m: Num,
    #[serde(default)]
    moment_arm_rms_m: BTreeMap<String, Num>,
}

/// A multivariate polynomial `Σ_k c_k Π_j q_j^{e_kj}`.
#[derive(Debug, Clone, PartialEq)]
pub struct Polynomial {
    /// Exponents, one row per term, one column per coordinate.
    pub terms: Vec<Vec<u8>>,
    pub coefficients: Vec<f64>,
}

impl Polynomial {
    /// The value at `q` and the gradient `∂/∂q_j` written into `gradient` (same length as `q`).
    ///
    /// Each power `q_j^e` is computed once per call (`powi`, as the terms used it) into a table,
    /// and every term and derivative multiplies the same factors in the same order as a
    /// `powi` per factor did: the same bits, for a fraction of the work (the `powi` calls were
    /// a fifth of `process` on a biomechZoo walk, issue #19).
    pub fn value_and_gradient(&self, q: &[f64], gradient: &mut [f64]) -> f64 {
        gradient.iter_mut().for_each(|g| *g = 0.0);
        let degree = self.terms.iter().flatten().copied().max().map_or(0, usize::from);
        let stride = degree + 1;
        let powers: Vec<f64> = q.iter().flat_map(|qj| (0..=degree).map(|e| qj.powi(e as i32))).collect();
        let power = |k: usize, e: u8| powers[k * stride + usize::from(e)];
        let mut value = 0.0;
        for (e, c) in self.terms.iter().zip(&self.coefficients) {
            let mut product = *c;
            for (k, ej) in e.iter().enumerate().take(q.len()) {
                product *= power(k, *ej);
            }
            value += product;
            for (j, ej) in e.iter().enumerate() {
                if *ej == 0 {
                    continue;
                }
                let mut d = c * f64::from(*ej);
                for (k, ek) in e.iter().enumerate().take(q.len()) {
                    let p = if k == j { ek - 1 } else { *ek };
                    d *= power(k, p);
                }
                gradient[j] += d;
            }
        }
        value
    }

    /// The value alone, as [`Self::value_and_gradient`] computes it (the same products in the
    /// same order: the same bits), without the derivatives: l_MT per frame needs no moment arms,
    /// and the gradient was most of the work (issue #19).
    pub fn value(&self, q: &[f64]) -> f64 {
        let degree = self.terms.iter().flatten().copied().max().map_or(0, usize::from);
        let stride = degree + 1;
        let mut powers = [0.0; 64];
        let heap: Vec<f64>;
        let powers: &[f64] = if q.len() * stride <= powers.len() {
            for (k, qj) in q.iter().enumerate() {
                for e in 0..=degree {
                    powers[k * stride + e] = qj.powi(e as i32);
                }
            }
            &powers[..q.len() * stride]
        } else {
            heap = q.iter().flat_map(|qj| (0..=degree).map(|e| qj.powi(e as i32))).collect();
            &heap
        };
        let mut value = 0.0;
        for (e, c) in self.terms.iter().zip(&self.coefficients) {
            let mut product = *c;
            for (k, ej) in e.iter().enumerate().take(q.len()) {
                product *= powers[k * stride + usize::from(*ej)];
            }
            value += product;
        }
        value
    }
}

/// One muscle of the model.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelMuscle {
    pub name: String,
    /// Maximum isometric force of the model (N).
    pub f_max: f64,
    /// Optimal fibre length l0 (m).
    pub optimal_fibre_length: f64,
    /// Tendon slack length ls (m).
    pub tendon_slack_length: f64,
    /// Pennation at optimal fibre length α0 (rad).
    pub pennation: f64,
    /// Our segments (`thigh`, `shank`, `upper_arm`, `forearm`) its path runs on, for scaling.
    pub segments: Vec<String>,
    /// The coordinates it crosses (model names), in polynomial order.
    pub coordinates: Vec<String>,
    /// Fitted range of each coordinate (rad), same order.
    pub ranges: Vec<(f64, f64)>,
    pub polynomial: Polynomial,
    /// RMS error of the length on held-out postures (m).
    pub holdout_rms: f64,
    /// RMS error of each moment arm on held-out postures (m), by coordinate.
    pub moment_arm_rms: BTreeMap<String, f64>,
}

/// What [`ModelMuscle::evaluate`] found at one posture.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Evaluation {
    /// l_MT (m) — the moment arms were written into the caller's slice.
    Length(f64),
    /// Coordinate index `coordinate` is outside its fitted range (or not finite).
    OutOfRange { coordinate: usize },
}

impl ModelMuscle {
    /// l_MT (m) at `q` (rad, one per [`Self::coordinates`], model convention) and the moment arms
    /// `r_j = −∂l_MT/∂q_j` (m) into `arms`; out of the fitted range: nothing is extrapolated.
    pub fn evaluate(&self, q: &[f64], arms: &mut [f64]) -> Evaluation {
        for (j, (v, (lo, hi))) in q.iter().zip(&self.ranges).enumerate() {
            if !(v.is_finite() && *v >= *lo && *v <= *hi) {
                return Evaluation::OutOfRange { coordinate: j };
            }
        }
        let l = self.polynomial.value_and_gradient(q, arms);
        arms.iter_mut().for_each(|a| *a = -*a);
        Evaluation::Length(l)
    }

    /// l_MT (m) at `q` as [`Self::evaluate`] gives it (the same bits), without the moment arms.
    pub fn length(&self, q: &[f64]) -> Evaluation {
        for (j, (v, (lo, hi))) in q.iter().zip(&self.ranges).enumerate() {
            if !(v.is_finite() && *v >= *lo && *v <= *hi) {
                return Evaluation::OutOfRange { coordinate: j };
            }
        }
        Evaluation::Length(self.polynomial.value(q))
    }

    /// Error naming `file`, this muscle and the first coordinate whose values (rad, per frame,
    /// `coordinates[j][f]`; NaN frames ignored) leave the fitted range, with the worst value.
    pub fn check_coverage(&self, file: &str, coordinates: &[Vec<f64>]) -> Result<(), GeometryError> {
        for (j, values) in coordinates.iter().enumerate() {
            let Some(&(low, high)) = self.ranges.get(j) else { continue };
            let outside: Vec<f64> =
                values.iter().copied().filter(|v| v.is_finite() && (*v < low || *v > high)).collect();
            if let Some(reached) = outside.iter().copied().max_by(|a, b| {
                let d = |v: f64| (low - v).max(v - high);
                d(*a).total_cmp(&d(*b))
            }) {
                return Err(GeometryError::RangeNotCovering {
                    file: file.to_string(),
                    muscle: self.name.clone(),
                    coordinate: self.coordinates[j].clone(),
                    low,
                    high,
                    reached,
                    frames: outside.len(),
                });
            }
        }
        Ok(())
    }
}

/// A model's geometry table.
#[derive(Debug, Clone, PartialEq)]
pub struct GeometryTable {
    /// Where it was read from (for messages).
    pub file: String,
    pub model: String,
    pub opensim_version: String,
    /// Total mass of the model (kg), the reference for scaling forces.
    pub mass_kg: f64,
    /// Segment lengths of the model at its default posture (m), the reference for scaling lengths.
    pub segment_lengths: BTreeMap<String, f64>,
    pub muscles: Vec<ModelMuscle>,
}

impl GeometryTable {
    /// Parse a table from JSON text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, GeometryError> {
        let raw: FileTable = serde_json::from_str(&non_finite_to_null(text))
            .map_err(|e| GeometryError::Read { file: file.into(), message: e.to_string() })?;
        let table_err = |field: &str, value: f64| GeometryError::NotFinite {
            file: file.into(),
            muscle: "(table)".into(),
            field: field.into(),
            value,
        };
        let mass_kg = raw.mass_kg.0;
        if !(mass_kg.is_finite() && mass_kg > 0.0) {
            return Err(table_err("mass_kg", mass_kg));
        }
        let mut segment_lengths = BTreeMap::new();
        for (name, Num(l)) in raw.segment_lengths_m {
            if !(l.is_finite() && l > 0.0) {
                return Err(table_err(&format!("segment_lengths_m.{name}"), l));
            }
            segment_lengths.insert(name, l);
        }
        let mut muscles = Vec::with_capacity(raw.muscles.len());
        for m in raw.muscles {
            let not_finite = |field: &str, value: f64| GeometryError::NotFinite {
                file: file.into(),
                muscle: m.name.clone(),
                field: field.into(),
                value,
            };
            for (field, v) in [
                ("max_isometric_force_n", m.max_isometric_force_n.0),
                ("optimal_fiber_length_m", m.optimal_fiber_length_m.0),
                ("tendon_slack_length_m", m.tendon_slack_length_m.0),
                ("pennation_angle_at_optimal_rad", m.pennation_angle_at_optimal_rad.0),
                ("holdout_rms_m", m.holdout_rms_m.0),
            ] {
                if !v.is_finite() || (field != "pennation_angle_at_optimal_rad" && v <= 0.0 && field != "holdout_rms_m")
                {
                    return Err(not_finite(field, v));
                }
            }
            if let Some((k, c)) = m.coefficients.iter().enumerate().find(|(_, c)| !c.0.is_finite()) {
                return Err(not_finite(&format!("coefficients[{k}]"), c.0));
            }
            let terms_err =
                |message: String| GeometryError::Terms { file: file.into(), muscle: m.name.clone(), message };
            if m.terms.len() != m.coefficients.len() || m.terms.is_empty() {
                return Err(terms_err(format!("{} terms but {} coefficients", m.terms.len(), m.coefficients.len())));
            }
            if let Some(t) = m.terms.iter().find(|t| t.len() != m.coordinates.len()) {
                return Err(terms_err(format!(
                    "a term has {} exponents for {} coordinates",
                    t.len(),
                    m.coordinates.len()
                )));
            }
            let mut ranges = Vec::with_capacity(m.coordinates.len());
            for c in &m.coordinates {
                match raw.coordinate_ranges_rad.get(c) {
                    Some([Num(lo), Num(hi)]) if lo.is_finite() && hi.is_finite() && lo < hi => ranges.push((*lo, *hi)),
                    Some([Num(lo), Num(hi)]) => {
                        let bad = if lo.is_finite() { *hi } else { *lo };
                        return Err(not_finite(&format!("coordinate_ranges_rad.{c} (low < high, both finite)"), bad));
                    }
                    None => {
                        return Err(GeometryError::UnknownCoordinate {
                            file: file.into(),
                            muscle: m.name.clone(),
                            coordinate: c.clone(),
                        });
                    }
                }
            }
            muscles.push(ModelMuscle {
                name: m.name,
                f_max: m.max_isometric_force_n.0,
                optimal_fibre_length: m.optimal_fiber_length_m.0,
                tendon_slack_length: m.tendon_slack_length_m.0,
                pennation: m.pennation_angle_at_optimal_rad.0,
                segments: m.segments,
                coordinates: m.coordinates,
                ranges,
                polynomial: Polynomial { terms: m.terms, coefficients: m.coefficients.iter().map(|c| c.0).collect() },
                holdout_rms: m.holdout_rms_m.0,
                moment_arm_rms: m.moment_arm_rms_m.into_iter().map(|(k, v)| (k, v.0)).collect(),
            });
        }
        Ok(Self {
            file: file.into(),
            model: raw.model,
            opensim_version: raw.opensim_version,
            mass_kg,
            segment_lengths,
            muscles,
        })
    }

    /// Read a table file.
    #[cfg(test)]
    pub fn read(path: &Path) -> Result<Self, GeometryError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| GeometryError::Read { file: file.clone(), message: e.to_string() })?;
        Self::parse(&text, &file)
    }

    /// The built-in Rajagopal 2016 table.
    pub fn rajagopal2016() -> Result<Self, GeometryError> {
        Self::parse(RAJAGOPAL2016, RAJAGOPAL2016_NAME)
    }

    /// The built-in arm26 table.
    pub fn arm26() -> Result<Self, GeometryError> {
        Self::parse(ARM26, ARM26_NAME)
    }

    /// The muscle called `name`, or an error naming the file and the muscle.
    pub fn muscle(&self, name: &str) -> Result<&ModelMuscle, GeometryError> {
        self.muscles
            .iter()
            .find(|m| m.name == name)
            .ok_or_else(|| GeometryError::MissingMuscle { file: self.file.clone(), muscle: name.into() })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polynomial_value_and_gradient() {
        // p = 1 + 2 x + 3 x y² ; ∂x = 2 + 3 y², ∂y = 6 x y.
        let p = Polynomial { terms: vec![vec![0, 0], vec![1, 0], vec![1, 2]], coefficients: vec![1.0, 2.0, 3.0] };
        let mut g = [0.0; 2];
        let v = p.value_and_gradient(&[0.5, -2.0], &mut g);
        assert!((v - (1.0 + 1.0 + 3.0 * 0.5 * 4.0)).abs() < 1e-12);
        assert!((g[0] - (2.0 + 12.0)).abs() < 1e-12 && (g[1] - (6.0 * 0.5 * -2.0)).abs() < 1e-12);
    }

    /// `length` (value only) gives the same bits as `evaluate` (value and moment arms) for every
    /// muscle of the built-in tables over a grid of each fitted range, and the same verdict out of
    /// range.
    #[test]
    fn length_alone_is_bitwise_the_evaluated_length() {
        for t in [GeometryTable::rajagopal2016().unwrap(), GeometryTable::arm26().unwrap()] {
            for m in &t.muscles {
                let mut arms = vec![0.0; m.ranges.len()];
                for step in 0..=20 {
                    let q: Vec<f64> = m
                        .ranges
                        .iter()
                        .enumerate()
                        .map(|(j, (a, b))| a + (b - a) * (((step * (j + 3)) % 21) as f64 / 20.0))
                        .collect();
                    match (m.evaluate(&q, &mut arms), m.length(&q)) {
                        (Evaluation::Length(a), Evaluation::Length(b)) => {
                            assert_eq!(a.to_bits(), b.to_bits(), "{} at {q:?}", m.name)
                        }
                        other => panic!("{} at {q:?}: {other:?}", m.name),
                    }
                }
                let mut far: Vec<f64> = m.ranges.iter().map(|(a, b)| 0.5 * (a + b)).collect();
                far[0] = m.ranges[0].1 + 0.01;
                assert_eq!(m.length(&far), Evaluation::OutOfRange { coordinate: 0 });
            }
        }
    }

    #[test]
    fn bare_non_finite_tokens_become_null_outside_strings() {
        assert_eq!(
            non_finite_to_null(r#"{"a": NaN, "NaN": [-Infinity, Infinity]}"#),
            r#"{"a": null, "NaN": [null, null]}"#
        );
    }

    #[test]
    fn built_in_tables_parse_and_stay_in_range() {
        for t in [GeometryTable::rajagopal2016().unwrap(), GeometryTable::arm26().unwrap()] {
            assert!(!t.muscles.is_empty());
            for m in &t.muscles {
                let q: Vec<f64> = m.ranges.iter().map(|(a, b)| 0.5 * (a + b)).collect();
                let mut arms = vec![0.0; q.len()];
                let Evaluation::Length(l) = m.evaluate(&q, &mut arms) else {
                    panic!("{} mid-range out of range", m.name)
                };
                assert!(l > 0.02 && l < 0.7, "{} {l}", m.name);
                let mut far = q.clone();
                far[0] = m.ranges[0].1 + 0.01;
                assert_eq!(m.evaluate(&far, &mut arms), Evaluation::OutOfRange { coordinate: 0 });
            }
        }
    }
}

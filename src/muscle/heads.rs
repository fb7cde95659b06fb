//! The model muscles (heads) behind each muscle of our limb models, their coordinates in our
//! joint angles, and their scaling to the subject (issue 14; [`crate::muscle::geometry`]).
//!
//! | ours | model muscles | table |
//! |---|---|---|
//! | GMAX | glmax1, glmax2, glmax3 | Rajagopal 2016 |
//! | IL | iliacus, psoas | Rajagopal 2016 |
//! | BFSH | bfsh | Rajagopal 2016 |
//! | VAS | vasint, vaslat, vasmed | Rajagopal 2016 |
//! | SM | semimem | Rajagopal 2016 |
//! | RF | recfem | Rajagopal 2016 |
//! | SOL | soleus | Rajagopal 2016 |
//! | TA | tibant | Rajagopal 2016 |
//! | GAS | gasmed, gaslat | Rajagopal 2016 |
//! | Br | BRA | arm26 |
//! | Tla | TRIlat | arm26 |
//! | Blo | BIClong | arm26 |
//! | Tlo | TRIlong | arm26 |
//! | Da, Dp | none: constant moment arms of [`crate::muscle::params`] (MoBL-ARMS) | — |
//! | E5 | none (placeholder, no activation) | — |
//!
//! The tables hold the right side; the left uses the same polynomials (the model's left side is
//! the mirror of its right) with the left joint angles.
//!
//! **Coordinates**: the model's own ([`crate::muscle::coordinates`]: pelvis placed on the
//! ASIS/PSIS markers, femur and tibia on our thigh and shank, the walker knee's axis), not our
//! joint angles, whose pelvis segment leans ~30° from the model's. [`coordinate_source`] says
//! only which of our joints a model coordinate belongs to.
//!
//! **Scaling to the subject.** Lengths (l_MT, moment arms, l0, ls) scale with the mean ratio of
//! the subject's segment lengths to the model's over the segments the muscle's path runs on
//! (thigh: hip–knee centres, shank: knee–ankle; upper arm: shoulder–elbow), as OpenSim's scaling
//! keeps l0/l_MT and ls/l_MT; forces scale with (body mass / model mass)^(2/3) (geometric
//! similarity: force ∝ cross-section), which brings the adult models' F_max down for the 20–50 kg
//! children of biomechZoo.

use crate::body::marker_model::SegmentFrames;
use crate::body::segments::Side;
use crate::muscle::curves::{ActiveCurve, PassiveCurve, TendonCurve};
use crate::muscle::geometry::{Evaluation, GeometryError, GeometryTable, ModelMuscle};
use crate::muscle::hill::{HillParams, InverseOptions, TendonCompliance, activation_from_force};
use crate::muscle::params::Joint;
use crate::signal::{FilterError, finite_median as median};
use crate::units::Hz;

/// Which built-in table a muscle's heads come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TableKind {
    Rajagopal2016,
    Arm26,
}

impl TableKind {
    /// The passive force–length curve the model's l0 and ls were set with: Rajagopal 2016's
    /// Millard 2012 muscles (strain 0.7 at F0, every muscle of the model), arm26's Thelen 2003
    /// muscles (ε0M 0.6, k_PE 4).
    pub fn passive_curve(self) -> PassiveCurve {
        match self {
            TableKind::Rajagopal2016 => PassiveCurve::Millard2012,
            TableKind::Arm26 => PassiveCurve::Thelen2003Arm26,
        }
    }

    /// The model's own active force–length and force–velocity curves: Rajagopal 2016's Millard
    /// 2012 curves ([`crate::muscle::millard`]); for arm26 (Thelen 2003 curves, not implemented)
    /// Delp 1990's stand in.
    pub fn active_curve(self) -> ActiveCurve {
        match self {
            TableKind::Rajagopal2016 => ActiveCurve::Millard2012,
            TableKind::Arm26 => ActiveCurve::Delp1990,
        }
    }

    /// The tendon curve of the model: Millard 2012's default (4.9 % strain at F0) for Rajagopal
    /// 2016 (its 6 heads with rigid tendons here, glmax1–3, iliacus, psoas and bfsh, get it too:
    /// their tendons are short), Delp 1990's for arm26 (3.3 %, the strain its Thelen tendons set).
    pub fn tendon_curve(self) -> TendonCurve {
        match self {
            TableKind::Rajagopal2016 => TendonCurve::Millard2012,
            TableKind::Arm26 => TendonCurve::Delp1990,
        }
    }
}

/// The model muscles of one of our muscles, `None` for those without one (Da, Dp, E5).
pub fn heads_of(name: &str) -> Option<(TableKind, &'static [&'static str])> {
    use TableKind::{Arm26, Rajagopal2016};
    let heads: (TableKind, &'static [&'static str]) = match name {
        "GMAX" => (Rajagopal2016, &["glmax1_r", "glmax2_r", "glmax3_r"]),
        "IL" => (Rajagopal2016, &["iliacus_r", "psoas_r"]),
        "BFSH" => (Rajagopal2016, &["bfsh_r"]),
        "VAS" => (Rajagopal2016, &["vasint_r", "vaslat_r", "vasmed_r"]),
        "SM" => (Rajagopal2016, &["semimem_r"]),
        "RF" => (Rajagopal2016, &["recfem_r"]),
        "SOL" => (Rajagopal2016, &["soleus_r"]),
        "TA" => (Rajagopal2016, &["tibant_r"]),
        "GAS" => (Rajagopal2016, &["gasmed_r", "gaslat_r"]),
        "Br" => (Arm26, &["BRA"]),
        "Tla" => (Arm26, &["TRIlat"]),
        "Blo" => (Arm26, &["BIClong"]),
        "Tlo" => (Arm26, &["TRIlong"]),
        _ => return None,
    };
    Some(heads)
}

/// Which of our joints (and Cardan component) a model coordinate belongs to, with the sign that
/// relates them roughly (the values come from [`crate::muscle::coordinates`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoordinateSource {
    pub joint: Joint,
    /// 0 = flexion (x), 1 = ab/adduction (y), 2 = axial rotation (z).
    pub component: usize,
    /// Multiplier on the right side.
    pub sign_right: f64,
    /// Multiplier on the left side.
    pub sign_left: f64,
}

/// The source of a model coordinate (side suffix ignored), `None` if we have no angle for it.
pub fn coordinate_source(model_coordinate: &str) -> Option<CoordinateSource> {
    let base = model_coordinate.strip_suffix("_r").unwrap_or(model_coordinate);
    let s =
        |joint, component, sign_right, sign_left| Some(CoordinateSource { joint, component, sign_right, sign_left });
    match base {
        "hip_flexion" => s(Joint::Hip, 0, 1.0, 1.0),
        "hip_adduction" => s(Joint::Hip, 1, 1.0, -1.0),
        "hip_rotation" => s(Joint::Hip, 2, 1.0, -1.0),
        "knee_angle" => s(Joint::Knee, 0, -1.0, -1.0),
        "ankle_angle" => s(Joint::Ankle, 0, 1.0, 1.0),
        "r_shoulder_elev" => s(Joint::Shoulder, 0, 1.0, 1.0),
        "r_elbow_flex" => s(Joint::Elbow, 0, 1.0, 1.0),
        _ => None,
    }
}

/// A model muscle scaled to a subject.
#[derive(Debug, Clone, PartialEq)]
pub struct ScaledHead {
    pub muscle: ModelMuscle,
    /// Length scale (subject / model).
    pub length_scale: f64,
    /// Force scale (subject / model).
    pub force_scale: f64,
    /// The table it came from (for messages).
    pub table_file: String,
    /// The model's passive force–length curve ([`TableKind::passive_curve`]).
    pub passive: PassiveCurve,
    /// The model's tendon curve ([`TableKind::tendon_curve`]).
    pub tendon: TendonCurve,
    /// The model's own active curves ([`TableKind::active_curve`]), used when
    /// [`HeadChoices::model_curves`] asks for them.
    pub active: ActiveCurve,
}

/// How the heads' Hill models are set up beyond their tables (the `activation` keys).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadChoices {
    /// v_max in l0 per second (`activation.max_velocity_factor`; Rajagopal 2016's muscles all
    /// leave OpenSim's default, 10).
    pub max_velocity_factor: f64,
    /// Each head's own model's active force–length and force–velocity curves
    /// ([`ScaledHead::active`]) instead of Delp 1990's (`activation.curve_set`).
    pub model_curves: bool,
    /// Which tendons are rigid (`activation.tendon`).
    pub tendon: TendonCompliance,
}

impl ScaledHead {
    /// Subject F_max (N).
    pub fn f_max(&self) -> f64 {
        self.muscle.f_max * self.force_scale
    }
}

/// Length ratio of a muscle from per-segment ratios (`segment`, subject/model); 1 where no
/// segment of the muscle has one. Returns the ratio and whether any segment was known.
pub fn length_scale(muscle: &ModelMuscle, ratio: &dyn Fn(&str) -> Option<f64>) -> (f64, bool) {
    let known: Vec<f64> =
        muscle.segments.iter().filter_map(|s| ratio(s)).filter(|r| r.is_finite() && *r > 0.0).collect();
    if known.is_empty() { (1.0, false) } else { (known.iter().sum::<f64>() / known.len() as f64, true) }
}

/// Force ratio (body mass / model mass)^(2/3); 1 when the body mass is unknown.
pub fn force_scale(body_mass_kg: Option<f64>, table: &GeometryTable) -> f64 {
    match body_mass_kg {
        Some(m) if m.is_finite() && m > 0.0 => (m / table.mass_kg).powf(2.0 / 3.0),
        _ => 1.0,
    }
}

/// The heads of `name` from `table`, an error naming the file and the muscle if one is missing.
#[cfg(test)]
pub fn model_heads<'a>(table: &'a GeometryTable, heads: &[&str]) -> Result<Vec<&'a ModelMuscle>, GeometryError> {
    heads.iter().map(|h| table.muscle(h)).collect()
}

/// One head with its model coordinates per frame (`coordinates[j][f]`, rad, model convention,
/// NaN where unknown), in the order of [`ModelMuscle::coordinates`].
#[derive(Debug, Clone, PartialEq)]
pub struct HeadInput {
    pub head: ScaledHead,
    pub coordinates: Vec<Vec<f64>>,
}

impl HeadInput {
    /// Subject l_MT (m) per frame; NaN where a coordinate is unknown or outside the fitted range.
    pub fn musculotendon_length(&self) -> Vec<f64> {
        let n = self.coordinates.iter().map(Vec::len).min().unwrap_or(0);
        let k = self.coordinates.len();
        let mut q = vec![0.0; k];
        (0..n)
            .map(|f| {
                for (qj, c) in q.iter_mut().zip(&self.coordinates) {
                    *qj = c[f];
                }
                match self.head.muscle.length(&q) {
                    Evaluation::Length(l) => l * self.head.length_scale,
                    Evaluation::OutOfRange { .. } => f64::NAN,
                }
            })
            .collect()
    }

    /// The Hill parameters of the scaled head.
    pub fn hill(&self, choices: HeadChoices) -> HillParams {
        let m = &self.head.muscle;
        HillParams {
            max_force: self.head.f_max(),
            optimal_fibre_length: m.optimal_fibre_length * self.head.length_scale,
            tendon_slack_length: m.tendon_slack_length * self.head.length_scale,
            pennation: m.pennation,
            max_velocity_factor: choices.max_velocity_factor,
            passive: self.head.passive,
            tendon: self.head.tendon,
            active: if choices.model_curves { self.head.active } else { ActiveCurve::Delp1990 },
            rigid_tendon: choices.tendon.rigid(m.tendon_slack_length, m.optimal_fibre_length),
        }
    }
}

/// The activation of a lumped muscle and what happened on the way.
#[derive(Debug, Clone, PartialEq)]
pub struct LumpedActivation {
    /// F_max-weighted mean of the heads' activations; NaN where any head has none.
    pub activation: Vec<f64>,
    /// Per head, fibre length over optimal fibre length (NaN where invalid).
    pub normalised_fibre_length: Vec<Vec<f64>>,
    /// Samples clamped below 0 / above 1 (the most of any head).
    pub below: usize,
    pub above: usize,
    /// Samples without an activation.
    pub invalid: usize,
}

/// Activations of a muscle made of `heads` carrying `force` (N per frame): the force is shared
/// among the heads in proportion to their F_max (the same normalised force in each), each head
/// is inverted with its own Hill parameters and path ([`activation_from_force`], compliant
/// tendon unless `choices` make it rigid), and the activations are averaged weighted by F_max.
#[cfg(test)]
pub fn lumped_activation(
    heads: &[HeadInput],
    force: &[f64],
    rate: Hz,
    options: InverseOptions,
    choices: HeadChoices,
) -> Result<LumpedActivation, FilterError> {
    lumped_activation_with(heads, force, rate, options, choices, &mut LengthMemo::default())
}

/// Musculotendon lengths ([`HeadInput::musculotendon_length`]) already evaluated, kept by their
/// inputs (the head's muscle, its length scale, its coordinate series bit for bit): a head that
/// comes again with the same posture (the same muscle in two sharing methods, or in two limbs'
/// lumped muscles) gets the same lengths without evaluating its path again.
#[derive(Debug, Clone, Default)]
pub struct LengthMemo {
    entries: Vec<MemoLengths>,
}

/// One entry of [`LengthMemo`]: the inputs and the lengths they gave.
#[derive(Debug, Clone)]
struct MemoLengths {
    muscle: ModelMuscle,
    /// The length scale's bits.
    scale: u64,
    coordinates: Vec<Vec<f64>>,
    lengths: Vec<f64>,
}

impl LengthMemo {
    /// `h.musculotendon_length()`, from the memo when the same inputs were seen before.
    pub fn lengths(&mut self, h: &HeadInput) -> Vec<f64> {
        let scale = h.head.length_scale.to_bits();
        let same_series = |a: &[Vec<f64>], b: &[Vec<f64>]| {
            a.len() == b.len()
                && a.iter()
                    .zip(b)
                    .all(|(x, y)| x.len() == y.len() && x.iter().zip(y).all(|(u, v)| u.to_bits() == v.to_bits()))
        };
        if let Some(e) = self
            .entries
            .iter()
            .find(|e| e.scale == scale && e.muscle == h.head.muscle && same_series(&e.coordinates, &h.coordinates))
        {
            return e.lengths.clone();
        }
        let lengths = h.musculotendon_length();
        self.entries.push(MemoLengths {
            muscle: h.head.muscle.clone(),
            scale,
            coordinates: h.coordinates.clone(),
            lengths: lengths.clone(),
        });
        lengths
    }
}

/// [`lumped_activation`] with the musculotendon lengths taken from (and added to) `memo`.
pub fn lumped_activation_with(
    heads: &[HeadInput],
    force: &[f64],
    rate: Hz,
    options: InverseOptions,
    choices: HeadChoices,
    memo: &mut LengthMemo,
) -> Result<LumpedActivation, FilterError> {
    let total: f64 = heads.iter().map(|h| h.head.f_max()).sum();
    let n = force.len();
    let mut activation = vec![0.0; n];
    let mut out = LumpedActivation {
        activation: Vec::new(),
        normalised_fibre_length: Vec::with_capacity(heads.len()),
        below: 0,
        above: 0,
        invalid: 0,
    };
    for h in heads {
        let share = h.head.f_max() / total;
        let f: Vec<f64> = force.iter().map(|v| v * share).collect();
        let hill = h.hill(choices);
        let mut l_mt = memo.lengths(h);
        l_mt.resize(n, f64::NAN);
        let inv = activation_from_force(&hill, &f, &l_mt, rate, options)?;
        for (a, ai) in activation.iter_mut().zip(&inv.activation) {
            *a += share * ai;
        }
        out.below = out.below.max(inv.below);
        out.above = out.above.max(inv.above);
        out.normalised_fibre_length.push(inv.fibre_length.iter().map(|l| l / hill.optimal_fibre_length).collect());
    }
    out.invalid = activation.iter().filter(|a| a.is_nan()).count();
    out.activation = activation;
    Ok(out)
}

/// The model geometry tables and the subject's scales, per side [left, right].
pub struct ModelGeometry {
    pub leg: GeometryTable,
    pub arm: GeometryTable,
    /// Per side, subject/model length ratio of `thigh`, `shank`, `upper_arm` (None: unmeasured).
    pub segment_ratio: [Vec<(String, Option<f64>)>; 2],
    pub force_scale_leg: f64,
    pub force_scale_arm: f64,
}

impl ModelGeometry {
    /// The built-in tables scaled to the subject: segment lengths are the medians of the
    /// proximal–distal distances of `segments` (`thigh_l`, …), the body mass the session's.
    pub fn new(segments: Option<&[SegmentFrames]>, body_mass_kg: Option<f64>) -> Result<Self, GeometryError> {
        let leg = GeometryTable::rajagopal2016()?;
        let arm = GeometryTable::arm26()?;
        let ratio_for = |side: &str| -> Vec<(String, Option<f64>)> {
            ["thigh", "shank", "upper_arm"]
                .iter()
                .map(|seg| {
                    let model = leg.segment_lengths.get(*seg).or_else(|| arm.segment_lengths.get(*seg));
                    let subject = segments
                        .and_then(|s| s.iter().find(|f| f.name == format!("{seg}_{side}")))
                        .and_then(|f| median(f.lengths()));
                    ((*seg).to_string(), subject.zip(model.copied()).map(|(s, m)| s / m))
                })
                .collect()
        };
        Ok(Self {
            segment_ratio: [ratio_for("l"), ratio_for("r")],
            force_scale_leg: force_scale(body_mass_kg, &leg),
            force_scale_arm: force_scale(body_mass_kg, &arm),
            leg,
            arm,
        })
    }

    /// The scaled heads of our muscle `name` on `side`; `None` for a muscle without model heads.
    pub fn heads(&self, name: &str, side: Side) -> Option<Result<Vec<ScaledHead>, GeometryError>> {
        let (kind, heads) = heads_of(name)?;
        let (table, force) = match kind {
            TableKind::Rajagopal2016 => (&self.leg, self.force_scale_leg),
            TableKind::Arm26 => (&self.arm, self.force_scale_arm),
        };
        let ratios = &self.segment_ratio[usize::from(side == Side::Right)];
        let ratio = |seg: &str| ratios.iter().find(|(s, _)| s == seg).and_then(|(_, r)| *r);
        Some(
            heads
                .iter()
                .map(|h| {
                    let muscle = table.muscle(h)?.clone();
                    let (length_scale, _) = length_scale(&muscle, &ratio);
                    Ok(ScaledHead {
                        muscle,
                        length_scale,
                        force_scale: force,
                        table_file: table.file.clone(),
                        passive: kind.passive_curve(),
                        tendon: kind.tendon_curve(),
                        active: kind.active_curve(),
                    })
                })
                .collect(),
        )
    }

    /// One line for the notes: tables, versions, scales.
    pub fn note(&self) -> String {
        let fmt = |r: &[(String, Option<f64>)]| {
            r.iter()
                .map(|(s, v)| match v {
                    Some(v) => format!("{s} {v:.3}"),
                    None => format!("{s} unmeasured (1)"),
                })
                .collect::<Vec<_>>()
                .join(", ")
        };
        format!(
            "musculotendon geometry: {} and {} polynomial paths (OpenSim {}; Da, Dp constant arms); length scale left {}; right {}; force scale {:.3} (body mass / {:.1} kg model)^(2/3)",
            self.leg.model,
            self.arm.model,
            self.leg.opensim_version,
            fmt(&self.segment_ratio[0]),
            fmt(&self.segment_ratio[1]),
            self.force_scale_leg,
            self.leg.mass_kg
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::muscle::params::{MuscleTable, limb_muscles};
    use crate::muscle::series::LimbModel;

    #[test]
    fn every_anatomical_muscle_maps_to_the_built_in_tables() {
        let leg = GeometryTable::rajagopal2016().unwrap();
        let arm = GeometryTable::arm26().unwrap();
        let table = MuscleTable::default();
        for limb in LimbModel::ALL {
            for name in limb_muscles(limb).names() {
                let Some((kind, heads)) = heads_of(name) else {
                    assert!(["Da", "Dp", "E5"].contains(&name), "{name} unmapped");
                    continue;
                };
                let t = if kind == TableKind::Rajagopal2016 { &leg } else { &arm };
                let found = model_heads(t, heads).unwrap();
                let ours = table.muscle(name).unwrap();
                for h in found {
                    for c in &h.coordinates {
                        assert!(coordinate_source(c).is_some(), "{name}: {c}");
                    }
                    // The model's heads cross at least the joints our muscle crosses.
                    for arm in &ours.moment_arms {
                        let joint = arm.joint;
                        assert!(
                            h.coordinates.iter().any(|c| coordinate_source(c).is_some_and(|s| s.joint == joint)),
                            "{name}/{}: no coordinate at {}",
                            h.name,
                            joint.as_str()
                        );
                    }
                }
            }
        }
        assert!(matches!(model_heads(&leg, &["nosuch_r"]), Err(GeometryError::MissingMuscle { .. })));
    }
}

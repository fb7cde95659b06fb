//! Stage `activation`: muscle activations from the estimated muscle forces with the Hill model
//! (METHODS.md §5, [`crate::muscle::hill`]), one set per sharing model that stage `muscles`
//! produced.
//!
//! Per muscle and side: the Hill parameters and signed moment arms of the muscle table
//! ([`crate::muscle::params`]: Delp 1990 l0, ls, α0; F_max as the force stage used it), the
//! musculotendon length from the joint angles of that side ([`crate::muscle::musculotendon`]:
//! neutral reference length minus moment arm × coordinate change, the ankle's neutral offset
//! removed), then the inverse with the fibre velocity low-passed at
//! `activation.velocity_cutoff_hz`, from the compliant-tendon fibre length or the path
//! (`activation.fibre_velocity`, [`crate::muscle::hill::FibreVelocity`]); tendons shorter than
//! their fibre's optimal length rigid, or every tendon as OpenSim's static optimisation takes it
//! (`activation.tendon`, [`crate::muscle::hill::TendonCompliance`]); Delp 1990 active force–length and force–velocity
//! curves, or the Rajagopal 2016 heads' own Millard 2012 ones (`activation.curve_set`). Samples computed outside [0, 1] are clamped and counted per
//! muscle (warnings, and the `/muscles/activation_info` record). Beside each activation, the
//! neural excitation behind it by inverse first-order activation dynamics
//! ([`crate::muscle::excitation`], METHODS.md §9; `activation.activation_time_constant_s`,
//! `deactivation_time_constant_s`, `excitation_cutoff_hz`), invalid where the activation is,
//! clamps counted the same way. The placeholder antagonist E5 of
//! the lower-leg model is not an anatomical muscle and gets no activation.

use std::collections::BTreeSet;

use crate::body::segments::Side;
use crate::muscle::coordinates::{ModelCoordinates, model_coordinates, sided};
use crate::muscle::curves::{ActiveCurve, PassiveCurve, TendonCurve};
use crate::muscle::excitation::{ExcitationParams, excitation_from_activation};
use crate::muscle::heads::{HeadChoices, HeadInput, LengthMemo, ModelGeometry, ScaledHead, lumped_activation_with};
use crate::muscle::hill::{ForceMeaning, HillParams, InverseOptions, activation_from_force};
use crate::muscle::musculotendon::{
    MomentArmCurve, MusculotendonPath, ankle_neutrals, coordinate_from_flexion, musculotendon_length,
};
use crate::muscle::params::{MuscleParams, MuscleTable};
use crate::muscle::series::ClampCount;
use crate::muscle::{MuscleActivations, MuscleForces, MuscleId, MuscleSet, MuscleTrace};
use crate::pipeline::config::{ActivationConfig, CurveSet, MusculotendonGeometry};
use crate::pipeline::{Config, Derived, Product, Section, Stage, StageError, StageInputs, StageOutput};
use crate::session::{PointSeries, Session, TimeBase};
use crate::signal::resample_linear;
use crate::units::Hz;

pub struct ActivationStage;

const NAME: &str = "activation";

fn failed(what: String) -> StageError {
    StageError::Failed { stage: NAME, what }
}

/// What the inverse needs of one muscle.
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleMechanics {
    pub hill: HillParams,
    pub path: MusculotendonPath,
}

/// How one of our muscles is turned into an activation.
#[derive(Debug, Clone, PartialEq)]
pub enum Mechanics {
    /// One Hill model on a constant-moment-arm path ([`mechanics`]).
    Constant(MuscleMechanics),
    /// The model muscles behind it, each with its own path and Hill parameters, scaled to the
    /// subject ([`crate::muscle::heads`]).
    Model(Vec<ScaledHead>),
}

/// Hill parameters and path of a muscle-table entry (constant moment arms, neutral reference).
pub fn mechanics(p: &MuscleParams, config: &ActivationConfig) -> MuscleMechanics {
    let hill = HillParams {
        max_force: p.f_max.0,
        optimal_fibre_length: p.optimal_fibre_length.0,
        tendon_slack_length: p.tendon_slack_length.0,
        pennation: p.pennation_rad,
        max_velocity_factor: config.max_velocity_factor,
        passive: PassiveCurve::Delp1990,
        tendon: TendonCurve::Delp1990,
        active: ActiveCurve::Delp1990,
        rigid_tendon: config.tendon.rigid(p.tendon_slack_length.0, p.optimal_fibre_length.0),
    };
    let arms = p.moment_arms.iter().map(|m| MomentArmCurve::constant(m.joint, m.arm.0)).collect();
    MuscleMechanics { hill, path: MusculotendonPath::from_neutral(hill.neutral_length(), arms) }
}

/// The flexion angle (rad) of joint `name` (e.g. `knee_r`) on `time`, NaN where invalid.
fn flexion_on(angles: &PointSeries, name: &str, time: TimeBase) -> Result<Option<Vec<f64>>, StageError> {
    let component = 0;
    let Some(k) = angles.names.iter().position(|n| n == name) else {
        return Ok(None);
    };
    let n = angles.names.len();
    let x: Vec<f64> = (0..angles.time.len)
        .map(|f| {
            let i = f * n + k;
            match (angles.values.get(i), angles.valid.get(i)) {
                (Some(v), Some(true)) if v[component].is_finite() => v[component],
                _ => f64::NAN,
            }
        })
        .collect();
    let same = angles.time.len == time.len
        && (angles.time.rate.0 - time.rate.0).abs() < 1e-9 * time.rate.0
        && (angles.time.start.0 - time.start.0).abs() < 1e-9;
    if same {
        return Ok(Some(x));
    }
    resample_linear(&x, angles.time, time).map(Some).map_err(|e| failed(format!("joint angle {name}: {e}")))
}

/// Activations of every muscle of every set in `forces`; `lookup` gives a muscle's mechanics
/// (`None`: skipped, with a note); `ankle_neutral` is [left, right] (rad, see
/// [`crate::muscle::musculotendon::ankle_neutrals`]). Returns the activations, the notes and the warnings (frames outside a
/// model's fitted coordinate range, made invalid).
pub fn activations(
    forces: &MuscleForces,
    angles: &PointSeries,
    lookup: &dyn Fn(&MuscleId) -> Option<Mechanics>,
    model: Option<&ModelCoordinates>,
    ankle_neutral: [f64; 2],
    config: &ActivationConfig,
) -> Result<(MuscleActivations, Vec<String>, Vec<String>), StageError> {
    let mut out = MuscleActivations::default();
    let mut notes = Vec::new();
    let mut warnings = BTreeSet::new();
    // Musculotendon lengths depend on the posture only: kept across the sets and the muscles.
    let mut lengths = LengthMemo::default();
    for set in &forces.sets {
        let rate = set.time.rate;
        let cutoff = (config.velocity_cutoff_hz < 0.5 * rate.0).then_some(Hz(config.velocity_cutoff_hz));
        if cutoff.is_none() {
            notes.push(format!(
                "{}: activation.velocity_cutoff_hz {} Hz is not below half the rate {} Hz: fibre velocity not filtered",
                set.model.as_str(),
                config.velocity_cutoff_hz,
                rate.0
            ));
        }
        let options = InverseOptions {
            velocity_cutoff: cutoff,
            force: ForceMeaning::Contractile,
            velocity: config.fibre_velocity,
        };
        let mut traces = Vec::new();
        let mut excitations = Vec::new();
        let dynamics = ExcitationParams {
            activation_time_constant_s: config.activation_time_constant_s,
            deactivation_time_constant_s: config.deactivation_time_constant_s,
            cutoff_hz: Some(config.excitation_cutoff_hz).filter(|c| *c < 0.5 * rate.0),
        };
        let mut invalid = Vec::new();
        let mut skipped = Vec::new();
        for trace in &set.traces {
            let m = &trace.muscle;
            let Some(mech) = lookup(m) else {
                skipped.push(format!("{} (no Hill model)", m.key()));
                continue;
            };
            let (side, neutral) = if m.side == Side::Left { ("l", ankle_neutral[0]) } else { ("r", ankle_neutral[1]) };
            let (activation, below, above, n_invalid) = match mech {
                Mechanics::Constant(mech) => {
                    let mut coordinates = Vec::new();
                    for arm in &mech.path.moment_arms {
                        let name = format!("{}_{side}", arm.joint.as_str());
                        let Some(flex) = flexion_on(angles, &name, set.time)? else {
                            skipped.push(format!("{} (no joint angle {name})", m.key()));
                            break;
                        };
                        coordinates.push(
                            flex.into_iter()
                                .map(|q| coordinate_from_flexion(arm.joint, q, neutral))
                                .collect::<Vec<_>>(),
                        );
                    }
                    if coordinates.len() != mech.path.moment_arms.len() {
                        continue;
                    }
                    let l_mt = musculotendon_length(&mech.path, &coordinates);
                    let inv = activation_from_force(&mech.hill, &trace.values, &l_mt, rate, options)
                        .map_err(|e| failed(format!("{}: {}: {e}", set.model.as_str(), m.key())))?;
                    (inv.activation, inv.below, inv.above, inv.invalid)
                }
                Mechanics::Model(heads) => {
                    let n_heads = heads.len();
                    let mut inputs = Vec::with_capacity(heads.len());
                    for head in heads {
                        let mut coordinates = Vec::new();
                        for c in &head.muscle.coordinates {
                            let name = sided(c, m.side);
                            let found = match model {
                                Some(mc) => mc
                                    .on(&name, set.time)
                                    .map_err(|e| failed(format!("model coordinate {name}: {e}")))?,
                                None => None,
                            };
                            let Some(values) = found else {
                                skipped.push(format!("{} (no model coordinate {name})", m.key()));
                                break;
                            };
                            coordinates.push(values);
                        }
                        if coordinates.len() != head.muscle.coordinates.len() {
                            break;
                        }
                        if let Err(e) = head.muscle.check_coverage(&head.table_file, &coordinates) {
                            warnings.insert(format!(
                                "{} {}: {e} (of {} frames)",
                                set.model.as_str(),
                                m.key(),
                                set.time.len
                            ));
                        }
                        inputs.push(HeadInput { head, coordinates });
                    }
                    if inputs.len() != n_heads {
                        continue;
                    }
                    let choices = HeadChoices {
                        max_velocity_factor: config.max_velocity_factor,
                        model_curves: config.curve_set == CurveSet::Millard2012,
                        tendon: config.tendon,
                    };
                    let inv = lumped_activation_with(&inputs, &trace.values, rate, options, choices, &mut lengths)
                        .map_err(|e| failed(format!("{}: {}: {e}", set.model.as_str(), m.key())))?;
                    (inv.activation, inv.below, inv.above, inv.invalid)
                }
            };
            out.clamped.push(ClampCount { model: set.model, muscle: m.clone(), below, above });
            if n_invalid > 0 {
                invalid.push(format!("{} {}", m.key(), n_invalid));
            }
            let exc = excitation_from_activation(&activation, rate, &dynamics)
                .map_err(|e| failed(format!("{}: {}: excitation: {e}", set.model.as_str(), m.key())))?;
            out.excitation_clamped.push(ClampCount {
                model: set.model,
                muscle: m.clone(),
                below: exc.below,
                above: exc.above,
            });
            excitations.push(MuscleTrace { muscle: m.clone(), values: exc.excitation });
            traces.push(MuscleTrace { muscle: m.clone(), values: activation });
        }
        if !skipped.is_empty() {
            notes.push(format!("{}: skipped: {}", set.model.as_str(), skipped.join(", ")));
        }
        if !invalid.is_empty() {
            notes.push(format!(
                "{}: samples without an activation (no force, no joint angle, or a tendon longer than the \
                 musculotendon path), of {}: {}",
                set.model.as_str(),
                set.time.len,
                invalid.join(", ")
            ));
        }
        out.sets.push(MuscleSet { time: set.time, model: set.model, traces });
        out.excitations.push(MuscleSet { time: set.time, model: set.model, traces: excitations });
    }
    Ok((out, notes, warnings.into_iter().collect()))
}

/// One warning line per model listing the muscles whose activations were clamped.
pub fn clamp_warnings(a: &MuscleActivations) -> Vec<String> {
    let mut w = Vec::new();
    for set in &a.sets {
        let n = set.time.len;
        for (counts, what) in
            [(&a.clamped, "activations"), (&a.excitation_clamped, "excitations (inverse activation dynamics)")]
        {
            let parts: Vec<String> = counts
                .iter()
                .filter(|c| c.model == set.model && c.below + c.above > 0)
                .map(|c| format!("{} {} < 0, {} > 1", c.muscle.key(), c.below, c.above))
                .collect();
            if !parts.is_empty() {
                w.push(format!(
                    "{}: {what} clamped into [0, 1] (samples of {n}): {}",
                    set.model.as_str(),
                    parts.join("; ")
                ));
            }
        }
    }
    w
}

impl Stage for ActivationStage {
    fn name(&self) -> &'static str {
        NAME
    }
    fn about(&self) -> &'static str {
        "muscle activations from the muscle forces with the Hill model (Delp 1990 curves)"
    }
    fn needs(&self) -> &'static [Product] {
        &[Product::MuscleForces, Product::JointAngles]
    }
    fn produces(&self) -> &'static [Product] {
        &[Product::MuscleActivations]
    }
    fn reads(&self) -> &'static [Section] {
        &[Section::Activation, Section::Muscles]
    }
    fn run(
        &self,
        session: &Session,
        derived: &Derived,
        _inputs: &StageInputs,
        config: &Config,
    ) -> Result<StageOutput, StageError> {
        let forces = derived.muscle_forces.as_ref().ok_or(StageError::not_provided(NAME, Product::MuscleForces))?;
        let angles = derived.joint_angles.as_ref().ok_or(StageError::not_provided(NAME, Product::JointAngles))?;
        // The same table (and σ) as stage `muscles`, so F_max matches the forces.
        let table = MuscleTable::new(config.muscles.sigma_n_per_cm2).map_err(|e| failed(e.to_string()))?;
        let geometry = match config.activation.geometry {
            MusculotendonGeometry::Opensim => Some(
                ModelGeometry::new(derived.segments.as_deref(), session.meta.subject.body_mass)
                    .map_err(|e| failed(e.to_string()))?,
            ),
            MusculotendonGeometry::ConstantArms => None,
        };
        let mut heads = std::collections::BTreeMap::new();
        if let Some(g) = &geometry {
            for set in &forces.sets {
                for t in &set.traces {
                    let key = (t.muscle.name.clone(), t.muscle.side == Side::Right);
                    if heads.contains_key(&key) {
                        continue;
                    }
                    if let Some(h) = g.heads(&t.muscle.name, t.muscle.side) {
                        heads.insert(key, h.map_err(|e| failed(e.to_string()))?);
                    }
                }
            }
        }
        let lookup = |m: &MuscleId| {
            let p = table.muscle(&m.name).filter(|p| !p.placeholder)?;
            match heads.get(&(m.name.clone(), m.side == Side::Right)) {
                Some(h) => Some(Mechanics::Model(h.clone())),
                None => Some(Mechanics::Constant(mechanics(p, &config.activation))),
            }
        };
        let (neutral, neutral_note) = ankle_neutrals(derived.segments.as_deref(), session);
        let model = geometry.as_ref().map(|_| {
            model_coordinates(
                derived.segments.as_deref().unwrap_or_default(),
                derived.filtered_markers.as_ref(),
                angles,
                neutral,
            )
        });
        let (acts, mut notes, mut warnings) =
            activations(forces, angles, &lookup, model.as_ref(), neutral, &config.activation)?;
        warnings.extend(clamp_warnings(&acts));
        notes.insert(0, neutral_note);
        if let Some(mc) = &model {
            for (k, note) in mc.notes.iter().enumerate() {
                notes.insert(k, note.clone());
            }
        }
        if let Some(g) = &geometry {
            notes.insert(0, g.note());
        }
        notes.insert(
            0,
            format!(
                "Hill inverse: {} curves, v0 = {} l0/s, fibre velocity low-passed at {} Hz, {} tendons, {} muscle traces; \
                 excitation by inverse activation dynamics: tau_act {} s, tau_deact {} s, activation low-passed \
                 at {} Hz before da/dt",
                config.activation.curve_set,
                config.activation.max_velocity_factor,
                config.activation.velocity_cutoff_hz,
                config.activation.tendon.as_str(),
                acts.sets.iter().map(|s| s.traces.len()).sum::<usize>(),
                config.activation.activation_time_constant_s,
                config.activation.deactivation_time_constant_s,
                config.activation.excitation_cutoff_hz,
            ),
        );
        Ok(StageOutput { derived: Derived { muscle_activations: Some(acts), ..Derived::default() }, warnings, notes })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::muscle::hill::simulate;
    use crate::muscle::{LimbModel, SharingModel};
    use crate::session::{PointKind, Vec3};
    use crate::units::Seconds;

    /// A knee swinging 0 → 40° flexion, and the tendon force a known activation makes a VAS-like
    /// muscle carry there (forward simulation): the stage returns that activation.
    #[test]
    fn stage_recovers_a_simulated_vasti_activation() {
        let rate = 100.0;
        let n = 150;
        let time = TimeBase::new(Hz(rate), Seconds(0.0), n);
        let two_pi = std::f64::consts::TAU;
        let flex: Vec<f64> =
            (0..n).map(|i| -20f64.to_radians() * (1.0 - (two_pi * 0.7 * i as f64 / rate).cos())).collect();
        let mut angles = PointSeries::new_invalid(PointKind::Scalars, time, vec!["knee_r".into()], "rad");
        for (f, q) in flex.iter().enumerate() {
            angles.values[f] = Vec3::new(*q, 0.0, 0.0);
            angles.valid[f] = true;
        }
        let config = ActivationConfig {
            velocity_cutoff_hz: 20.0,
            geometry: MusculotendonGeometry::ConstantArms,
            ..ActivationConfig::default()
        };
        let table = MuscleTable::default();
        let vas = mechanics(table.muscle("VAS").unwrap(), &config);
        let l_mt = musculotendon_length(&vas.path, std::slice::from_ref(&flex));
        // Knee flexion lengthens the vasti (PARAMETERS.md §2c: r > 0 at the knee).
        assert!(l_mt[71] > l_mt[0] + 0.025, "{} vs {}", l_mt[71], l_mt[0]);
        let a: Vec<f64> = (0..n).map(|i| 0.3 + 0.2 * (two_pi * 1.3 * i as f64 / rate).sin()).collect();
        let sim = simulate(&vas.hill, &a, &l_mt, Hz(rate), 50).unwrap();
        let muscle = MuscleId { name: "VAS".into(), side: Side::Right, limb: LimbModel::LowerLeg };
        let mut placeholder = muscle.clone();
        placeholder.name = "E5".into();
        // The stage reads the shared force as the contractile force along the line: the
        // simulated tendon force less its passive part.
        let curves = crate::muscle::curves::DelpCurves::get();
        let mut nan_force: Vec<f64> = sim
            .tendon_force
            .iter()
            .zip(&l_mt)
            .map(|(f, l)| {
                let s = crate::muscle::hill::fibre_state(&vas.hill, *f, *l).unwrap();
                let l = s.length / vas.hill.optimal_fibre_length;
                f - vas.hill.max_force * curves.passive(vas.hill.passive, l) * s.cos_pennation
            })
            .collect();
        nan_force[70] = f64::NAN;
        let forces = MuscleForces {
            sets: vec![MuscleSet {
                time,
                model: SharingModel::CoordinationControl,
                traces: vec![
                    MuscleTrace { muscle: muscle.clone(), values: nan_force },
                    MuscleTrace { muscle: placeholder, values: vec![1.0; n] },
                ],
            }],
        };
        let lookup = |m: &MuscleId| {
            table.muscle(&m.name).filter(|p| !p.placeholder).map(|p| Mechanics::Constant(mechanics(p, &config)))
        };
        let (acts, notes, _) = activations(
            &forces,
            &angles,
            &lookup,
            None,
            [crate::muscle::musculotendon::DEFAULT_ANKLE_NEUTRAL_RAD; 2],
            &config,
        )
        .unwrap();
        let set = acts.set(SharingModel::CoordinationControl).unwrap();
        assert_eq!(set.traces.len(), 1, "{notes:?}");
        assert!(notes.iter().any(|n| n.contains("E5")), "{notes:?}");
        let got = &set.trace(&muscle).unwrap().values;
        assert!(got[70].is_nan());
        let worst =
            (5..n - 5).filter(|i| (*i as i64 - 70).abs() > 3).map(|i| (got[i] - a[i]).abs()).fold(0.0, f64::max);
        assert!(worst < 0.02, "max |Δa| {worst}");
        // The excitation beside it: same muscles and time base, invalid where the activation is.
        let exc = &acts.excitations[0];
        assert_eq!((exc.model, exc.time, exc.traces.len()), (SharingModel::CoordinationControl, time, 1));
        let u = &exc.traces[0].values;
        assert!(u[70].is_nan() && u.iter().filter(|x| x.is_finite()).all(|x| (0.0..=1.0).contains(x)));
        assert!(u.iter().filter(|x| x.is_finite()).count() > n - 10);
        assert_eq!(acts.excitation_clamped.len(), 1);
        assert_eq!(acts.clamped.len(), 1);
        assert_eq!(acts.clamped[0].below + acts.clamped[0].above, 0);
        assert!(clamp_warnings(&acts).is_empty());
    }
}

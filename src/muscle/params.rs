//! The muscle table of the three two-link limb models (METHODS.md §4 table; values from
//! PARAMETERS.md §2, §3, §5): per muscle its maximum force, Hill parameters and signed moment arms
//! at the joints it crosses, each with its source.
//!
//! # Sources and choices
//! - **Maximum force, legs:** `F_max = PCSA · σ` (METHODS.md §4), PCSA from PARAMETERS.md §2b,
//!   column "Friederich & Brand 1990 / Thorpe 1997" (the only column that covers all nine leg
//!   muscles), σ = 50 N/cm² by default (§5, the thesis's value). Lumped muscles sum their heads'
//!   PCSA.
//! - **Maximum force, arm:** no PCSA exists (§3a), so `F_max = F0` of the model file, independent of
//!   σ: deltoids from MoBL-ARMS (`bm_model.xml`, 1218.9 / 201.6 N, the set where both heads come
//!   from one source), the others from arm26.osim (Holzbaur 2005).
//! - **Hill parameters** (optimal fibre length, tendon slack length, pennation): PARAMETERS.md §2a
//!   "Delp 1990" columns for the legs, §3a for the arm.
//! - **Moment arms** (m, signed in the gait2392 / arm26 coordinate convention of PARAMETERS.md §2c:
//!   positive = tension increases hip flexion, knee *extension*, ankle dorsiflexion, shoulder
//!   elevation, elbow flexion), constant, read at one reference posture per limb:
//!   legs hip 0°, knee 30° flexion (`knee_angle_r` = −30°), ankle 0° (§2c tables, the other
//!   coordinates at 0); arm shoulder elevation 0°, elbow 90° flexion (§3b: arm26 `r_elbow_flex`
//!   +90° column for the elbow, arm26 `r_shoulder_elev` 0° for BIClong/TRIlong at the shoulder,
//!   MoBL-ARMS elevation 0° / elv_angle 90° for the deltoids).
//! - **Lumped muscles** — IL = iliacus + psoas, GMAX = glut_max1–3, VAS = vastus lateralis +
//!   medialis + intermedius, GAS = medial + lateral gastrocnemius: PCSA summed; optimal fibre
//!   length, tendon slack length, pennation and each moment arm are the means of the heads'
//!   values weighted by the heads' Delp 1990 F0, so that the lumped muscle's maximum moment
//!   (Σ F0ᵢ rᵢ) equals the sum of its heads'. gluteus maximus has one PCSA for the whole muscle
//!   (§2b), so its three heads only enter the weighted means.
//! - **SM** is semimembranosus alone (the thesis's name for the posterior biarticular muscle), not
//!   the whole hamstrings group.
//! - **E5**, the lower-leg model's antagonist of GAS, is a placeholder (METHODS.md §4: "tiny
//!   force"): `F_max` = 1 % of GAS's, moment arms the negatives of GAS's, fibre/tendon geometry
//!   copied from GAS. [`MuscleParams::placeholder`] is `true` for it: it is not an anatomical muscle.
//!
//! Pair labels follow the thesis (METHODS.md §4): the `f` muscle of each pair is listed first.

use crate::muscle::series::LimbModel;
use crate::units::{Metres, Newtons};

/// Default specific tension σ (N/cm²), the thesis's value (PARAMETERS.md §5).
pub const DEFAULT_SIGMA: f64 = 50.0;

/// Force of the placeholder E5 as a fraction of GAS's maximum force.
pub const PLACEHOLDER_FRACTION: f64 = 0.01;

/// A joint a muscle crosses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Joint {
    Hip,
    Knee,
    Ankle,
    Shoulder,
    Elbow,
}

impl Joint {
    pub fn as_str(self) -> &'static str {
        match self {
            Joint::Hip => "hip",
            Joint::Knee => "knee",
            Joint::Ankle => "ankle",
            Joint::Shoulder => "shoulder",
            Joint::Elbow => "elbow",
        }
    }
}

/// A signed moment arm at one joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MomentArm {
    pub joint: Joint,
    /// Signed moment arm (sign: [`Joint::positive_direction`]).
    pub arm: Metres,
    /// Joint angle (deg, in the same coordinate convention) at which it was read.
    pub reference_angle_deg: f64,
}

/// Where a muscle's maximum force comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ForceSource {
    /// `F_max = PCSA · σ`.
    Pcsa {
        /// Physiological cross-sectional area (cm², lumped heads summed).
        cm2: f64,
        /// Specific tension σ used (N/cm²).
        sigma: f64,
        /// Table and column of the PCSA.
        source: &'static str,
    },
    /// `F_max = F0` of a model file (no PCSA available).
    F0 { source: &'static str },
}

/// One muscle (possibly lumped) of the limb models.
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleParams {
    /// Abbreviation as in METHODS.md §4 (`GMAX`, `IL`, … `Tlo`, and `E5`).
    pub name: &'static str,
    /// What it is made of, e.g. `iliacus_r + psoas_r`.
    pub description: &'static str,
    /// Maximum isometric force.
    pub f_max: Newtons,
    pub force_source: ForceSource,
    /// Optimal fibre length l0.
    pub optimal_fibre_length: Metres,
    /// Tendon slack length ls.
    pub tendon_slack_length: Metres,
    /// Pennation at optimal fibre length (rad).
    pub pennation_rad: f64,
    /// Source of l0, ls and pennation.
    pub hill_source: &'static str,
    /// One entry per joint crossed, proximal first.
    pub moment_arms: Vec<MomentArm>,
    /// Source of the moment arms.
    pub moment_arm_source: &'static str,
    /// `true` for the placeholder E5 only.
    pub placeholder: bool,
}

impl MuscleParams {
    /// Signed moment arm (m) at `joint`, 0 if the muscle does not cross it.
    pub fn moment_arm(&self, joint: Joint) -> f64 {
        self.moment_arms.iter().find(|m| m.joint == joint).map_or(0.0, |m| m.arm.0)
    }

    /// Whether the muscle crosses `joint`.
    #[cfg(test)]
    pub fn crosses(&self, joint: Joint) -> bool {
        self.moment_arms.iter().any(|m| m.joint == joint)
    }
}

/// Which of the three antagonistic pairs (METHODS.md §4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PairKind {
    /// Monoarticular pair at the proximal joint P (f1/e1).
    Proximal,
    /// Monoarticular pair at the middle joint Q (f2/e2).
    Middle,
    /// Biarticular pair crossing P and Q (f3/e3).
    Biarticular,
}

/// One antagonistic pair of a limb model, by muscle name.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PairSpec {
    pub kind: PairKind,
    /// The thesis's `f` muscle (listed first in METHODS.md §4).
    pub f: &'static str,
    /// Its antagonist `e`.
    pub e: &'static str,
}

/// The muscles of one two-link limb model: joints P and Q, and the three pairs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LimbMuscles {
    pub limb: LimbModel,
    /// Proximal joint P.
    pub proximal: Joint,
    /// Middle joint Q.
    pub middle: Joint,
    /// Proximal pair, middle pair, biarticular pair, in that order.
    pub pairs: [PairSpec; 3],
}

impl LimbMuscles {
    /// The six muscle names in channel order: f1, e1, f2, e2, f3, e3.
    pub fn names(&self) -> [&'static str; 6] {
        let [a, b, c] = self.pairs;
        [a.f, a.e, b.f, b.e, c.f, c.e]
    }
}

/// The pair structure of the three limb models (METHODS.md §4 table, thesis labels).
pub fn limb_muscles(limb: LimbModel) -> LimbMuscles {
    let pair = |kind, f, e| PairSpec { kind, f, e };
    match limb {
        LimbModel::Thigh => LimbMuscles {
            limb,
            proximal: Joint::Hip,
            middle: Joint::Knee,
            pairs: [
                pair(PairKind::Proximal, "GMAX", "IL"),
                pair(PairKind::Middle, "BFSH", "VAS"),
                pair(PairKind::Biarticular, "SM", "RF"),
            ],
        },
        LimbModel::LowerLeg => LimbMuscles {
            limb,
            proximal: Joint::Knee,
            middle: Joint::Ankle,
            pairs: [
                pair(PairKind::Proximal, "BFSH", "VAS"),
                pair(PairKind::Middle, "SOL", "TA"),
                pair(PairKind::Biarticular, "GAS", "E5"),
            ],
        },
        LimbModel::Arm => LimbMuscles {
            limb,
            proximal: Joint::Shoulder,
            middle: Joint::Elbow,
            pairs: [
                pair(PairKind::Proximal, "Da", "Dp"),
                pair(PairKind::Middle, "Br", "Tla"),
                pair(PairKind::Biarticular, "Blo", "Tlo"),
            ],
        },
    }
}

/// Invalid table settings.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamsError {
    #[error("muscles: specific tension sigma must be finite and > 0 N/cm², got {0}")]
    Sigma(f64),
}

/// The muscle table for a given σ. Build once per run; look muscles up by name.
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleTable {
    sigma: f64,
    muscles: Vec<MuscleParams>,
}

impl Default for MuscleTable {
    /// σ = [`DEFAULT_SIGMA`].
    fn default() -> Self {
        Self::build(DEFAULT_SIGMA)
    }
}

impl MuscleTable {
    /// The table with `F_max = PCSA · sigma` (N/cm²) for the leg muscles.
    pub fn new(sigma: f64) -> Result<Self, ParamsError> {
        if !(sigma.is_finite() && sigma > 0.0) {
            return Err(ParamsError::Sigma(sigma));
        }
        Ok(Self::build(sigma))
    }

    fn build(sigma: f64) -> Self {
        let mut muscles: Vec<MuscleParams> = LEG_MUSCLES.iter().map(|s| lump(s, sigma)).collect();
        if let Some(gas) = muscles.iter().find(|m| m.name == "GAS").cloned() {
            muscles.push(placeholder_e5(&gas));
        }
        muscles.extend(ARM_MUSCLES.iter().map(|s| lump(s, sigma)));
        Self { sigma, muscles }
    }

    /// All muscles: the leg muscles (each once, BFSH and VAS serve both leg models), E5, the arm.
    #[cfg(test)]
    pub fn all(&self) -> &[MuscleParams] {
        &self.muscles
    }

    /// The muscle called `name` (METHODS.md §4 abbreviation, case-sensitive).
    pub fn muscle(&self, name: &str) -> Option<&MuscleParams> {
        self.muscles.iter().find(|m| m.name == name)
    }

    /// The six muscles of `limb` in channel order (f1, e1, f2, e2, f3, e3).
    #[cfg(test)]
    pub fn limb(&self, limb: LimbModel) -> Vec<&MuscleParams> {
        limb_muscles(limb).names().iter().filter_map(|n| self.muscle(n)).collect()
    }
}

// ---- Raw data ----------------------------------------------------------------------------------

/// One head as listed in PARAMETERS.md §2a / §3a, moment arms in mm at the reference posture.
struct Head {
    delp_f0: f64,
    lopt: f64,
    lts: f64,
    pen_deg: f64,
    /// (joint, mm, reference angle in deg).
    arms: &'static [(Joint, f64, f64)],
}

enum Strength {
    /// PCSA (cm²) of the whole lumped muscle.
    Pcsa(f64),
    /// F0 (N) from a model file.
    F0(f64, &'static str),
}

struct Spec {
    name: &'static str,
    description: &'static str,
    strength: Strength,
    heads: &'static [Head],
    hill_source: &'static str,
    arm_source: &'static str,
}

const PCSA_SOURCE: &str = "PARAMETERS.md §2b, column Friederich & Brand 1990 / Thorpe 1997";
const LEG_HILL: &str = "PARAMETERS.md §2a, Delp 1990 columns (F0-weighted mean of the heads)";
const LEG_ARMS: &str = "PARAMETERS.md §2c, gait2392 computeMomentArm at hip 0°, knee −30°, ankle 0° (F0-weighted)";
const ARM_HILL: &str = "PARAMETERS.md §3a";

use Joint::{Ankle, Elbow, Hip, Knee, Shoulder};

const KNEE_REF: f64 = -30.0;

const LEG_MUSCLES: &[Spec] = &[
    Spec {
        name: "GMAX",
        description: "glut_max1_r + glut_max2_r + glut_max3_r",
        strength: Strength::Pcsa(41.7),
        heads: &[
            Head { delp_f0: 382.0, lopt: 0.142, lts: 0.125, pen_deg: 5.0, arms: &[(Hip, -45.7, 0.0)] },
            Head { delp_f0: 546.0, lopt: 0.147, lts: 0.127, pen_deg: 0.0, arms: &[(Hip, -55.7, 0.0)] },
            Head { delp_f0: 368.0, lopt: 0.144, lts: 0.145, pen_deg: 5.0, arms: &[(Hip, -73.2, 0.0)] },
        ],
        hill_source: LEG_HILL,
        arm_source: LEG_ARMS,
    },
    Spec {
        name: "IL",
        description: "iliacus_r + psoas_r",
        strength: Strength::Pcsa(32.0 + 15.6),
        heads: &[
            Head { delp_f0: 429.0, lopt: 0.100, lts: 0.090, pen_deg: 7.0, arms: &[(Hip, 39.4, 0.0)] },
            Head { delp_f0: 371.0, lopt: 0.104, lts: 0.130, pen_deg: 8.0, arms: &[(Hip, 38.5, 0.0)] },
        ],
        hill_source: LEG_HILL,
        arm_source: LEG_ARMS,
    },
    Spec {
        name: "BFSH",
        description: "bifemsh_r",
        strength: Strength::Pcsa(8.14),
        heads: &[Head { delp_f0: 402.0, lopt: 0.173, lts: 0.100, pen_deg: 23.0, arms: &[(Knee, -32.1, KNEE_REF)] }],
        hill_source: LEG_HILL,
        arm_source: LEG_ARMS,
    },
    Spec {
        name: "VAS",
        description: "vas_lat_r + vas_med_r + vas_int_r",
        strength: Strength::Pcsa(68.8 + 46.7 + 53.7),
        heads: &[
            Head { delp_f0: 1871.0, lopt: 0.084, lts: 0.157, pen_deg: 5.0, arms: &[(Knee, 45.5, KNEE_REF)] },
            Head { delp_f0: 1294.0, lopt: 0.089, lts: 0.126, pen_deg: 5.0, arms: &[(Knee, 44.1, KNEE_REF)] },
            Head { delp_f0: 1365.0, lopt: 0.087, lts: 0.136, pen_deg: 3.0, arms: &[(Knee, 44.7, KNEE_REF)] },
        ],
        hill_source: LEG_HILL,
        arm_source: LEG_ARMS,
    },
    Spec {
        name: "SM",
        description: "semimem_r",
        strength: Strength::Pcsa(39.9),
        heads: &[Head {
            delp_f0: 1030.0,
            lopt: 0.080,
            lts: 0.359,
            pen_deg: 15.0,
            arms: &[(Hip, -49.2, 0.0), (Knee, -38.5, KNEE_REF)],
        }],
        hill_source: LEG_HILL,
        arm_source: LEG_ARMS,
    },
    Spec {
        name: "RF",
        description: "rect_fem_r",
        strength: Strength::Pcsa(33.6),
        heads: &[Head {
            delp_f0: 779.0,
            lopt: 0.084,
            lts: 0.346,
            pen_deg: 5.0,
            arms: &[(Hip, 42.5, 0.0), (Knee, 49.6, KNEE_REF)],
        }],
        hill_source: LEG_HILL,
        arm_source: LEG_ARMS,
    },
    Spec {
        name: "SOL",
        description: "soleus_r",
        strength: Strength::Pcsa(118.7),
        heads: &[Head { delp_f0: 2839.0, lopt: 0.030, lts: 0.268, pen_deg: 25.0, arms: &[(Ankle, -45.3, 0.0)] }],
        hill_source: LEG_HILL,
        arm_source: LEG_ARMS,
    },
    Spec {
        name: "TA",
        description: "tib_ant_r",
        strength: Strength::Pcsa(20.4),
        heads: &[Head { delp_f0: 603.0, lopt: 0.098, lts: 0.223, pen_deg: 5.0, arms: &[(Ankle, 42.0, 0.0)] }],
        hill_source: LEG_HILL,
        arm_source: LEG_ARMS,
    },
    Spec {
        name: "GAS",
        description: "med_gas_r + lat_gas_r",
        strength: Strength::Pcsa(41.8 + 19.9),
        heads: &[
            Head {
                delp_f0: 1113.0,
                lopt: 0.045,
                lts: 0.408,
                pen_deg: 17.0,
                arms: &[(Knee, -20.9, KNEE_REF), (Ankle, -46.3, 0.0)],
            },
            Head {
                delp_f0: 488.0,
                lopt: 0.064,
                lts: 0.385,
                pen_deg: 8.0,
                arms: &[(Knee, -21.2, KNEE_REF), (Ankle, -47.2, 0.0)],
            },
        ],
        hill_source: LEG_HILL,
        arm_source: LEG_ARMS,
    },
];

const ARM26: &str = "PARAMETERS.md §3a, arm26.osim (Holzbaur 2005) F0";
const MOBL: &str = "PARAMETERS.md §3a, MoBL-ARMS bm_model.xml / CusToM F0";
const ARM_ARMS: &str = "PARAMETERS.md §3b: arm26 r_elbow_flex +90° (elbow), arm26 r_shoulder_elev 0° (shoulder)";
const DELT_ARMS: &str = "PARAMETERS.md §3b: MoBL-ARMS shoulder elevation 0°, elv_angle 90°";

const ARM_MUSCLES: &[Spec] = &[
    Spec {
        name: "Da",
        description: "DELT1 (anterior deltoid)",
        strength: Strength::F0(1218.9, MOBL),
        heads: &[Head { delp_f0: 1.0, lopt: 0.0976, lts: 0.093, pen_deg: 22.0, arms: &[(Shoulder, 38.8, 0.0)] }],
        hill_source: ARM_HILL,
        arm_source: DELT_ARMS,
    },
    Spec {
        name: "Dp",
        description: "DELT3 (posterior deltoid)",
        strength: Strength::F0(201.6, MOBL),
        heads: &[Head { delp_f0: 1.0, lopt: 0.1367, lts: 0.038, pen_deg: 18.0, arms: &[(Shoulder, -28.9, 0.0)] }],
        hill_source: ARM_HILL,
        arm_source: DELT_ARMS,
    },
    Spec {
        name: "Br",
        description: "BRA (brachialis)",
        strength: Strength::F0(987.26, ARM26),
        heads: &[Head { delp_f0: 1.0, lopt: 0.0858, lts: 0.0535, pen_deg: 0.0, arms: &[(Elbow, 22.7, 90.0)] }],
        hill_source: ARM_HILL,
        arm_source: ARM_ARMS,
    },
    Spec {
        name: "Tla",
        description: "TRIlat (triceps lateral head)",
        strength: Strength::F0(624.3, ARM26),
        heads: &[Head { delp_f0: 1.0, lopt: 0.1138, lts: 0.098, pen_deg: 9.0, arms: &[(Elbow, -19.9, 90.0)] }],
        hill_source: ARM_HILL,
        arm_source: ARM_ARMS,
    },
    Spec {
        name: "Blo",
        description: "BIClong (biceps long head)",
        strength: Strength::F0(624.3, ARM26),
        heads: &[Head {
            delp_f0: 1.0,
            lopt: 0.1157,
            lts: 0.2723,
            pen_deg: 0.0,
            arms: &[(Shoulder, 21.6, 0.0), (Elbow, 48.8, 90.0)],
        }],
        hill_source: ARM_HILL,
        arm_source: ARM_ARMS,
    },
    Spec {
        name: "Tlo",
        description: "TRIlong (triceps long head)",
        strength: Strength::F0(798.52, ARM26),
        heads: &[Head {
            delp_f0: 1.0,
            lopt: 0.134,
            lts: 0.143,
            pen_deg: 12.0,
            arms: &[(Shoulder, -37.5, 0.0), (Elbow, -19.9, 90.0)],
        }],
        hill_source: ARM_HILL,
        arm_source: ARM_ARMS,
    },
];

/// F0-weighted mean of `value` over the heads.
fn weighted(heads: &[Head], value: impl Fn(&Head) -> f64) -> f64 {
    let total: f64 = heads.iter().map(|h| h.delp_f0).sum();
    heads.iter().map(|h| h.delp_f0 * value(h)).sum::<f64>() / total
}

fn lump(spec: &Spec, sigma: f64) -> MuscleParams {
    let (f_max, force_source) = match spec.strength {
        Strength::Pcsa(cm2) => (cm2 * sigma, ForceSource::Pcsa { cm2, sigma, source: PCSA_SOURCE }),
        Strength::F0(n, source) => (n, ForceSource::F0 { source }),
    };
    let mut moment_arms: Vec<MomentArm> = Vec::new();
    for head in spec.heads {
        for &(joint, _, reference_angle_deg) in head.arms {
            if moment_arms.iter().all(|m| m.joint != joint) {
                let mm = weighted(spec.heads, |h| h.arms.iter().find(|a| a.0 == joint).map_or(0.0, |a| a.1));
                moment_arms.push(MomentArm { joint, arm: Metres(mm / 1000.0), reference_angle_deg });
            }
        }
    }
    MuscleParams {
        name: spec.name,
        description: spec.description,
        f_max: Newtons(f_max),
        force_source,
        optimal_fibre_length: Metres(weighted(spec.heads, |h| h.lopt)),
        tendon_slack_length: Metres(weighted(spec.heads, |h| h.lts)),
        pennation_rad: weighted(spec.heads, |h| h.pen_deg).to_radians(),
        hill_source: spec.hill_source,
        moment_arms,
        moment_arm_source: spec.arm_source,
        placeholder: false,
    }
}

fn placeholder_e5(gas: &MuscleParams) -> MuscleParams {
    MuscleParams {
        name: "E5",
        description: "placeholder antagonist of GAS (METHODS.md §4): 1 % of GAS's force, opposite moment arms",
        f_max: Newtons(gas.f_max.0 * PLACEHOLDER_FRACTION),
        force_source: ForceSource::F0 { source: "1 % of GAS F_max (placeholder)" },
        moment_arms: gas.moment_arms.iter().map(|m| MomentArm { arm: Metres(-m.arm.0), ..*m }).collect(),
        moment_arm_source: "negated GAS moment arms (placeholder)",
        hill_source: "copied from GAS (placeholder)",
        placeholder: true,
        ..gas.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn every_limb_has_six_muscles_crossing_the_right_joints() {
        let table = MuscleTable::default();
        for limb in LimbModel::ALL {
            let spec = limb_muscles(limb);
            let muscles = table.limb(limb);
            assert_eq!(muscles.len(), 6, "{limb:?}");
            for pair in spec.pairs {
                let f = table.muscle(pair.f).unwrap();
                let e = table.muscle(pair.e).unwrap();
                let (p, q) = (spec.proximal, spec.middle);
                let expect = match pair.kind {
                    PairKind::Proximal => (true, false),
                    PairKind::Middle => (false, true),
                    PairKind::Biarticular => (true, true),
                };
                for m in [f, e] {
                    assert_eq!((m.crosses(p), m.crosses(q)), expect, "{}", m.name);
                }
                // Antagonists: opposite signs at every joint they cross.
                for j in [p, q] {
                    assert!(f.moment_arm(j) * e.moment_arm(j) <= 0.0, "{} {} at {j:?}", f.name, e.name);
                }
            }
        }
    }

    #[test]
    fn pcsa_times_sigma_and_lumping() {
        let table = MuscleTable::new(50.0).unwrap();
        let vas = table.muscle("VAS").unwrap();
        assert!(close(vas.f_max.0, (68.8 + 46.7 + 53.7) * 50.0, 1e-9));
        // F0-weighted knee moment arm of the vasti: (1871·45.5 + 1294·44.1 + 1365·44.7)/4530 mm.
        let expected = (1871.0 * 45.5 + 1294.0 * 44.1 + 1365.0 * 44.7) / 4530.0 / 1000.0;
        assert!(close(vas.moment_arm(Joint::Knee), expected, 1e-12));
        let gmax = table.muscle("GMAX").unwrap();
        let expected = -(382.0 * 45.7 + 546.0 * 55.7 + 368.0 * 73.2) / 1296.0 / 1000.0;
        assert!(close(gmax.moment_arm(Joint::Hip), expected, 1e-12));
        assert!(close(gmax.pennation_rad.to_degrees(), (382.0 * 5.0 + 368.0 * 5.0) / 1296.0, 1e-9));
        let twice = MuscleTable::new(100.0).unwrap();
        assert!(close(twice.muscle("SOL").unwrap().f_max.0, 2.0 * table.muscle("SOL").unwrap().f_max.0, 1e-9));
        // Arm forces are F0, independent of sigma.
        assert_eq!(twice.muscle("Br").unwrap().f_max, table.muscle("Br").unwrap().f_max);
        assert!(matches!(table.muscle("Br").unwrap().force_source, ForceSource::F0 { .. }));
    }

    #[test]
    fn placeholder_is_tiny_and_opposite() {
        let table = MuscleTable::default();
        let gas = table.muscle("GAS").unwrap();
        let e5 = table.muscle("E5").unwrap();
        assert!(e5.placeholder && !gas.placeholder);
        assert!(close(e5.f_max.0, 0.01 * gas.f_max.0, 1e-9));
        assert_eq!(e5.moment_arm(Joint::Ankle), -gas.moment_arm(Joint::Ankle));
    }

    #[test]
    fn bad_sigma_is_rejected() {
        assert!(MuscleTable::new(0.0).is_err());
        assert!(MuscleTable::new(f64::NAN).is_err());
        assert!(MuscleTable::default().muscle("nope").is_none());
    }
}

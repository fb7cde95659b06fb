//! The processing configuration: one TOML file, every key optional, defaults documented in
//! [`DEFAULT_TOML`] (what `biomcap config --default` prints). Unknown keys are errors, so a typo
//! never silently falls back to a default.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use crate::gait::split::SplitMethod;
pub use crate::muscle::{LimbModel, SharingModel};
pub use choices::{
    CopModel, CurveSet, CutoffMethod, CycleEvents, EndContact, EventDetection, FootPoints, RollOver,
    SegmentTableChoice, SingleSupportLateral, StageName, UnknownStage,
};

mod choices;
#[cfg(test)]
mod tests;
mod validate;

/// Why a configuration could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Parse { path: String, message: String },
    #[error("{path}: {what}")]
    Invalid { path: String, what: String },
}

/// Subject measurements that replace the session's (SI units). Absent: use the session's.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SubjectOverrides {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub body_mass_kg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub height_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub leg_length_left_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub leg_length_right_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub knee_width_left_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub knee_width_right_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ankle_width_left_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ankle_width_right_m: Option<f64>,
    /// Any other measurement by its session name (e.g. `InterAsisDistance`), SI.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub other: BTreeMap<String, f64>,
}

impl SubjectOverrides {
    /// Lays `o` over these overrides: every value `o` gives replaces this one's, the rest stay
    /// (a `subject.toml` over the configuration's `[subject]`).
    pub fn overlay(&mut self, o: SubjectOverrides) {
        let pairs = [
            (&mut self.body_mass_kg, o.body_mass_kg),
            (&mut self.height_m, o.height_m),
            (&mut self.leg_length_left_m, o.leg_length_left_m),
            (&mut self.leg_length_right_m, o.leg_length_right_m),
            (&mut self.knee_width_left_m, o.knee_width_left_m),
            (&mut self.knee_width_right_m, o.knee_width_right_m),
            (&mut self.ankle_width_left_m, o.ankle_width_left_m),
            (&mut self.ankle_width_right_m, o.ankle_width_right_m),
        ];
        for (slot, v) in pairs {
            if v.is_some() {
                *slot = v;
            }
        }
        self.other.extend(o.other);
    }

    /// The configured value of `field`, if any.
    pub fn value(&self, field: crate::session::SubjectField) -> Option<f64> {
        use crate::session::SubjectField as F;
        match field {
            F::BodyMass => self.body_mass_kg,
            F::Height => self.height_m,
            F::LegLengthLeft => self.leg_length_left_m,
            F::LegLengthRight => self.leg_length_right_m,
            F::KneeWidthLeft => self.knee_width_left_m,
            F::KneeWidthRight => self.knee_width_right_m,
            F::AnkleWidthLeft => self.ankle_width_left_m,
            F::AnkleWidthRight => self.ankle_width_right_m,
        }
    }
}

/// Stage `kinematics`: gap filling, filtering, joint centres, segment frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KinematicsConfig {
    pub gap_fill_max_s: f64,
    pub cutoff_hz: f64,
    /// How the markers' cut-off is chosen (see [`CutoffMethod`]); `cutoff_hz` is the fixed one
    /// (and the fallback of residual analysis). Always written (a file recorded without it was
    /// processed before `residual` became the default, at `fixed`).
    pub cutoff_method: CutoffMethod,
    pub marker_model: String,
    pub marker_radius_m: f64,
    /// Static calibration trial (path); empty: none.
    pub static_trial: String,
}

impl Default for KinematicsConfig {
    fn default() -> Self {
        Self {
            gap_fill_max_s: 0.1,
            cutoff_hz: 6.0,
            cutoff_method: CutoffMethod::Residual,
            marker_model: "auto".into(),
            marker_radius_m: 0.007,
            static_trial: String::new(),
        }
    }
}

/// Stage `kinetics`: segment parameters and inverse dynamics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KineticsConfig {
    pub segment_table: SegmentTableChoice,
    pub force_cutoff_hz: f64,
    pub plate_foot_max_distance_m: f64,
    /// Where the feet's ground reactions come from (see [`GrfSource`]).
    pub grf_source: GrfSource,
    /// A plate contact (a run of frames with a valid CoP) longer than this is more than one
    /// stance (s): its frames are invalid for inverse dynamics and validation, with a warning.
    pub max_plate_contact_s: f64,
    /// Segment masses (kg) that replace the table's, by segment kind (both sides), e.g. from the
    /// model a comparison is made against; inertia is scaled with the mass.
    pub segment_mass_kg: BTreeMap<String, f64>,
}

impl Default for KineticsConfig {
    fn default() -> Self {
        Self {
            segment_table: SegmentTableChoice::Ae1992,
            force_cutoff_hz: 0.0,
            plate_foot_max_distance_m: 0.25,
            grf_source: GrfSource::default(),
            max_plate_contact_s: 1.5,
            segment_mass_kg: BTreeMap::new(),
        }
    }
}

/// `kinetics.grf_source`: the ground reaction on each foot for inverse dynamics.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GrfSource {
    /// The measured force plates only: a foot on no plate leaves its leg's loads unknown.
    Plates,
    /// The kinematic estimate only (stage `grf_estimate`), plates ignored.
    Estimated,
    /// The plates where a foot is on one, the estimate where the foot is off the plates (or the
    /// session has none). Frames where the plates' assignment is doubtful stay unknown.
    #[default]
    PlatesThenEstimated,
}

impl GrfSource {
    /// The configuration's spelling.
    pub fn as_str(self) -> &'static str {
        match self {
            GrfSource::Plates => "plates",
            GrfSource::Estimated => "estimated",
            GrfSource::PlatesThenEstimated => "plates_then_estimated",
        }
    }
}

/// Stages `gait_events` and `grf_estimate`: ground reactions from kinematics alone.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GrfEstimateConfig {
    pub split: SplitMethod,
    pub event_method: EventDetection,
    pub foot_speed_threshold_m_s: f64,
    pub plate_threshold_n: f64,
    pub floor_height_m: f64,
    pub cop_min_force_n: f64,
    /// Validation: low-pass of the measured plates before they are compared with the estimate
    /// (Hz); 0 (the default) scores against the raw plates.
    pub plate_cutoff_hz: f64,
    /// Where each foot's estimate acts ([`CopModel`]).
    pub cop: CopModel,
    /// A foot's contact before its first and after its last event ([`EndContact`]).
    pub contact_at_ends: EndContact,
    /// The stance foot's mediolateral force in single support ([`SingleSupportLateral`]).
    pub single_support_lateral: SingleSupportLateral,
    /// The heel and toe points of the foot-contact CoP ([`FootPoints`]).
    pub foot_points: FootPoints,
    /// The foot-contact CoP's place between them ([`RollOver`]).
    pub roll_over: RollOver,
    /// Zero-lag Butterworth cut-off (Hz) of the markers the estimate's body motion is built from
    /// (and the gait events' foot and pelvis tracks), whatever `kinematics.cutoff_method` and
    /// `cutoff_hz` are: the estimate differentiates every segment's centre of mass and rotation
    /// twice, so it needs a fixed, low cut-off ([`crate::stages::kinematics`] makes those
    /// segments when the kinematics' own low-pass differs).
    pub marker_cutoff_hz: f64,
}

impl Default for GrfEstimateConfig {
    fn default() -> Self {
        Self {
            split: SplitMethod::Pivot,
            event_method: EventDetection::Hybrid,
            foot_speed_threshold_m_s: 0.8,
            plate_threshold_n: 20.0,
            floor_height_m: 0.0,
            cop_min_force_n: 20.0,
            plate_cutoff_hz: 0.0,
            cop: CopModel::FootContactPivot,
            contact_at_ends: EndContact::Unknown,
            single_support_lateral: SingleSupportLateral::Mean,
            foot_points: FootPoints::Fixed,
            roll_over: RollOver::Lifts,
            marker_cutoff_hz: 6.0,
        }
    }
}

/// Stage `gait_cycles`: strides and their curves ([`crate::stages::gait_cycles`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GaitCyclesConfig {
    /// Which events the cycles are cut at ([`CycleEvents`]).
    pub events: CycleEvents,
}

/// Stage `emg`: the EMG linear envelope (METHODS.md §6, [`crate::stages::emg`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EmgConfig {
    pub channels: Vec<String>,
    pub band_pass: bool,
    pub band_low_hz: f64,
    pub band_high_hz: f64,
    pub cutoff_hz: f64,
    pub mvc_session: String,
    pub rate_hz: f64,
    pub mains_fraction: f64,
    pub low_frequency_fraction: f64,
    pub max_median_frequency_hz: f64,
    pub white_noise_flatness: f64,
}

impl Default for EmgConfig {
    fn default() -> Self {
        Self {
            channels: Vec::new(),
            band_pass: true,
            band_low_hz: 20.0,
            band_high_hz: 450.0,
            cutoff_hz: 6.0,
            mvc_session: String::new(),
            rate_hz: 100.0,
            mains_fraction: 0.5,
            low_frequency_fraction: 0.4,
            max_median_frequency_hz: 200.0,
            white_noise_flatness: 0.85,
        }
    }
}

/// F and R of one Frey-Law joint, replacing the PARAMETERS.md §7c row (1/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointRatesConfig {
    pub fatigue_per_s: f64,
    pub recovery_per_s: f64,
}

/// Stages `fatigue` and `fatigue_emg`: the three-compartment model per muscle
/// ([`crate::stages::fatigue`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FatigueConfig {
    /// The trial is looped this many times, the state carried from one repetition to the next.
    pub repetitions: u32,
    /// Rest (zero target load) between two repetitions (s).
    pub rest_between_s: f64,
    /// Controller development gain L_D (1/s).
    pub development_gain_per_s: f64,
    /// Controller relaxation gain L_R (1/s).
    pub relaxation_gain_per_s: f64,
    /// Per-joint F and R overrides, by joint name (`ankle`, `knee`, `trunk`, `shoulder`, `elbow`,
    /// `hand`, `general`).
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub rates: BTreeMap<String, JointRatesConfig>,
}

impl Default for FatigueConfig {
    fn default() -> Self {
        Self {
            repetitions: 1,
            rest_between_s: 0.0,
            development_gain_per_s: crate::fatigue::three_compartment::DEFAULT_GAIN,
            relaxation_gain_per_s: crate::fatigue::three_compartment::DEFAULT_GAIN,
            rates: BTreeMap::new(),
        }
    }
}

/// Stage `muscles`: muscle forces by the coordination-control (hexagon) model and by static
/// optimisation (METHODS.md §4, [`crate::stages::muscles`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MusclesConfig {
    pub models: Vec<SharingModel>,
    pub limbs: Vec<LimbModel>,
    pub sigma_n_per_cm2: f64,
    pub so_exponent: u32,
    pub singular_threshold: f64,
    pub calibration_file: String,
    /// Where the moment arms the joint moments are shared with come from: the table's constant
    /// arms (default) or the model paths at each frame's posture. The paths are not the default
    /// yet: on the Rajagopal walk they lower the coordination-control activation-vs-EMG median r
    /// from 0.49 to 0.37, and the surrogate's fitted ranges (gait) leave a third of the frames of
    /// the synthetic lifting sessions without arms.
    pub geometry: MusculotendonGeometry,
}

impl Default for MusclesConfig {
    fn default() -> Self {
        Self {
            models: SharingModel::ALL.to_vec(),
            limbs: LimbModel::ALL.to_vec(),
            sigma_n_per_cm2: 50.0,
            so_exponent: 2,
            singular_threshold: 0.05,
            calibration_file: String::new(),
            geometry: MusculotendonGeometry::ConstantArms,
        }
    }
}

/// Largest controller gain accepted (`fatigue.development_gain_per_s`, `relaxation_gain_per_s`),
/// 1/s: ten times the published 10 1/s. The integrator takes `10 × gain / rate` steps per sample,
/// so the run time grows with the gain (a gain of 1e9 made `process` run for minutes).
pub const MAX_FATIGUE_GAIN_PER_S: f64 = 100.0;

/// Largest fatigue or recovery rate accepted (`fatigue.rates.*`), 1/s; published F and R are
/// below 0.1 1/s (Frey-Law et al. 2012).
pub const MAX_FATIGUE_RATE_PER_S: f64 = 10.0;

/// Largest frequency (Hz) any cut-off, band edge or output rate may name: above any capture
/// system's sampling rate's Nyquist frequency (analog rates reach 20 kHz).
pub const MAX_FREQUENCY_HZ: f64 = 10_000.0;

/// Longest duration (s) `fatigue.rest_between_s` and `kinematics.gap_fill_max_s` accept.
pub const MAX_DURATION_S: f64 = 86_400.0;

/// Most repetitions `fatigue.repetitions` accepts (the stage also bounds the total sample count).
pub const MAX_FATIGUE_REPETITIONS: u32 = 100_000;

/// Stage `activation`: the Hill-model inverse from muscle force to activation (METHODS.md §5,
/// [`crate::stages::activation`]), and the muscle ↔ EMG mapping `validate emg` uses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActivationConfig {
    pub curve_set: CurveSet,
    pub max_velocity_factor: f64,
    pub velocity_cutoff_hz: f64,
    pub emg_map: Vec<String>,
    /// Inverse activation dynamics (excitation, [`crate::muscle::excitation`]): activation time
    /// constant τ_act (s), default 0.015 (Thelen 2003; 10–15 ms reported).
    pub activation_time_constant_s: f64,
    /// Deactivation time constant τ_deact (s), default 0.050 (Thelen 2003; 40–60 ms reported).
    pub deactivation_time_constant_s: f64,
    /// Low-pass cut-off (Hz) of the activation before its derivative is taken for the
    /// excitation, default 6 (not applied when at or above half the rate).
    pub excitation_cutoff_hz: f64,
    /// Where the musculotendon lengths and the Hill parameters come from.
    pub geometry: MusculotendonGeometry,
    /// Where the inverse's fibre velocity comes from ([`crate::muscle::hill::FibreVelocity`]).
    pub fibre_velocity: crate::muscle::hill::FibreVelocity,
    /// Which tendons the inverse takes as rigid ([`crate::muscle::hill::TendonCompliance`]).
    pub tendon: crate::muscle::hill::TendonCompliance,
}

/// Source of the musculotendon geometry of the activation stage.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MusculotendonGeometry {
    /// Polynomial surrogates of OpenSim's Rajagopal 2016 and arm26 paths with those models' Hill
    /// parameters, scaled to the subject ([`crate::muscle::heads`]); the deltoids keep constant arms.
    Opensim,
    /// Constant moment arms about the neutral posture and the muscle table's Delp 1990 parameters
    /// ([`crate::muscle::musculotendon`]), the behaviour before issue 14.
    ConstantArms,
}

impl Default for ActivationConfig {
    fn default() -> Self {
        use crate::muscle::excitation::{DEFAULT_ACTIVATION_TIME_CONSTANT_S, DEFAULT_DEACTIVATION_TIME_CONSTANT_S};
        Self {
            curve_set: CurveSet::Delp1990,
            max_velocity_factor: 10.0,
            velocity_cutoff_hz: 6.0,
            emg_map: Vec::new(),
            activation_time_constant_s: DEFAULT_ACTIVATION_TIME_CONSTANT_S,
            deactivation_time_constant_s: DEFAULT_DEACTIVATION_TIME_CONSTANT_S,
            excitation_cutoff_hz: 6.0,
            geometry: MusculotendonGeometry::Opensim,
            fibre_velocity: crate::muscle::hill::FibreVelocity::Compliant,
            tendon: crate::muscle::hill::TendonCompliance::RigidShort,
        }
    }
}

/// The whole configuration.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// The stages to run. `None`: the default list ([`StageName::DEFAULT`]), where a stage
    /// whose inputs the session lacks is skipped with a warning; named (in the file or with
    /// `--stages`): each must run, or the run fails saying why.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stages: Option<Vec<StageName>>,
    pub subject: SubjectOverrides,
    pub kinematics: KinematicsConfig,
    pub kinetics: KineticsConfig,
    pub emg: EmgConfig,
    pub grf_estimate: GrfEstimateConfig,
    pub fatigue: FatigueConfig,
    pub muscles: MusclesConfig,
    pub activation: ActivationConfig,
    pub gait_cycles: GaitCyclesConfig,
    /// `[output]`: convention and units of `export` and the report ([`crate::conventions`]);
    /// left out of the recorded configuration when default, so that files stay as they were.
    #[serde(skip_serializing_if = "crate::conventions::OutputConfig::is_default")]
    pub output: crate::conventions::OutputConfig,
}

/// Every parameter with its default and a one-line comment (`biomcap config --default`).
pub const DEFAULT_TOML: &str = r#"# biomcap processing configuration. Every key is optional; the values shown are the defaults.

# Stages to run, in any order: the runner orders them by what each needs. Unset (as here), the
# list below runs, and a stage whose inputs the session lacks (no force plates, no marker model)
# is skipped with a warning; stages named in a configuration file (uncomment the line) or with
# --stages must run, or `process` fails saying why.
# stages = ["kinematics", "kinetics", "gait_events", "grf_estimate", "muscles", "activation", "fatigue", "emg", "gait_cycles"] # also: fatigue_emg (fatigue driven by the EMG envelopes)

[subject]
# Replace the session's subject measurements (SI units). Unset: taken from the session.
# Each must be finite and > 0; a value outside the plausible range (10–300 kg, 0.5–2.5 m height,
# 0.3–1.5 m leg length, 0.03–0.3 m knee, 0.02–0.25 m ankle width) is used with a warning.
# body_mass_kg = 70.0          # body mass (kg)
# height_m = 1.75              # standing height (m)
# leg_length_left_m = 0.90     # ASIS to medial malleolus (m)
# leg_length_right_m = 0.90
# knee_width_left_m = 0.10     # knee width across the epicondyles (m)
# knee_width_right_m = 0.10
# ankle_width_left_m = 0.07    # ankle width across the malleoli (m)
# ankle_width_right_m = 0.07
# [subject.other]
# InterAsisDistance = 0.25     # any other measurement by its session name (m)

[kinematics]
gap_fill_max_s = 0.1           # fill marker gaps up to this long with a cubic spline; longer gaps stay invalid
cutoff_hz = 6.0                # zero-lag 2nd-order Butterworth cut-off for marker trajectories with cutoff_method = "fixed", and for a marker too short for residual analysis (Hz)
cutoff_method = "residual"     # residual (Winter's residual analysis per marker), residual_trial (one cut-off per trial: the median of the markers') or fixed (cutoff_hz)
marker_model = "auto"          # auto (from the marker names), plug-in-gait-full, plug-in-gait-lower, helen-hayes, gait2354, rajagopal, fullbody-2009, isb-landmarks, isb-landmarks-trunk, isb-landmarks-lower, cast-lower, or a TOML file
marker_radius_m = 0.007        # marker radius added to the Plug-in Gait offsets (m)
static_trial = ""              # static calibration trial (MCAP, C3D, TRC, ...) for models that build joint centres from it (gait2354, rajagopal), relative to this file's folder; empty: none

[kinetics]
segment_table = "ae1992"       # body-segment parameters: ae1992 (Ae, Tang & Yokoi 1992) or deleva1996 (de Leva 1996, trunk split at the xiphion, mean omphalion)
force_cutoff_hz = 0.0          # low-pass of the plate wrenches before inverse dynamics (Hz); 0 = none, as Plug-in Gait and OpenSim
plate_foot_max_distance_m = 0.25 # a plate contact is assigned to a foot whose centre is this close to the CoP (m)
grf_source = "plates_then_estimated" # ground reactions: plates, estimated (stage grf_estimate), or plates_then_estimated (the estimate where a foot is off the plates)
max_plate_contact_s = 1.5      # a plate contact longer than this is more than one stance: its frames are invalid, with a warning (s)
# [kinetics.segment_mass_kg]   # replace the table's segment masses (kg, each side), inertia scaled with them
# thigh = 8.98                 # keys: foot, shank, thigh, lower_trunk, upper_trunk, upper_arm, forearm, hand, head

[grf_estimate]
split = "pivot"                # double-support split: pivot (feet's forces towards a point above the CoM), com (METHODS.md 2.20-2.21), ren2008 (smooth transition of the hip load), transition (smooth transition of the ground force) or cop_lever (whole-body CoP)
event_method = "hybrid"        # contact events: hybrid (touch-down by foot speed, toe-off by Zeni), zeni (foot vs pelvis, Zeni 2008), velocity
foot_speed_threshold_m_s = 0.8 # velocity method: a foot is down while its centre moves slower than this (m/s)
plate_threshold_n = 20.0       # plate events (validation, and gait_cycles.events = "plates_then_*"): vertical force crossing this (N)
floor_height_m = 0.0           # height of the floor along the vertical, for the estimated CoP (m)
cop_min_force_n = 20.0         # below this estimated vertical force the CoP is not computed (N)
plate_cutoff_hz = 0.0          # validate grf: score against the raw plates (0) or plates low-passed at this cut-off (Hz; the table's title says which)
cop = "foot_contact_pivot"     # where each foot's estimate acts: foot_contact_pivot (between heel and toe by their lift off the floor, force line through the pivot above the CoM), foot_contact (same point, the split's force) or dynamics (where the estimated wrench's horizontal moment vanishes)
contact_at_ends = "unknown"    # a foot's contact before its first and after its last event: unknown (no estimate there), foot_speed (below foot_speed_threshold_m_s: down) nearest_event (the nearest event's state, flipped where the foot's speed crosses the threshold after agreeing with it) or stride_timing (the nearest event's state, then the other phase, each lasting the foot's median stance or swing)
single_support_lateral = "mean" # foot_contact_pivot, single support: the stance foot's mediolateral force from the force line through the pivot (pivot), the top-down dynamics (dynamics) or their mean (mean)
foot_points = "fixed"          # foot_contact*: the CoP's heel and toe points, fixed (0.2 of the ankle-to-toe length behind the ankle, and the toe point) or rockers (where the foot turns about the floor early and late in its contacts, from its own motion)
roll_over = "lifts"            # foot_contact*: the CoP between those points by their lifts (lifts) or by the three rockers of stance (three_rockers: moving on linearly from foot flat to heel off)
marker_cutoff_hz = 6.0         # fixed low-pass (Hz) of the markers the estimate and the gait events are built from, whatever kinematics.cutoff_method is (the estimate takes second derivatives)

[gait_cycles]
events = "plates_then_file"    # where the cycles are cut: plates_then_file (a stance on a force plate from its threshold crossings, plate_threshold_n; elsewhere the file's events, or ours when they make no stride), file, kinematic (ours), plates_then_kinematic

[emg]
channels = []                  # EMG channel names; empty: names naming a muscle (TA, R Gast, R_tibialis_anterior, ...) or EMG, generic inputs (Pin n, R Spare, ...), channels with an EMG spectrum
band_pass = true               # zero-lag Butterworth band-pass before rectification (skipped with a note when the rate is too low)
band_low_hz = 20.0             # band-pass lower edge (Hz)
band_high_hz = 450.0           # band-pass upper edge (Hz)
cutoff_hz = 6.0                # critically damped zero-lag low-pass of the rectified signal (Hz)
mvc_session = ""               # MCAP session with the MVC trials (relative to this file's folder): each channel divided by its maximum there; empty: by the session maximum (flagged)
rate_hz = 100.0                # envelope rate when the session has no markers (else the marker rate)
mains_fraction = 0.5           # a channel with this fraction of its power in 45-65 Hz is floating (mains hum)
low_frequency_fraction = 0.4   # a channel with this fraction of its power below 20 Hz is floating (drift, no EMG)
max_median_frequency_hz = 200.0 # a channel whose median frequency reaches this is floating (white or aliased noise)
white_noise_flatness = 0.85    # a channel whose spectral flatness (20 Hz to 0.45 x rate) reaches this is floating (white noise)

[fatigue]
# Stage "fatigue" (per-muscle three-compartment model driven by the muscle activations) and stage
# "fatigue_emg" (the same model driven by the EMG envelopes of stage "emg", channel -> muscle by name).
repetitions = 1                # loop the trial this many times (also `process --repeat N`); the state carries over
rest_between_s = 0.0           # rest (zero target load) between repetitions (s), rounded to whole samples
development_gain_per_s = 10.0  # controller gain L_D (1/s, at most 100), Xia & Frey-Law 2008
relaxation_gain_per_s = 10.0   # controller gain L_R (1/s, at most 100)
# [fatigue.rates.knee]         # replace a joint's Frey-Law 2012 F and R: ankle, knee, trunk, shoulder, elbow, hand, general
# fatigue_per_s = 0.015        # F (1/s, 0 to 10)
# recovery_per_s = 0.00149     # R (1/s, 0 to 10)

[muscles]
models = ["coordination_control", "static_optimisation"] # force sharing: coordination_control (hexagon, METHODS.md §4) and/or static_optimisation (Crowninshield & Brand)
limbs = ["thigh", "lower_leg", "arm"] # two-link limb models, both sides each; a limb whose joint centres or moments are missing is skipped with a warning
sigma_n_per_cm2 = 50.0         # specific tension: F_max = PCSA x sigma for the leg muscles (arm muscles use their model F0)
so_exponent = 2                # static optimisation: minimise sum (F_i/A_i)^p, p = 2 (quadratic) or 3 (power cones)
singular_threshold = 0.05      # coordination control: a frame with |sin(middle joint angle)| below this (straight limb) is invalid
calibration_file = ""          # hexagon calibration (measured maximum end-point forces, TOML; docs/hexagon-calibration-thigh.toml); empty: PCSA model
geometry = "constant_arms"     # moment arms the moments are shared with: constant_arms (the muscle table's) or opensim (Rajagopal 2016 / arm26 polynomial paths at each frame's posture, scaled to the subject; Da, Dp constant)

[activation]
curve_set = "delp1990"         # active force-length and force-velocity curves: delp1990 (Delp 1990 / Zajac 1989 spline points, PARAMETERS.md 4a) or millard2012 (the Rajagopal 2016 heads' own Millard 2012 curves; arm26 and the muscle table keep delp1990)
max_velocity_factor = 10.0     # maximum shortening velocity v0, in optimal fibre lengths per second
velocity_cutoff_hz = 6.0       # zero-lag Butterworth low-pass of the differenced fibre velocity (Hz)
activation_time_constant_s = 0.015   # excitation by inverse activation dynamics: tau_act (Thelen 2003; 10-15 ms reported)
deactivation_time_constant_s = 0.05  # tau_deact (Thelen 2003; 40-60 ms reported)
excitation_cutoff_hz = 6.0     # zero-lag Butterworth low-pass of the activation before da/dt (Hz)
emg_map = []                   # validate emg: "CHANNEL=MUSCLE" or "CHANNEL=side/MUSCLE" (e.g. "MH=right/SM", "Pin 3=L Tib Ant"); empty: the EMG channel map's names
geometry = "opensim"           # musculotendon lengths: opensim (Rajagopal 2016 / arm26 polynomial paths and Hill parameters, scaled to the subject) or constant_arms
fibre_velocity = "compliant"   # fibre velocity of the force-velocity factor: compliant (difference of the compliant-tendon fibre length) or musculotendon (cos(pennation) x path lengthening speed)
tendon = "rigid_short"         # tendons of the inverse: rigid_short (rigid where ls/l0 < 1, as Rajagopal 2016 sets its muscles), compliant (all) or rigid (all: the inextensible tendon of OpenSim's static optimisation)

[output]
# How `export` (csv, jsonl) and the report write joint angles, moments and powers; the derived
# file always holds biomcap's own values. `biomcap info` prints what each convention means.
convention = "biomcap"         # biomcap (as stored), pig (Vicon Plug-in Gait signs and zeros) or isb (ISB joint coordinate systems)
angle_unit = "rad"             # rad or deg
moment_unit = "N.m"            # N.m or N.m/kg (powers then W/kg; needs the subject's body mass)
"#;

impl Config {
    /// Parses a configuration; `origin` names the source in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let c: Config = toml::from_str(text)
            .map_err(|e| ConfigError::Parse { path: origin.to_string(), message: e.to_string() })?;
        c.validate(origin)?;
        Ok(c)
    }

    /// Reads a configuration file; its file paths are resolved against its folder. A file that
    /// names `stages` makes each of them required ([`Config::stages`]).
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| ConfigError::Io { path: path.to_path_buf(), source })?;
        let mut config = Self::from_toml(&text, &path.display().to_string())?;
        config.resolve_paths(path.parent().unwrap_or(Path::new("")));
        Ok(config)
    }

    /// Resolves the file paths the configuration names (`kinematics.static_trial`,
    /// `emg.mvc_session`) against `base`, the configuration file's folder: a configuration means
    /// the same files whatever the working directory it is used from.
    pub fn resolve_paths(&mut self, base: &Path) {
        for slot in [&mut self.kinematics.static_trial, &mut self.emg.mvc_session] {
            let p = slot.trim();
            if !p.is_empty() && Path::new(p).is_relative() && !base.as_os_str().is_empty() {
                *slot = base.join(p).display().to_string();
            }
        }
    }

    /// The full configuration as TOML (recorded in the provenance).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// The stages to run: the named ones, else [`StageName::DEFAULT`].
    pub fn stage_list(&self) -> Vec<StageName> {
        self.stages.clone().unwrap_or_else(|| StageName::DEFAULT.to_vec())
    }

    /// Whether `stage` is among the stages to run.
    pub fn runs(&self, stage: StageName) -> bool {
        self.stages.as_deref().unwrap_or(&StageName::DEFAULT).contains(&stage)
    }

    /// The sections `sections` as one TOML document, each under its header (what a stage
    /// reads, for the provenance; [`crate::pipeline::Stage::reads`]).
    pub fn sections_toml(&self, sections: &[Section]) -> String {
        let mut table = toml::Table::new();
        for &s in sections {
            let value = match s {
                Section::Subject => toml::Value::try_from(&self.subject),
                Section::Kinematics => toml::Value::try_from(&self.kinematics),
                Section::Kinetics => toml::Value::try_from(&self.kinetics),
                Section::GrfEstimate => toml::Value::try_from(&self.grf_estimate),
                Section::Emg => toml::Value::try_from(&self.emg),
                Section::Fatigue => toml::Value::try_from(&self.fatigue),
                Section::Muscles => toml::Value::try_from(&self.muscles),
                Section::Activation => toml::Value::try_from(&self.activation),
                Section::GaitCycles => toml::Value::try_from(&self.gait_cycles),
            };
            if let Ok(v) = value {
                table.insert(s.key().to_string(), v);
            }
        }
        toml::to_string(&table).unwrap_or_default()
    }
}

/// A section of the configuration (a TOML table), as a stage declares it reads it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Section {
    Subject,
    Kinematics,
    Kinetics,
    GrfEstimate,
    Emg,
    Fatigue,
    Muscles,
    Activation,
    GaitCycles,
}

impl Section {
    /// The table's name in the file.
    pub fn key(self) -> &'static str {
        match self {
            Section::Subject => "subject",
            Section::Kinematics => "kinematics",
            Section::Kinetics => "kinetics",
            Section::GrfEstimate => "grf_estimate",
            Section::Emg => "emg",
            Section::Fatigue => "fatigue",
            Section::Muscles => "muscles",
            Section::Activation => "activation",
            Section::GaitCycles => "gait_cycles",
        }
    }
}

//! The processing configuration: one TOML file, every key optional, defaults documented in
//! [`DEFAULT_TOML`] (what `biomcap config --default` prints). Unknown keys are errors, so a typo
//! never silently falls back to a default.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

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
    pub segment_table: String,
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
            segment_table: "ae1992".into(),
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
    pub split: String,
    pub event_method: String,
    pub foot_speed_threshold_m_s: f64,
    pub plate_threshold_n: f64,
    pub floor_height_m: f64,
    pub cop_min_force_n: f64,
    /// Validation: low-pass of the measured plates before they are compared with the estimate
    /// (Hz); 0 (the default) scores against the raw plates.
    pub plate_cutoff_hz: f64,
}

impl Default for GrfEstimateConfig {
    fn default() -> Self {
        Self {
            split: "pivot".into(),
            event_method: "hybrid".into(),
            foot_speed_threshold_m_s: 0.8,
            plate_threshold_n: 20.0,
            floor_height_m: 0.0,
            cop_min_force_n: 20.0,
            plate_cutoff_hz: 0.0,
        }
    }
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
    pub models: Vec<String>,
    pub limbs: Vec<String>,
    pub sigma_n_per_cm2: f64,
    pub so_exponent: u32,
    pub singular_threshold: f64,
    pub calibration_file: String,
}

impl Default for MusclesConfig {
    fn default() -> Self {
        Self {
            models: vec!["coordination_control".into(), "static_optimisation".into()],
            limbs: vec!["thigh".into(), "lower_leg".into(), "arm".into()],
            sigma_n_per_cm2: 50.0,
            so_exponent: 2,
            singular_threshold: 0.05,
            calibration_file: String::new(),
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
    pub curve_set: String,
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
            curve_set: "delp1990".into(),
            max_velocity_factor: 10.0,
            velocity_cutoff_hz: 6.0,
            emg_map: Vec::new(),
            activation_time_constant_s: DEFAULT_ACTIVATION_TIME_CONSTANT_S,
            deactivation_time_constant_s: DEFAULT_DEACTIVATION_TIME_CONSTANT_S,
            excitation_cutoff_hz: 6.0,
            geometry: MusculotendonGeometry::Opensim,
        }
    }
}

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    pub stages: Vec<String>,
    pub subject: SubjectOverrides,
    pub kinematics: KinematicsConfig,
    pub kinetics: KineticsConfig,
    pub emg: EmgConfig,
    pub grf_estimate: GrfEstimateConfig,
    pub fatigue: FatigueConfig,
    pub muscles: MusclesConfig,
    pub activation: ActivationConfig,
    /// `[output]`: convention and units of `export` and the report ([`crate::conventions`]);
    /// left out of the recorded configuration when default, so that files stay as they were.
    #[serde(skip_serializing_if = "crate::conventions::OutputConfig::is_default")]
    pub output: crate::conventions::OutputConfig,
}

impl Default for Config {
    fn default() -> Self {
        Self {
            stages: vec![
                "kinematics".into(),
                "kinetics".into(),
                "gait_events".into(),
                "grf_estimate".into(),
                "muscles".into(),
                "activation".into(),
                "fatigue".into(),
                "emg".into(),
                "gait_cycles".into(),
            ],
            subject: SubjectOverrides::default(),
            kinematics: KinematicsConfig::default(),
            kinetics: KineticsConfig::default(),
            emg: EmgConfig::default(),
            grf_estimate: GrfEstimateConfig::default(),
            fatigue: FatigueConfig::default(),
            muscles: MusclesConfig::default(),
            activation: ActivationConfig::default(),
            output: crate::conventions::OutputConfig::default(),
        }
    }
}

/// Every parameter with its default and a one-line comment (`biomcap config --default`).
pub const DEFAULT_TOML: &str = r#"# biomcap processing configuration. Every key is optional; the values shown are the defaults.

# Stages to run, in any order: the runner orders them by what each needs. With this default list
# a stage whose inputs the session lacks (no force plates, no marker model) is skipped with a note;
# stages named in a configuration file or with --stages must run, or `process` fails saying why.
stages = ["kinematics", "kinetics", "gait_events", "grf_estimate", "muscles", "activation", "fatigue", "emg", "gait_cycles"] # also: fatigue_emg (fatigue driven by the EMG envelopes)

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
cutoff_hz = 6.0                # zero-lag 2nd-order Butterworth cut-off for marker trajectories (Hz)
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
plate_threshold_n = 20.0       # plate events (validation): vertical force crossing this (N)
floor_height_m = 0.0           # height of the floor along the vertical, for the estimated CoP (m)
cop_min_force_n = 20.0         # below this estimated vertical force the CoP is not computed (N)
plate_cutoff_hz = 0.0          # validate grf: score against the raw plates (0) or plates low-passed at this cut-off (Hz; the table's title says which)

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

[activation]
curve_set = "delp1990"         # normalised Hill curves: delp1990 (Delp 1990 / Zajac 1989 spline points, PARAMETERS.md 4a)
max_velocity_factor = 10.0     # maximum shortening velocity v0, in optimal fibre lengths per second
velocity_cutoff_hz = 6.0       # zero-lag Butterworth low-pass of the differenced fibre velocity (Hz)
activation_time_constant_s = 0.015   # excitation by inverse activation dynamics: tau_act (Thelen 2003; 10-15 ms reported)
deactivation_time_constant_s = 0.05  # tau_deact (Thelen 2003; 40-60 ms reported)
excitation_cutoff_hz = 6.0     # zero-lag Butterworth low-pass of the activation before da/dt (Hz)
emg_map = []                   # validate emg: "CHANNEL=MUSCLE" or "CHANNEL=side/MUSCLE" (e.g. "MH=right/SM", "Pin 3=L Tib Ant"); empty: the EMG channel map's names
geometry = "opensim"           # musculotendon lengths: opensim (Rajagopal 2016 / arm26 polynomial paths and Hill parameters, scaled to the subject) or constant_arms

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

    /// Reads a configuration file.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        Ok(Self::from_file_with_stages(path)?.0)
    }

    /// Reads a configuration file, and says whether it names the stages itself (then they must
    /// all run: see [`crate::pipeline::run`]).
    pub fn from_file_with_stages(path: &Path) -> Result<(Self, bool), ConfigError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| ConfigError::Io { path: path.to_path_buf(), source })?;
        let mut config = Self::from_toml(&text, &path.display().to_string())?;
        config.resolve_paths(path.parent().unwrap_or(Path::new("")));
        let names_stages = toml::from_str::<toml::Table>(&text).is_ok_and(|t| t.contains_key("stages"));
        Ok((config, names_stages))
    }

    fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let bad = |what: String| Err(ConfigError::Invalid { path: origin.to_string(), what });
        // Upper bounds of every numeric key, checked first (finiteness and the lower bounds
        // follow, key by key): a value beyond them is a typo or a unit slip, and some (gains,
        // rates) would make a run take hours.
        let (k, t, g, e, fa, a) =
            (&self.kinematics, &self.kinetics, &self.grf_estimate, &self.emg, &self.fatigue, &self.activation);
        for (key, v, max) in [
            ("kinematics.cutoff_hz", k.cutoff_hz, MAX_FREQUENCY_HZ),
            ("kinematics.gap_fill_max_s", k.gap_fill_max_s, MAX_DURATION_S),
            ("kinematics.marker_radius_m", k.marker_radius_m, 0.1),
            ("kinetics.force_cutoff_hz", t.force_cutoff_hz, MAX_FREQUENCY_HZ),
            ("kinetics.plate_foot_max_distance_m", t.plate_foot_max_distance_m, 10.0),
            ("kinetics.max_plate_contact_s", t.max_plate_contact_s, MAX_DURATION_S),
            ("grf_estimate.foot_speed_threshold_m_s", g.foot_speed_threshold_m_s, 100.0),
            ("grf_estimate.plate_threshold_n", g.plate_threshold_n, 1e5),
            ("grf_estimate.cop_min_force_n", g.cop_min_force_n, 1e5),
            ("grf_estimate.plate_cutoff_hz", g.plate_cutoff_hz, MAX_FREQUENCY_HZ),
            ("grf_estimate.floor_height_m", g.floor_height_m.abs(), 100.0),
            ("emg.band_low_hz", e.band_low_hz, MAX_FREQUENCY_HZ),
            ("emg.band_high_hz", e.band_high_hz, MAX_FREQUENCY_HZ),
            ("emg.cutoff_hz", e.cutoff_hz, MAX_FREQUENCY_HZ),
            ("emg.rate_hz", e.rate_hz, MAX_FREQUENCY_HZ),
            ("emg.max_median_frequency_hz", e.max_median_frequency_hz, MAX_FREQUENCY_HZ),
            ("fatigue.rest_between_s", fa.rest_between_s, MAX_DURATION_S),
            ("fatigue.development_gain_per_s", fa.development_gain_per_s, MAX_FATIGUE_GAIN_PER_S),
            ("fatigue.relaxation_gain_per_s", fa.relaxation_gain_per_s, MAX_FATIGUE_GAIN_PER_S),
            ("activation.max_velocity_factor", a.max_velocity_factor, 100.0),
            ("activation.velocity_cutoff_hz", a.velocity_cutoff_hz, MAX_FREQUENCY_HZ),
            ("activation.excitation_cutoff_hz", a.excitation_cutoff_hz, MAX_FREQUENCY_HZ),
            ("activation.activation_time_constant_s", a.activation_time_constant_s, 1.0),
            ("activation.deactivation_time_constant_s", a.deactivation_time_constant_s, 1.0),
            ("muscles.sigma_n_per_cm2", self.muscles.sigma_n_per_cm2, 1000.0),
        ] {
            if !v.is_finite() {
                return bad(format!("{key} must be a finite number, got {v}"));
            }
            if v > max {
                return bad(format!("{key} must be at most {max}, got {v}"));
            }
        }
        for (joint, r) in &fa.rates {
            for (key, v) in [("fatigue_per_s", r.fatigue_per_s), ("recovery_per_s", r.recovery_per_s)] {
                if v > MAX_FATIGUE_RATE_PER_S {
                    return bad(format!(
                        "fatigue.rates.{joint}.{key} must be at most {MAX_FATIGUE_RATE_PER_S}, got {v}"
                    ));
                }
            }
        }
        for (kind, m) in &t.segment_mass_kg {
            if *m > 300.0 {
                return bad(format!("kinetics.segment_mass_kg.{kind} must be at most 300 kg, got {m}"));
            }
        }
        for f in crate::session::SubjectField::ALL {
            if let Some(v) = self.subject.value(f)
                && let Some(why) = f.unusable(v)
            {
                return bad(format!("subject.{}: {why}", f.key()));
            }
        }
        for (name, v) in &self.subject.other {
            if !v.is_finite() {
                return bad(format!("subject.other.{name} must be a finite number, got {v}"));
            }
        }
        if !(k.cutoff_hz.is_finite() && k.cutoff_hz > 0.0) {
            return bad(format!("kinematics.cutoff_hz must be a positive frequency, got {}", k.cutoff_hz));
        }
        if !(k.gap_fill_max_s.is_finite() && k.gap_fill_max_s >= 0.0) {
            return bad(format!("kinematics.gap_fill_max_s must be ≥ 0, got {}", k.gap_fill_max_s));
        }
        if !(k.marker_radius_m.is_finite() && k.marker_radius_m >= 0.0) {
            return bad(format!("kinematics.marker_radius_m must be ≥ 0, got {}", k.marker_radius_m));
        }
        if !matches!(t.segment_table.as_str(), "ae1992" | "deleva1996") {
            return bad(format!("kinetics.segment_table must be ae1992 or deleva1996, got {:?}", t.segment_table));
        }
        for (kind, m) in &t.segment_mass_kg {
            if crate::body::segments::SegmentKind::from_key(kind).is_none() {
                return bad(format!(
                    "kinetics.segment_mass_kg: unknown segment {kind:?}; use foot, shank, thigh, lower_trunk, upper_trunk, upper_arm, forearm, hand or head"
                ));
            }
            if !(m.is_finite() && *m > 0.0) {
                return bad(format!("kinetics.segment_mass_kg.{kind} must be a positive mass, got {m}"));
            }
        }
        if t.max_plate_contact_s <= 0.0 {
            return bad(format!(
                "kinetics.max_plate_contact_s must be a positive duration, got {}",
                t.max_plate_contact_s
            ));
        }
        if !(t.force_cutoff_hz.is_finite() && t.force_cutoff_hz >= 0.0) {
            return bad(format!("kinetics.force_cutoff_hz must be ≥ 0 (0: no filter), got {}", t.force_cutoff_hz));
        }
        if crate::gait::split::SplitMethod::from_name(&g.split).is_none() {
            let names = crate::gait::split::SplitMethod::NAMES.join(", ");
            return bad(format!("grf_estimate.split must be one of {names}, got {:?}", g.split));
        }
        if !matches!(g.event_method.as_str(), "hybrid" | "zeni" | "velocity") {
            return bad(format!(
                "grf_estimate.event_method must be hybrid, zeni or velocity, got {:?}",
                g.event_method
            ));
        }
        for (key, v) in [
            ("foot_speed_threshold_m_s", g.foot_speed_threshold_m_s),
            ("plate_threshold_n", g.plate_threshold_n),
            ("cop_min_force_n", g.cop_min_force_n),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("grf_estimate.{key} must be positive, got {v}"));
            }
        }
        if !(g.plate_cutoff_hz.is_finite() && g.plate_cutoff_hz >= 0.0) {
            return bad(format!("grf_estimate.plate_cutoff_hz must be ≥ 0 (0: raw plates), got {}", g.plate_cutoff_hz));
        }
        if !g.floor_height_m.is_finite() {
            return bad(format!("grf_estimate.floor_height_m must be finite, got {}", g.floor_height_m));
        }
        for (key, v) in [
            ("band_low_hz", e.band_low_hz),
            ("band_high_hz", e.band_high_hz),
            ("cutoff_hz", e.cutoff_hz),
            ("rate_hz", e.rate_hz),
            ("max_median_frequency_hz", e.max_median_frequency_hz),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("emg.{key} must be a positive frequency, got {v}"));
            }
        }
        if e.band_low_hz >= e.band_high_hz {
            return bad(format!(
                "emg.band_low_hz ({}) must be below emg.band_high_hz ({})",
                e.band_low_hz, e.band_high_hz
            ));
        }
        for (key, v) in [
            ("mains_fraction", e.mains_fraction),
            ("low_frequency_fraction", e.low_frequency_fraction),
            ("white_noise_flatness", e.white_noise_flatness),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 1.0) {
                return bad(format!("emg.{key} must be in (0, 1], got {v}"));
            }
        }
        if fa.repetitions == 0 || fa.repetitions > MAX_FATIGUE_REPETITIONS {
            return bad(format!("fatigue.repetitions must be 1 to {MAX_FATIGUE_REPETITIONS}, got {}", fa.repetitions));
        }
        if !(fa.rest_between_s.is_finite() && fa.rest_between_s >= 0.0) {
            return bad(format!("fatigue.rest_between_s must be ≥ 0, got {}", fa.rest_between_s));
        }
        for (key, v) in
            [("development_gain_per_s", fa.development_gain_per_s), ("relaxation_gain_per_s", fa.relaxation_gain_per_s)]
        {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("fatigue.{key} must be positive, got {v}"));
            }
        }
        for (joint, r) in &fa.rates {
            if crate::fatigue::three_compartment::Joint::from_name(joint).is_none() {
                return bad(format!(
                    "fatigue.rates.{joint}: unknown joint; joints: ankle, knee, trunk, shoulder, elbow, hand, general"
                ));
            }
            for (key, v) in [("fatigue_per_s", r.fatigue_per_s), ("recovery_per_s", r.recovery_per_s)] {
                if !(v.is_finite() && v >= 0.0) {
                    return bad(format!("fatigue.rates.{joint}.{key} must be ≥ 0, got {v}"));
                }
            }
        }
        let mu = &self.muscles;
        for m in &mu.models {
            if !matches!(m.as_str(), "coordination_control" | "static_optimisation") {
                return bad(format!("muscles.models: {m:?} is not coordination_control or static_optimisation"));
            }
        }
        for l in &mu.limbs {
            if !matches!(l.as_str(), "thigh" | "lower_leg" | "arm") {
                return bad(format!("muscles.limbs: {l:?} is not thigh, lower_leg or arm"));
            }
        }
        if !(mu.sigma_n_per_cm2.is_finite() && mu.sigma_n_per_cm2 > 0.0) {
            return bad(format!("muscles.sigma_n_per_cm2 must be positive, got {}", mu.sigma_n_per_cm2));
        }
        if !matches!(mu.so_exponent, 2 | 3) {
            return bad(format!("muscles.so_exponent must be 2 or 3, got {}", mu.so_exponent));
        }
        if !(mu.singular_threshold.is_finite() && (0.0..1.0).contains(&mu.singular_threshold)) {
            return bad(format!("muscles.singular_threshold must be in [0, 1), got {}", mu.singular_threshold));
        }
        if a.curve_set != "delp1990" {
            return bad(format!("activation.curve_set must be delp1990, got {:?}", a.curve_set));
        }
        for (key, v) in [
            ("max_velocity_factor", a.max_velocity_factor),
            ("velocity_cutoff_hz", a.velocity_cutoff_hz),
            ("excitation_cutoff_hz", a.excitation_cutoff_hz),
            ("activation_time_constant_s", a.activation_time_constant_s),
            ("deactivation_time_constant_s", a.deactivation_time_constant_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(format!("activation.{key} must be positive, got {v}"));
            }
        }
        if let Err(e) = crate::emg::ChannelMap::with_overrides(&a.emg_map) {
            return bad(format!("activation.emg_map: {e}"));
        }
        Ok(())
    }

    /// Checks the cut-offs against the rates of `session` for the stages this configuration
    /// runs: each must be below half the rate of the data it filters (the filters would refuse
    /// it, without naming the key).
    pub fn check_for_session(&self, session: &crate::session::Session) -> Result<(), ConfigError> {
        let runs = |s: &str| self.stages.iter().any(|x| x == s);
        let bad = |what: String| Err(ConfigError::Invalid { path: "configuration".to_string(), what });
        let below = |key: &str, cutoff: f64, what: &str, rate: f64| -> Result<(), ConfigError> {
            if cutoff > 0.0 && rate > 0.0 && cutoff >= 0.5 * rate {
                return bad(format!(
                    "{key} = {cutoff} Hz is not below half the {what} rate ({rate} Hz, Nyquist {} Hz) of this session",
                    0.5 * rate
                ));
            }
            Ok(())
        };
        if runs("kinematics")
            && let Some(m) = session.markers()
        {
            below("kinematics.cutoff_hz", self.kinematics.cutoff_hz, "marker", m.time.rate.0)?;
        }
        // Which analog channels are EMG is the stage's decision; a cut-off at or above half the
        // highest analog rate fails on every one of them.
        let analog_rate = session.analogs.iter().map(|a| a.time.rate.0).fold(0.0, f64::max);
        if (runs("emg") || runs("fatigue_emg")) && analog_rate > 0.0 {
            below("emg.cutoff_hz", self.emg.cutoff_hz, "highest analog", analog_rate)?;
        }
        let plate_rate = session.force_plates.iter().map(|p| p.time.rate.0).fold(f64::INFINITY, f64::min);
        if plate_rate.is_finite() {
            if runs("kinetics") {
                below("kinetics.force_cutoff_hz", self.kinetics.force_cutoff_hz, "force plate", plate_rate)?;
            }
            if runs("grf_estimate") {
                below("grf_estimate.plate_cutoff_hz", self.grf_estimate.plate_cutoff_hz, "force plate", plate_rate)?;
            }
        }
        Ok(())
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

    /// One section as TOML (the stage's own configuration, for the provenance).
    pub fn section_toml(&self, stage: &str) -> String {
        let value = match stage {
            "kinematics" => toml::to_string(&self.kinematics),
            "kinetics" => toml::to_string(&self.kinetics),
            "emg" => toml::to_string(&self.emg),
            "activation" => toml::to_string(&self.activation),
            "gait_events" | "grf_estimate" => toml::to_string(&self.grf_estimate),
            "fatigue" | "fatigue_emg" => toml::to_string(&self.fatigue),
            "muscles" => toml::to_string(&self.muscles),
            _ => Ok(String::new()),
        };
        value.unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_paths_are_relative_to_the_config_folder() {
        let mut c =
            Config::from_toml("[kinematics]\nstatic_trial = \"st.c3d\"\n[emg]\nmvc_session = \"/abs/mvc.mcap\"\n", "x")
                .unwrap();
        c.resolve_paths(Path::new("cfg"));
        assert_eq!(Path::new(&c.kinematics.static_trial), Path::new("cfg/st.c3d"));
        assert_eq!(c.emg.mvc_session, "/abs/mvc.mcap");
    }

    #[test]
    fn default_text_is_the_default_config() {
        assert_eq!(Config::from_toml(DEFAULT_TOML, "default").unwrap(), Config::default());
    }

    #[test]
    fn every_parameter_is_documented() {
        let full = Config {
            subject: SubjectOverrides {
                body_mass_kg: Some(1.0),
                height_m: Some(1.0),
                leg_length_left_m: Some(1.0),
                leg_length_right_m: Some(1.0),
                knee_width_left_m: Some(1.0),
                knee_width_right_m: Some(1.0),
                ankle_width_left_m: Some(1.0),
                ankle_width_right_m: Some(1.0),
                other: [("InterAsisDistance".to_string(), 1.0)].into(),
            },
            kinetics: KineticsConfig {
                segment_mass_kg: [("thigh".to_string(), 8.98)].into(),
                ..KineticsConfig::default()
            },
            fatigue: FatigueConfig {
                rates: [("knee".to_string(), JointRatesConfig { fatigue_per_s: 0.01, recovery_per_s: 0.001 })].into(),
                ..FatigueConfig::default()
            },
            ..Config::default()
        };
        let text = full.to_toml();
        for line in text.lines() {
            if let Some((key, _)) = line.split_once(" = ") {
                assert!(DEFAULT_TOML.contains(&format!("{key} = ")), "{key} is not in DEFAULT_TOML");
            }
        }
    }

    /// Every numeric key is range-checked where it enters, with the key named: values that made
    /// `process` run for minutes (a fatigue gain of 1e9), non-finite subject values, absurd
    /// frequencies and durations.
    #[test]
    fn numbers_out_of_range_name_their_key() {
        for (text, key) in [
            ("[fatigue]\ndevelopment_gain_per_s = 1e9\n", "fatigue.development_gain_per_s"),
            ("[fatigue]\nrelaxation_gain_per_s = 1e6\n", "fatigue.relaxation_gain_per_s"),
            ("[fatigue.rates.knee]\nfatigue_per_s = 1e7\nrecovery_per_s = 0.001\n", "fatigue.rates.knee.fatigue_per_s"),
            ("[fatigue]\nrest_between_s = 1e12\n", "fatigue.rest_between_s"),
            ("[kinematics]\ncutoff_hz = inf\n", "kinematics.cutoff_hz"),
            ("[kinematics]\ngap_fill_max_s = nan\n", "kinematics.gap_fill_max_s"),
            ("[emg]\nrate_hz = 1e9\n", "emg.rate_hz"),
            ("[grf_estimate]\nfloor_height_m = -1e9\n", "grf_estimate.floor_height_m"),
            ("[activation]\nvelocity_cutoff_hz = nan\n", "activation.velocity_cutoff_hz"),
            ("[subject]\nbody_mass_kg = 0.0\n", "subject.body_mass_kg"),
            ("[subject]\nbody_mass_kg = nan\n", "subject.body_mass_kg"),
            ("[subject]\nleg_length_left_m = -0.9\n", "subject.leg_length_left_m"),
            ("[subject]\nheight_m = inf\n", "subject.height_m"),
            ("[subject.other]\nInterAsisDistance = nan\n", "subject.other.InterAsisDistance"),
        ] {
            let e = Config::from_toml(text, "c.toml").unwrap_err().to_string();
            assert!(e.starts_with("c.toml:") && e.contains(key), "{text}: {e}");
        }
        // The published values and the defaults pass.
        let ok = "[fatigue]\ndevelopment_gain_per_s = 10.0\nrelaxation_gain_per_s = 100.0\n[subject]\nbody_mass_kg = 500.0\n";
        assert!(Config::from_toml(ok, "c.toml").is_ok());
    }

    /// Cut-offs at or above half the session's rate are refused with the key and the rate.
    #[test]
    fn cutoffs_are_checked_against_the_session_rates() {
        use crate::session::{PointKind, PointSeries, Session, TimeBase};
        use crate::units::{Hz, Seconds};
        let mut session = Session::default();
        let time = TimeBase::new(Hz(100.0), Seconds(0.0), 10);
        session.points.push(PointSeries::new_invalid(PointKind::Markers, time, vec!["A".into()], "m"));
        let c = Config { stages: vec!["kinematics".into()], ..Config::default() };
        assert!(c.check_for_session(&session).is_ok());
        let c = Config {
            stages: vec!["kinematics".into()],
            kinematics: KinematicsConfig { cutoff_hz: 50.0, ..KinematicsConfig::default() },
            ..Config::default()
        };
        let e = c.check_for_session(&session).unwrap_err().to_string();
        assert!(e.contains("kinematics.cutoff_hz") && e.contains("100 Hz"), "{e}");
        session.analogs.push(crate::session::AnalogChannel {
            name: "R_TA".into(),
            description: String::new(),
            unit: "V".into(),
            time: TimeBase::new(Hz(1000.0), Seconds(0.0), 10),
            samples: vec![0.0; 10],
        });
        let c = Config {
            stages: vec!["emg".into()],
            emg: EmgConfig { cutoff_hz: 600.0, ..EmgConfig::default() },
            ..Config::default()
        };
        let e = c.check_for_session(&session).unwrap_err().to_string();
        assert!(e.contains("emg.cutoff_hz") && e.contains("1000 Hz"), "{e}");
        assert!(Config { stages: vec!["emg".into()], ..Config::default() }.check_for_session(&session).is_ok());
    }

    #[test]
    fn typos_and_bad_values_are_errors() {
        let e = Config::from_toml("[kinematics]\ncutof_hz = 5.0\n", "x.toml").unwrap_err().to_string();
        assert!(e.starts_with("x.toml:") && e.contains("cutof_hz"), "{e}");
        let e = Config::from_toml("[kinematics]\ncutoff_hz = -5.0\n", "x.toml").unwrap_err().to_string();
        assert!(e.contains("kinematics.cutoff_hz"), "{e}");
        let c = Config::from_toml("stages = [\"kinematics\"]\n[subject]\nbody_mass_kg = 61.5\n", "x").unwrap();
        assert_eq!(c.subject.body_mass_kg, Some(61.5));
        assert_eq!(c.kinematics, KinematicsConfig::default());
        let e = Config::from_toml("[fatigue]\nrepetitions = 0\n", "x").unwrap_err().to_string();
        assert!(e.contains("fatigue.repetitions"), "{e}");
        let e = Config::from_toml("[fatigue.rates.hip]\nfatigue_per_s = 0.01\nrecovery_per_s = 0.001\n", "x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("fatigue.rates.hip"), "{e}");
        let c = Config::from_toml("[fatigue.rates.knee]\nfatigue_per_s = 0.02\nrecovery_per_s = 0.002\n", "x").unwrap();
        assert_eq!(c.fatigue.rates["knee"], JointRatesConfig { fatigue_per_s: 0.02, recovery_per_s: 0.002 });
    }
}

//! Marker models: TOML files that say how joint centres and segment frames are built from the
//! markers of one marker set, and the evaluator that applies them to a marker series
//! (FORMATS.md §3; METHODS.md §2).
//!
//! # File format
//!
//! ```toml
//! name = "plug-in-gait-lower"          # identifier used by the config and in errors
//! description = "Vicon Plug-in Gait, lower body"
//! marker_radius = 0.007                 # m; default 0.007 (14 mm markers). The subject's
//!                                       # MarkerDiameter, then the override `marker_radius`, win.
//!
//! [[point]]                             # a point built from markers and earlier points
//! name = "sacrum"
//! kind = "midpoint"
//! of = ["LPSI", "RPSI"]
//!
//! [[point]]                             # same name again: an alternative, used when the file
//! name = "sacrum"                       # lacks a marker the first one needs
//! kind = "marker"
//! marker = "SACR"
//!
//! [[frame]]                             # a coordinate frame (Gram–Schmidt of two directions)
//! name = "pelvis"
//! origin = "mid_asis"
//! primary = { axis = "y", from = "RASI", to = "LASI" }
//! secondary = { axis = "x", from = "sacrum", to = "mid_asis" }
//!
//! [[point]]
//! name = "LHJC"
//! joint = true                          # output it as a joint centre
//! kind = "davis_hip"
//! side = "left"
//! frame = "pelvis"                      # must be x forward, y left, z up, origin mid-ASIS
//!
//! [[segment]]                           # origin at the proximal point, y = distal → proximal
//! name = "thigh_l"
//! proximal = "LHJC"
//! distal = "LKJC"
//! third = { axis = "-z", from = "LKJC", to = "LKNE" }  # this direction, made ⟂ y, is −z
//! ```
//!
//! A name in a construction refers to a model point when the model defines one of that name
//! (it must be defined earlier in the file), otherwise to a marker of the file. `kind = "marker"`
//! always names a file marker, so a model point may carry the name of the file's own virtual
//! marker (FULLBODY_2009's `LHJC`).
//!
//! Point kinds (lengths in metres):
//! - `marker` (`marker`): a file marker as it is.
//! - `midpoint` (`of`): mean of two or more points.
//! - `offset` (`from`, `frame`, `along` = `x`/`-y`/…, `distance`): a point moved along a frame axis.
//! - `cross` (`origin`, `u`, `v`, `distance`): origin + distance·unit(u × v). A vector is
//!   `{ from, to }` (two points) or `{ frame, axis }`. Used for wand points and the PiG wrist.
//! - `davis_hip` (`side`, `frame`): Davis 1991 with Plug-in Gait's constants; needs leg lengths,
//!   inter-ASIS distance (default: mean LASI–RASI distance of the trial), ASIS–trochanter
//!   distance (default 0.1288·LegLength − 48.56 mm) and the marker radius.
//! - `harrington_hip` (`side`, `frame`, `asis_left`, `asis_right`, `psis_mid`, `use_leg_length`):
//!   Harrington 2007; PW and PD are the trial means of the marker distances; the leg length
//!   is used when `use_leg_length` (default true) and the subject has one, else the PW-only form.
//! - `scaled_hip` (`side`, `frame`, `asis_left`, `asis_right`, `psis_mid`, `posterior`,
//!   `lateral`, `inferior`): a hip fixed in the pelvis and scaled with it, as in OpenSim's
//!   models: offsets from mid-ASIS of `posterior`·PD, `lateral`·PW and `inferior`·PW, with PW and
//!   PD as for `harrington_hip` (see [`crate::body::joint_centres::scaled_hip`]).
//! - `chord` (`proximal`, `wand`, `joint_marker`, `delta`, optional `wand_rotation`): PiG chord function
//!   (see [`crate::body::joint_centres::chord`]): the point at `delta` from `joint_marker`, at a right
//!   angle to `proximal`, in the plane of the three, away from the wand. `wand_rotation =
//!   { measurement = "thigh_rotation_left", sign = -1.0 }` first turns the wand about the
//!   joint→proximal axis (PiG's static-trial thigh/shank rotation offsets; an absent
//!   measurement counts as 0).
//! - `cluster` (`markers` = three markers): a point fixed in the technical frame of a marker
//!   cluster, calibrated in a static trial with [`calibrate`] (from another alternative of the
//!   same point, e.g. the midpoint of medial and lateral knee markers that only the static trial
//!   has).
//!
//! A distance is `{ measurement = "knee_width_left", factor = 0.5, radii = 1.0, constant = 0.0 }`
//! meaning factor·measurement + radii·marker_radius + constant (all optional; factor 1);
//! `default = 0.1` gives the measurement's value (m) when the subject has none, else a missing
//! measurement is an error.
//!
//! Measurements (snake-case key; PiG VSK name; C3D PROCESSING name): `inter_asis_distance`,
//! `leg_length_{left,right}`, `asis_trocanter_distance_*`, `knee_width_*`, `ankle_width_*`,
//! `tibial_torsion_*`, `thigh_rotation_*`, `shank_rotation_*` (rad), `shoulder_offset_*`, `elbow_width_*`, `wrist_width_*`,
//! `hand_thickness_*`. They are taken from the overrides (`subject.<key>` or `<key>`, SI), then
//! the [`Subject`]'s typed fields, then `Subject::other` under the PROCESSING name
//! (case-insensitive), then the model default where there is one.
//!
//! Invalid samples: a point is invalid at every sample where any input is invalid or the
//! construction is undefined; segments are invalid where any of their points are.
//!
//! The code is split by concept: [`format`] (the file format, parsing and validation),
//! [`measurements`] (subject measurements a model reads), [`pick`] (which markers a model needs,
//! model selection and the no-fit explanation) and [`evaluate`] (applying a model to a marker
//! series, static calibration of cluster points). The marker sets themselves are the TOML files
//! of `models/`.

pub mod evaluate;
pub mod format;
pub mod measurements;
pub mod pick;

pub use evaluate::{BodyKinematics, SegmentFrames, calibrate, compute};
#[cfg(test)]
pub use format::builtin;
#[cfg(test)]
pub use format::builtin_models;
pub use format::{MarkerModel, builtin_models_ref, parse};
#[cfg(test)]
pub use measurements::Measurement;
#[cfg(test)]
pub use pick::select_model;
pub use pick::{explain_no_fit, ranked_models};

#[cfg(test)]
pub use crate::body::segments::SEGMENT_NAMES;

/// Default marker radius (m): 14 mm markers (FORMATS.md §3.2).
pub const DEFAULT_MARKER_RADIUS: f64 = 0.007;

/// The models shipped in `models/`, as (file name, TOML text).
pub const BUILTIN_MODELS: [(&str, &str); 11] = [
    ("plug-in-gait-full.toml", include_str!("../../../models/plug-in-gait-full.toml")),
    ("plug-in-gait-lower.toml", include_str!("../../../models/plug-in-gait-lower.toml")),
    ("helen-hayes.toml", include_str!("../../../models/helen-hayes.toml")),
    ("fullbody-2009.toml", include_str!("../../../models/fullbody-2009.toml")),
    ("gait2354.toml", include_str!("../../../models/gait2354.toml")),
    ("rajagopal.toml", include_str!("../../../models/rajagopal.toml")),
    ("sagittal-lift.toml", include_str!("../../../models/sagittal-lift.toml")),
    ("isb-landmarks.toml", include_str!("../../../models/isb-landmarks.toml")),
    ("isb-landmarks-trunk.toml", include_str!("../../../models/isb-landmarks-trunk.toml")),
    ("isb-landmarks-lower.toml", include_str!("../../../models/isb-landmarks-lower.toml")),
    ("cast-lower.toml", include_str!("../../../models/cast-lower.toml")),
];

/// A subject measurement a model needs and nobody gave.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MissingMeasurement {
    /// The Plug-in Gait VSK name (`LeftKneeWidth`).
    pub vsk_name: String,
    /// The configuration key that sets it (`subject.knee_width_left_m`,
    /// `subject.other.RShoulderOffset`), as `biomcap config --default` documents.
    pub config_key: String,
}

fn format_missing(m: &[MissingMeasurement]) -> String {
    let parts: Vec<String> =
        m.iter().map(|m| format!("{} (set {} in the configuration)", m.vsk_name, m.config_key)).collect();
    parts.join(", ")
}

/// What went wrong reading or applying a marker model.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum ModelError {
    #[error("marker model file {source_name}: {message}")]
    Parse { source_name: String, message: String },
    #[error("marker model {model}: {message}")]
    Invalid { model: String, message: String },
    #[error("marker model {model} needs marker {marker} (for {needed_by}), which the file does not have")]
    MissingMarker { model: String, marker: String, needed_by: String },
    /// Every measurement the model needs that neither the session nor the configuration gives,
    /// each with the configuration key that sets it.
    #[error("marker model {model} needs subject measurements the session does not have: {}", format_missing(.missing))]
    MissingMeasurement { model: String, missing: Vec<MissingMeasurement> },
    #[error("marker model {model}: point {point} needs a static calibration trial (cluster)")]
    NeedsCalibration { model: String, point: String },
    #[error("marker model {model}: calibration of {point} failed: {message}")]
    Calibration { model: String, point: String, message: String },
    #[error("marker model {model}: no marker series is empty of frames or points")]
    Empty { model: String },
}

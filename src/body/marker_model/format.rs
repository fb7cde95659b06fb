//! The marker-model file format (module documentation of [`super`]): the parsed types, the
//! parser and the validation of a model's references, axes and measurements.

use std::collections::BTreeSet;

use serde::Deserialize;

use super::measurements::Measurement;
use super::{BUILTIN_MODELS, DEFAULT_MARKER_RADIUS, ModelError};
use crate::body::joint_centres::{Side, SignedAxis};

/// A parsed, validated marker model.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerModel {
    pub name: String,
    pub description: String,
    /// Default marker radius (m) when neither the subject nor the overrides give one.
    pub marker_radius: f64,
    /// Point definitions in file order; several with one name are alternatives, tried in order.
    pub points: Vec<PointDef>,
    pub frames: Vec<FrameDef>,
    pub segments: Vec<SegmentDef>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    name: String,
    #[serde(default)]
    description: String,
    marker_radius: Option<f64>,
    #[serde(default)]
    point: Vec<PointDef>,
    #[serde(default)]
    frame: Vec<FrameDef>,
    #[serde(default)]
    segment: Vec<SegmentDef>,
}

/// One way of building a named point.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct PointDef {
    pub name: String,
    /// Output it among the joint centres.
    #[serde(default)]
    pub joint: bool,
    #[serde(flatten)]
    pub construction: Construction,
}

/// How a point is built (see the module documentation).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Construction {
    Marker {
        marker: String,
    },
    Midpoint {
        of: Vec<String>,
    },
    Offset {
        from: String,
        frame: String,
        along: String,
        distance: Distance,
    },
    Cross {
        origin: String,
        u: VectorRef,
        v: VectorRef,
        distance: Distance,
    },
    DavisHip {
        side: Side,
        frame: String,
        asis_left: String,
        asis_right: String,
    },
    HarringtonHip {
        side: Side,
        frame: String,
        asis_left: String,
        asis_right: String,
        psis_mid: String,
        #[serde(default = "yes")]
        use_leg_length: bool,
    },
    Chord {
        proximal: String,
        wand: String,
        joint_marker: String,
        delta: Distance,
        wand_rotation: Option<AngleRef>,
    },
    ScaledHip {
        side: Side,
        frame: String,
        asis_left: String,
        asis_right: String,
        psis_mid: String,
        /// Posterior offset from mid-ASIS as a fraction of the pelvis depth PD.
        posterior: f64,
        /// Lateral offset from mid-ASIS as a fraction of the pelvis width PW.
        lateral: f64,
        /// Inferior offset from mid-ASIS as a fraction of the pelvis width PW.
        inferior: f64,
    },
    Cluster {
        markers: [String; 3],
    },
}

fn yes() -> bool {
    true
}

fn one() -> f64 {
    1.0
}

/// factor·measurement + radii·marker_radius + constant (m).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Distance {
    pub measurement: Option<String>,
    #[serde(default = "one")]
    pub factor: f64,
    #[serde(default)]
    pub radii: f64,
    #[serde(default)]
    pub constant: f64,
    /// Value of `measurement` (m) when neither the overrides nor the subject give one: a
    /// population default (listed in [`BodyKinematics::defaulted`]). Without it a missing
    /// measurement is an error.
    pub default: Option<f64>,
}

/// sign·measurement (rad).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AngleRef {
    pub measurement: String,
    #[serde(default = "one")]
    pub sign: f64,
}

/// A direction: from one point to another, or an axis of a frame.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum VectorRef {
    Points { from: String, to: String },
    FrameAxis { frame: String, axis: String },
}

/// A direction that becomes one axis of a frame.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisDef {
    pub axis: String,
    pub from: String,
    pub to: String,
}

/// A coordinate frame from an origin and two directions.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameDef {
    pub name: String,
    pub origin: String,
    pub primary: AxisDef,
    pub secondary: AxisDef,
}

/// A body segment: long axis y from `distal` to `proximal`, origin at `proximal`, and `third`
/// fixing the rotation about the long axis.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentDef {
    pub name: String,
    pub proximal: String,
    pub distal: String,
    pub third: AxisDef,
}

/// Parses and validates a model file. `source_name` names the file in errors.
pub fn parse(text: &str, source_name: &str) -> Result<MarkerModel, ModelError> {
    let file: ModelFile = toml::from_str(text)
        .map_err(|e| ModelError::Parse { source_name: source_name.to_string(), message: e.to_string() })?;
    let model = MarkerModel {
        name: file.name,
        description: file.description,
        marker_radius: file.marker_radius.unwrap_or(DEFAULT_MARKER_RADIUS),
        points: file.point,
        frames: file.frame,
        segments: file.segment,
    };
    validate(&model)?;
    Ok(model)
}

/// The shipped models, parsed once per process: the text is compiled in, so every parse gives
/// the same models (the TOML parse cost ~36 M instructions, and `process` asked for it two to
/// three times per run).
static BUILTIN: std::sync::LazyLock<Result<Vec<MarkerModel>, ModelError>> =
    std::sync::LazyLock::new(|| BUILTIN_MODELS.iter().map(|(file, text)| parse(text, file)).collect());

/// All shipped models, parsed (an owned copy, for the tests).
#[cfg(test)]
pub fn builtin_models() -> Result<Vec<MarkerModel>, ModelError> {
    builtin_models_ref().map(<[MarkerModel]>::to_vec)
}

/// All shipped models, parsed, without a copy ([`builtin_models`]).
pub fn builtin_models_ref() -> Result<&'static [MarkerModel], ModelError> {
    BUILTIN.as_ref().map(Vec::as_slice).map_err(Clone::clone)
}

/// A shipped model by name.
#[cfg(test)]
pub fn builtin(name: &str) -> Result<Option<MarkerModel>, ModelError> {
    Ok(builtin_models()?.into_iter().find(|m| m.name == name))
}

pub(super) fn validate(m: &MarkerModel) -> Result<(), ModelError> {
    let bad = |message: String| ModelError::Invalid { model: m.name.clone(), message };
    if m.name.trim().is_empty() {
        return Err(bad("empty name".into()));
    }
    if !(m.marker_radius.is_finite() && m.marker_radius >= 0.0 && m.marker_radius < 0.05) {
        return Err(bad(format!("marker_radius {} m is not plausible", m.marker_radius)));
    }
    let point_names: BTreeSet<&str> = m.points.iter().map(|p| p.name.as_str()).collect();
    // Points may use only points defined earlier (no cycles) and frames defined anywhere whose
    // inputs are, in turn, earlier points: checked by requiring frames to use earlier points too.
    let mut seen: BTreeSet<&str> = BTreeSet::new();
    let first_index = |name: &str| m.points.iter().position(|p| p.name == name);
    for (i, p) in m.points.iter().enumerate() {
        for r in point_refs(&p.construction) {
            if point_names.contains(r) && !seen.contains(r) && first_index(r) >= Some(i) {
                return Err(bad(format!("point {} uses point {r} before it is defined", p.name)));
            }
        }
        for f in frame_refs(&p.construction) {
            let Some(fd) = m.frames.iter().find(|fd| fd.name == f) else {
                return Err(bad(format!("point {} uses unknown frame {f}", p.name)));
            };
            for r in frame_def_refs(fd) {
                if point_names.contains(r) && !seen.contains(r) {
                    return Err(bad(format!("frame {f} (used by point {}) uses point {r} defined later", p.name)));
                }
            }
        }
        match &p.construction {
            Construction::Midpoint { of } if of.len() < 2 => {
                return Err(bad(format!("midpoint {} needs at least two points", p.name)));
            }
            Construction::Offset { along, .. } if SignedAxis::parse(along).is_none() => {
                return Err(bad(format!("point {}: bad axis {along}", p.name)));
            }
            _ => {}
        }
        for d in distances(&p.construction) {
            if let Some(meas) = &d.measurement
                && Measurement::from_key(meas).is_none()
            {
                return Err(bad(format!("point {}: unknown measurement {meas}", p.name)));
            }
        }
        if let Construction::Chord { wand_rotation: Some(a), .. } = &p.construction
            && Measurement::from_key(&a.measurement).is_none()
        {
            return Err(bad(format!("point {}: unknown measurement {}", p.name, a.measurement)));
        }
        seen.insert(p.name.as_str());
    }
    let mut dup = BTreeSet::new();
    for f in &m.frames {
        if !dup.insert(f.name.as_str()) {
            return Err(bad(format!("frame {} defined twice", f.name)));
        }
        check_axes(&m.name, &f.name, &f.primary, &f.secondary)?;
    }
    let mut dup = BTreeSet::new();
    for s in &m.segments {
        if !dup.insert(s.name.as_str()) {
            return Err(bad(format!("segment {} defined twice", s.name)));
        }
        let long = AxisDef { axis: "y".into(), from: String::new(), to: String::new() };
        check_axes(&m.name, &s.name, &long, &s.third)?;
    }
    Ok(())
}

fn check_axes(model: &str, owner: &str, a: &AxisDef, b: &AxisDef) -> Result<(), ModelError> {
    let bad = |message: String| ModelError::Invalid { model: model.to_string(), message };
    let pa = SignedAxis::parse(&a.axis).ok_or_else(|| bad(format!("{owner}: bad axis {}", a.axis)))?;
    let pb = SignedAxis::parse(&b.axis).ok_or_else(|| bad(format!("{owner}: bad axis {}", b.axis)))?;
    if pa.index == pb.index {
        return Err(bad(format!("{owner}: both directions name the same axis")));
    }
    Ok(())
}

/// Names a construction reads as points or markers (not `marker`, which reads a file marker).
pub(super) fn point_refs(c: &Construction) -> Vec<&str> {
    match c {
        Construction::Marker { .. } | Construction::Cluster { .. } => vec![],
        Construction::Midpoint { of } => of.iter().map(String::as_str).collect(),
        Construction::Offset { from, .. } => vec![from],
        Construction::Cross { origin, u, v, .. } => {
            let mut r = vec![origin.as_str()];
            for vr in [u, v] {
                if let VectorRef::Points { from, to } = vr {
                    r.push(from);
                    r.push(to);
                }
            }
            r
        }
        Construction::DavisHip { asis_left, asis_right, .. } => vec![asis_left, asis_right],
        Construction::HarringtonHip { asis_left, asis_right, psis_mid, .. }
        | Construction::ScaledHip { asis_left, asis_right, psis_mid, .. } => {
            vec![asis_left, asis_right, psis_mid]
        }
        Construction::Chord { proximal, wand, joint_marker, .. } => vec![proximal, wand, joint_marker],
    }
}

pub(super) fn frame_refs(c: &Construction) -> Vec<&str> {
    match c {
        Construction::Offset { frame, .. }
        | Construction::DavisHip { frame, .. }
        | Construction::HarringtonHip { frame, .. }
        | Construction::ScaledHip { frame, .. } => vec![frame],
        Construction::Cross { u, v, .. } => [u, v]
            .into_iter()
            .filter_map(|vr| match vr {
                VectorRef::FrameAxis { frame, .. } => Some(frame.as_str()),
                VectorRef::Points { .. } => None,
            })
            .collect(),
        _ => vec![],
    }
}

pub(super) fn frame_def_refs(f: &FrameDef) -> [&str; 5] {
    [&f.origin, &f.primary.from, &f.primary.to, &f.secondary.from, &f.secondary.to]
}

fn distances(c: &Construction) -> Vec<&Distance> {
    match c {
        Construction::Offset { distance, .. } | Construction::Cross { distance, .. } => {
            vec![distance]
        }
        Construction::Chord { delta, .. } => vec![delta],
        _ => vec![],
    }
}

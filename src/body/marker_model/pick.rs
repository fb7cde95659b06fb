//! Which markers a model needs, whether it fits a marker set, which model to pick, and why none
//! fits (per segment, the landmarks missing).

use std::borrow::Cow;
use std::collections::{BTreeMap, BTreeSet};

use super::ModelError;
use super::evaluate::Calibration;
use super::format::{Construction, MarkerModel, PointDef, frame_def_refs, frame_refs, point_refs};
use crate::body::landmark_names;
use crate::session::{PointSeries, Vec3};

/// Markers the model needs (the union over the alternatives it would pick for this marker set),
/// or the first missing marker.
pub(super) fn resolve_plan<'m>(
    model: &'m MarkerModel,
    markers: &BTreeSet<&str>,
    calibration: Option<&Calibration>,
    calibrating: bool,
) -> Result<BTreeMap<&'m str, &'m PointDef>, ModelError> {
    let point_names: BTreeSet<&str> = model.points.iter().map(|p| p.name.as_str()).collect();
    let mut chosen: BTreeMap<&str, &PointDef> = BTreeMap::new();
    let mut first_missing: BTreeMap<&str, ModelError> = BTreeMap::new();
    let names_in_order: Vec<&str> = {
        let mut v: Vec<&str> = vec![];
        for p in &model.points {
            if !v.contains(&p.name.as_str()) {
                v.push(&p.name);
            }
        }
        v
    };
    let available = |r: &str, chosen: &BTreeMap<&str, &PointDef>| -> bool {
        if point_names.contains(r) { chosen.contains_key(r) } else { markers.contains(r) }
    };
    for name in names_in_order {
        for p in model.points.iter().filter(|p| p.name == name) {
            let mut missing: Option<String> = None;
            let refs: Vec<&str> = match &p.construction {
                Construction::Marker { marker } => {
                    if !markers.contains(marker.as_str()) {
                        missing = Some(marker.clone());
                    }
                    vec![]
                }
                Construction::Cluster { markers: cm } => {
                    if let Some(m) = cm.iter().find(|m| !markers.contains(m.as_str())) {
                        missing = Some(m.clone());
                    } else if calibrating {
                        missing = Some(String::new());
                    } else if !calibration.is_some_and(|c| c.local.contains_key(name)) {
                        // The most useful thing to say: the markers are there, the static is not.
                        first_missing.insert(
                            name,
                            ModelError::NeedsCalibration { model: model.name.clone(), point: name.to_string() },
                        );
                        continue;
                    }
                    vec![]
                }
                c => point_refs(c),
            };
            let mut frame_inputs: Vec<&str> = vec![];
            for f in frame_refs(&p.construction) {
                if let Some(fd) = model.frames.iter().find(|fd| fd.name == f) {
                    frame_inputs.extend(frame_def_refs(fd));
                }
            }
            if missing.is_none() {
                missing =
                    refs.iter().chain(frame_inputs.iter()).find(|r| !available(r, &chosen)).map(|r| r.to_string());
            }
            match missing {
                None => {
                    chosen.insert(name, p);
                    break;
                }
                Some(m) if m.is_empty() => {}
                Some(m) => {
                    let err = if point_names.contains(m.as_str()) {
                        first_missing.get(m.as_str()).cloned().unwrap_or(ModelError::MissingMarker {
                            model: model.name.clone(),
                            marker: m.clone(),
                            needed_by: name.to_string(),
                        })
                    } else {
                        ModelError::MissingMarker { model: model.name.clone(), marker: m, needed_by: name.to_string() }
                    };
                    first_missing.entry(name).or_insert(err);
                }
            }
        }
    }
    // Every point and every segment's inputs must resolve.
    for p in &model.points {
        if !chosen.contains_key(p.name.as_str()) {
            return Err(first_missing.remove(p.name.as_str()).unwrap_or(ModelError::Invalid {
                model: model.name.clone(),
                message: format!("point {} cannot be built", p.name),
            }));
        }
    }
    for s in &model.segments {
        for r in [&s.proximal, &s.distal, &s.third.from, &s.third.to] {
            if !available(r, &chosen) {
                return Err(ModelError::MissingMarker {
                    model: model.name.clone(),
                    marker: r.clone(),
                    needed_by: format!("segment {}", s.name),
                });
            }
        }
    }
    Ok(chosen)
}

/// Whether every point and segment of `model` can be built from markers with these names
/// (cluster points count as buildable: they need a static calibration at compute time).
pub fn applies_to(model: &MarkerModel, marker_names: &[String]) -> Result<(), ModelError> {
    let renamed = model_names(model, marker_names);
    let set: BTreeSet<&str> = renamed.iter().map(String::as_str).collect();
    let fake = Calibration {
        model: model.name.clone(),
        local: model.points.iter().map(|p| (p.name.clone(), Vec3::zeros())).collect(),
    };
    resolve_plan(model, &set, Some(&fake), false).map(|_| ())
}

/// The file markers a model names (every name in a construction, frame or segment that is not
/// one of the model's points).
pub fn marker_refs(model: &MarkerModel) -> BTreeSet<&str> {
    let points: BTreeSet<&str> = model.points.iter().map(|p| p.name.as_str()).collect();
    let mut refs: BTreeSet<&str> = BTreeSet::new();
    for p in &model.points {
        match &p.construction {
            Construction::Marker { marker } => {
                refs.insert(marker);
            }
            Construction::Cluster { markers } => refs.extend(markers.iter().map(String::as_str)),
            c => refs.extend(point_refs(c)),
        }
    }
    for f in &model.frames {
        refs.extend(frame_def_refs(f));
    }
    for s in &model.segments {
        refs.extend([s.proximal.as_str(), s.distal.as_str(), s.third.from.as_str(), s.third.to.as_str()]);
    }
    refs.retain(|r| !points.contains(r));
    refs
}

/// The file's marker names as `model` would read them: a marker the model names under another
/// spelling of the same landmark and side (`RASIS` for `R_IAS`, `L.Heel` for `L_FCC`; see
/// [`landmark_names`]) takes the model's name.
pub fn model_names(model: &MarkerModel, marker_names: &[String]) -> Vec<String> {
    let map = landmark_names::match_names(&marker_refs(model), marker_names);
    let back: BTreeMap<&str, &str> = map.iter().map(|(model_name, file)| (*file, model_name.as_str())).collect();
    marker_names.iter().map(|n| back.get(n.as_str()).map_or_else(|| n.clone(), |m| (*m).to_string())).collect()
}

/// `markers` with the names [`model_names`] gives them (borrowed when nothing is renamed).
pub fn adapt_markers<'a>(model: &MarkerModel, markers: &'a PointSeries) -> Cow<'a, PointSeries> {
    let names = model_names(model, &markers.names);
    if names == markers.names {
        return Cow::Borrowed(markers);
    }
    let mut renamed = markers.clone();
    renamed.names = names;
    Cow::Owned(renamed)
}

/// Per segment (in the model's order) the file markers (model names) it lacks.
pub type MissingBySegment = Vec<(String, BTreeSet<String>)>;

/// The file markers each segment of `model` lacks (under the model's names), for the segments
/// with any missing: for a point with alternatives, those of the alternative that lacks the
/// fewest. A marker is listed once, under the first segment (in file order) that needs it, so a
/// missing pelvis marker is not repeated for every leg segment. Cluster points count as
/// buildable (their calibration comes from a static trial).
pub fn missing_by_segment(model: &MarkerModel, marker_names: &[String]) -> MissingBySegment {
    let renamed = model_names(model, marker_names);
    let have: BTreeSet<&str> = renamed.iter().map(String::as_str).collect();
    let mut memo: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut listed: BTreeSet<String> = BTreeSet::new();
    let mut out = vec![];
    for s in &model.segments {
        let mut miss = BTreeSet::new();
        for r in [&s.proximal, &s.distal, &s.third.from, &s.third.to] {
            miss.extend(missing_for(model, r, &have, &mut memo));
        }
        miss.retain(|m| !listed.contains(m));
        listed.extend(miss.iter().cloned());
        if !miss.is_empty() {
            out.push((s.name.clone(), miss));
        }
    }
    out
}

fn missing_for(
    model: &MarkerModel,
    name: &str,
    have: &BTreeSet<&str>,
    memo: &mut BTreeMap<String, BTreeSet<String>>,
) -> BTreeSet<String> {
    if let Some(m) = memo.get(name) {
        return m.clone();
    }
    let alternatives: Vec<&PointDef> = model.points.iter().filter(|p| p.name == name).collect();
    if alternatives.is_empty() {
        return if have.contains(name) { BTreeSet::new() } else { BTreeSet::from([name.to_string()]) };
    }
    // Guards against a point that (invalidly) reaches itself.
    memo.insert(name.to_string(), BTreeSet::new());
    let mut best: Option<BTreeSet<String>> = None;
    for p in alternatives {
        let mut refs: Vec<&str> = match &p.construction {
            Construction::Marker { marker } => {
                let mut m = BTreeSet::new();
                if !have.contains(marker.as_str()) {
                    m.insert(marker.clone());
                }
                if best.as_ref().is_none_or(|b| m.len() < b.len()) {
                    best = Some(m);
                }
                continue;
            }
            Construction::Cluster { markers } => markers.iter().map(String::as_str).collect(),
            c => point_refs(c),
        };
        for f in frame_refs(&p.construction) {
            if let Some(fd) = model.frames.iter().find(|fd| fd.name == f) {
                refs.extend(frame_def_refs(fd));
            }
        }
        let mut m = BTreeSet::new();
        for r in refs {
            if r != name {
                m.extend(missing_for(model, r, have, memo));
            }
        }
        if best.as_ref().is_none_or(|b| m.len() < b.len()) {
            best = Some(m);
        }
    }
    let m = best.unwrap_or_default();
    memo.insert(name.to_string(), m.clone());
    m
}

/// Why no model of `models` fits these markers: the closest models (fewest missing markers, at
/// most two; among equals the most complete) with, per segment, the landmarks they lack, e.g.
/// `isb-landmarks lacks thigh_l: L_FLE, L_FME; shank_l: L_FAL`.
pub fn explain_no_fit(models: &[MarkerModel], marker_names: &[String]) -> String {
    let mut ranked: Vec<(usize, &MarkerModel, MissingBySegment)> = models
        .iter()
        .map(|m| {
            let miss = missing_by_segment(m, marker_names);
            (miss.iter().map(|(_, v)| v.len()).sum(), m, miss)
        })
        .collect();
    // Fewest missing first; among equals the most complete model.
    ranked.sort_by_key(|(n, m, _)| (*n, std::cmp::Reverse(m.segments.len())));
    let Some(fewest) = ranked.first().map(|r| r.0) else {
        return "no marker models".into();
    };
    ranked
        .iter()
        .filter(|(n, _, miss)| *n == fewest && !miss.is_empty())
        .take(2)
        .map(|(_, m, miss)| {
            let per: Vec<String> = miss
                .iter()
                .map(|(seg, names)| format!("{seg}: {}", names.iter().cloned().collect::<Vec<_>>().join(", ")))
                .collect();
            format!("{} lacks {}", m.name, per.join("; "))
        })
        .collect::<Vec<_>>()
        .join(" | ")
}

/// Picks the model for a marker set: among those that apply, the one with the most segments,
/// then the most joint centres, then the first in `models`. `None` when none applies.
#[cfg(test)]
pub fn select_model<'a>(models: &'a [MarkerModel], marker_names: &[String]) -> Option<&'a MarkerModel> {
    ranked_models(models, marker_names).into_iter().next()
}

/// Every model that applies to the marker set, best first in the order of [`select_model`].
pub fn ranked_models<'a>(models: &'a [MarkerModel], marker_names: &[String]) -> Vec<&'a MarkerModel> {
    let mut fits: Vec<(&MarkerModel, (usize, usize))> = models
        .iter()
        .filter(|m| applies_to(m, marker_names).is_ok())
        .map(|m| {
            let joints: BTreeSet<&str> = m.points.iter().filter(|p| p.joint).map(|p| p.name.as_str()).collect();
            (m, (m.segments.len(), joints.len()))
        })
        .collect();
    // Stable: ties keep the order of `models`.
    fits.sort_by_key(|f| std::cmp::Reverse(f.1));
    fits.into_iter().map(|(m, _)| m).collect()
}

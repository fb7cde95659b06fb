//! Reconciles header and parameters into a data layout, and turns a parsed [`C3dFile`] into a
//! [`Session`] (SI units; FORMATS.md §1.5–§1.7, §6).

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use nalgebra::Matrix6;

use super::data::DataLayout;
use super::events;
use super::force_plates::{LabTransform, PlateChannels, PreparedPlate, plate_frame};
use super::header::{BLOCK, Header};
use super::parameters::{ParamValue, Parameters};
use super::{C3dError, C3dFile};
use crate::import::ImportOptions;
use crate::session::{
    self, AnalogChannel, Axis, ForcePlate, PointKind, PointSeries, Session, Subject, SubjectField, TimeBase, Vec3, nan3,
};
use crate::units::{Hz, Seconds, length_scale, moment_scale, normalise_unit};

/// Most analog channels a C3D may declare in `ANALOG:USED`. High-density EMG systems record a
/// few hundred; a damaged count (32,767 or 65,534) made every channel a series of its own, and
/// import memory grew with the count, not with the file (99 MB for a 1.6 MB file).
pub const MAX_ANALOG_CHANNELS: usize = 16_384;

type LayoutResult = Result<(DataLayout, f64, f64, usize), (&'static str, String)>;

/// Decides the data layout: parameters first, header as fallback, warnings on disagreement.
/// Returns the layout (frames clamped to the complete frames present), point rate, analog rate and
/// the declared frame count.
pub(super) fn layout(file: &[u8], h: &Header, prm: &Parameters, warnings: &mut Vec<String>) -> LayoutResult {
    let pu16 = |g: &str, n: &str| prm.get(g, n).and_then(|p| p.first_u16());
    let pf64 = |g: &str, n: &str| prm.get(g, n).and_then(|p| p.first_f64()).filter(|v| v.is_finite());

    let points = match pu16("POINT", "USED") {
        Some(n) => {
            if n != h.point_count {
                warnings.push(format!("POINT:USED = {n} but header word 2 = {}; using POINT:USED", h.point_count));
            }
            usize::from(n)
        }
        None => usize::from(h.point_count),
    };
    let scale = match pf64("POINT", "SCALE") {
        Some(s) => {
            let hs = f64::from(h.scale);
            if (s - hs).abs() > 1e-6 * s.abs().max(1e-12) {
                warnings.push(format!("POINT:SCALE = {s} but the header says {hs}; using POINT:SCALE"));
            }
            s
        }
        None => f64::from(h.scale),
    };
    if !scale.is_finite() {
        return Err(("POINT:SCALE", format!("scale factor {scale} is not a number")));
    }
    let float = scale < 0.0;
    if scale == 0.0 && points > 0 {
        warnings.push("POINT:SCALE is 0: integer point coordinates will all be 0".into());
    }
    let data_start = match pu16("POINT", "DATA_START").filter(|&d| d > 0) {
        Some(d) => {
            if d != h.data_start {
                warnings.push(format!(
                    "POINT:DATA_START = {d} but header word 9 = {}; using POINT:DATA_START",
                    h.data_start
                ));
            }
            d
        }
        None => h.data_start,
    };
    if data_start == 0 {
        return Err(("header", "data section start block is 0".into()));
    }
    let offset = (usize::from(data_start) - 1) * BLOCK;
    if offset > file.len() {
        return Err(("header", format!("data section starts at block {data_start}, past the end of the file")));
    }

    let analog_channels = match pu16("ANALOG", "USED") {
        Some(n) => usize::from(n),
        None if h.analog_samples_per_frame > 0 => usize::from(h.analog_words_per_frame / h.analog_samples_per_frame),
        None => 0,
    };
    if analog_channels > MAX_ANALOG_CHANNELS {
        return Err((
            "ANALOG:USED",
            format!(
                "{analog_channels} analog channels: more than the {MAX_ANALOG_CHANNELS} any capture system \
                 records (a damaged count?)"
            ),
        ));
    }
    let header_spf = usize::from(h.analog_samples_per_frame);
    let mut point_rate = pf64("POINT", "RATE").filter(|&r| r > 0.0).unwrap_or_else(|| {
        let hr = f64::from(h.frame_rate);
        if prm.get("POINT", "RATE").is_some() || !prm.groups.is_empty() {
            warnings.push(format!("POINT:RATE missing or not positive; using the header rate {hr} Hz"));
        }
        hr
    });
    let hr = f64::from(h.frame_rate);
    if point_rate > 0.0 && hr > 0.0 && (point_rate - hr).abs() > 1e-3 * point_rate {
        warnings.push(format!("POINT:RATE = {point_rate} Hz but the header says {hr} Hz; using POINT:RATE"));
    }
    let analog_rate_param = pf64("ANALOG", "RATE").filter(|&r| r > 0.0);
    let mut samples_per_frame = header_spf.max(1);
    if analog_channels > 0 {
        match (analog_rate_param, point_rate > 0.0 && point_rate.is_finite()) {
            (Some(ar), true) => {
                let ratio = ar / point_rate;
                let r = ratio.round();
                if r >= 1.0 && (ratio - r).abs() < 1e-3 * ratio {
                    samples_per_frame = r as usize;
                } else {
                    warnings.push(format!(
                        "ANALOG:RATE {ar} Hz is not a whole multiple of POINT:RATE {point_rate} Hz; using {} samples per frame",
                        samples_per_frame
                    ));
                }
            }
            (Some(ar), false) => {
                warnings.push(format!(
                    "no usable point rate; derived from ANALOG:RATE {ar} Hz / {samples_per_frame} samples per frame"
                ));
                point_rate = ar / samples_per_frame as f64;
            }
            (None, _) => {}
        }
        if samples_per_frame != header_spf {
            warnings.push(format!(
                "analog samples per frame: parameters give {samples_per_frame}, header word 10 says {header_spf}; using {samples_per_frame}"
            ));
        }
        let words = samples_per_frame.saturating_mul(analog_channels);
        if words != usize::from(h.analog_words_per_frame) {
            warnings.push(format!(
                "analog words per frame: parameters give {words}, header word 3 says {}",
                h.analog_words_per_frame
            ));
        }
    } else {
        samples_per_frame = header_spf;
    }
    let analog_rate = point_rate * samples_per_frame as f64;

    // Frame count (FORMATS.md §1.6): FRAMES, then TRIAL (lo + hi·65536), then LONG_FRAMES.
    let header_frames = usize::from(h.last_frame).saturating_sub(usize::from(h.first_frame)) + 1;
    let trial_frames = trial_field(prm, "ACTUAL_START_FIELD")
        .zip(trial_field(prm, "ACTUAL_END_FIELD"))
        .filter(|(s, e)| e >= s)
        .map(|(s, e)| (e - s) as usize + 1);
    let long_frames = pf64("POINT", "LONG_FRAMES").filter(|&v| v > 0.0).map(|v| v.round() as usize);
    let point_frames = prm.get("POINT", "FRAMES").and_then(|p| match &p.value {
        ParamValue::Float(v) => v.first().filter(|x| x.is_finite() && **x >= 0.0).map(|&x| x.round() as usize),
        _ => p.first_u16().map(usize::from),
    });
    let declared = match point_frames {
        Some(65535) | None => trial_frames
            .or(long_frames)
            .or(point_frames)
            .unwrap_or(if prm.groups.is_empty() || h.last_frame != 65535 { header_frames } else { 65535 }),
        Some(n) => n,
    };
    let declared = declared.min(u32::MAX as usize);

    let mut layout = DataLayout {
        offset,
        points,
        analog_channels,
        samples_per_frame,
        frames: declared,
        float,
        scale,
        analog_unsigned: false,
    };
    let frame_bytes = layout.frame_bytes().ok_or(("data section", "frame size overflows".to_string()))?;
    let available = file.len() - offset;
    if let Some(complete) = available.checked_div(frame_bytes) {
        if complete < declared {
            warnings.push(format!(
                "data section holds {complete} complete frames of the {declared} declared; importing {complete}"
            ));
            layout.frames = complete;
        }
    } else if declared > available {
        // Frames without points or analogs need no bytes; a count beyond the file's size is corrupt.
        layout.frames = 0;
        warnings.push(format!("{declared} frames declared with no point or analog data; ignored"));
    }

    // ANALOG:FORMAT; without it, offsets near 32767 in a 16-bit file mean unsigned (§1.5).
    if !float {
        let format = prm.get("ANALOG", "FORMAT").map(|p| p.string().to_ascii_uppercase());
        layout.analog_unsigned = match format.as_deref() {
            Some("UNSIGNED") => true,
            Some(_) => false,
            None => {
                let offsets: Vec<u16> = prm.series("ANALOG", "OFFSET").iter().flat_map(|p| p.u16s()).collect();
                let hint = !offsets.is_empty() && offsets.iter().all(|&o| (30000..=35000).contains(&o));
                if hint {
                    warnings.push(
                        "ANALOG:FORMAT missing and every OFFSET is near 32767: reading analog values as unsigned"
                            .into(),
                    );
                }
                hint
            }
        };
    }
    Ok((layout, point_rate, analog_rate, declared))
}

/// TRIAL:<name> as `lo + hi·65536` (FORMATS.md §1.6: not ·65535).
pub fn trial_field(prm: &Parameters, name: &str) -> Option<u32> {
    let v = prm.get("TRIAL", name)?.u16s();
    trial_words(&v)
}

/// Combines a TRIAL field's two 16-bit words, low word first.
pub fn trial_words(v: &[u16]) -> Option<u32> {
    match v {
        [lo, hi, ..] => Some(u32::from(*lo) + u32::from(*hi) * 65536),
        [lo] => Some(u32::from(*lo)),
        [] => None,
    }
}

/// Unit conversion of one model-output quantity: (scale to SI, unit string after conversion).
///
/// `per_kg`: the file's kinetics are normalised to body mass although the unit parameter does
/// not say so, as Vicon Plug-in Gait writes them (`MOMENT_UNITS` "Nmm" holding N·mm/kg, "W"
/// holding W/kg, "N" holding N/kg); a `/kg` in the unit string counts as well.
fn quantity_unit(kind: PointKind, unit: &str, length: f64, per_kg: bool) -> (f64, String) {
    let u = unit.trim();
    let lower = u.to_ascii_lowercase();
    let kg = |base: &str, says_kg: bool| if says_kg || per_kg { format!("{base}/kg") } else { base.to_string() };
    let strip_kg = |s: &str| -> (String, bool) {
        let t: String = s.to_ascii_lowercase().chars().filter(|c| !c.is_whitespace()).collect();
        match t.strip_suffix("/kg") {
            Some(b) => (b.to_string(), true),
            None => (t, false),
        }
    };
    match kind {
        PointKind::Markers => (length, "m".into()),
        PointKind::Angles => match lower.as_str() {
            "rad" | "radian" | "radians" => (1.0, "rad".into()),
            _ => (std::f64::consts::PI / 180.0, "rad".into()),
        },
        PointKind::Moments => match moment_scale(u) {
            Some((s, says_kg)) => (s, kg("N.m", says_kg)),
            None if u.is_empty() => (1e-3, kg("N.m", false)),
            None => (1.0, normalise_unit(u)),
        },
        PointKind::Forces => {
            let (base, says_kg) = strip_kg(u);
            match base.as_str() {
                "" | "n" | "nt" | "newton" | "newtons" => (1.0, kg("N", says_kg)),
                _ => (1.0, normalise_unit(u)),
            }
        }
        PointKind::Powers => {
            let (base, says_kg) = strip_kg(u);
            match base.as_str() {
                "" | "w" | "watt" | "watts" => (1.0, kg("W", says_kg)),
                _ => (1.0, normalise_unit(u)),
            }
        }
        PointKind::Scalars => match length_scale(u) {
            Some(s) => (s, "m".into()),
            None => (1.0, normalise_unit(u)),
        },
    }
}

/// Largest magnitude a body-mass-normalised model output reaches in any movement, per kind
/// (N·m/kg, N/kg, W/kg): walking peaks near 1.5 N·m/kg, 12 N/kg and 4 W/kg, sprinting and
/// landing a few times more. A Vicon file whose outputs exceed it holds absolute values.
fn per_kg_ceiling(kind: PointKind) -> Option<f64> {
    match kind {
        PointKind::Moments => Some(20.0),
        PointKind::Forces => Some(100.0),
        PointKind::Powers => Some(100.0),
        _ => None,
    }
}

/// Whether the kinetics of this file are normalised to body mass although no unit says `/kg`:
/// files written by Vicon software (Plug-in Gait, the Vicon model that writes FORCES, MOMENTS
/// and POWERS, divides them by the subject's mass).
fn vicon_model_outputs(prm: &Parameters) -> bool {
    ["COMPANY", "SOFTWARE"].iter().any(|n| {
        prm.get("MANUFACTURER", n).is_some_and(|p| {
            let t = p.string().to_ascii_lowercase();
            t.contains("vicon") || t.contains("nexus")
        })
    })
}

/// Builds the session from a parsed file.
pub(super) fn build(f: &C3dFile, bytes: &[u8], path: &Path, opts: &ImportOptions) -> Result<Session, C3dError> {
    let prm = &f.parameters;
    let mut warnings = f.warnings.clone();
    let mut s = Session::default();
    let text = |g: &str, n: &str| prm.get(g, n).map(|p| p.string()).filter(|t| !t.is_empty());

    // Source and software.
    let version = text("MANUFACTURER", "VERSION_LABEL").or_else(|| {
        prm.get("MANUFACTURER", "VERSION").and_then(|p| match &p.value {
            ParamValue::Char(_) => Some(p.string()).filter(|t| !t.is_empty()),
            _ => {
                let v = p.f64s();
                (!v.is_empty()).then(|| v.iter().map(|x| format!("{x}")).collect::<Vec<_>>().join("."))
            }
        })
    });
    // "Vicon" + "Vicon Nexus" + version → "Vicon Nexus <version>": no repeated company name.
    let product = text("MANUFACTURER", "SOFTWARE");
    let company =
        text("MANUFACTURER", "COMPANY").filter(|c| !product.as_deref().is_some_and(|p| p.starts_with(c.as_str())));
    let software: Vec<String> = [company, product, version].into_iter().flatten().collect();
    let software = (!software.is_empty()).then(|| software.join(" "));
    s.meta.sources.push(crate::import::source_file(path, bytes, "c3d", software));
    s.meta.start_time_ns = session::DEFAULT_START_TIME_NS;
    let first_frame = trial_field(prm, "ACTUAL_START_FIELD")
        .filter(|&v| v > 0)
        .map(u64::from)
        .unwrap_or(u64::from(f.header.first_frame.max(1)));
    s.meta.first_frame = Some(first_frame);

    if !(f.point_rate > 0.0 && f.point_rate.is_finite()) && (f.layout.frames > 0) {
        return Err(C3dError::Invalid {
            path: path.to_path_buf(),
            section: "POINT:RATE",
            what: format!("no usable frame rate (POINT:RATE and header give {})", f.point_rate),
        });
    }
    let point_rate = if f.point_rate > 0.0 && f.point_rate.is_finite() { f.point_rate } else { 1.0 };
    let analog_rate = if f.analog_rate > 0.0 && f.analog_rate.is_finite() { f.analog_rate } else { point_rate };

    // Lab axes.
    let y_screen = text("POINT", "Y_SCREEN").and_then(|t| Axis::parse(&t));
    if let Some(y) = y_screen {
        s.meta.lab.vertical = match y.index() {
            1 => Axis::PosY,
            _ => Axis::PosZ,
        };
    }

    points(f, prm, point_rate, &mut s, &mut warnings);
    let consumed = plates(f, prm, analog_rate, opts, &mut s, &mut warnings);
    analogs(f, prm, analog_rate, &consumed, &mut s, &mut warnings);
    let shift = (first_frame as f64 - 1.0) / point_rate;
    s.events = events::events(prm, &f.header, shift, &mut warnings);
    subject(prm, &mut s, &mut warnings);
    detect_vertical(&mut s, y_screen, &mut warnings);
    s.meta.lab.walking = s.detect_walking_direction();
    s.meta.warnings = warnings;
    Ok(s)
}

/// Labs with Y (or any axis) up are read as Z-up ones are: the vertical the data show (plates'
/// gravity, else the markers' spread) replaces POINT:Y_SCREEN when that is absent, or when the
/// plates contradict it; the change is recorded as a warning (and in the session's lab axes).
fn detect_vertical(s: &mut Session, y_screen: Option<Axis>, warnings: &mut Vec<String>) {
    let Some((axis, evidence)) = s.detect_vertical() else {
        return;
    };
    // Another axis, not the declared one reversed: a plate with the opposite sign convention
    // or markers below the origin do not make a lab upside down.
    let trusted = evidence == session::VerticalEvidence::Plates || y_screen.is_none();
    if axis.index() != s.meta.lab.vertical.index() && trusted {
        let declared = y_screen.map_or_else(|| "absent".to_string(), |a| a.to_string());
        warnings.push(format!(
            "lab vertical {axis}, detected from {evidence} (POINT:Y_SCREEN {declared}); the data are used as recorded with {axis} up"
        ));
        s.meta.lab.vertical = axis;
    }
}

fn points(f: &C3dFile, prm: &Parameters, rate: f64, s: &mut Session, warnings: &mut Vec<String>) {
    let n = f.points.points;
    if n == 0 {
        return;
    }
    let frames = f.points.frames;
    let motion_analysis = prm.get("MANUFACTURER", "COMPANY").is_some_and(|p| p.string().starts_with("Motion Analysis"));
    let mut raw_labels = prm.strings_concat("POINT", "LABELS");
    if motion_analysis {
        let d = prm.strings_concat("POINT", "DESCRIPTIONS");
        if d.len() >= n && d.iter().take(n).all(|x| !x.is_empty()) {
            raw_labels = d;
        }
    }
    if raw_labels.len() < n && !prm.groups.is_empty() {
        warnings.push(format!("POINT:USED = {n} but only {} labels; the rest are named POINT<n>", raw_labels.len()));
    }
    raw_labels.resize(n, String::new());
    raw_labels.truncate(n);

    // Subject prefixes.
    let mut prefixes: Vec<String> = prm
        .get("SUBJECTS", "LABEL_PREFIXES")
        .map(|p| p.strings())
        .unwrap_or_default()
        .into_iter()
        .filter(|p| !p.is_empty())
        .collect();
    prefixes.sort_by_key(|p| std::cmp::Reverse(p.len()));
    let mut found: Vec<String> = Vec::new();
    let strip = |label: &str, found: &mut Vec<String>| -> String {
        let prefix = prefixes
            .iter()
            .find(|p| label.starts_with(p.as_str()) && label.len() > p.len())
            .cloned()
            .or_else(|| label.find(':').filter(|&i| i > 0 && i + 1 < label.len()).map(|i| label[..=i].to_string()));
        match prefix {
            Some(p) => {
                let rest = label[p.len()..].to_string();
                if !found.contains(&p) {
                    found.push(p);
                }
                rest
            }
            None => label.to_string(),
        }
    };
    let mut names: Vec<String> = raw_labels
        .iter()
        .enumerate()
        .map(|(i, l)| if l.is_empty() { format!("POINT{}", i + 1) } else { strip(l, &mut found) })
        .collect();
    for p in prefixes.iter() {
        if !found.contains(p) {
            found.push(p.clone());
        }
    }
    s.meta.subject_prefixes = found;

    // Kinds from POINT:ANGLES, FORCES, MOMENTS, POWERS, SCALARS.
    let mut kind_of: HashMap<String, PointKind> = HashMap::new();
    for (param, kind) in [
        ("ANGLES", PointKind::Angles),
        ("FORCES", PointKind::Forces),
        ("MOMENTS", PointKind::Moments),
        ("POWERS", PointKind::Powers),
        ("SCALARS", PointKind::Scalars),
    ] {
        for l in prm.strings_concat("POINT", param) {
            if !l.is_empty() {
                kind_of.entry(l).or_insert(kind);
            }
        }
    }
    let kinds: Vec<PointKind> = raw_labels
        .iter()
        .zip(&names)
        .map(|(raw, name)| kind_of.get(raw).or_else(|| kind_of.get(name)).copied().unwrap_or(PointKind::Markers))
        .collect();

    // Units: one string, or one per point (Optotrak).
    let units = prm.strings_concat("POINT", "UNITS");
    let unit_scale = |u: &str| -> Option<f64> { if u.trim().is_empty() { None } else { length_scale(u) } };
    let global = units.first().map(String::as_str).unwrap_or("");
    let global_scale = unit_scale(global).unwrap_or_else(|| {
        if !global.trim().is_empty() {
            warnings.push(format!("POINT:UNITS {global:?} is not a length unit; assuming mm"));
        }
        1e-3
    });
    let per_point: Vec<f64> = if units.len() == n && n > 1 {
        units.iter().map(|u| unit_scale(u).unwrap_or(global_scale)).collect()
    } else {
        vec![global_scale; n]
    };
    let res_scale = global_scale;
    let unit_param = |k: PointKind| -> String {
        let name = match k {
            PointKind::Angles => "ANGLE_UNITS",
            PointKind::Forces => "FORCE_UNITS",
            PointKind::Moments => "MOMENT_UNITS",
            PointKind::Powers => "POWER_UNITS",
            PointKind::Scalars => "SCALAR_UNITS",
            PointKind::Markers => "UNITS",
        };
        prm.get("POINT", name).map(|p| p.string()).unwrap_or_default()
    };

    let vicon = vicon_model_outputs(prm);
    let time = TimeBase::new(Hz(rate), Seconds(0.0), frames);
    for kind in PointKind::all() {
        let idx: Vec<usize> = (0..n).filter(|&i| kinds[i] == kind).collect();
        if idx.is_empty() {
            continue;
        }
        let (qscale, unit) = quantity_unit(kind, &unit_param(kind), global_scale, vicon);
        let mut sn: Vec<String> = idx.iter().map(|&i| std::mem::take(&mut names[i])).collect();
        make_unique(&mut sn, "point", warnings);
        let m = idx.len();
        let mut series = PointSeries {
            kind,
            time,
            names: sn,
            unit,
            values: Vec::with_capacity(frames * m),
            valid: Vec::with_capacity(frames * m),
            residual: Vec::with_capacity(frames * m),
            camera_mask: Vec::with_capacity(frames * m),
        };
        let p = &f.points;
        // Per-kg labels from the Vicon rule only while the values look normalised (PiG's
        // NormalisedGRF is in % body weight and is left out of the check).
        if let Some(ceiling) = per_kg_ceiling(kind).filter(|_| vicon && series.unit.ends_with("/kg"))
            && !unit_param(kind).to_ascii_lowercase().contains("/kg")
        {
            let peak = (0..frames)
                .flat_map(|fr| idx.iter().zip(&series.names).map(move |(&i, nm)| (fr * n + i, nm)))
                .filter(|(k, n)| p.valid.get(*k).copied().unwrap_or(false) && !is_normalised_grf(n))
                .filter_map(|(k, _)| p.xyz.get(k))
                .flat_map(|xyz| xyz.iter().map(|v| (v * qscale).abs()))
                .filter(|v| v.is_finite())
                .fold(0.0_f64, f64::max);
            if peak > ceiling {
                let unit = series.unit.trim_end_matches("/kg").to_string();
                warnings.push(format!(
                    "POINT:{}: {kind:?} peak {peak:.1} {unit} is above any body-mass-normalised value; labelled {unit}, not {unit}/kg",
                    match kind {
                        PointKind::Forces => "FORCE_UNITS",
                        PointKind::Moments => "MOMENT_UNITS",
                        _ => "POWER_UNITS",
                    }
                ));
                series.unit = unit.clone();
            }
        }
        if kind == PointKind::Forces && series.unit.ends_with("/kg") {
            let grf: Vec<&str> = series.names.iter().filter(|n| is_normalised_grf(n)).map(String::as_str).collect();
            if !grf.is_empty() {
                warnings.push(format!(
                    "model outputs {} are in % body weight, not {} as the rest of /model_outputs/forces",
                    grf.join(", "),
                    series.unit
                ));
            }
        }
        for fr in 0..frames {
            for &i in &idx {
                let k = fr * n + i;
                let sc = if kind == PointKind::Markers { per_point[i] } else { qscale };
                let (xyz, ok) =
                    (p.xyz.get(k).copied().unwrap_or([f64::NAN; 3]), p.valid.get(k).copied().unwrap_or(false));
                series.values.push(if ok { Vec3::new(xyz[0] * sc, xyz[1] * sc, xyz[2] * sc) } else { nan3() });
                series.valid.push(ok);
                series.residual.push(p.residual.get(k).map_or(f64::NAN, |r| r * res_scale));
                series.camera_mask.push(p.camera_mask.get(k).copied().unwrap_or(0));
            }
        }
        s.points.push(series);
    }
}

/// Plug-in Gait's ground reaction normalised to body weight (`LNormalisedGRF`), in %.
fn is_normalised_grf(name: &str) -> bool {
    let n = name.to_ascii_lowercase();
    (n.contains("normalised") || n.contains("normalized")) && n.contains("grf")
}

/// Makes names unique by appending `#2`, `#3`, … with a warning.
fn make_unique(names: &mut [String], what: &str, warnings: &mut Vec<String>) {
    let mut seen: HashMap<String, usize> = HashMap::new();
    for n in names.iter() {
        seen.entry(n.clone()).or_insert(0);
    }
    let mut count: HashMap<String, usize> = HashMap::new();
    for name in names.iter_mut() {
        let c = count.entry(name.clone()).or_insert(0);
        *c += 1;
        if *c > 1 {
            let mut k = *c;
            let mut candidate = format!("{name}#{k}");
            while seen.contains_key(&candidate) {
                k += 1;
                candidate = format!("{name}#{k}");
            }
            warnings.push(format!("duplicate {what} label {name:?} renamed {candidate:?}"));
            seen.insert(candidate.clone(), 0);
            *name = candidate;
        }
    }
}

/// Per-channel analog scaling `(raw − OFFSET)·SCALE·GEN_SCALE` (FORMATS.md §1.5).
pub(super) struct AnalogScaling {
    pub offset: Vec<f64>,
    pub scale: Vec<f64>,
    pub gen_scale: f64,
}

pub(super) fn analog_scaling(f: &C3dFile, prm: &Parameters, warnings: &mut Vec<String>) -> AnalogScaling {
    let a = f.analog.channels;
    let gen_scale = prm.get("ANALOG", "GEN_SCALE").and_then(|p| p.first_f64()).filter(|v| v.is_finite());
    if gen_scale.is_none() && a > 0 {
        warnings.push("ANALOG:GEN_SCALE missing; using 1".into());
    }
    let mut scale = prm.f64s_concat("ANALOG", "SCALE");
    if scale.len() < a {
        warnings.push(format!("ANALOG:SCALE has {} values for {a} channels; using 1 for the rest", scale.len()));
        scale.resize(a, 1.0);
    }
    // OFFSET follows ANALOG:FORMAT in float files too: Vicon Workstation DEC-REAL files store
    // OFFSET −32768 (i.e. u16 32768) with FORMAT UNSIGNED and raw floats around 32768.
    let unsigned = f.layout.analog_unsigned
        || prm.get("ANALOG", "FORMAT").is_some_and(|p| p.string().eq_ignore_ascii_case("UNSIGNED"));
    let mut offset: Vec<f64> = Vec::new();
    for p in prm.series("ANALOG", "OFFSET") {
        match &p.value {
            ParamValue::Int(v) if unsigned => offset.extend(v.iter().map(|&x| f64::from(x as u16))),
            _ => offset.extend(p.f64s()),
        }
    }
    if offset.len() < a {
        if !offset.is_empty() || !prm.groups.is_empty() {
            warnings.push(format!("ANALOG:OFFSET has {} values for {a} channels; using 0 for the rest", offset.len()));
        }
        offset.resize(a, 0.0);
    }
    AnalogScaling { offset, scale, gen_scale: gen_scale.unwrap_or(1.0) }
}

/// Scaled values of channel `c` (0-based), one per analog sample.
fn scaled_channel(f: &C3dFile, sc: &AnalogScaling, c: usize) -> Vec<f64> {
    let a = f.analog.channels;
    let (o, k) = (sc.offset.get(c).copied().unwrap_or(0.0), sc.scale.get(c).copied().unwrap_or(1.0) * sc.gen_scale);
    f.analog.raw.iter().skip(c).step_by(a.max(1)).map(|&r| (r - o) * k).collect()
}

/// Corners farther than this from the lab origin are corrupt (FP_Type1.c3d plates 2–4).
const MAX_CORNER_M: f64 = 100.0;

/// Matrix `k` (0-based) of FORCE_PLATFORM:CAL_MATRIX (6, 6, n), stored column-major:
/// element (i, j) = `values[k*36 + j*6 + i]` (FORMATS.md §1.7).
pub fn cal_matrix(values: &[f64], k: usize) -> Option<Matrix6<f64>> {
    let m = values.get(k.checked_mul(36)?..k.checked_mul(36)?.checked_add(36)?)?;
    Some(Matrix6::from_column_slice(m))
}

fn plates(
    f: &C3dFile,
    prm: &Parameters,
    rate: f64,
    opts: &ImportOptions,
    s: &mut Session,
    warnings: &mut Vec<String>,
) -> Vec<bool> {
    let a = f.analog.channels;
    let mut consumed = vec![false; a];
    let used = prm.get("FORCE_PLATFORM", "USED").and_then(|p| p.first_u16()).map_or(0, usize::from);
    if used == 0 {
        return consumed;
    }
    let sc = analog_scaling(f, prm, &mut Vec::new());
    let types = prm.get("FORCE_PLATFORM", "TYPE").map(|p| p.u16s()).unwrap_or_default();
    let channel_p = prm.get("FORCE_PLATFORM", "CHANNEL");
    let channels = channel_p.map(|p| p.u16s()).unwrap_or_default();
    let stride = channel_p.and_then(|p| p.dims.first()).map_or(6, |&d| usize::from(d).max(1));
    let corners = prm.get("FORCE_PLATFORM", "CORNERS").map(|p| p.f64s()).unwrap_or_default();
    let origins = prm.get("FORCE_PLATFORM", "ORIGIN").map(|p| p.f64s()).unwrap_or_default();
    let cal = prm.get("FORCE_PLATFORM", "CAL_MATRIX").map(|p| p.f64s()).unwrap_or_default();
    let units = prm.get("POINT", "UNITS").map(|p| p.string()).unwrap_or_default();
    let ls = length_scale(&units).unwrap_or(1e-3);
    let threshold = opts.cop_threshold.0;
    let samples = f.analog.samples;
    let time = TimeBase::new(Hz(rate), Seconds(0.0), samples);
    let mut type4_index = 0usize;

    // Plates past the TYPE array are not described at all: one warning for all of them (a corrupt
    // USED of 65,535 gave one line per plate, megabytes of warnings kept in the session record).
    if used > types.len() {
        let first = types.len() + 1;
        let plates = if used == first { format!("plate {used}") } else { format!("plates {first}–{used}") };
        warnings.push(format!(
            "FORCE_PLATFORM:USED is {used} but FORCE_PLATFORM:TYPE describes {}; force {plates} skipped",
            types.len()
        ));
    }
    for (plate, &ty) in types.iter().enumerate().take(used) {
        let number = plate + 1;
        let n_ch = match ty {
            1 | 2 | 4 => 6,
            3 => 8,
            _ => {
                warnings.push(format!("force plate {number}: TYPE {ty} is not supported (1–4); skipped"));
                continue;
            }
        };
        let chans: Vec<usize> =
            (0..n_ch).map(|k| channels.get(plate * stride + k).map_or(0, |&c| usize::from(c))).collect();
        // A channel feeds one plate: a plate reusing consumed channels is a corrupt declaration,
        // and refusing it bounds the plates' memory by the analog data's size.
        if let Some(&c) = chans.iter().find(|&&c| c >= 1 && consumed.get(c - 1).copied().unwrap_or(false)) {
            warnings
                .push(format!("force plate {number}: analog channel {c} already belongs to another plate; skipped"));
            continue;
        }
        if chans.iter().any(|&c| c == 0 || c > a) {
            warnings.push(format!(
                "force plate {number}: FORCE_PLATFORM:CHANNEL {chans:?} refers to channels past the {a} analog channels; skipped"
            ));
            continue;
        }
        let Some(c) = corners.get(plate * 12..plate * 12 + 12) else {
            warnings.push(format!("force plate {number}: FORCE_PLATFORM:CORNERS missing; skipped"));
            continue;
        };
        let cn = |i: usize| Vec3::new(c[3 * i], c[3 * i + 1], c[3 * i + 2]);
        let cs = [cn(0), cn(1), cn(2), cn(3)];
        if cs.iter().any(|v| !v.iter().all(|x| x.is_finite() && (x * ls).abs() < MAX_CORNER_M)) {
            warnings.push(format!(
                "force plate {number}: FORCE_PLATFORM:CORNERS {c:?} are not plausible lab positions; skipped"
            ));
            continue;
        }
        let Some((r, centre)) = plate_frame(&cs) else {
            warnings.push(format!("force plate {number}: degenerate FORCE_PLATFORM:CORNERS; skipped"));
            continue;
        };
        let origin = match origins.get(plate * 3..plate * 3 + 3) {
            Some(o) => Vec3::new(o[0], o[1], o[2]),
            None => {
                warnings.push(format!("force plate {number}: FORCE_PLATFORM:ORIGIN missing; using 0"));
                Vec3::zeros()
            }
        };
        let kind = match ty {
            1 => PlateChannels::Type1,
            2 => PlateChannels::Type2,
            3 => {
                if origin.x == 0.0 || origin.y == 0.0 {
                    warnings.push(format!(
                        "force plate {number}: TYPE 3 with ORIGIN {:?} gives no sensor spacing; its CoP and moments are not meaningful",
                        [origin.x, origin.y, origin.z]
                    ));
                }
                PlateChannels::Type3 { a: origin.x.abs(), b: origin.y.abs(), az0: -origin.z.abs() }
            }
            _ => {
                // CAL_MATRIX (6,6,n) holds one matrix per TYPE-4 plate... or per plate: use the
                // plate index when there is one matrix per plate, else the type-4 index.
                let per_plate = cal.len() >= used * 36;
                let k = if per_plate { plate } else { type4_index };
                type4_index += 1;
                let Some(m) = cal_matrix(&cal, k) else {
                    warnings.push(format!("force plate {number}: TYPE 4 without FORCE_PLATFORM:CAL_MATRIX; skipped"));
                    continue;
                };
                PlateChannels::Type4 { cal: Box::new(m) }
            }
        };
        let data: Vec<Vec<f64>> = chans.iter().map(|&c| scaled_channel(f, &sc, c - 1)).collect();
        let origin_used = if ty == 3 { Vec3::zeros() } else { origin };
        let prepared = PreparedPlate::new(&kind, origin_used);
        let lab = LabTransform::new(&r, centre);
        let mut fp = ForcePlate {
            name: number.to_string(),
            plate_type: ty,
            corners: Some([cs[0] * ls, cs[1] * ls, cs[2] * ls, cs[3] * ls]),
            time,
            force: Vec::with_capacity(samples),
            moment: Vec::with_capacity(samples),
            cop: Vec::with_capacity(samples),
            free_moment: Vec::with_capacity(samples),
            valid: Vec::with_capacity(samples),
            cop_valid: Vec::with_capacity(samples),
        };
        let mut ch = [0.0f64; 8];
        let v3 = |a: [f64; 3], k: f64| Vec3::new(a[0] * k, a[1] * k, a[2] * k);
        for k in 0..samples {
            for (slot, d) in ch.iter_mut().zip(&data) {
                *slot = d.get(k).copied().unwrap_or(f64::NAN);
            }
            let w = prepared
                .wrench(&ch[..n_ch], threshold)
                .filter(|w| w.force.iter().chain(&w.moment_centre).all(|v| v.is_finite()));
            match w {
                Some(w) => {
                    let (f_lab, m_lab, cop, tz) = lab.apply(&w);
                    let cop_ok = w.cop[0].is_finite() && w.tz.is_finite();
                    fp.force.push(v3(f_lab, 1.0));
                    fp.moment.push(v3(m_lab, ls));
                    fp.valid.push(true);
                    if cop_ok {
                        fp.cop.push(v3(cop, ls));
                        fp.free_moment.push(v3(tz, ls));
                    } else {
                        fp.cop.push(nan3());
                        fp.free_moment.push(nan3());
                    }
                    fp.cop_valid.push(cop_ok);
                }
                None => {
                    fp.force.push(nan3());
                    fp.moment.push(nan3());
                    fp.cop.push(nan3());
                    fp.free_moment.push(nan3());
                    fp.valid.push(false);
                    fp.cop_valid.push(false);
                }
            }
        }
        for &c in &chans {
            if let Some(x) = consumed.get_mut(c - 1) {
                *x = true;
            }
        }
        s.force_plates.push(fp);
    }
    consumed
}

fn analogs(f: &C3dFile, prm: &Parameters, rate: f64, consumed: &[bool], s: &mut Session, warnings: &mut Vec<String>) {
    let a = f.analog.channels;
    if a == 0 {
        return;
    }
    let sc = analog_scaling(f, prm, warnings);
    let labels = prm.strings_concat("ANALOG", "LABELS");
    let descriptions = prm.strings_concat("ANALOG", "DESCRIPTIONS");
    let units = prm.strings_concat("ANALOG", "UNITS");
    let keep: Vec<usize> = (0..a).filter(|&c| !consumed.get(c).copied().unwrap_or(false)).collect();
    let mut names: Vec<String> = keep
        .iter()
        .map(|&c| labels.get(c).filter(|l| !l.is_empty()).cloned().unwrap_or_else(|| format!("ANALOG{}", c + 1)))
        .collect();
    make_unique(&mut names, "analog", warnings);
    let time = TimeBase::new(Hz(rate), Seconds(0.0), f.analog.samples);
    for (&c, name) in keep.iter().zip(names) {
        s.analogs.push(AnalogChannel {
            name,
            description: descriptions.get(c).cloned().unwrap_or_default(),
            unit: units.get(c).map(|u| normalise_unit(u)).unwrap_or_default(),
            time,
            samples: scaled_channel(f, &sc, c),
        });
    }
}

/// The subject field a parameter or label names (`Bodymass`, `weight`, `R_legLength`, …), compared
/// without case, separators or a `mm`/`kg` suffix.
fn subject_field_of(name: &str) -> Option<SubjectField> {
    let n: String = name.to_ascii_lowercase().chars().filter(|c| c.is_ascii_alphanumeric()).collect();
    let n = n.strip_suffix("mm").or_else(|| n.strip_suffix("kg")).unwrap_or(&n);
    Some(match n {
        "bodymass" | "mass" | "weight" | "bodyweight" => SubjectField::BodyMass,
        "height" | "bodyheight" => SubjectField::Height,
        "lleglength" | "leglengthl" | "leftleglength" | "leglengthleft" => SubjectField::LegLengthLeft,
        "rleglength" | "leglengthr" | "rightleglength" | "leglengthright" => SubjectField::LegLengthRight,
        "lkneewidth" | "kneewidthl" | "leftkneewidth" | "kneewidthleft" => SubjectField::KneeWidthLeft,
        "rkneewidth" | "kneewidthr" | "rightkneewidth" | "kneewidthright" => SubjectField::KneeWidthRight,
        "lanklewidth" | "anklewidthl" | "leftanklewidth" | "anklewidthleft" => SubjectField::AnkleWidthLeft,
        "ranklewidth" | "anklewidthr" | "rightanklewidth" | "anklewidthright" => SubjectField::AnkleWidthRight,
        _ => return None,
    })
}

/// Scale to kilograms of a mass unit, `None` when `unit` is not one.
fn mass_scale(unit: &str) -> Option<f64> {
    match unit.trim().to_ascii_lowercase().as_str() {
        "kg" | "kilogram" | "kilograms" | "kgs" => Some(1.0),
        "g" | "gram" | "grams" => Some(1e-3),
        "lb" | "lbs" | "pound" | "pounds" => Some(0.453_592_37),
        _ => None,
    }
}

/// Collects subject values with the parameter each came from: the first usable (finite,
/// positive) value of a field wins; an unusable one is kept only while nothing better is found,
/// so that [`Subject::check_values`] can name it.
struct SubjectReader {
    origin: Vec<(SubjectField, String)>,
}

impl SubjectReader {
    fn set(&mut self, subj: &mut Subject, f: SubjectField, v: f64, origin: String) {
        let slot = subj.field_mut(f);
        let better = match *slot {
            None => true,
            Some(old) => f.unusable(old).is_some() && f.unusable(v).is_none(),
        };
        if better {
            *slot = Some(v);
            self.origin.retain(|(g, _)| *g != f);
            self.origin.push((f, origin));
        }
    }
}

/// Subject from SUBJECTS:NAMES and, in this order, the Nexus `PROCESSING` group (Bodymass kg;
/// lengths mm → m), a `SUBJECT` group of parallel `LABELS`/`VALUES`/`UNITS` arrays (units
/// honoured), and `SUBJECTS:WEIGHT`/`MASS`/`HEIGHT` (the first subject's). Nexus repeats
/// PROCESSING parameters, the later copy often zeroed: the first usable value of a named field
/// wins, other parameters keep their last value as before. A value that is 0,
/// negative or not finite is unknown, with a warning naming the parameter; one outside its
/// plausible range is kept with a warning.
fn subject(prm: &Parameters, s: &mut Session, warnings: &mut Vec<String>) {
    let subj = &mut s.meta.subject;
    subj.name =
        prm.get("SUBJECTS", "NAMES").map(|p| p.strings()).unwrap_or_default().into_iter().find(|n| !n.is_empty());
    let mut r = SubjectReader { origin: Vec::new() };
    let mut other = BTreeMap::new();
    // Divide rather than multiply by 1e-3: 1505 mm gives 1.505 m, not 1.5050000000000001.
    let mm = |v: f64| v / 1000.0;
    if let Some(g) = prm.group("PROCESSING") {
        for p in &g.parameters {
            let Some(v) = p.first_f64() else {
                continue;
            };
            let origin = format!("PROCESSING:{}", p.name);
            match subject_field_of(&p.name) {
                Some(SubjectField::BodyMass) => r.set(subj, SubjectField::BodyMass, v, origin),
                Some(f) => r.set(subj, f, mm(v), origin),
                None if !v.is_finite() => {}
                // PiG's HeadOffset is an angle despite its name; every other *Offset is a length.
                None if p.name.eq_ignore_ascii_case("headoffset") => {
                    other.insert(p.name.clone(), v);
                }
                None => {
                    let is_length = ["Distance", "Width", "Length", "Offset", "Height", "Thickness"]
                        .iter()
                        .any(|k| p.name.to_ascii_lowercase().contains(&k.to_ascii_lowercase()));
                    other.insert(p.name.clone(), if is_length { mm(v) } else { v });
                }
            }
        }
    }
    // SUBJECT:LABELS / VALUES / UNITS (Schreiber & Moissenet 2019: weight kg, height m, …).
    let labels = prm.strings_concat("SUBJECT", "LABELS");
    let values = prm.f64s_concat("SUBJECT", "VALUES");
    let units = prm.strings_concat("SUBJECT", "UNITS");
    for (i, (label, &v)) in labels.iter().zip(&values).enumerate() {
        if label.is_empty() {
            continue;
        }
        let unit = units.get(i).map_or("", |u| u.trim());
        let origin = if unit.is_empty() {
            format!("SUBJECT:VALUES[{}] ({label})", i + 1)
        } else {
            format!("SUBJECT:VALUES[{}] ({label}, {unit})", i + 1)
        };
        match subject_field_of(label) {
            Some(SubjectField::BodyMass) => match mass_scale(unit) {
                Some(k) => r.set(subj, SubjectField::BodyMass, v * k, origin),
                None if unit.is_empty() => r.set(subj, SubjectField::BodyMass, v, origin),
                None => warnings.push(format!("{origin}: {unit:?} is not a mass unit; the value is not used")),
            },
            Some(f) => match length_scale(unit) {
                Some(k) => r.set(subj, f, v * k, origin),
                // No unit: metres when it reads as metres, else millimetres (the C3D default).
                None if unit.is_empty() => r.set(subj, f, if v > 3.0 { mm(v) } else { v }, origin),
                None => warnings.push(format!("{origin}: {unit:?} is not a length unit; the value is not used")),
            },
            None if v.is_finite() => {
                let v = length_scale(unit).map_or(v, |k| v * k);
                other.entry(label.clone()).or_insert(v);
            }
            None => {}
        }
    }
    // SUBJECTS:WEIGHT / MASS / BODY_MASS (kg) and HEIGHT (mm when above 3, else m), first subject.
    if let Some(g) = prm.group("SUBJECTS") {
        for p in &g.parameters {
            let Some(f) =
                subject_field_of(&p.name).filter(|f| matches!(f, SubjectField::BodyMass | SubjectField::Height))
            else {
                continue;
            };
            let Some(v) = p.first_f64() else {
                continue;
            };
            let v = if f == SubjectField::Height && v > 3.0 { mm(v) } else { v };
            r.set(subj, f, v, format!("SUBJECTS:{}", p.name));
        }
    }
    subj.other = other;
    let origin = |f: SubjectField| {
        r.origin.iter().find(|(g, _)| *g == f).map_or_else(|| f.key().to_string(), |(_, o)| o.clone())
    };
    warnings.extend(subj.check_values(origin));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trial_fields_combine_lo_plus_hi_times_65536() {
        assert_eq!(trial_words(&[63, 0]), Some(63));
        assert_eq!(trial_words(&[1, 1]), Some(65537));
        // 100 000 frames: lo = 34 464, hi = 1.
        assert_eq!(trial_words(&[34464, 1]), Some(100_000));
        assert_eq!(trial_words(&[65535, 65535]), Some(u32::MAX));
        assert_eq!(trial_words(&[]), None);
    }

    use super::super::header::Header;
    use super::super::parameters::{Group, Parameter};

    fn param(name: &str, value: ParamValue) -> Parameter {
        let dims = match &value {
            ParamValue::Int(v) if v.len() > 1 => vec![v.len() as u8],
            _ => Vec::new(),
        };
        Parameter { name: name.into(), dims, value, description: String::new(), locked: false }
    }

    fn header() -> Header {
        Header {
            parameter_block: 2,
            point_count: 1,
            analog_words_per_frame: 0,
            first_frame: 1,
            last_frame: 65535,
            max_interpolation_gap: 0,
            scale: -1.0,
            data_start: 3,
            analog_samples_per_frame: 0,
            frame_rate: 100.0,
            events: Vec::new(),
        }
    }

    /// Frames decoded for a 1-point float file with `stored` frames and these parameters.
    fn frames_with(frames: ParamValue, extra: Vec<Group>, stored: usize) -> (usize, usize, Vec<String>) {
        let mut groups = vec![Group {
            id: 1,
            name: "POINT".into(),
            description: String::new(),
            parameters: vec![
                param("USED", ParamValue::Int(vec![1])),
                param("SCALE", ParamValue::Float(vec![-1.0])),
                param("RATE", ParamValue::Float(vec![100.0])),
                param("DATA_START", ParamValue::Int(vec![3])),
                param("FRAMES", frames),
            ],
        }];
        groups.extend(extra);
        let prm = Parameters { groups };
        let file = vec![0u8; 1024 + 16 * stored];
        let mut w = Vec::new();
        let (l, _, _, declared) = layout(&file, &header(), &prm, &mut w).unwrap_or_else(|e| panic!("{e:?}"));
        (l.frames, declared, w)
    }

    #[test]
    fn frame_count_rules() {
        // Plain FRAMES.
        assert_eq!(frames_with(ParamValue::Int(vec![450]), vec![], 450).0, 450);
        // FRAMES = −1 (65535): TRIAL start 1, end 34464 + 1·65536 = 100 000.
        let trial = Group {
            id: 2,
            name: "TRIAL".into(),
            description: String::new(),
            parameters: vec![
                param("ACTUAL_START_FIELD", ParamValue::Int(vec![1, 0])),
                param("ACTUAL_END_FIELD", ParamValue::Int(vec![34464u16 as i16, 1])),
            ],
        };
        let (n, declared, _) = frames_with(ParamValue::Int(vec![-1]), vec![trial], 100_000);
        assert_eq!((n, declared), (100_000, 100_000));
        // Float FRAMES (ezc3d #351).
        assert_eq!(frames_with(ParamValue::Float(vec![70_000.0]), vec![], 70_000).0, 70_000);
        // FRAMES = 65535 without TRIAL: POINT:LONG_FRAMES is not in POINT here, so 65535.
        assert_eq!(frames_with(ParamValue::Int(vec![-1]), vec![], 65_535).1, 65_535);
        // Declared more than stored: the complete frames, with a warning.
        let (n, declared, w) = frames_with(ParamValue::Int(vec![500]), vec![], 120);
        assert_eq!((n, declared), (120, 500));
        assert!(w.iter().any(|m| m.contains("120 complete frames of the 500")));
    }

    #[test]
    fn cal_matrix_is_column_major() {
        let v: Vec<f64> = (0..72).map(f64::from).collect();
        let m = cal_matrix(&v, 1).unwrap_or_else(|| panic!("matrix"));
        // Element (row 1, column 2) of the second matrix = v[36 + 2*6 + 1].
        assert_eq!(m[(1, 2)], 49.0);
        assert!(cal_matrix(&v, 2).is_none());
    }

    #[test]
    fn model_output_units() {
        let (s, u) = quantity_unit(PointKind::Moments, "Nmm", 1e-3, false);
        assert_eq!((s, u.as_str()), (1e-3, "N.m"));
        let (s, u) = quantity_unit(PointKind::Moments, "Nmm", 1e-3, true);
        assert_eq!((s, u.as_str()), (1e-3, "N.m/kg"));
        assert_eq!(quantity_unit(PointKind::Powers, "W", 1e-3, true).1, "W/kg");
        assert_eq!(quantity_unit(PointKind::Forces, "N/kg", 1e-3, false).1, "N/kg");
        assert_eq!(quantity_unit(PointKind::Forces, "N", 1e-3, false).1, "N");
        assert_eq!(quantity_unit(PointKind::Scalars, "mm", 1e-3, true), (1e-3, "m".to_string()));
        let (s, u) = quantity_unit(PointKind::Angles, "deg", 1e-3, true);
        assert!((s - std::f64::consts::PI / 180.0).abs() < 1e-15 && u == "rad");
        assert_eq!(quantity_unit(PointKind::Markers, "", 1e-3, false).0, 1e-3);
    }

    /// Mass and height in a `SUBJECTS` group (first subject's), a height in mm, and a mass of 0
    /// with a usable one later: the usable value is read, with no warning; implausible values warn
    /// naming the parameter; a non-mass unit in a SUBJECT group is not used.
    #[test]
    fn subject_from_subjects_group_and_bad_values() {
        let group = |name: &str, parameters: Vec<Parameter>| Group {
            id: 1,
            name: name.into(),
            description: String::new(),
            parameters,
        };
        let prm = Parameters {
            groups: vec![group(
                "SUBJECTS",
                vec![
                    param("WEIGHT", ParamValue::Float(vec![0.0, 80.0])),
                    param("MASS", ParamValue::Float(vec![64.0])),
                    param("HEIGHT", ParamValue::Float(vec![1712.0])),
                ],
            )],
        };
        let (mut s, mut w) = (Session::default(), Vec::new());
        subject(&prm, &mut s, &mut w);
        assert_eq!(s.meta.subject.body_mass, Some(64.0));
        assert!((s.meta.subject.height.unwrap_or(0.0) - 1.712).abs() < 1e-12);
        assert!(w.is_empty(), "{w:?}");

        let text = |v: &[&str]| {
            let width = v.iter().map(|x| x.len()).max().unwrap_or(0);
            let bytes = v.iter().flat_map(|x| format!("{x:width$}").into_bytes()).collect();
            Parameter {
                name: String::new(),
                dims: vec![width as u8, v.len() as u8],
                value: ParamValue::Char(bytes),
                description: String::new(),
                locked: false,
            }
        };
        let labels = Parameter { name: "LABELS".into(), ..text(&["weight", "height", "L_legLength"]) };
        let units = Parameter { name: "UNITS".into(), ..text(&["lb", "cm", "m"]) };
        let values = Parameter { dims: vec![3], ..param("VALUES", ParamValue::Float(vec![105_000.0, 180.0, 800.0])) };
        let prm = Parameters { groups: vec![group("SUBJECT", vec![labels, units, values])] };
        let (mut s, mut w) = (Session::default(), Vec::new());
        subject(&prm, &mut s, &mut w);
        let m = s.meta.subject.body_mass.unwrap_or(0.0);
        assert!((m - 105_000.0 * 0.453_592_37).abs() < 1e-6, "{m}");
        assert!((s.meta.subject.height.unwrap_or(0.0) - 1.8).abs() < 1e-12);
        assert_eq!(s.meta.subject.leg_length_left, Some(800.0));
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(w[0].contains("SUBJECT:VALUES[1] (weight, lb)") && w[0].contains("10–300 kg"), "{w:?}");
        assert!(w[1].contains("SUBJECT:VALUES[3] (L_legLength, m)") && w[1].contains("0.3–1.5 m"), "{w:?}");
    }

    #[test]
    fn duplicate_names_get_suffixes() {
        let mut v = vec!["A".to_string(), "A".into(), "B".into(), "A#2".into()];
        let mut w = Vec::new();
        make_unique(&mut v, "point", &mut w);
        assert_eq!(v, vec!["A", "A#3", "B", "A#2"]);
        assert_eq!(w.len(), 1);
    }
}

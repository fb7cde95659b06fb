//! OpenSim text formats (FORMATS.md §4): TRC marker files, and MOT/STO storage files (joint
//! angles, inverse-dynamics moments, and per-foot ground reactions).
//!
//! OpenSim's lab frame is Y-up (`meta.lab.vertical = +Y`). Coordinates are kept as recorded,
//! only scaled to metres. Time comes from the file: a TRC or MOT time of 0 is the session's
//! `t = 0`, so the TRC, MOT and ANC of one trial share one clock.

use std::path::Path;

use crate::import::text::{self, Ctx, ParseError, TimeGrid};
use crate::import::{ImportOptions, source_file};
use crate::session::{self, AnalogChannel, Axis, ForcePlate, PointKind, PointSeries, Session, TimeBase, Vec3, nan3};
use crate::units::{Hz, Seconds, length_scale};

// ---------------------------------------------------------------------------------------------
// TRC
// ---------------------------------------------------------------------------------------------

/// Imports a TRC marker file. Header line 3 gives `DataRate` and `Units`; line 4 the marker
/// names (each followed by two empty cells); line 5 the `X1 Y1 Z1 …` labels; the data rows are
/// `Frame#, Time, x, y, z, …`, tab- or comma-delimited, with empty fields for missing markers.
/// The time base starts at the first row's `Time`; `meta.first_frame` is its `Frame#`.
pub fn import_trc_bytes(bytes: &[u8], path: &Path, _opts: &ImportOptions) -> Result<Session, ParseError> {
    let ctx = Ctx { path, format: "trc" };
    let text = text::decode(bytes);
    let lines = text::numbered_lines(&text);
    let header_line = |i: usize, what: &str| -> Result<(usize, &str), ParseError> {
        lines.get(i).copied().ok_or_else(|| ctx.err(i + 1, 1, format!("file ends before the {what} line")))
    };
    let (n1, l1) = header_line(0, "PathFileType")?;
    if !l1.trim_start().starts_with("PathFileType") {
        return Err(ctx.err(n1, 1, "expected `PathFileType` (TRC header line 1)"));
    }
    let (n2, l2) = header_line(1, "DataRate/CameraRate/… key")?;
    let (n3, l3) = header_line(2, "header value")?;
    let keys = header_fields(l2);
    let values = header_fields(l3);
    if !keys.first().is_some_and(|k| k.eq_ignore_ascii_case("DataRate")) {
        return Err(ctx.err(n2, 1, "expected `DataRate` (TRC header line 2)"));
    }
    if values.len() != keys.len() {
        return Err(ctx.err(
            n3,
            values.len().min(keys.len()) + 1,
            format!("{} header values for {} keys on line {n2}", values.len(), keys.len()),
        ));
    }
    let value_of = |key: &str| -> Option<(usize, &str)> {
        keys.iter().position(|k| k.eq_ignore_ascii_case(key)).and_then(|i| values.get(i).map(|v| (i + 1, *v)))
    };
    let (rate_col, rate_text) = value_of("DataRate").ok_or_else(|| ctx.err(n3, 1, "no DataRate value"))?;
    let rate = ctx.number(rate_text, n3, rate_col, false)?;
    if !(rate > 0.0 && rate <= text::MAX_RATE_HZ) {
        return Err(ctx.err(n3, rate_col, format!("DataRate {rate} is not a positive rate")));
    }
    let (units_col, units) = value_of("Units").ok_or_else(|| ctx.err(n3, 1, "no Units value"))?;
    let scale = length_scale(units).ok_or_else(|| ctx.err(n3, units_col, format!("unknown length unit {units:?}")))?;
    let header_markers = value_of("NumMarkers").and_then(|(_, v)| text::parse_number(v, false));
    let header_frames = value_of("NumFrames").and_then(|(_, v)| text::parse_number(v, false));

    let (n4, l4) = header_line(3, "marker-name")?;
    let delim = if l4.contains('\t') { '\t' } else { ',' };
    let name_fields = text::split(l4, delim);
    if !name_fields.first().is_some_and(|f| f.starts_with("Frame")) {
        return Err(ctx.err(n4, 1, "expected `Frame#` (TRC header line 4)"));
    }
    let mut names = Vec::new();
    for (c, f) in name_fields.iter().enumerate().skip(2) {
        if f.is_empty() {
            continue;
        }
        if (c - 2) % 3 != 0 {
            return Err(ctx.err(n4, c + 1, format!("marker name {f:?} is not at the start of an X,Y,Z group")));
        }
        names.push(f.to_string());
    }
    let (n5, l5) = header_line(4, "X1/Y1/Z1 label")?;
    if !text::split(l5, delim).get(2).is_some_and(|f| f.starts_with(['X', 'x'])) {
        return Err(ctx.err(n5, 3, "expected the X1, Y1, Z1, … labels (TRC header line 5)"));
    }
    let mut warnings = Vec::new();
    if let Some(h) = header_markers
        && h as usize != names.len()
    {
        warnings.push(format!("TRC header says NumMarkers {h}, line {n4} names {} markers", names.len()));
    }

    let width = 2 + 3 * names.len();
    let mut frames: Vec<u64> = Vec::new();
    let mut times: Vec<f64> = Vec::new();
    let mut values: Vec<Vec3> = Vec::new();
    let mut valid: Vec<bool> = Vec::new();
    for &(n, line) in lines.iter().skip(5) {
        if line.trim().is_empty() {
            continue;
        }
        let fields = text::split(line, delim);
        let used = text::trim_trailing_empty(fields.clone()).len();
        if used > width || fields.len() < width {
            return Err(ctx.err(
                n,
                fields.len().min(width) + 1,
                format!("{} fields, expected {width} (Frame#, Time, 3 × {} markers)", fields.len(), names.len()),
            ));
        }
        let frame = ctx.number(fields.first().copied().unwrap_or(""), n, 1, false)?;
        let time = ctx.number(fields.get(1).copied().unwrap_or(""), n, 2, false)?;
        frames.push(frame.max(0.0) as u64);
        times.push(time);
        for (m, marker) in names.iter().enumerate() {
            let mut v = Vec3::zeros();
            let mut present = 0;
            for k in 0..3 {
                let c = 2 + 3 * m + k;
                if let Some(x) = ctx.optional_number(fields.get(c).copied().unwrap_or(""), n, c + 1, false)? {
                    v[k] = x * scale;
                    present += 1;
                }
            }
            match present {
                3 if v.iter().all(|x| x.is_finite()) => {
                    values.push(v);
                    valid.push(true);
                }
                0 | 3 => {
                    values.push(nan3());
                    valid.push(false);
                }
                _ => {
                    return Err(ctx.err(n, 3 + 3 * m, format!("marker {marker} has only {present} of 3 coordinates")));
                }
            }
        }
    }
    if frames.is_empty() {
        return Err(ctx.err(n5 + 1, 1, "no data rows"));
    }
    if let Some(h) = header_frames
        && h as usize != frames.len()
    {
        warnings.push(format!("TRC header says NumFrames {h}, the file has {} data rows", frames.len()));
    }
    let start = times.first().copied().unwrap_or(0.0);
    // The first stamp is the series' start: finite and in range, or an error at its row.
    if let Err(e) = text::check_stamp(0, start) {
        return Err(ctx.err(n5 + 1, 2, e.to_string()));
    }
    let grid = text::time_grid(&times);
    if let Ok(TimeGrid::Resample { .. }) = grid {
        warnings.push(format!(
            "TRC Time column is not uniform at DataRate {rate} Hz; the DataRate grid from the first time is used"
        ));
    } else if let Ok(TimeGrid::Uniform { rate: r, .. }) = grid
        && (r - rate).abs() > 0.01 * rate
    {
        warnings.push(format!("TRC Time column runs at {r:.3} Hz, header DataRate is {rate} Hz; DataRate used"));
    }
    let time = TimeBase::new(Hz(rate), Seconds(start), frames.len());
    let mut markers = PointSeries::new_invalid(PointKind::Markers, time, names, "m");
    markers.values = values;
    markers.valid = valid;

    let mut s = Session::default();
    s.meta.first_frame = frames.first().copied();
    s.meta.lab.vertical = Axis::PosY;
    s.meta.start_time_ns = session::DEFAULT_START_TIME_NS;
    s.meta.sources.push(source_file(path, bytes, "trc", None));
    s.meta.warnings = warnings;
    s.points.push(markers);
    s.meta.lab.walking = s.detect_walking_direction();
    Ok(s)
}

/// Header line fields: tab- (or, in a spreadsheet re-save, comma-) separated, empty cells
/// dropped since some writers pad with double tabs; else whitespace-separated.
fn header_fields(line: &str) -> Vec<&str> {
    if let Some(d) = ['\t', ','].into_iter().find(|d| line.contains(*d)) {
        line.split(d).map(str::trim).filter(|f| !f.is_empty()).collect()
    } else {
        line.split_whitespace().collect()
    }
}

// ---------------------------------------------------------------------------------------------
// MOT / STO
// ---------------------------------------------------------------------------------------------

/// One external force as an ExternalLoads file (or the column names) describes it.
#[derive(Debug, Clone, PartialEq)]
pub struct ExternalForceColumns {
    /// `right`, `left`, or a 1-based number.
    pub name: String,
    /// Column prefix of the force, e.g. `ground_force_r_v` (columns `…x`, `…y`, `…z`).
    pub force: String,
    /// Column prefix of the point of application, e.g. `ground_force_r_p`.
    pub point: String,
    /// Column prefix of the torque, e.g. `ground_torque_r_`.
    pub torque: String,
}

/// Reads the `<ExternalForce>` entries of an OpenSim ExternalLoads XML document (name, and the
/// force, point and torque identifiers). A small tag scanner: the documents are flat and
/// machine-written; anything unexpected yields fewer entries, never an error.
pub fn parse_external_loads(xml: &str) -> Vec<ExternalForceColumns> {
    let mut out = Vec::new();
    let mut rest = xml;
    while let Some(i) = rest.find("<ExternalForce") {
        rest = &rest[i + "<ExternalForce".len()..];
        let Some(end) = rest.find("</ExternalForce>") else {
            break;
        };
        let body = &rest[..end];
        let name = body
            .split_once("name=\"")
            .and_then(|(_, r)| r.split_once('"'))
            .map(|(n, _)| n.trim().to_string())
            .unwrap_or_default();
        let tag = |t: &str| -> Option<String> {
            let open = format!("<{t}>");
            let close = format!("</{t}>");
            let a = body.find(&open)? + open.len();
            let b = body[a..].find(&close)? + a;
            Some(body[a..b].trim().to_string())
        };
        if let (Some(force), Some(point), Some(torque)) =
            (tag("force_identifier"), tag("point_identifier"), tag("torque_identifier"))
        {
            let name = side_name(&name, tag("applied_to_body").as_deref().unwrap_or(""));
            out.push(ExternalForceColumns { name, force, point, torque });
        }
        rest = &rest[end..];
    }
    out
}

/// `right`/`left` for an ExternalForce whose name says so (`Right_GRF`, `left`) or whose body
/// is a right/left one (`calcn_r`, `calcn_l`); its own name otherwise.
fn side_name(name: &str, body: &str) -> String {
    let (n, b) = (name.to_ascii_lowercase(), body.trim().to_ascii_lowercase());
    if n.contains("right") || n == "r" || b.ends_with("_r") {
        "right".to_string()
    } else if n.contains("left") || n == "l" || b.ends_with("_l") {
        "left".to_string()
    } else {
        name.to_string()
    }
}

/// The `<datafile>` an ExternalLoads document names (file name only), to match it to a MOT.
pub fn external_loads_datafile(xml: &str) -> Option<String> {
    let a = xml.find("<datafile>")? + "<datafile>".len();
    let b = xml[a..].find("</datafile>")? + a;
    let p = xml[a..b].trim().replace('\\', "/");
    Some(p.rsplit('/').next().unwrap_or(&p).to_string())
}

/// Imports a MOT or STO file. Both header styles end at `endheader`: the OpenSim one
/// (`version=1`, `nRows=`, `nColumns=`, `inDegrees=`) and the SIMM one (`datacolumns N`,
/// `datarows N`, `range t0 t1`). The header's row and column counts are checked against the
/// data and a warning records any mismatch; the data rows are what is imported.
///
/// Ground reactions (`<p>vx, vy, vz` with `<p>px, py, pz` and optionally the torque
/// `<t>x, y, z`) become one [`ForcePlate`] each, named from `external_loads` (the ExternalLoads
/// XML text, when given) or from the column names (`_r_` → `right`, `_l_` → `left`, else
/// `1`, `2`, … in order). Their moment about the lab origin is `p × F + T`; the CoP and free
/// moment are invalid where the vertical (Y) force is below `opts.cop_threshold`. Every other
/// column becomes an [`AnalogChannel`] named by its label (see [`column_unit`]).
///
/// Time stamps that are a rounded uniform grid are used as is (rate from the span); otherwise
/// every column is linearly resampled at the median step, with a warning.
pub fn import_mot_bytes(
    bytes: &[u8],
    path: &Path,
    opts: &ImportOptions,
    external_loads: Option<&str>,
) -> Result<Session, ParseError> {
    let format = if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("sto")) { "sto" } else { "mot" };
    let ctx = Ctx { path, format };
    let text = text::decode(bytes);
    let lines = text::numbered_lines(&text);
    let mut header = MotHeader::default();
    let mut end = None;
    for (i, &(_, line)) in lines.iter().enumerate() {
        // Trailing tabs or commas pad header lines in re-saved files.
        let t = line.trim().trim_end_matches([',', '\t', ' ']);
        if t.eq_ignore_ascii_case("endheader") {
            end = Some(i);
            break;
        }
        header.read(t);
    }
    let Some(end) = end else {
        return Err(ctx.err(lines.len().max(1), 1, "no `endheader` line"));
    };
    let mut rest = lines.iter().skip(end + 1).filter(|(_, l)| !l.trim().is_empty());
    let &(label_line, label_text) = rest
        .next()
        .ok_or_else(|| ctx.err(lines.get(end).map_or(1, |l| l.0) + 1, 1, "file ends before the column-label line"))?;
    // Whitespace (tabs or spaces; OpenSim labels have no spaces), or commas in a file
    // re-saved by a spreadsheet.
    let delim = if label_text.contains(',') && !label_text.contains('\t') { Some(',') } else { None };
    let labels: Vec<String> =
        text::trim_trailing_empty(text::split_fields(label_text, delim)).iter().map(|s| s.to_string()).collect();
    if !labels.first().is_some_and(|l| l.eq_ignore_ascii_case("time")) {
        return Err(ctx.err(label_line, 1, "first column label must be `time`"));
    }
    let ncol = labels.len();
    let mut columns: Vec<Vec<f64>> = vec![Vec::new(); ncol];
    let mut first_data_line = None;
    let mut row_lines = Vec::new();
    for &(n, line) in rest {
        first_data_line.get_or_insert(n);
        row_lines.push(n);
        let fields = text::trim_trailing_empty(text::split_fields(line, delim));
        if fields.len() != ncol {
            return Err(ctx.err(
                n,
                fields.len().min(ncol) + 1,
                format!("{} fields, expected {ncol} (one per label on line {label_line})", fields.len()),
            ));
        }
        for (c, (f, col)) in fields.iter().zip(columns.iter_mut()).enumerate() {
            col.push(ctx.number(f, n, c + 1, false)?);
        }
    }
    let rows = columns.first().map_or(0, Vec::len);
    if rows == 0 {
        return Err(ctx.err(label_line + 1, 1, "no data rows"));
    }
    let mut warnings = Vec::new();
    if let Some(h) = header.rows
        && h != rows
    {
        warnings.push(format!("{format} header says {h} rows, the file has {rows} data rows (data used)"));
    }
    if let Some(h) = header.columns
        && h != ncol
    {
        warnings.push(format!("{format} header says {h} columns, the label line has {ncol} (labels used)"));
    }

    let times = columns.first().cloned().unwrap_or_default();
    let grid = match (rows, text::time_grid(&times)) {
        // One row: a single sample, at its own time.
        (1, _) => text::check_stamp(0, times[0])
            .map(|()| TimeGrid::Uniform { start: times[0], rate: 1.0, max_error: 0.0 })
            .map_err(|e| ctx.err(first_data_line.unwrap_or(label_line), 1, e.to_string()))?,
        (_, Ok(g)) => g,
        (_, Err(e)) => {
            let row = e.row().unwrap_or(0);
            let line = row_lines.get(row).copied().unwrap_or(label_line);
            return Err(ctx.err(line, 1, format!("time column, data row {}: {e}", row + 1)));
        }
    };
    let (time, resample) = match grid {
        TimeGrid::Uniform { start, rate, max_error } => {
            if max_error > 1e-9 {
                warnings.push(format!(
                    "{format} time stamps are a uniform {rate:.4} Hz grid rounded by up to {max_error:.2e} s; \
                     used as uniform"
                ));
            }
            (TimeBase::new(Hz(rate), Seconds(start), rows), None)
        }
        TimeGrid::Resample { start, rate, len, max_gap } => {
            warnings.push(format!(
                "{format} time stamps are not uniform; resampled linearly at {rate:.4} Hz (median step), \
                 samples inside gaps over {max_gap:.4} s marked invalid"
            ));
            (TimeBase::new(Hz(rate), Seconds(start), len), Some(max_gap))
        }
    };
    let on_grid = |col: &[f64]| -> Vec<f64> {
        if let Some(max_gap) = resample {
            (0..time.len).map(|i| text::interpolate(&times, col, time.time(i).0, max_gap)).collect()
        } else {
            col.to_vec()
        }
    };
    let index_of = |label: &str| labels.iter().position(|l| l == label);

    // Ground reactions.
    let groups = match external_loads.map(parse_external_loads) {
        Some(g) if !g.is_empty() => g,
        _ => grf_groups_from_labels(&labels),
    };
    let mut used = vec![false; ncol];
    let mut plates = Vec::new();
    for g in &groups {
        let cols = |prefix: &str| -> Option<[usize; 3]> {
            Some([index_of(&format!("{prefix}x"))?, index_of(&format!("{prefix}y"))?, index_of(&format!("{prefix}z"))?])
        };
        let (Some(fc), Some(pc)) = (cols(&g.force), cols(&g.point)) else {
            warnings
                .push(format!("external force {:?}: columns {}x/y/z or {}x/y/z not found", g.name, g.force, g.point));
            continue;
        };
        let tc = cols(&g.torque);
        if tc.is_none() {
            warnings
                .push(format!("external force {:?}: no torque columns {}x/y/z; torque taken as 0", g.name, g.torque));
        }
        let series =
            |c: [usize; 3]| -> [Vec<f64>; 3] { c.map(|i| on_grid(columns.get(i).map_or(&[][..], Vec::as_slice))) };
        let f = series(fc);
        let p = series(pc);
        let t = tc.map(series);
        for i in fc.iter().chain(pc.iter()).chain(tc.iter().flatten()) {
            if let Some(u) = used.get_mut(*i) {
                *u = true;
            }
        }
        let v3 = |a: &[Vec<f64>; 3], k: usize| {
            let at = |c: &Vec<f64>| c.get(k).copied().unwrap_or(f64::NAN);
            Vec3::new(at(&a[0]), at(&a[1]), at(&a[2]))
        };
        let n = time.len;
        let mut plate = ForcePlate {
            name: g.name.clone(),
            plate_type: 0,
            corners: None,
            time,
            force: Vec::with_capacity(n),
            moment: Vec::with_capacity(n),
            cop: Vec::with_capacity(n),
            free_moment: Vec::with_capacity(n),
            valid: Vec::with_capacity(n),
            cop_valid: Vec::with_capacity(n),
        };
        for k in 0..n {
            let force = v3(&f, k);
            let point = v3(&p, k);
            let torque = t.as_ref().map_or(Vec3::zeros(), |t| v3(t, k));
            let valid = force.iter().chain(torque.iter()).all(|x| x.is_finite());
            let cop_valid = valid && point.iter().all(|x| x.is_finite()) && force.y >= opts.cop_threshold.0;
            plate.force.push(if valid { force } else { nan3() });
            plate.moment.push(if !valid {
                nan3()
            } else if point.iter().all(|x| x.is_finite()) {
                point.cross(&force) + torque
            } else {
                torque
            });
            plate.cop.push(if cop_valid { point } else { nan3() });
            plate.free_moment.push(if cop_valid { torque } else { nan3() });
            plate.valid.push(valid);
            plate.cop_valid.push(cop_valid);
        }
        plates.push(plate);
    }

    let mut analogs = Vec::new();
    for (c, label) in labels.iter().enumerate().skip(1) {
        if used.get(c).copied().unwrap_or(true) {
            continue;
        }
        let (unit, scale) = column_unit(label, header.in_degrees);
        let samples = on_grid(columns.get(c).map_or(&[][..], Vec::as_slice)).into_iter().map(|x| x * scale).collect();
        analogs.push(AnalogChannel {
            name: label.clone(),
            description: format!("{format} column {label}"),
            unit: unit.to_string(),
            time,
            samples,
        });
    }

    let mut s = Session::default();
    s.meta.lab.vertical = Axis::PosY;
    s.meta.start_time_ns = session::DEFAULT_START_TIME_NS;
    s.meta.sources.push(source_file(path, bytes, format, None));
    s.meta.warnings = warnings;
    s.force_plates = plates;
    s.analogs = analogs;
    s.meta.lab.walking = s.detect_walking_direction();
    Ok(s)
}

/// Unit and scale of a non-GRF MOT/STO column, from its label: `…_moment`/`…_torque` → N.m,
/// `…_force` → N, translations `…_tx/_ty/_tz` → m, and everything else a rotational
/// coordinate in rad (converted from degrees when the header says `inDegrees=yes`). A
/// heuristic, documented in the channel's unit, since MOT/STO carry no per-column units.
pub fn column_unit(label: &str, in_degrees: bool) -> (&'static str, f64) {
    let l = label.to_ascii_lowercase();
    if l.ends_with("_moment") || l.ends_with("_torque") {
        ("N.m", 1.0)
    } else if l.ends_with("_force") {
        ("N", 1.0)
    } else if l.ends_with("_tx") || l.ends_with("_ty") || l.ends_with("_tz") {
        ("m", 1.0)
    } else if in_degrees {
        ("rad", std::f64::consts::PI / 180.0)
    } else {
        ("rad", 1.0)
    }
}

/// Ground-reaction groups found from the labels alone: every `<p>vx` with `<p>vy`, `<p>vz`
/// and a matching `<p'>px` (`v` → `p`); the torque prefix is the force prefix with `force`
/// replaced by `torque` and the trailing `v` removed (`ground_force_r_v` → `ground_torque_r_`).
fn grf_groups_from_labels(labels: &[String]) -> Vec<ExternalForceColumns> {
    let mut out: Vec<ExternalForceColumns> = Vec::new();
    for l in labels {
        let Some(base) = l.strip_suffix("vx") else {
            continue;
        };
        if base.is_empty() {
            continue;
        }
        let force = format!("{base}v");
        let point = format!("{base}p");
        let torque = base.replacen("force", "torque", 1);
        let has = |s: String| labels.contains(&s);
        if !(has(format!("{force}y")) && has(format!("{force}z")) && has(format!("{point}x"))) {
            continue;
        }
        let lower = base.to_ascii_lowercase();
        let name = if lower.contains("_r_") || lower.ends_with("_r") || lower.starts_with("r_") {
            "right".to_string()
        } else if lower.contains("_l_") || lower.ends_with("_l") || lower.starts_with("l_") {
            "left".to_string()
        } else {
            (out.len() + 1).to_string()
        };
        out.push(ExternalForceColumns { name, force, point, torque });
    }
    out
}

#[derive(Debug, Default)]
struct MotHeader {
    rows: Option<usize>,
    columns: Option<usize>,
    in_degrees: bool,
}

impl MotHeader {
    fn read(&mut self, line: &str) {
        let (key, value) = match line.split_once('=') {
            Some((k, v)) => (k.trim(), v.trim()),
            None => match line.split_once(char::is_whitespace) {
                Some((k, v)) => (k.trim(), v.trim()),
                None => return,
            },
        };
        let count = || value.split_whitespace().next().and_then(|v| v.parse::<usize>().ok());
        match key.to_ascii_lowercase().as_str() {
            "nrows" | "datarows" => self.rows = count(),
            "ncolumns" | "datacolumns" => self.columns = count(),
            "indegrees" => self.in_degrees = value.to_ascii_lowercase().starts_with('y'),
            _ => {}
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grf_groups_from_the_three_naming_styles() {
        let labels: Vec<String> = [
            "time",
            "ground_force_vx",
            "ground_force_vy",
            "ground_force_vz",
            "ground_force_px",
            "ground_force_py",
            "ground_force_pz",
            "1_ground_force_vx",
            "1_ground_force_vy",
            "1_ground_force_vz",
            "1_ground_force_px",
            "1_ground_force_py",
            "1_ground_force_pz",
            "ground_force_r_vx",
            "ground_force_r_vy",
            "ground_force_r_vz",
            "ground_force_r_px",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let g = grf_groups_from_labels(&labels);
        assert_eq!(g.len(), 3);
        assert_eq!((g[0].name.as_str(), g[0].torque.as_str()), ("1", "ground_torque_"));
        assert_eq!((g[1].name.as_str(), g[1].torque.as_str()), ("2", "1_ground_torque_"));
        assert_eq!((g[2].name.as_str(), g[2].torque.as_str()), ("right", "ground_torque_r_"));
    }

    #[test]
    fn synthetic_grf_moment_about_origin() {
        // F = (0, 100, 0) at p = (1, 0, 2), torque (0, 3, 0): p × F = (−200, 0, 100).
        let mot = "grf\nversion=1\nnRows=3\nnColumns=10\ninDegrees=no\nendheader\n\
time\tf_vx\tf_vy\tf_vz\tf_px\tf_py\tf_pz\tground_torque_x\tground_torque_y\tground_torque_z\n\
0\t0\t100\t0\t1\t0\t2\t0\t3\t0\n0.01\t0\t100\t0\t1\t0\t2\t0\t3\t0\n0.02\t0\t5\t0\t1\t0\t2\t0\t3\t0\n";
        let xml = "<ExternalForce name=\"right\"><force_identifier>f_v</force_identifier>\
<point_identifier>f_p</point_identifier><torque_identifier>ground_torque_</torque_identifier></ExternalForce>";
        let s = import_mot_bytes(mot.as_bytes(), Path::new("x.mot"), &ImportOptions::default(), Some(xml)).unwrap();
        assert_eq!(s.force_plates.len(), 1);
        let p = &s.force_plates[0];
        assert_eq!(p.name, "right");
        assert!((p.time.rate.0 - 100.0).abs() < 1e-9);
        assert_eq!(p.moment[0], Vec3::new(-200.0, 3.0, 100.0));
        assert!(p.cop_valid[0] && !p.cop_valid[2]);
        assert!(p.cop[2].x.is_nan());
        assert!(s.analogs.is_empty());
        assert_eq!(s.meta.lab.vertical, Axis::PosY);
    }

    #[test]
    fn simm_header_and_degrees() {
        let mot = "name x\ndatacolumns 3\ndatarows 5\nrange 0 1\nendheader\ntime knee_angle_r pelvis_tx\n\
0 90 1\n0.5 180 2\n1 0 3\n";
        let mut s = import_mot_bytes(mot.as_bytes(), Path::new("x.mot"), &ImportOptions::default(), None).unwrap();
        assert_eq!(s.analogs.len(), 2);
        assert_eq!(s.analogs[0].unit, "rad");
        // datarows says 5; three rows are used and the mismatch is noted.
        assert!(s.meta.warnings.iter().any(|w| w.contains("5 rows")));
        // SIMM header has no inDegrees: values kept.
        assert_eq!(s.analogs[0].samples[1], 180.0);
        assert_eq!(s.analogs.remove(1).unit, "m");
    }
}

//! Vicon Nexus "Export ASCII" CSV/TXT (FORMATS.md §2): sections `Trajectories`, `Devices`,
//! `Model Outputs`, `Joints`, `Segments`, each with a name line, a rate line, an object-name
//! line, a component line (`Frame,Sub Frame,X,Y,Z,…`), a units line and data rows, separated
//! by a blank line. Also the legacy layout (`TRAJECTORIES`, `100,Hz`, `Field #,X,Y,Z`, no units
//! line). Delimiter `,`, `\t` or `;` (then with comma decimals); UTF-8 BOM and spreadsheet
//! padding tolerated; empty cells are gaps.
//!
//! Output matches what the C3D importer gives for the same trial: markers in metres with
//! subject prefixes stripped, Devices channels named `<Output>.<Channel>` (the device line is
//! `<Device> - <Output>`, the component line gives the channel), Nexus force plates
//! (`<Plate> - Force/Moment/CoP`) as [`ForcePlate`]s, and time `(Frame − first Frame)/rate`
//! (plus `Sub Frame/device rate`), so the first stored frame is `t = 0`.

use std::path::Path;

use crate::import::text::{self, Ctx, ParseError};
use crate::import::{ImportOptions, source_file};
use crate::session::{self, AnalogChannel, ForcePlate, PointKind, PointSeries, Session, TimeBase, Vec3, nan3};
use crate::units::{Hz, Seconds, length_scale, moment_scale, normalise_unit};

const FORMAT: &str = "nexus-csv";

/// The kind of a Nexus section.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum SectionKind {
    Trajectories,
    Devices,
    /// `Model Outputs`, `Joints`, `Segments`: model quantities split into triplets.
    Model,
}

fn section_kind(field: &str) -> Option<SectionKind> {
    match field.trim().to_ascii_lowercase().as_str() {
        "trajectories" => Some(SectionKind::Trajectories),
        "devices" => Some(SectionKind::Devices),
        "model outputs" | "joints" | "segments" => Some(SectionKind::Model),
        _ => None,
    }
}

/// One column group of a section: an object name and the columns it spans.
#[derive(Debug, Clone)]
struct Group {
    name: String,
    /// Column indices (0-based) in the row.
    columns: Vec<usize>,
}

/// One parsed section, values still as text-derived numbers (NaN for empty cells). Component
/// and unit cells borrow the file's text: a `String` per cell took ~50 bytes for a 2-byte cell,
/// and a 60 MB export with one very wide component line peaked at 3.2 GB.
#[derive(Debug)]
struct Section<'a> {
    kind: SectionKind,
    /// Line of the section keyword.
    line: usize,
    rate: f64,
    groups: Vec<Group>,
    /// The component line's cells (`X`, `Fx`, …); a missing cell is `""`.
    components: Vec<&'a str>,
    /// The units line's cells, as long as that line is (a missing cell is `""`).
    units: Vec<&'a str>,
    /// Frame of the first row and its sub frame.
    first_frame: u64,
    first_sub: u64,
    /// Sub frames per frame (1 outside Devices).
    sub_frames: u64,
    /// Row-major values: `rows × width`, NaN for gaps.
    values: Vec<f64>,
    width: usize,
    rows: usize,
}

impl Section<'_> {
    fn column(&self, c: usize) -> impl Iterator<Item = f64> + '_ {
        (0..self.rows).map(move |r| self.values.get(r * self.width + c).copied().unwrap_or(f64::NAN))
    }
}

/// Imports a Nexus CSV/TXT export.
pub fn import_bytes(bytes: &[u8], path: &Path, opts: &ImportOptions) -> Result<Session, ParseError> {
    let ctx = Ctx { path, format: FORMAT };
    let text = text::decode(bytes);
    let lines = text::numbered_lines(&text);
    let first = lines.iter().find(|(_, l)| !l.trim().is_empty()).map(|(_, l)| *l).unwrap_or("");
    let (delim, comma_decimal) = if first.contains('\t') {
        ('\t', false)
    } else if first.contains(';') {
        (';', true)
    } else {
        (',', false)
    };

    let mut sections = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let Some(&(n, line)) = lines.get(i) else {
            break;
        };
        let head = text::split(line, delim);
        if let Some(kind) = head.first().and_then(|f| section_kind(f)) {
            let (section, next) = parse_section(&ctx, &lines, i, kind, delim, comma_decimal)?;
            sections.push(section);
            i = next;
        } else {
            // Before the first section: the legacy Title/Date/… preamble. Between sections:
            // blank lines. Anything else is an unknown section.
            if !sections.is_empty() && !text::is_blank(line) {
                return Err(ctx.err(
                    n,
                    1,
                    format!(
                        "expected a section name (Trajectories, Devices, Model Outputs, Joints, Segments), found {:?}",
                        head.first().copied().unwrap_or("")
                    ),
                ));
            }
            i += 1;
        }
    }
    if sections.is_empty() {
        return Err(ctx.err(1, 1, "no section header (Trajectories, Devices, Model Outputs, Joints or Segments)"));
    }
    build_session(&ctx, bytes, sections, opts)
}

/// Parses the section whose keyword is at `lines[start]`; returns it and the index of the line
/// after its data.
fn parse_section<'a>(
    ctx: &Ctx<'_>,
    lines: &[(usize, &'a str)],
    start: usize,
    kind: SectionKind,
    delim: char,
    comma_decimal: bool,
) -> Result<(Section<'a>, usize), ParseError> {
    let keyword_line = lines.get(start).map_or(1, |l| l.0);
    let get = |k: usize, what: &str| -> Result<(usize, Vec<&'a str>), ParseError> {
        match lines.get(start + k) {
            Some(&(n, l)) if !text::is_blank(l) || k == 4 => Ok((n, text::split(l, delim))),
            Some(&(n, _)) => Err(ctx.err(n, 1, format!("blank line where the {what} line should be"))),
            None => Err(ctx.err(keyword_line + k, 1, format!("file ends before the {what} line"))),
        }
    };
    let (rate_line, rate_fields) = get(1, "sample-rate")?;
    let rate_text = rate_fields.first().copied().unwrap_or("");
    let rate = text::parse_number(rate_text, comma_decimal)
        .filter(|r| *r > 0.0 && r.is_finite())
        .ok_or_else(|| ctx.err(rate_line, 1, format!("expected the sample rate in Hz, found {rate_text:?}")))?;
    let (names_line, names) = get(2, "object-name")?;
    let (comp_line, comps) = get(3, "component (Frame, Sub Frame, …)")?;
    let c0 = comps.first().copied().unwrap_or("");
    let legacy = c0.eq_ignore_ascii_case("Field #") || c0.eq_ignore_ascii_case("Field#");
    if !legacy && !c0.eq_ignore_ascii_case("Frame") {
        return Err(ctx.err(comp_line, 1, format!("expected `Frame` (component line), found {c0:?}")));
    }
    let has_sub = comps.get(1).is_some_and(|c| c.eq_ignore_ascii_case("Sub Frame"));
    let data_col = if has_sub { 2 } else { 1 };
    let width = comps.iter().rposition(|c| !c.is_empty()).map_or(0, |i| i + 1);
    if width <= data_col {
        return Err(ctx.err(comp_line, data_col + 1, "no data columns"));
    }
    let units: Vec<&'a str> = if legacy {
        Vec::new()
    } else {
        let (units_line, u) = get(4, "units")?;
        if u.iter().take(data_col).any(|f| !f.is_empty()) || u.get(data_col).is_none_or(|f| f.is_empty()) {
            return Err(ctx.err(units_line, 1, "expected the units line (empty Frame/Sub Frame cells, then units)"));
        }
        let mut u = u;
        u.truncate(width);
        u
    };
    let mut groups: Vec<Group> = Vec::new();
    for c in data_col..width {
        let name = names.get(c).copied().unwrap_or("");
        if !name.is_empty() {
            groups.push(Group { name: name.to_string(), columns: vec![c] });
        } else if let Some(g) = groups.last_mut() {
            g.columns.push(c);
        } else {
            return Err(ctx.err(names_line, c + 1, "first data column has no object name"));
        }
    }
    let mut components = comps;
    components.truncate(width);

    let mut k = start + if legacy { 4 } else { 5 };
    let mut values = Vec::new();
    let mut frames: Vec<(u64, u64, usize)> = Vec::new();
    while let Some(&(n, line)) = lines.get(k) {
        if text::is_blank(line) {
            break;
        }
        let fields = text::split(line, delim);
        if fields.len() < width {
            return Err(ctx.err(n, fields.len() + 1, format!("{} fields, expected {width}", fields.len())));
        }
        if let Some(extra) = fields.iter().skip(width).position(|f| !f.is_empty()) {
            return Err(ctx.err(n, width + extra + 1, format!("more than the {width} fields of the component line")));
        }
        let int = |c: usize| -> Result<u64, ParseError> {
            let f = fields.get(c).copied().unwrap_or("");
            f.parse::<u64>().map_err(|_| ctx.err(n, c + 1, format!("expected a frame number, found {f:?}")))
        };
        let frame = int(0)?;
        let sub = if has_sub { int(1)? } else { 0 };
        frames.push((frame, sub, n));
        for c in data_col..width {
            let v = ctx.optional_number(fields.get(c).copied().unwrap_or(""), n, c + 1, comma_decimal)?;
            values.push(v.unwrap_or(f64::NAN));
        }
        k += 1;
    }
    let Some(&(first_frame, first_sub, _)) = frames.first() else {
        return Err(ctx.err(lines.get(k).map_or(keyword_line + 5, |l| l.0), 1, "section has no data rows"));
    };
    // Sub frames per frame: largest Sub Frame + 1; rows must run (frame, 0..spf) in order.
    let spf = frames.iter().map(|f| f.1).max().unwrap_or(0) + 1;
    if kind != SectionKind::Devices && spf != 1 {
        let bad = frames.iter().find(|f| f.1 != 0).map_or(keyword_line, |f| f.2);
        return Err(ctx.err(bad, 2, "Sub Frame must be 0 outside a Devices section"));
    }
    let mut expect = (first_frame, first_sub);
    for &(f, s, n) in &frames {
        if (f, s) != expect {
            let col = if f != expect.0 { 1 } else { 2 };
            return Err(ctx.err(n, col, format!("frame {f}.{s} out of sequence, expected {}.{}", expect.0, expect.1)));
        }
        expect = if s + 1 < spf { (f, s + 1) } else { (f + 1, 0) };
    }
    let data_width = width - data_col;
    // Re-index values to full-width columns so that group column indices apply directly.
    let rows = frames.len();
    let mut full = vec![f64::NAN; rows.saturating_mul(width)];
    for r in 0..rows {
        for c in 0..data_width {
            if let (Some(dst), Some(src)) = (full.get_mut(r * width + data_col + c), values.get(r * data_width + c)) {
                *dst = *src;
            }
        }
    }
    let section = Section {
        kind,
        line: keyword_line,
        rate,
        groups,
        components,
        units,
        first_frame,
        first_sub,
        sub_frames: spf,
        values: full,
        width,
        rows,
    };
    Ok((section, k))
}

/// Splits `Subject:Marker` into the prefix and the name.
fn strip_prefix(label: &str) -> (Option<&str>, &str) {
    match label.split_once(':') {
        Some((p, n)) if !p.is_empty() && !n.is_empty() => (Some(p), n),
        _ => (None, label),
    }
}

/// One point series being collected: point-major columns, laid out frame-major at the end.
struct PendingSeries {
    kind: PointKind,
    time: TimeBase,
    unit: String,
    names: Vec<String>,
    columns: Vec<Vec<Vec3>>,
}

/// Accumulates one point series per kind.
#[derive(Default)]
struct PointsBuilder {
    series: Vec<PendingSeries>,
}

impl PointsBuilder {
    /// Adds a point (its values frame by frame) to the series of `kind`. Returns a warning
    /// when it cannot be added (unit or time base differs from the series', or duplicate name).
    fn add(&mut self, kind: PointKind, time: TimeBase, unit: &str, name: String, values: Vec<Vec3>) -> Option<String> {
        let s = match self.series.iter().position(|s| s.kind == kind) {
            Some(i) => self.series.get_mut(i)?,
            None => {
                self.series.push(PendingSeries {
                    kind,
                    time,
                    unit: unit.to_string(),
                    names: Vec::new(),
                    columns: Vec::new(),
                });
                self.series.last_mut()?
            }
        };
        if s.unit != unit || s.time != time {
            return Some(format!(
                "{name} ({unit}) not kept: the {kind:?} series is in {} at {} Hz",
                s.unit, s.time.rate.0
            ));
        }
        if s.names.contains(&name) {
            return Some(format!("duplicate {kind:?} name {name}; second one dropped"));
        }
        s.names.push(name);
        s.columns.push(values);
        None
    }

    /// The finished series, frame-major, with a sample valid when all three coordinates are
    /// finite.
    fn finish(self) -> Vec<PointSeries> {
        self.series
            .into_iter()
            .map(|p| {
                let mut out = PointSeries::new_invalid(p.kind, p.time, p.names, &p.unit);
                let n = p.columns.len();
                for (j, col) in p.columns.iter().enumerate() {
                    for (f, v) in col.iter().enumerate().take(p.time.len) {
                        let i = f * n + j;
                        if v.iter().all(|x| x.is_finite())
                            && let (Some(slot), Some(ok)) = (out.values.get_mut(i), out.valid.get_mut(i))
                        {
                            *slot = *v;
                            *ok = true;
                        }
                    }
                }
                out
            })
            .collect()
    }
}

/// The kinetics kinds (moments, forces, powers) of a `Model Outputs` section that are per kg of
/// body mass although their unit says `Nmm`, `N` or `W`: Nexus exports Plug-in Gait's kinetics
/// normalised to body mass under those units. A kind counts as per kg while every value of it is
/// within what a normalised output reaches (20 N·m/kg, 100 N/kg, 100 W/kg; `NormalisedGRF`, in
/// % body weight, left out), else its values are absolute.
fn per_kg_kinds(sec: &Section) -> Vec<PointKind> {
    let ceiling = |k: PointKind| match k {
        PointKind::Moments => Some(20.0),
        PointKind::Forces | PointKind::Powers => Some(100.0),
        _ => None,
    };
    let mut peak: Vec<(PointKind, f64)> = Vec::new();
    for g in &sec.groups {
        let lower = g.name.to_ascii_lowercase();
        if (lower.contains("normalised") || lower.contains("normalized")) && lower.contains("grf") {
            continue;
        }
        for &c in &g.columns {
            let unit = sec.units.get(c).copied().unwrap_or("");
            let (kind, si, scale) = model_kind(unit);
            if ceiling(kind).is_none() || si.ends_with("/kg") {
                continue;
            }
            let m = sec.column(c).map(|v| (v * scale).abs()).filter(|v| v.is_finite()).fold(0.0, f64::max);
            match peak.iter_mut().find(|(k, _)| *k == kind) {
                Some((_, p)) => *p = p.max(m),
                None => peak.push((kind, m)),
            }
        }
    }
    peak.into_iter().filter(|(k, p)| ceiling(*k).is_some_and(|c| *p <= c)).map(|(k, _)| k).collect()
}

/// Kind, SI unit and scale of a model-output triplet from its unit string.
fn model_kind(unit: &str) -> (PointKind, String, f64) {
    let u = unit.trim();
    let lower = u.to_ascii_lowercase();
    if lower == "deg" || lower == "degrees" {
        return (PointKind::Angles, "rad".into(), std::f64::consts::PI / 180.0);
    }
    if lower == "rad" {
        return (PointKind::Angles, "rad".into(), 1.0);
    }
    if let Some((scale, per_kg)) = moment_scale(u) {
        return (PointKind::Moments, if per_kg { "N.m/kg".into() } else { "N.m".into() }, scale);
    }
    if lower == "n" || lower == "n/kg" {
        return (PointKind::Forces, if lower == "n" { "N".into() } else { "N/kg".into() }, 1.0);
    }
    if lower == "w" || lower == "w/kg" {
        return (PointKind::Powers, if lower == "w" { "W".into() } else { "W/kg".into() }, 1.0);
    }
    if let Some(scale) = length_scale(u) {
        return (PointKind::Scalars, "m".into(), scale);
    }
    (PointKind::Scalars, u.to_string(), 1.0)
}

fn build_session(
    ctx: &Ctx<'_>,
    bytes: &[u8],
    sections: Vec<Section<'_>>,
    opts: &ImportOptions,
) -> Result<Session, ParseError> {
    let mut s = Session::default();
    s.meta.start_time_ns = session::DEFAULT_START_TIME_NS;
    s.meta.sources.push(source_file(ctx.path, bytes, FORMAT, None));
    let first_frame = sections.first().map_or(1, |x| x.first_frame);
    s.meta.first_frame = Some(first_frame);
    // Camera (frame) rate: from a non-Devices section, else the device rate / sub frames.
    let camera_rate = sections.iter().find(|x| x.kind != SectionKind::Devices).map(|x| x.rate);
    let mut points = PointsBuilder::default();
    let mut warnings = Vec::new();
    let mut plate_count = 0usize;

    for sec in &sections {
        let frame_rate = camera_rate.unwrap_or(sec.rate / sec.sub_frames as f64);
        let start = (sec.first_frame as f64 - first_frame as f64) / frame_rate + sec.first_sub as f64 / sec.rate;
        let time = TimeBase::new(Hz(sec.rate), Seconds(start), sec.rows);
        if sec.kind == SectionKind::Devices
            && let Some(cr) = camera_rate
        {
            let expected = (sec.rate / cr).round() as u64;
            if expected != sec.sub_frames {
                warnings.push(format!(
                    "Devices (line {}): {} sub frames per frame, but {} Hz / {cr} Hz = {expected}",
                    sec.line, sec.sub_frames, sec.rate
                ));
            }
        }
        match sec.kind {
            SectionKind::Trajectories => {
                for g in &sec.groups {
                    let (prefix, name) = strip_prefix(&g.name);
                    if let Some(p) = prefix
                        && !s.meta.subject_prefixes.iter().any(|x| x == p)
                    {
                        s.meta.subject_prefixes.push(p.to_string());
                    }
                    let [cx, cy, cz] = g.columns[..] else {
                        warnings.push(format!(
                            "trajectory {} spans {} columns, not 3; skipped",
                            g.name,
                            g.columns.len()
                        ));
                        continue;
                    };
                    let unit = sec.units.get(cx).copied().unwrap_or("");
                    let scale = if unit.is_empty() {
                        1e-3
                    } else {
                        length_scale(unit).ok_or_else(|| {
                            ctx.err(sec.line + 4, cx + 1, format!("unknown length unit {unit:?} for {}", g.name))
                        })?
                    };
                    let mut partial = 0usize;
                    let values: Vec<Vec3> = sec
                        .column(cx)
                        .zip(sec.column(cy))
                        .zip(sec.column(cz))
                        .map(|((x, y), z)| {
                            let v = Vec3::new(x, y, z) * scale;
                            let n = v.iter().filter(|c| c.is_finite()).count();
                            if n != 0 && n != 3 {
                                partial += 1;
                            }
                            v
                        })
                        .collect();
                    if partial > 0 {
                        warnings
                            .push(format!("{}: {partial} frames with only some coordinates; marked invalid", g.name));
                    }
                    if let Some(w) = points.add(PointKind::Markers, time, "m", name.to_string(), values) {
                        warnings.push(w);
                    }
                }
            }
            SectionKind::Model => {
                let per_kg = per_kg_kinds(sec);
                for g in &sec.groups {
                    let (prefix, name) = strip_prefix(&g.name);
                    if let Some(p) = prefix
                        && !s.meta.subject_prefixes.iter().any(|x| x == p)
                    {
                        s.meta.subject_prefixes.push(p.to_string());
                    }
                    if g.columns.len() % 3 != 0 {
                        warnings.push(format!("model output {} spans {} columns; skipped", g.name, g.columns.len()));
                        continue;
                    }
                    for (j, trip) in g.columns.chunks(3).enumerate() {
                        let [cx, cy, cz] = trip[..] else { continue };
                        let unit = sec.units.get(cx).copied().unwrap_or("");
                        let (kind, mut si, scale) = model_kind(unit);
                        if per_kg.contains(&kind) && !si.ends_with("/kg") {
                            si.push_str("/kg");
                        }
                        let point_name = if g.columns.len() == 3 {
                            name.to_string()
                        } else {
                            let comp = sec.components.get(cx).copied().unwrap_or("");
                            let stem = comp.strip_suffix(['X', 'x']).filter(|s| !s.is_empty());
                            format!("{name}.{}", stem.map_or(j.to_string(), str::to_string))
                        };
                        let values: Vec<Vec3> = sec
                            .column(cx)
                            .zip(sec.column(cy))
                            .zip(sec.column(cz))
                            .map(|((x, y), z)| Vec3::new(x, y, z) * scale)
                            .collect();
                        if let Some(w) = points.add(kind, time, &si, point_name, values) {
                            warnings.push(w);
                        }
                    }
                }
            }
            SectionKind::Devices => {
                devices(sec, time, opts, &mut s, &mut plate_count, &mut warnings);
            }
        }
    }
    s.points = points.finish();
    s.meta.warnings = warnings;
    s.meta.lab.walking = s.detect_walking_direction();
    Ok(s)
}

/// Splits a device line `<Device> - <Output>` (the output may be absent).
fn device_output(name: &str) -> (&str, &str) {
    name.rsplit_once(" - ").map_or((name, name), |(d, o)| (d.trim(), o.trim()))
}

/// The Devices section: force plates (a device with `Force`, `Moment` and `CoP` outputs) and
/// analog channels `<Output>.<Channel>`.
fn devices(
    sec: &Section<'_>,
    time: TimeBase,
    opts: &ImportOptions,
    s: &mut Session,
    plate_count: &mut usize,
    warnings: &mut Vec<String>,
) {
    // Force-plate devices: names with all three outputs, each 3 columns wide.
    let mut plate_devices: Vec<&str> = Vec::new();
    for g in &sec.groups {
        let (dev, out) = device_output(&g.name);
        if out.eq_ignore_ascii_case("Force") && !plate_devices.contains(&dev) {
            let has = |o: &str| {
                sec.groups.iter().any(|h| {
                    let (d2, o2) = device_output(&h.name);
                    d2 == dev && o2.eq_ignore_ascii_case(o) && h.columns.len() == 3
                })
            };
            if has("Force") && has("Moment") && has("CoP") {
                plate_devices.push(dev);
            }
        }
    }
    for dev in &plate_devices {
        let find = |o: &str| {
            sec.groups.iter().find(|h| {
                let (d2, o2) = device_output(&h.name);
                d2 == *dev && o2.eq_ignore_ascii_case(o)
            })
        };
        let (Some(fg), Some(mg), Some(pg)) = (find("Force"), find("Moment"), find("CoP")) else {
            continue;
        };
        let unit_of =
            |g: &Group| g.columns.first().and_then(|c| sec.units.get(*c)).map_or(String::new(), |u| u.to_string());
        let mscale = moment_scale(&unit_of(mg)).map_or(1e-3, |m| m.0);
        let pscale = length_scale(&unit_of(pg)).unwrap_or(1e-3);
        let vec_of = |g: &Group, scale: f64| -> Vec<Vec3> {
            let [cx, cy, cz] = g.columns[..] else {
                return vec![nan3(); sec.rows];
            };
            sec.column(cx)
                .zip(sec.column(cy))
                .zip(sec.column(cz))
                .map(|((x, y), z)| Vec3::new(x, y, z) * scale)
                .collect()
        };
        *plate_count += 1;
        let plate = nexus_plate(
            plate_count.to_string(),
            time,
            vec_of(fg, 1.0),
            vec_of(mg, mscale),
            vec_of(pg, pscale),
            opts,
            s.meta.lab.vertical.index(),
            dev,
            warnings,
        );
        s.force_plates.push(plate);
    }

    for g in &sec.groups {
        let (dev, out) = device_output(&g.name);
        if plate_devices.contains(&dev) {
            continue;
        }
        let mut held = Vec::new();
        for &c in &g.columns {
            let channel = sec.components.get(c).copied().unwrap_or("");
            let name = if channel.is_empty() { out.to_string() } else { format!("{out}.{channel}") };
            let samples: Vec<f64> = sec.column(c).collect();
            if let Some(k) = hold_factor(&samples) {
                held.push(k);
            }
            s.analogs.push(AnalogChannel {
                name,
                description: g.name.clone(),
                unit: normalise_unit(sec.units.get(c).copied().unwrap_or("")),
                time,
                samples,
            });
        }
        held.sort_unstable();
        if let Some(&k) = held.get(held.len() / 2) {
            warnings.push(format!(
                "{}: values change only every {k} samples: a ~{:.0} Hz device repeated (sample-and-hold) to the \
                 {} Hz Devices rate; kept as stored",
                g.name,
                sec.rate / k as f64,
                sec.rate
            ));
        }
    }
}

/// Typical run length of repeated values when a channel is sample-and-hold (≥ 2), `None` for
/// a channel that changes every sample or is constant.
fn hold_factor(samples: &[f64]) -> Option<usize> {
    let mut runs = Vec::new();
    let mut run = 1usize;
    for w in samples.windows(2) {
        if w[0] == w[1] {
            run += 1;
        } else {
            runs.push(run);
            run = 1;
        }
    }
    runs.push(run);
    if runs.len() < 4 {
        return None; // constant (or nearly): nothing to say
    }
    runs.sort_unstable();
    let median = *runs.get(runs.len() / 2)?;
    (median >= 2).then_some(median)
}

/// A Nexus force plate from its Force (N), Moment (N·m after scaling) and CoP (m) outputs.
///
/// The CSV's frame and sign are not documented (FORMATS.md §2, UNVERIFIED). We take the values
/// to be in the lab frame and, when the mean vertical force over the loaded samples is
/// negative (the force on the plate, not on the subject), flip force and moment so that
/// `force` is the reaction on the subject, with a warning. The exported moment is taken as the
/// moment about the lab origin; the free moment is its part not explained by the CoP,
/// `M − CoP × F`, kept along the vertical only.
#[allow(clippy::too_many_arguments)]
fn nexus_plate(
    name: String,
    time: TimeBase,
    mut force: Vec<Vec3>,
    mut moment: Vec<Vec3>,
    cop: Vec<Vec3>,
    opts: &ImportOptions,
    vertical: usize,
    device: &str,
    warnings: &mut Vec<String>,
) -> ForcePlate {
    let loaded: Vec<f64> =
        force.iter().map(|f| f[vertical]).filter(|v| v.is_finite() && v.abs() >= opts.cop_threshold.0).collect();
    let mean = if loaded.is_empty() { 0.0 } else { loaded.iter().sum::<f64>() / loaded.len() as f64 };
    if mean < 0.0 {
        force.iter_mut().for_each(|f| *f = -*f);
        moment.iter_mut().for_each(|m| *m = -*m);
        warnings.push(format!("{device}: vertical force negative (force on the plate); sign flipped to the reaction"));
    }
    let n = time.len;
    let mut plate = ForcePlate {
        name,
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
        let f = force.get(k).copied().unwrap_or_else(nan3);
        let m = moment.get(k).copied().unwrap_or_else(nan3);
        let p = cop.get(k).copied().unwrap_or_else(nan3);
        let valid = f.iter().chain(m.iter()).all(|x| x.is_finite());
        let cop_valid = valid && p.iter().all(|x| x.is_finite()) && f[vertical] >= opts.cop_threshold.0;
        plate.force.push(if valid { f } else { nan3() });
        plate.moment.push(if valid { m } else { nan3() });
        plate.cop.push(if cop_valid { p } else { nan3() });
        plate.free_moment.push(if cop_valid {
            let mut t = Vec3::zeros();
            t[vertical] = (m - p.cross(&f))[vertical];
            t
        } else {
            nan3()
        });
        plate.valid.push(valid);
        plate.cop_valid.push(cop_valid);
    }
    plate
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn semicolon_comma_decimal_with_bom_and_gaps() {
        let csv = "\u{feff}Trajectories;;;;\n100;;;;\n;;S:A;;\nFrame;Sub Frame;X;Y;Z\n;;mm;mm;mm\n\
5;0;1,5;2;3\n6;0;;;\n7;0;4;5;6\n";
        let s = import_bytes(csv.as_bytes(), Path::new("a.csv"), &ImportOptions::default()).unwrap();
        let m = s.markers().unwrap();
        assert_eq!(m.names, vec!["A"]);
        assert_eq!(s.meta.subject_prefixes, vec!["S"]);
        assert_eq!(s.meta.first_frame, Some(5));
        assert_eq!(m.get(0, 0), Some(Vec3::new(0.0015, 0.002, 0.003)));
        assert_eq!(m.get(1, 0), None);
        assert!(m.values[1].x.is_nan());
        assert_eq!(m.time.start, Seconds(0.0));
    }

    #[test]
    fn legacy_tab_layout() {
        let txt =
            "Title:\tx\nDate:\t1\nTRAJECTORIES\n100\tHz\n\tLASI\t\t\nField #\tX\tY\tZ\n1\t10\t20\t30\n2\t11\t21\t31\n";
        let s = import_bytes(txt.as_bytes(), Path::new("a.txt"), &ImportOptions::default()).unwrap();
        let m = s.markers().unwrap();
        assert_eq!(m.frames(), 2);
        assert_eq!(m.get(1, 0), Some(Vec3::new(0.011, 0.021, 0.031)));
    }

    /// Nexus writes Plug-in Gait's kinetics per kg under `Nmm`, `N` and `W`: labelled per kg
    /// while the values are those of a normalised output, absolute when they are too large.
    #[test]
    fn model_output_kinetics_per_kg_by_their_values() {
        let csv = |moment: f64, power: f64| {
            format!(
                "Model Outputs\n100\n,,T:LAnkleMoment,,,T:LAnklePower,,\nFrame,Sub Frame,X,Y,Z,X,Y,Z\n,,Nmm,Nmm,Nmm,W,W,W\n\
                 1,0,{moment},0,0,0,0,{power}\n2,0,0,0,0,0,0,0\n"
            )
        };
        let s = import_bytes(csv(1300.0, 3.5).as_bytes(), Path::new("m.csv"), &ImportOptions::default()).unwrap();
        assert_eq!(s.points_of(PointKind::Moments).unwrap().unit, "N.m/kg");
        assert_eq!(s.points_of(PointKind::Powers).unwrap().unit, "W/kg");
        assert!((s.points_of(PointKind::Moments).unwrap().values[0].x - 1.3).abs() < 1e-12);
        let s = import_bytes(csv(65_000.0, 180.0).as_bytes(), Path::new("m.csv"), &ImportOptions::default()).unwrap();
        assert_eq!(s.points_of(PointKind::Moments).unwrap().unit, "N.m");
        assert_eq!(s.points_of(PointKind::Powers).unwrap().unit, "W");
    }

    #[test]
    fn model_outputs_and_force_plate() {
        let csv = "Model Outputs\n100\n,,T:LKneeAngles,,,T:LKneeMoment,,,T:HED,,,,,,,,\n\
Frame,Sub Frame,X,Y,Z,X,Y,Z,RX,RY,RZ,TX,TY,TZ,SX,SY,SZ\n,,deg,deg,deg,N.mm/kg,N.mm/kg,N.mm/kg,deg,deg,deg,mm,mm,mm,mm,mm,mm\n\
1,0,180,0,90,1000,,,0,0,0,1,2,3,4,5,6\n\nDevices\n1000\n,,FP - Force,,,FP - Moment,,,FP - CoP,,,EMG - Voltage\n\
Frame,Sub Frame,Fx,Fy,Fz,Mx,My,Mz,Cx,Cy,Cz,1\n,,N,N,N,N.mm,N.mm,N.mm,mm,mm,mm,V\n";
        let mut rows = String::new();
        for sub in 0..10 {
            rows.push_str(&format!("1,{sub},0,0,-100,0,0,5000,100,200,0,{}\n", sub / 2));
        }
        let s = import_bytes(format!("{csv}{rows}").as_bytes(), Path::new("m.csv"), &ImportOptions::default()).unwrap();
        let a = s.points_of(PointKind::Angles).unwrap();
        assert_eq!(a.names, vec!["LKneeAngles", "HED.R"]);
        assert!((a.values[0].x - std::f64::consts::PI).abs() < 1e-12);
        let mo = s.points_of(PointKind::Moments).unwrap();
        assert_eq!(mo.unit, "N.m/kg");
        assert_eq!(mo.get(0, 0), None); // partial row: invalid
        let sc = s.points_of(PointKind::Scalars).unwrap();
        assert_eq!(sc.names, vec!["HED.T", "HED.S"]);
        assert_eq!(sc.get(0, 1), Some(Vec3::new(0.004, 0.005, 0.006)));
        let p = &s.force_plates[0];
        assert_eq!(p.name, "1");
        assert_eq!(p.force[0], Vec3::new(0.0, 0.0, 100.0)); // flipped to the reaction
        assert!(p.cop_valid[0]);
        assert_eq!(p.cop[0], Vec3::new(0.1, 0.2, 0.0));
        assert_eq!(p.time.rate, Hz(1000.0));
        assert_eq!(s.analogs.len(), 1);
        assert_eq!(s.analogs[0].name, "Voltage.1");
        assert!(s.meta.warnings.iter().any(|w| w.contains("every 2 samples")));
    }
}

//! The report's "estimated against measured ground reaction" section.
//!
//! The estimate is the file's own `/grf/estimated/left|right` (written by stage `grf_estimate`),
//! with the file's own segment frames, gait events and phases, read back by
//! [`crate::mcap_io::derived::load_derived`]; the measured reaction on each foot is
//! [`measured_feet`] (the kinetics stage's plate-to-foot assignment, plates low-passed at
//! `grf_estimate.plate_cutoff_hz`) with the file's own configuration (its provenance). The
//! statistics are [`validate_derived`]'s, so the numbers are the ones `biomcap validate grf`
//! prints for the same file.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use super::thin_series;
use crate::dynamics::Wrench;
use crate::mcap_io::LoadedFile;
use crate::pipeline::{Config, Derived};
use crate::plot::{line_plot_in, xml_escape};
use crate::session::ForcePlate;
use crate::validate::grf::{GrfValidation, StancePhase, measured_feet, validate_derived};

/// Axis names in the order of [`crate::gait::events::Directions::components`].
pub const AXES: [&str; 3] = ["anteroposterior", "mediolateral", "vertical"];
const AXIS_KEYS: [&str; 3] = ["ap", "ml", "v"];

/// Estimated and measured ground reaction on both feet over the whole trial, with the validation.
#[derive(Debug, Clone)]
pub struct GrfComparison {
    pub validation: GrfValidation,
    /// Frame times (s).
    pub time_s: Vec<f64>,
    /// [left, right] per frame: [AP, ML, V] (N), NaN where unknown.
    pub estimated: [Vec<[f64; 3]>; 2],
    pub measured: [Vec<[f64; 3]>; 2],
}

/// The estimated-GRF topics of a file, decoded as plates named `left` and `right`.
pub type EstimatedPlates = [Option<ForcePlate>; 2];

/// Why the comparison could not be made (shown in the report instead of the section).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct GrfUnavailable(pub String);

fn unavailable(what: impl Into<String>) -> GrfUnavailable {
    GrfUnavailable(what.into())
}

/// The configuration the file was processed with (its provenance), else the default.
pub fn provenance_config(loaded: &LoadedFile) -> Result<Config, GrfUnavailable> {
    crate::mcap_io::derived::provenance_config(loaded)
        .map(Option::unwrap_or_default)
        .map_err(|e| unavailable(e.to_string()))
}

/// Compares the file's estimate with its plates (module doc). Errors say why it cannot.
pub fn compare(
    loaded: &LoadedFile,
    estimated: &EstimatedPlates,
    derived: &Derived,
) -> Result<GrfComparison, GrfUnavailable> {
    let [Some(_), Some(_)] = estimated else {
        return Err(unavailable("the file has only one of /grf/estimated/left and /grf/estimated/right"));
    };
    let session = &loaded.session;
    if session.force_plates.is_empty() {
        return Err(unavailable("the session has no force plates to compare with"));
    }
    session
        .meta
        .subject
        .body_mass
        .filter(|m| m.is_finite() && *m > 0.0)
        .ok_or_else(|| unavailable("no body mass in the session"))?;
    let config = provenance_config(loaded)?;
    let (validation, _) = validate_derived(loaded, derived, Some(&config)).map_err(|e| unavailable(e.to_string()))?;
    let (Some(est), Some(segments)) = (&derived.estimated_grf, derived.segments.as_deref()) else {
        return Err(unavailable("no estimate or segment frames read back"));
    };
    let measured = measured_feet(session, segments, &config).map_err(unavailable)?;
    let time = est.time;
    // Each frame in its own walking frame (turned per stride on a curved walk), as `validate`.
    let project = |f: usize, w: &Option<Wrench>| w.map_or([f64::NAN; 3], |w| est.directions_at(f).components(&w.force));
    Ok(GrfComparison {
        validation,
        time_s: (0..time.len).map(|f| time.time(f).0).collect(),
        estimated: [0, 1].map(|k| est.feet[k].iter().enumerate().map(|(f, w)| project(f, w)).collect()),
        measured: [0, 1].map(|k| measured[k].iter().enumerate().map(|(f, w)| project(f, w)).collect()),
    })
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.filter(|x| x.is_finite()).fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 { f64::NAN } else { s / n as f64 }
}

/// Key figures for a batch index: per axis the mean over stances of the whole-stance r and RMS
/// (% body weight), and the number of stances (`grf_r_v`, `grf_rms_bw_v`, …, `grf_stances`);
/// `grf_doubtful_stances` and `grf_plate_faults` flag figures from doubtful plate frames.
pub fn figures(c: &GrfComparison) -> BTreeMap<String, f64> {
    let mut m = BTreeMap::new();
    let doubtful = c.validation.stances.iter().filter(|s| s.doubtful).count();
    if doubtful > 0 || !c.validation.plate_faults.is_empty() {
        m.insert("grf_doubtful_stances".to_string(), doubtful as f64);
        m.insert("grf_plate_faults".to_string(), c.validation.plate_faults.len() as f64);
    }
    let stance_rows: Vec<_> =
        c.validation.stances.iter().filter_map(|s| s.rows.iter().find(|r| r.phase == StancePhase::Stance)).collect();
    m.insert("grf_stances".to_string(), stance_rows.len() as f64);
    for (a, key) in AXIS_KEYS.iter().enumerate() {
        let r = mean(stance_rows.iter().map(|row| row.axes[a].r));
        let rms = mean(stance_rows.iter().map(|row| row.axes[a].rms_pct_bw));
        if r.is_finite() {
            m.insert(format!("grf_r_{key}"), r);
        }
        if rms.is_finite() {
            m.insert(format!("grf_rms_bw_{key}"), rms);
        }
    }
    m
}

fn cell(v: f64, digits: usize) -> String {
    if v.is_finite() { format!("{v:.digits$}") } else { "—".into() }
}

/// The section's HTML: the validation table, then per foot and axis the estimate over the
/// measured reaction. `plot` wraps one SVG.
pub fn render(out: &mut String, c: &GrfComparison, plot: &dyn Fn(&mut String, &str)) {
    let v = &c.validation;
    let _ = write!(
        out,
        "<h2>Ground reaction: estimated vs measured</h2><p>Estimate <code>/grf/estimated/left|right</code> \
         (split {split}) against the plates assigned to each foot{plates}; walking along {w}, body weight \
         {bw:.0} N. \
         Statistics as <code>biomcap validate grf</code> computes them with this file's configuration, per \
         stance on a plate (D1: this foot leading in double support, S: single support, D2: trailing).</p>",
        split = xml_escape(&v.split),
        plates = match v.plate_cutoff_hz {
            Some(c) if c > 0.0 => format!(" (low-passed at {c} Hz)"),
            Some(_) => " (raw)".to_string(),
            None => String::new(),
        },
        w = xml_escape(&v.walking),
        bw = v.body_weight_n
    );
    for fault in &v.plate_faults {
        let _ = write!(out, "<p class=\"warn\">Doubtful plate frames, left out: {}</p>", xml_escape(fault));
    }
    if v.stances.is_empty() {
        out.push_str("<p class=\"warn\">No complete stance on a plate: nothing to compare.</p>");
    } else {
        out.push_str(
            "<table><tr><th>Foot</th><th>Stance (s)</th><th>Phase</th><th>Frames</th>\
             <th>r AP</th><th>r ML</th><th>r V</th><th>RMS AP (%BW)</th><th>RMS ML (%BW)</th><th>RMS V (%BW)</th></tr>",
        );
        for st in &v.stances {
            for row in &st.rows {
                let strong = row.phase == StancePhase::Stance;
                let class = if strong { " class=\"total\"" } else { "" };
                let _ = write!(
                    out,
                    "<tr{class}><td>{}{}</td><td>{:.2}–{:.2}</td><td>{:?}</td><td>{}</td>",
                    xml_escape(&st.side),
                    if st.doubtful { " (doubtful plate frames next to it)" } else { "" },
                    st.start_s,
                    st.end_s,
                    row.phase,
                    row.axes[2].frames
                );
                for a in &row.axes {
                    let _ = write!(out, "<td>{}</td>", cell(a.r, 3));
                }
                for a in &row.axes {
                    let _ = write!(out, "<td>{}</td>", cell(a.rms_pct_bw, 1));
                }
                out.push_str("</tr>");
            }
        }
        out.push_str("</table>");
    }
    out.push_str("<div class=\"grid\">");
    for (k, side) in ["left", "right"].iter().enumerate() {
        for (a, axis) in AXES.iter().enumerate() {
            let est: Vec<f64> = c.estimated[k].iter().map(|x| x[a]).collect();
            let meas: Vec<f64> = c.measured[k].iter().map(|x| x[a]).collect();
            if !est.iter().chain(&meas).any(|x| x.is_finite()) {
                continue;
            }
            let series = [
                thin_series(format!("estimated ({})", v.split), &c.time_s, &est),
                thin_series("measured (plates)", &c.time_s, &meas),
            ];
            let title = if a == 0 {
                format!("{side} foot, {axis} (forward {})", v.walking)
            } else {
                format!("{side} foot, {axis}")
            };
            // Every panel of the grid over the same time range: the compared window.
            let range = c.time_s.first().copied().zip(c.time_s.last().copied()).filter(|(a, b)| a < b);
            plot(out, &line_plot_in(&title, "time (s)", "ground reaction (N)", &series, range));
        }
    }
    out.push_str("</div>");
}

//! Dynamometer CSV: our own documented layout (`docs/dynamometer-csv.md`), since dynamometers
//! export no common format. Comma-separated, optional `#` comment lines, then a header line
//! whose first field is `time_s`, then one row per sample:
//!
//! ```text
//! time_s,force_x_N,force_y_N,force_z_N[,torque_x_Nm,torque_y_Nm,torque_z_Nm][,label]
//! time_s,force_N[,torque_Nm][,label]
//! ```
//!
//! A single-axis `force_N`/`torque_Nm` is stored along x (y and z are 0). Empty numeric cells
//! are invalid samples (NaN). Non-uniform time stamps are linearly resampled at the median
//! step (labels sample-and-hold), with a warning. A CSV is a dynamometer CSV, not a Nexus one,
//! exactly when its header line starts with `time_s` (see [`is_dynamometer_csv`]).

use std::path::Path;

use crate::import::text::{self, Ctx, ParseError, TimeGrid};
use crate::import::{ImportOptions, source_file};
use crate::session::{self, Dynamometer, Session, TimeBase, Vec3};
use crate::units::{Hz, Seconds};

const FORMAT: &str = "dynamometer-csv";

/// Whether a `.csv` is a dynamometer CSV: its first line that is neither blank nor a `#`
/// comment starts with the field `time_s` (Nexus exports start with a section name).
pub fn is_dynamometer_csv(bytes: &[u8]) -> bool {
    let text = text::decode(bytes.get(..4096.min(bytes.len())).unwrap_or(bytes));
    text.lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'))
        .is_some_and(|l| l.split(',').next().map(str::trim) == Some("time_s"))
}

/// Where each quantity sits in a row.
#[derive(Debug, Default)]
struct Layout {
    force: [Option<usize>; 3],
    torque: [Option<usize>; 3],
    label: Option<usize>,
}

/// Imports a dynamometer CSV into `Session::dynamometer`.
pub fn import_bytes(bytes: &[u8], path: &Path, _opts: &ImportOptions) -> Result<Session, ParseError> {
    let ctx = Ctx { path, format: FORMAT };
    let text = text::decode(bytes);
    let lines = text::numbered_lines(&text);
    let mut it = lines.iter().filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let &(hline, htext) = it.next().ok_or_else(|| ctx.err(1, 1, "no header line (time_s,…)"))?;
    let header = text::split(htext, ',');
    if header.first().copied() != Some("time_s") {
        return Err(ctx.err(hline, 1, "header must start with `time_s`"));
    }
    let mut layout = Layout::default();
    for (c, h) in header.iter().enumerate().skip(1) {
        let slot = match *h {
            "force_x_N" | "force_N" => &mut layout.force[0],
            "force_y_N" => &mut layout.force[1],
            "force_z_N" => &mut layout.force[2],
            "torque_x_Nm" | "torque_Nm" => &mut layout.torque[0],
            "torque_y_Nm" => &mut layout.torque[1],
            "torque_z_Nm" => &mut layout.torque[2],
            "label" => &mut layout.label,
            other => return Err(ctx.err(hline, c + 1, format!("unknown column {other:?}"))),
        };
        if slot.is_some() {
            return Err(ctx.err(hline, c + 1, format!("column {h:?} given twice")));
        }
        *slot = Some(c);
    }
    if layout.force[0].is_none() {
        return Err(ctx.err(hline, 2, "no force column (force_N or force_x_N)"));
    }
    let three_axis = layout.force[1].is_some() || layout.force[2].is_some();
    if three_axis && layout.force.iter().any(Option::is_none) {
        return Err(ctx.err(hline, 2, "force_x_N, force_y_N and force_z_N must all be present"));
    }
    let has_torque = layout.torque[0].is_some();
    if (layout.torque[1].is_some() || layout.torque[2].is_some()) && layout.torque.iter().any(Option::is_none) {
        return Err(ctx.err(hline, 2, "torque_x_Nm, torque_y_Nm and torque_z_Nm must all be present"));
    }
    let width = header.len();
    let mut times = Vec::new();
    let mut force = Vec::new();
    let mut torque = Vec::new();
    let mut labels = Vec::new();
    let mut row_lines = Vec::new();
    for &(n, line) in it {
        row_lines.push(n);
        let fields = text::split(line, ',');
        if fields.len() != width {
            return Err(ctx.err(n, fields.len().min(width) + 1, format!("{} fields, expected {width}", fields.len())));
        }
        times.push(ctx.number(fields.first().copied().unwrap_or(""), n, 1, false)?);
        let vec = |cols: &[Option<usize>; 3]| -> Result<Vec3, ParseError> {
            let mut v = Vec3::zeros();
            for (k, c) in cols.iter().enumerate() {
                if let Some(c) = *c {
                    v[k] =
                        ctx.optional_number(fields.get(c).copied().unwrap_or(""), n, c + 1, false)?.unwrap_or(f64::NAN);
                }
            }
            if v.iter().any(|x| x.is_nan()) { Ok(session::nan3()) } else { Ok(v) }
        };
        force.push(vec(&layout.force)?);
        if has_torque {
            torque.push(vec(&layout.torque)?);
        }
        labels.push(layout.label.and_then(|c| fields.get(c)).map_or(String::new(), |s| s.to_string()));
    }
    if times.is_empty() {
        return Err(ctx.err(hline + 1, 1, "no data rows"));
    }
    let mut warnings = Vec::new();
    // Every stamp is checked where it enters (finite, in range, increasing, no out-of-place
    // jump): a huge last stamp once wrapped the grid length to an empty channel.
    let line_of = |row: usize| row_lines.get(row).copied().unwrap_or(hline + 1);
    let grid = match (times.len(), text::time_grid(&times)) {
        (1, _) => text::check_stamp(0, times[0])
            .map(|()| TimeGrid::Uniform { start: times[0], rate: 1.0, max_error: 0.0 })
            .map_err(|e| ctx.err(line_of(0), 1, format!("time_s: {e}")))?,
        (_, Ok(g)) => g,
        (_, Err(e)) => {
            let row = e.row().unwrap_or(0);
            return Err(ctx.err(line_of(row), 1, format!("time_s, data row {}: {e}", row + 1)));
        }
    };
    let dyn_data = match grid {
        TimeGrid::Uniform { start, rate, .. } => Dynamometer {
            time: TimeBase::new(Hz(rate), Seconds(start), times.len()),
            force,
            torque: has_torque.then_some(torque),
            label: labels,
        },
        TimeGrid::Resample { start, rate, len, max_gap } => {
            warnings.push(format!(
                "dynamometer time stamps are not uniform; resampled linearly at {rate:.4} Hz, \
                 samples inside gaps over {max_gap:.4} s marked invalid"
            ));
            let time = TimeBase::new(Hz(rate), Seconds(start), len);
            let res = |v: &[Vec3]| -> Vec<Vec3> {
                let comp = |k: usize| -> Vec<f64> { v.iter().map(|x| x[k]).collect() };
                let (x, y, z) = (comp(0), comp(1), comp(2));
                (0..len)
                    .map(|i| {
                        let t = time.time(i).0;
                        Vec3::new(
                            text::interpolate(&times, &x, t, max_gap),
                            text::interpolate(&times, &y, t, max_gap),
                            text::interpolate(&times, &z, t, max_gap),
                        )
                    })
                    .collect()
            };
            Dynamometer {
                time,
                force: res(&force),
                torque: has_torque.then(|| res(&torque)),
                label: (0..len)
                    .map(|i| labels.get(text::previous_index(&times, time.time(i).0)).cloned().unwrap_or_default())
                    .collect(),
            }
        }
    };
    let mut s = Session::default();
    s.meta.start_time_ns = session::DEFAULT_START_TIME_NS;
    s.meta.sources.push(source_file(path, bytes, FORMAT, None));
    s.meta.warnings = warnings;
    s.dynamometer = Some(dyn_data);
    s.meta.lab.walking = s.detect_walking_direction();
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_axis_with_labels_and_resampling() {
        let csv = "# synthetic\ntime_s,force_N,label\n0.0,10,rest\n0.1,20,push\n0.3,40,push\n";
        assert!(is_dynamometer_csv(csv.as_bytes()));
        let s = import_bytes(csv.as_bytes(), Path::new("d.csv"), &ImportOptions::default()).unwrap();
        let d = s.dynamometer.unwrap();
        assert_eq!(d.time.len, 4);
        assert!((d.time.rate.0 - 10.0).abs() < 1e-9);
        assert!((d.force[2].x - 30.0).abs() < 1e-9);
        assert_eq!(d.force[2].y, 0.0);
        assert_eq!(d.label, vec!["rest", "push", "push", "push"]);
        assert!(d.torque.is_none());
        assert_eq!(s.meta.warnings.len(), 1);
    }

    #[test]
    fn not_a_nexus_csv() {
        assert!(!is_dynamometer_csv(b"Trajectories,,\n100\n"));
    }
}

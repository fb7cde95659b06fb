//! Shared pieces of the text importers (Nexus CSV, TRC, MOT/STO, ANC, dynamometer CSV):
//! decoding, line splitting, number parsing with file/line/column context, and the check that
//! a column of time stamps is uniform (with linear resampling when it is not).

use std::path::{Path, PathBuf};

/// A malformed text file: which file, which line and column (both 1-based), and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}: {format} line {line}, column {column}: {message}")]
pub struct ParseError {
    pub path: PathBuf,
    /// Format identifier (`nexus-csv`, `trc`, `mot`, `anc`, `dynamometer-csv`).
    pub format: &'static str,
    pub line: usize,
    pub column: usize,
    pub message: String,
}

/// Context for building [`ParseError`]s of one file.
#[derive(Debug, Clone, Copy)]
pub struct Ctx<'a> {
    pub path: &'a Path,
    pub format: &'static str,
}

impl Ctx<'_> {
    pub fn err(&self, line: usize, column: usize, message: impl Into<String>) -> ParseError {
        ParseError { path: self.path.to_path_buf(), format: self.format, line, column, message: message.into() }
    }

    /// Parses a decimal number; `comma_decimal` accepts `1,5` for 1.5 (`;`-delimited locales).
    pub fn number(&self, field: &str, line: usize, column: usize, comma_decimal: bool) -> Result<f64, ParseError> {
        parse_number(field, comma_decimal)
            .ok_or_else(|| self.err(line, column, format!("expected a number, found {:?}", truncate(field, 40))))
    }

    /// Parses a number, or `None` for an empty field (a gap).
    pub fn optional_number(
        &self,
        field: &str,
        line: usize,
        column: usize,
        comma_decimal: bool,
    ) -> Result<Option<f64>, ParseError> {
        if field.trim().is_empty() { Ok(None) } else { self.number(field, line, column, comma_decimal).map(Some) }
    }
}

/// Parses a decimal number (also `nan`, `inf`), trimming whitespace.
pub fn parse_number(field: &str, comma_decimal: bool) -> Option<f64> {
    let t = field.trim();
    if t.is_empty() {
        return None;
    }
    if comma_decimal && t.contains(',') { t.replace(',', ".").parse().ok() } else { t.parse().ok() }
}

fn truncate(s: &str, n: usize) -> String {
    s.chars().take(n).collect()
}

/// Decodes file bytes as text: strips a UTF-8 byte-order mark and replaces invalid UTF-8
/// (a Latin-1 unit string, say) rather than failing, since only numbers and ASCII labels matter.
pub fn decode(bytes: &[u8]) -> String {
    let bytes = bytes.strip_prefix(&[0xEF, 0xBB, 0xBF]).unwrap_or(bytes);
    String::from_utf8_lossy(bytes).into_owned()
}

/// The file's lines with their 1-based numbers, `\r` removed.
pub fn numbered_lines(text: &str) -> Vec<(usize, &str)> {
    text.lines().enumerate().map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l))).collect()
}

/// Splits a line on `delim`, trimming each field. A field in double quotes may contain the
/// delimiter; the quotes are removed (an escaped `""` inside is kept as is, which only matters
/// for labels).
pub fn split(line: &str, delim: char) -> Vec<&str> {
    if !line.contains('"') {
        return line.split(delim).map(str::trim).collect();
    }
    let mut out = Vec::new();
    let mut rest = line;
    loop {
        let t = rest.trim_start();
        if let Some(inner) = t.strip_prefix('"') {
            // Closing quote: a `"` not followed by another `"`.
            let bytes = inner.as_bytes();
            let mut i = 0;
            let close = loop {
                match bytes.get(i) {
                    Some(b'"') if bytes.get(i + 1) == Some(&b'"') => i += 2,
                    Some(b'"') => break Some(i),
                    Some(_) => i += 1,
                    None => break None,
                }
            };
            let Some(close) = close else {
                // Unterminated quote: keep the rest as one field.
                out.push(inner.trim());
                return out;
            };
            out.push(inner.get(..close).unwrap_or(""));
            let after = inner.get(close + 1..).unwrap_or("");
            match after.find(delim) {
                Some(d) => rest = after.get(d + delim.len_utf8()..).unwrap_or(""),
                None => return out,
            }
        } else {
            match rest.find(delim) {
                Some(d) => {
                    out.push(rest.get(..d).unwrap_or("").trim());
                    rest = rest.get(d + delim.len_utf8()..).unwrap_or("");
                }
                None => {
                    out.push(rest.trim());
                    return out;
                }
            }
        }
    }
}

/// Splits a line on `delim` or, when `delim` is `None`, on runs of whitespace.
pub fn split_fields(line: &str, delim: Option<char>) -> Vec<&str> {
    match delim {
        Some(d) => split(line, d),
        None => line.split_whitespace().collect(),
    }
}

/// Drops trailing empty fields (spreadsheet padding, a trailing tab).
pub fn trim_trailing_empty(mut fields: Vec<&str>) -> Vec<&str> {
    while fields.last().is_some_and(|f| f.is_empty()) {
        fields.pop();
    }
    fields
}

/// Whether every field of the line is empty (a section separator).
pub fn is_blank(line: &str) -> bool {
    line.chars().all(|c| c.is_whitespace() || c == ',' || c == ';')
}

/// How a column of time stamps maps onto a uniform time base.
#[derive(Debug, Clone, PartialEq)]
pub enum TimeGrid {
    /// Uniform within half a sample period: use `start + i / rate` as is. `max_error` is the
    /// largest deviation of a stamp from the grid (rounded stamps give a non-zero value).
    Uniform { start: f64, rate: f64, max_error: f64 },
    /// Not uniform: resample onto `rate` (from the median step), starting at `start`. Two
    /// stamps further apart than `max_gap` seconds are a gap: grid times inside it have no
    /// sample (see [`interpolate`]).
    Resample { start: f64, rate: f64, len: usize, max_gap: f64 },
}

/// Largest time stamp magnitude accepted (s): about 317 years, room for Unix-epoch seconds, and
/// far below where nanosecond times overflow.
pub const MAX_TIME_S: f64 = 1e10;
/// Highest sample rate a time column may imply (Hz).
pub const MAX_RATE_HZ: f64 = 1e7;
/// A resampled grid may have at most this many samples per time stamp given: more means one
/// step of the column is out of all proportion to the others (a damaged or huge stamp).
const MAX_GRID_PER_STAMP: f64 = 16.0;

/// Why a time column cannot be used; `row` is the index (0-based) of the offending stamp.
#[derive(Debug, Clone, PartialEq)]
pub enum TimeGridError {
    /// Fewer than two stamps.
    TooFew,
    NotFinite {
        row: usize,
        value: f64,
    },
    OutOfRange {
        row: usize,
        value: f64,
    },
    NotIncreasing {
        row: usize,
    },
    /// The stamps imply a sample rate above [`MAX_RATE_HZ`].
    RateOutOfRange {
        rate: f64,
    },
    /// One step is so large that the resampled grid would hold more than
    /// [`MAX_GRID_PER_STAMP`] samples per stamp.
    Gap {
        row: usize,
        step: f64,
        median: f64,
    },
}

impl TimeGridError {
    /// The offending stamp (0-based), when there is one.
    pub fn row(&self) -> Option<usize> {
        match self {
            TimeGridError::NotFinite { row, .. }
            | TimeGridError::OutOfRange { row, .. }
            | TimeGridError::NotIncreasing { row }
            | TimeGridError::Gap { row, .. } => Some(*row),
            TimeGridError::TooFew | TimeGridError::RateOutOfRange { .. } => None,
        }
    }
}

impl std::fmt::Display for TimeGridError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TimeGridError::TooFew => write!(f, "fewer than two time stamps"),
            TimeGridError::NotFinite { value, .. } => write!(f, "time stamp {value} is not a finite number"),
            TimeGridError::OutOfRange { value, .. } => {
                write!(f, "time stamp {value} s is out of range (|t| ≤ {MAX_TIME_S:e} s)")
            }
            TimeGridError::NotIncreasing { .. } => write!(f, "time stamps do not increase"),
            TimeGridError::RateOutOfRange { rate } => {
                write!(f, "time stamps imply {rate:e} Hz, above {MAX_RATE_HZ:e} Hz")
            }
            TimeGridError::Gap { step, median, .. } => write!(
                f,
                "time stamp jumps by {step} s (the median step is {median} s): a damaged or out-of-place time stamp"
            ),
        }
    }
}

/// Checks one time stamp (the `row`-th, 0-based): finite and within ±[`MAX_TIME_S`].
pub fn check_stamp(row: usize, t: f64) -> Result<(), TimeGridError> {
    if !t.is_finite() {
        Err(TimeGridError::NotFinite { row, value: t })
    } else if t.abs() > MAX_TIME_S {
        Err(TimeGridError::OutOfRange { row, value: t })
    } else {
        Ok(())
    }
}

/// Classifies time stamps, checking each where it enters: every stamp finite and within
/// ±[`MAX_TIME_S`], strictly increasing, an implied rate up to [`MAX_RATE_HZ`], and no step so
/// large that resampling would need more than 16 samples per stamp (a huge last stamp once
/// wrapped the grid's length to 0 or padded it with interpolated samples across the jump).
///
/// The rate of a uniform column is taken from its span, `(n − 1)/(t_last − t_first)`, not from
/// the median step: stamps rounded to 1e-4 s at 600 Hz have a median step of 0.0017 s, which
/// would say 588 Hz.
pub fn time_grid(times: &[f64]) -> Result<TimeGrid, TimeGridError> {
    let n = times.len();
    if n < 2 {
        return Err(TimeGridError::TooFew);
    }
    for (row, &t) in times.iter().enumerate() {
        check_stamp(row, t)?;
    }
    if let Some(i) = times.windows(2).position(|w| w[1] <= w[0]) {
        return Err(TimeGridError::NotIncreasing { row: i + 1 });
    }
    let (first, last) = (times[0], times[n - 1]);
    let rate = (n - 1) as f64 / (last - first);
    let max_error = times.iter().enumerate().map(|(i, &t)| (t - (first + i as f64 / rate)).abs()).fold(0.0, f64::max);
    // Rounded stamps are off the grid by the rounding only; anything beyond a tenth of a
    // period is real jitter or a gap.
    if max_error < 0.1 / rate {
        if rate.is_nan() || rate > MAX_RATE_HZ {
            return Err(TimeGridError::RateOutOfRange { rate });
        }
        return Ok(TimeGrid::Uniform { start: first, rate, max_error });
    }
    let steps: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    let mut sorted = steps.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[(sorted.len() - 1) / 2];
    let rate = 1.0 / median;
    if rate.is_nan() || rate > MAX_RATE_HZ {
        return Err(TimeGridError::RateOutOfRange { rate });
    }
    let len = ((last - first) * rate + 1e-6).floor() + 1.0;
    if len.is_nan() || len > MAX_GRID_PER_STAMP * n as f64 {
        let (i, &step) = steps.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1)).unwrap_or((0, &median));
        return Err(TimeGridError::Gap { row: i + 1, step, median });
    }
    Ok(TimeGrid::Resample { start: first, rate, len: len as usize, max_gap: 2.0 * median })
}

/// Linear interpolation of `values` (at `times`, increasing) at `t`; NaN outside the range,
/// next to a NaN sample, or strictly inside a gap between two stamps more than `max_gap`
/// seconds apart: a resampled grid never invents a sample where the input had none.
pub fn interpolate(times: &[f64], values: &[f64], t: f64, max_gap: f64) -> f64 {
    // A grid time within rounding of a stamp (the grid's `start + k / rate` drifts by ulps) is
    // that stamp's sample, also at the ends of the span and at the edges of a gap.
    let near = |x: f64| (t - x).abs() <= 1e-9 * (1.0 + x.abs());
    let i = times.partition_point(|&x| x <= t);
    if let Some(j) = [i.checked_sub(1), Some(i)].into_iter().flatten().find(|&j| times.get(j).is_some_and(|&x| near(x)))
    {
        return values.get(j).copied().unwrap_or(f64::NAN);
    }
    if i == 0 {
        return f64::NAN;
    }
    let lo = i - 1;
    let (Some(&t0), Some(&v0), Some(&t1), Some(&v1)) = (times.get(lo), values.get(lo), times.get(i), values.get(i))
    else {
        return f64::NAN;
    };
    if t1 - t0 > max_gap {
        return f64::NAN;
    }
    v0 + (v1 - v0) * (t - t0) / (t1 - t0)
}

/// Index of the last stamp at or before `t` (sample-and-hold for labels).
pub fn previous_index(times: &[f64], t: f64) -> usize {
    times.partition_point(|&x| x <= t).saturating_sub(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounded_stamps_are_uniform_at_the_span_rate() {
        let times: Vec<f64> = (0..1501).map(|i| (i as f64 / 600.0 * 1e4).round() / 1e4).collect();
        match time_grid(&times) {
            Ok(TimeGrid::Uniform { rate, start, max_error }) => {
                assert!((rate - 600.0).abs() < 1e-9);
                assert_eq!(start, 0.0);
                assert!(max_error > 0.0 && max_error <= 0.5e-4 + 1e-12);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn jittered_stamps_are_resampled_at_the_median_step() {
        // Steps of 0.01 with one long gap of 0.05: not uniform.
        let mut times: Vec<f64> = (0..50).map(|i| i as f64 * 0.01).collect();
        times.extend((0..50).map(|i| 0.54 + i as f64 * 0.01));
        match time_grid(&times) {
            Ok(TimeGrid::Resample { rate, start, len, max_gap }) => {
                assert!((rate - 100.0).abs() < 1e-6);
                assert_eq!(start, 0.0);
                assert_eq!(len, 104);
                assert!((max_gap - 0.02).abs() < 1e-9);
            }
            other => panic!("{other:?}"),
        }
        let v: Vec<f64> = times.iter().map(|t| 2.0 * t).collect();
        assert!((interpolate(&times, &v, 0.415, 0.02) - 0.83).abs() < 1e-12);
        assert!(interpolate(&times, &v, -0.1, 0.02).is_nan());
        // Inside the 0.05 s gap there is no sample: NaN, not a line drawn across it.
        assert!(interpolate(&times, &v, 0.515, 0.02).is_nan());
        assert_eq!(interpolate(&times, &v, 0.54, 0.02), 1.08);
    }

    #[test]
    fn a_huge_or_bad_stamp_is_an_error_naming_its_row() {
        let good: Vec<f64> = (0..100).map(|i| i as f64 * 0.01).collect();
        let with_last = |t: f64| {
            let mut v = good.clone();
            v.push(t);
            v
        };
        // Once an integer wrap to an empty grid (1e300) or a grid padded across the jump.
        for t in [1e300, 1e9, 50.0] {
            match time_grid(&with_last(t)) {
                Err(TimeGridError::Gap { row: 100, .. } | TimeGridError::OutOfRange { row: 100, .. }) => {}
                other => panic!("{t}: {other:?}"),
            }
        }
        assert!(matches!(time_grid(&with_last(f64::INFINITY)), Err(TimeGridError::NotFinite { row: 100, .. })));
        assert!(matches!(time_grid(&with_last(f64::NAN)), Err(TimeGridError::NotFinite { row: 100, .. })));
        assert!(matches!(time_grid(&with_last(0.5)), Err(TimeGridError::NotIncreasing { row: 100 })));
        assert!(matches!(time_grid(&[0.0, 1e-12, 2e-12]), Err(TimeGridError::RateOutOfRange { .. })));
        assert!(matches!(time_grid(&[0.0]), Err(TimeGridError::TooFew)));
        // A moderate jump resamples, with the jump's grid points invalid.
        match time_grid(&with_last(1.5)) {
            Ok(TimeGrid::Resample { len, max_gap, .. }) => {
                assert_eq!(len, 151);
                let v = with_last(1.5);
                let t = 1.2;
                assert!(interpolate(&v, &v, t, max_gap).is_nan());
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn quoted_fields() {
        assert_eq!(split("a,\"b, c\",d", ','), vec!["a", "b, c", "d"]);
        assert_eq!(split("\"x\",,", ','), vec!["x", "", ""]);
        assert_eq!(split("1,2", ','), vec!["1", "2"]);
        assert_eq!(split("\"open,1", ','), vec!["open,1"]);
        assert_eq!(split("\"a\"\"b\";2", ';'), vec!["a\"\"b", "2"]);
    }

    #[test]
    fn numbers() {
        assert_eq!(parse_number(" 1.5 ", false), Some(1.5));
        assert_eq!(parse_number("1,5", true), Some(1.5));
        assert_eq!(parse_number("1,5", false), None);
        assert_eq!(parse_number("-2.61E-05", false), Some(-2.61e-5));
        assert_eq!(parse_number("abc", false), None);
    }
}

//! The fallback force–time input of `biomcap fatigue fit --csv`: a CSV text with a header naming
//! `time_s` and `force_N` columns (case-insensitive, any order, other columns ignored). Empty,
//! `nan` or `NaN` force fields are invalid samples (NaN); a missing or unparsable time is an
//! error. Parsing works on text; reading the file is the caller's job.

use thiserror::Error;

/// A CSV problem, with the 1-based line it was found on.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ForceCsvError {
    #[error("line {line}: {message}")]
    Syntax { line: u64, message: String },
    #[error("header lacks a `{column}` column (found: {found})")]
    MissingColumn { column: &'static str, found: String },
    #[error("line {line}, column `{column}`: cannot parse {value:?} as a number")]
    Number { line: u64, column: &'static str, value: String },
}

/// Time (s) and force (N) columns of a CSV text.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ForceSeries {
    pub time: Vec<f64>,
    pub force: Vec<f64>,
}

/// Parses a `time_s,force_N` CSV text.
pub fn parse_force_csv(text: &str) -> Result<ForceSeries, ForceCsvError> {
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).flexible(true).from_reader(text.as_bytes());
    let headers = reader.headers().map_err(|e| ForceCsvError::Syntax { line: 1, message: e.to_string() })?.clone();
    let find = |name: &'static str| {
        headers.iter().position(|h| h.eq_ignore_ascii_case(name)).ok_or_else(|| ForceCsvError::MissingColumn {
            column: name,
            found: headers.iter().collect::<Vec<_>>().join(","),
        })
    };
    let i_time = find("time_s")?;
    let i_force = find("force_N")?;
    let mut out = ForceSeries::default();
    for record in reader.records() {
        let record = record.map_err(|e| ForceCsvError::Syntax {
            line: e.position().map_or(0, |p| p.line()),
            message: e.to_string(),
        })?;
        let line = record.position().map_or(0, |p| p.line());
        if record.iter().all(|f| f.is_empty()) {
            continue;
        }
        let time_field = record.get(i_time).unwrap_or("");
        let time: f64 = time_field
            .parse()
            .ok()
            .filter(|t: &f64| t.is_finite())
            .ok_or_else(|| ForceCsvError::Number { line, column: "time_s", value: time_field.to_string() })?;
        let force_field = record.get(i_force).unwrap_or("");
        let force = if force_field.is_empty() || force_field.eq_ignore_ascii_case("nan") {
            f64::NAN
        } else {
            force_field.parse().map_err(|_| ForceCsvError::Number {
                line,
                column: "force_N",
                value: force_field.to_string(),
            })?
        };
        out.time.push(time);
        out.force.push(force);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_columns_in_any_order_with_gaps() {
        let s = parse_force_csv("force_N, time_s ,x\n1.5,0.0,a\n,0.01,b\nNaN,0.02,c\n2,0.03,d\n").unwrap();
        assert_eq!(s.time, vec![0.0, 0.01, 0.02, 0.03]);
        assert_eq!(s.force[0], 1.5);
        assert!(s.force[1].is_nan() && s.force[2].is_nan());
        assert_eq!(s.force[3], 2.0);
    }

    #[test]
    fn reports_line_and_column() {
        let e = parse_force_csv("time_s,force_N\n0,1\n0.1,abc\n").unwrap_err();
        assert_eq!(e, ForceCsvError::Number { line: 3, column: "force_N", value: "abc".into() });
        assert!(matches!(parse_force_csv("t,f\n0,1\n"), Err(ForceCsvError::MissingColumn { column: "time_s", .. })));
        assert!(matches!(parse_force_csv("time_s,force_N\n,1\n"), Err(ForceCsvError::Number { line: 2, .. })));
    }
}

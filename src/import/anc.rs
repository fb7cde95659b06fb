//! Motion Analysis analog ASCII (`.anc`, "Analog R/C ASCII"): a header of `Key:<tab>value`
//! pairs (File_Type, Generation#, Board_Type, Polarity, Trial_Name, Trial#, Duration(Sec.),
//! #Channels, BitDepth, PreciseRate), then the `Name`, `Rate` and `Range` lines (one entry per
//! channel; Range in mV), then rows of `time, count, count, …` with integer ADC counts.
//!
//! Counts are converted to volts at the ADC input with
//! `V = count · (Range / 1000) / 2^(BitDepth − 1)`: a bipolar converter of `BitDepth` bits maps
//! ±Range mV onto −2^(BitDepth−1) … 2^(BitDepth−1) − 1 counts. This is the generation-2 scale of
//! BTK (`btkANxFileIOUtils.cpp`, `ANxFileIOStoreHeader`: `2 · range / 1000 / 2^bitDepth`).
//! Generation-1 files (whose Range line holds a resolution, not mV) get a warning.
//! All channels are kept as [`AnalogChannel`]s (force channels stay raw: their calibration is
//! not in the file).

use std::path::Path;

use crate::import::text::{self, Ctx, ParseError, TimeGrid};
use crate::import::{ImportOptions, source_file};
use crate::session::{self, AnalogChannel, Session, TimeBase};
use crate::units::{Hz, Seconds};

const FORMAT: &str = "anc";

/// Imports an ANC file.
pub fn import_bytes(bytes: &[u8], path: &Path, _opts: &ImportOptions) -> Result<Session, ParseError> {
    let ctx = Ctx { path, format: FORMAT };
    let text = text::decode(bytes);
    let lines = text::numbered_lines(&text);
    let first = lines.first().map_or("", |l| l.1);
    if !first.trim_start().starts_with("File_Type") {
        return Err(ctx.err(1, 1, "expected `File_Type:` (ANC header line 1)"));
    }
    // Header key/value pairs up to the Name line.
    let mut pairs: Vec<(String, String, usize, usize)> = Vec::new();
    let mut name_idx = None;
    for (i, &(n, line)) in lines.iter().enumerate() {
        let fields: Vec<&str> = line.split('\t').map(str::trim).collect();
        if fields.first().is_some_and(|f| *f == "Name") {
            name_idx = Some(i);
            break;
        }
        let mut k = 0;
        while k + 1 < fields.len() {
            if let (Some(key), Some(val)) = (fields.get(k), fields.get(k + 1))
                && let Some(key) = key.strip_suffix(':')
            {
                pairs.push((key.to_string(), val.to_string(), n, k + 2));
            }
            k += 2;
        }
    }
    let name_idx = name_idx.ok_or_else(|| ctx.err(lines.len().max(1), 1, "no `Name` line (channel names)"))?;
    let header = |key: &str| pairs.iter().find(|p| p.0.eq_ignore_ascii_case(key));
    let header_number = |key: &str| -> Result<f64, ParseError> {
        let (_, v, n, c) = header(key)
            .ok_or_else(|| ctx.err(lines.get(name_idx).map_or(1, |l| l.0), 1, format!("header has no `{key}:`")))?;
        ctx.number(v, *n, *c, false)
    };
    let bits = header_number("BitDepth")?;
    if !(1.0..=32.0).contains(&bits) || bits.fract() != 0.0 {
        let (_, _, n, c) = header("BitDepth").map_or((String::new(), String::new(), 1, 1), Clone::clone);
        return Err(ctx.err(n, c, format!("BitDepth {bits} is not 1–32")));
    }
    let declared_channels = header_number("#Channels").ok();
    let generation = header_number("Generation#").ok();
    let precise_rate = header_number("PreciseRate").ok();

    let row = |k: usize, key: &str| -> Result<(usize, Vec<&str>), ParseError> {
        let &(n, line) = lines.get(name_idx + k).ok_or_else(|| {
            ctx.err(lines.get(name_idx).map_or(1, |l| l.0) + k, 1, format!("file ends before the `{key}` line"))
        })?;
        let fields = text::trim_trailing_empty(text::split(line, '\t'));
        if fields.first().copied() != Some(key) {
            return Err(ctx.err(n, 1, format!("expected the `{key}` line")));
        }
        Ok((n, fields.into_iter().skip(1).collect()))
    };
    let (name_line, names) = row(0, "Name")?;
    let (rate_line, rates) = row(1, "Rate")?;
    let (range_line, ranges) = row(2, "Range")?;
    let nch = names.len();
    if nch == 0 {
        return Err(ctx.err(name_line, 2, "no channel names"));
    }
    for (line, v, what) in [(rate_line, &rates, "Rate"), (range_line, &ranges, "Range")] {
        if v.len() != nch {
            return Err(ctx.err(line, v.len().min(nch) + 2, format!("{} {what} entries for {nch} channels", v.len())));
        }
    }
    let rates: Vec<f64> =
        rates.iter().enumerate().map(|(c, f)| ctx.number(f, rate_line, c + 2, false)).collect::<Result<_, _>>()?;
    let ranges: Vec<f64> =
        ranges.iter().enumerate().map(|(c, f)| ctx.number(f, range_line, c + 2, false)).collect::<Result<_, _>>()?;
    let mut warnings = Vec::new();
    if generation.is_some_and(|g| g != 2.0) {
        warnings.push(format!(
            "ANC Generation# {} (not 2): Range taken as ±mV anyway; check the volts",
            generation.unwrap_or(0.0)
        ));
    }
    if let Some(d) = declared_channels
        && d as usize != nch
    {
        warnings.push(format!("ANC header says #Channels {d}, the Name line has {nch}"));
    }

    let mut times = Vec::new();
    let mut counts: Vec<Vec<f64>> = vec![Vec::new(); nch];
    let mut first_data_line = None;
    for &(n, line) in lines.iter().skip(name_idx + 3) {
        if line.trim().is_empty() {
            continue;
        }
        first_data_line.get_or_insert(n);
        let fields = text::trim_trailing_empty(text::split(line, '\t'));
        if fields.len() != nch + 1 {
            return Err(ctx.err(
                n,
                fields.len().min(nch + 1) + 1,
                format!("{} fields, expected {} (time + {nch} channels)", fields.len(), nch + 1),
            ));
        }
        times.push(ctx.number(fields.first().copied().unwrap_or(""), n, 1, false)?);
        for (c, col) in counts.iter_mut().enumerate() {
            col.push(ctx.number(fields.get(c + 1).copied().unwrap_or(""), n, c + 2, false)?);
        }
    }
    if times.is_empty() {
        return Err(ctx.err(range_line + 1, 1, "no data rows"));
    }
    let row_rate = precise_rate.or_else(|| rates.first().copied()).filter(|r| *r > 0.0 && r.is_finite());
    let row_rate = match (row_rate, text::time_grid(&times)) {
        (Some(r), _) if r <= text::MAX_RATE_HZ => r,
        (Some(r), _) => {
            return Err(ctx.err(range_line, 1, format!("rate {r} Hz is out of range (≤ {:e} Hz)", text::MAX_RATE_HZ)));
        }
        (None, Ok(TimeGrid::Uniform { rate, .. } | TimeGrid::Resample { rate, .. })) => rate,
        (None, Err(_)) => {
            return Err(ctx.err(range_line + 1, 1, "no usable rate (PreciseRate, Rate or time column)"));
        }
    };
    // The first stamp is the series' start: finite and in range, or an error at its row.
    if let Err(e) = text::check_stamp(0, times.first().copied().unwrap_or(0.0)) {
        return Err(ctx.err(first_data_line.unwrap_or(range_line + 1), 1, e.to_string()));
    }
    if rates.iter().any(|r| (r - row_rate).abs() > 1e-6 * row_rate) {
        warnings.push(format!("ANC channel rates {rates:?} differ from the row rate {row_rate} Hz; row rate used"));
    }
    match text::time_grid(&times) {
        Ok(TimeGrid::Uniform { rate, .. }) if (rate - row_rate).abs() <= 1e-3 * row_rate => {}
        _ => warnings.push(format!("ANC time column is not a uniform {row_rate} Hz grid; the header rate is used")),
    }
    let time = TimeBase::new(Hz(row_rate), Seconds(times.first().copied().unwrap_or(0.0)), times.len());
    let full_scale = 2f64.powi(bits as i32 - 1);
    let analogs = names
        .iter()
        .zip(ranges.iter())
        .zip(counts)
        .map(|((name, range), c)| AnalogChannel {
            name: name.to_string(),
            description: format!("ANC raw counts, ±{range} mV over {bits} bits"),
            unit: "V".to_string(),
            time,
            samples: c.into_iter().map(|x| x * (range / 1000.0) / full_scale).collect(),
        })
        .collect();
    let board = header("Board_Type").map(|p| p.1.clone());
    let mut s = Session::default();
    s.meta.start_time_ns = session::DEFAULT_START_TIME_NS;
    s.meta.sources.push(source_file(path, bytes, FORMAT, board));
    s.meta.warnings = warnings;
    s.analogs = analogs;
    s.meta.lab.walking = s.detect_walking_direction();
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_to_volts() {
        let anc = "File_Type:\tAnalog R/C ASCII\tGeneration#:\t2\nBitDepth:\t16\tPreciseRate:\t1000.0\n\n\
Name\tA\tB\t\nRate\t1000\t1000\t\nRange\t5000\t1000\t\n0.000\t32768\t-16384\t\n0.001\t0\t1\t\n";
        let s = import_bytes(anc.as_bytes(), Path::new("x.anc"), &ImportOptions::default()).unwrap();
        assert_eq!(s.analogs.len(), 2);
        // 32768 counts = full scale = 5 V; −16384 at ±1 V range = −0.5 V.
        assert_eq!(s.analogs[0].samples[0], 5.0);
        assert_eq!(s.analogs[1].samples[0], -0.5);
        assert_eq!(s.analogs[1].time.rate, Hz(1000.0));
        assert!(s.meta.warnings.is_empty(), "{:?}", s.meta.warnings);
    }
}

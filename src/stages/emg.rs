//! Stage `emg`: the linear envelope of surface EMG (METHODS.md §6) — offset (mean) removal, an
//! optional zero-lag band-pass, full-wave rectification, the zero-lag critically damped low-pass
//! at 6 Hz, normalisation by the same channel's maximum envelope in an MVC session (else by the
//! session maximum, and the output says so), then resampling to the marker rate.
//!
//! **Which channels.** `emg.channels` names them; empty (the default) picks automatically every
//! analog channel whose name or description contains `EMG`, whose name, with a side prefix or
//! suffix (`L_`, `R_`, `Left`, `Right`, `.`-separated device prefixes) removed, is a known muscle
//! abbreviation ([`MUSCLES`]) or whose description names a muscle, and every generic unnamed
//! input in volts (`Pin n`, `Channel n`, `CH n`, `Sensor n`, `Voltage n`) — an unnamed input may
//! be an electrode, and if it carries only noise it is flagged, never normalised. Force-plate
//! channels (`Fx1`, `F1X`, `Mz2`, …) are never picked.
//!
//! **Channel quality** (before filtering, on the offset-removed raw signal):
//! - *dead*: no variance, a flat line (≥ 90 % of samples equal to the previous one) or clipped
//!   (≥ 1 % of the samples at the channel's extreme values, with ≥ 0.5 % at each end for
//!   rail-to-rail clipping);
//! - *floating* (electrode not on skin, amplifier input open), from the Welch spectrum: ≥ 50 %
//!   of the power in 45–65 Hz (mains hum at 50 or 60 Hz, `emg.mains_fraction`); ≥ 40 % below
//!   20 Hz (drift with no EMG-band signal, `emg.low_frequency_fraction`); a median frequency
//!   ≥ 200 Hz (white or aliased noise, `emg.max_median_frequency_hz`); or a spectrum as flat as
//!   white noise (flatness ≥ 0.85 over 20 Hz to 0.45 × the rate, `emg.white_noise_flatness`).
//!   Surface EMG has its power in 20–250 Hz with a median of 50–150 Hz: on the shipped
//!   recordings (Rajagopal ANC, Vicon PiG) the real channels have ≤ 16 % below 20 Hz, ≤ 24 % at
//!   45–65 Hz, medians 31–145 Hz and flatness ≤ 0.67; PiG's unconnected 'Pin n' inputs have
//!   55–99 % below 20 Hz.
//!
//! Flagged channels are marked invalid in every frame and not normalised.
//!
//! **MVC.** Stages do no I/O: `process` reads the session named by `emg.mvc_session` (MCAP, or
//! any format `import_path` reads), computes [`mvc_maxima`] with the same chain and seeds the run
//! with them ([`Derived::emg_mvc`], [`crate::pipeline::run_seeded`]). A channel with no MVC
//! maximum (no MVC session, or the channel missing or flagged there) is divided by its own
//! session maximum, and the stage warns that those values are not % MVC.

use std::collections::BTreeMap;

use crate::pipeline::{Config, Derived, Product, Stage, StageError, StageOutput};
use crate::session::{AnalogChannel, Session, TimeBase};
use crate::signal::spectrum::welch_power;
use crate::signal::{butterworth_zero_lag, critically_damped_zero_lag, downsample, filter_valid_runs};
use crate::units::Hz;

pub use crate::pipeline::config::EmgConfig;

pub struct EmgStage;

const NAME: &str = "emg";

/// Muscle abbreviations recognised in channel names (lower-limb, trunk and upper-limb muscles of
/// the usual gait and EMG protocols).
pub const MUSCLES: &[&str] = &[
    "SOL", "GAS", "GL", "GM", "GAL", "GAM", "GASLAT", "GASMED", "TA", "TIBANT", "PL", "PB", "PE", "PER", "MH", "LH",
    "BF", "BFL", "BFS", "ST", "SM", "SEMT", "VL", "VM", "VI", "RF", "REF", "GMAX", "GMED", "GMIN", "GLMAX", "GLMED",
    "ADD", "ADDL", "ADDM", "TFL", "IL", "ILIO", "SART", "GRA", "HAM", "QUAD", "ES", "ERS", "RA", "EO", "IO", "LD",
    "DELT", "DA", "DM", "DP", "BIC", "BB", "TRI", "TB", "BR", "TRAP", "PEC", "SUPRA", "INFRA", "SUBSCAP", "FCR", "FCU",
    "ECR", "ECU",
];

/// Words in a description that name a muscle.
const MUSCLE_WORDS: &[&str] = &[
    "soleus",
    "gastrocnemius",
    "tibialis",
    "peroneus",
    "fibularis",
    "hamstring",
    "biceps",
    "triceps",
    "semitendinosus",
    "semimembranosus",
    "vastus",
    "rectus",
    "gluteus",
    "adductor",
    "sartorius",
    "gracilis",
    "deltoid",
    "trapezius",
    "pectoralis",
    "erector",
    "oblique",
    "latissimus",
    "brachioradialis",
    "flexor",
    "extensor",
];

/// What the quality checks found for one channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChannelStatus {
    /// Plausible EMG.
    Ok,
    /// No signal: no variance, flat or clipped.
    Dead,
    /// Mains hum or white noise only: an open or unattached electrode.
    Floating,
}

impl ChannelStatus {
    pub fn as_str(self) -> &'static str {
        match self {
            ChannelStatus::Ok => "ok",
            ChannelStatus::Dead => "dead",
            ChannelStatus::Floating => "floating",
        }
    }
}

/// Measures behind the status of a channel.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelQuality {
    pub status: ChannelStatus,
    /// Why it is dead or floating (empty when ok).
    pub reason: String,
    /// Root mean square after offset removal, in the channel's unit.
    pub rms: f64,
    /// Fraction of the power (above DC) in 45–65 Hz.
    pub mains_fraction: f64,
    /// Spectral flatness over 20 Hz … 0.45 × the rate (1 = white noise).
    pub flatness: f64,
    /// Fraction of the power (above DC) below 20 Hz: drift and movement artefact, not EMG.
    pub low_fraction: f64,
    /// Median frequency of the power spectrum (Hz).
    pub median_frequency: f64,
}

/// How an envelope was scaled.
#[derive(Debug, Clone, PartialEq)]
pub enum Normalisation {
    /// Divided by the maximum envelope of the same channel in the MVC session.
    Mvc { max: f64 },
    /// Divided by this session's own maximum envelope (no MVC given for this channel).
    SessionMax { max: f64 },
    /// Not normalised: the channel is flagged (or has no positive maximum).
    None,
}

impl Normalisation {
    /// `mvc`, `session_max` or `none`.
    pub fn kind(&self) -> &'static str {
        match self {
            Normalisation::Mvc { .. } => "mvc",
            Normalisation::SessionMax { .. } => "session_max",
            Normalisation::None => "none",
        }
    }
    /// The divisor (NaN when none), in the channel's unit.
    pub fn divisor(&self) -> f64 {
        match self {
            Normalisation::Mvc { max } | Normalisation::SessionMax { max } => *max,
            Normalisation::None => f64::NAN,
        }
    }
}

/// The envelope of one channel on the output time base.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelEnvelope {
    pub name: String,
    /// The raw channel's unit (the envelope is dimensionless once normalised).
    pub unit: String,
    pub quality: ChannelQuality,
    pub normalisation: Normalisation,
    /// Normalised envelope (1 = the normaliser's maximum); NaN where invalid.
    pub values: Vec<f64>,
    pub valid: Vec<bool>,
}

/// `/emg/envelope`: every EMG channel's envelope on one time base (the marker rate).
#[derive(Debug, Clone, PartialEq)]
pub struct EmgEnvelopes {
    pub time: TimeBase,
    pub channels: Vec<ChannelEnvelope>,
    /// The filter applied before rectification (of the first channel's rate), if any.
    pub band_pass: Option<BandPass>,
}

/// Maximum envelope per channel name in an MVC session, in the channels' units.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MvcMaxima {
    /// Where the maxima come from (the MVC file's name), for the notes.
    pub source: String,
    pub max: BTreeMap<String, f64>,
}

fn failed(what: String) -> StageError {
    StageError::Failed { stage: NAME, what }
}

/// Upper-case alphanumeric tokens of a name, with the side markers removed.
fn name_tokens(name: &str) -> Vec<String> {
    name.split(|c: char| !c.is_ascii_alphanumeric())
        .filter(|t| !t.is_empty())
        .map(|t| t.to_ascii_uppercase())
        .filter(|t| !matches!(t.as_str(), "L" | "R" | "LEFT" | "RIGHT" | "LT" | "RT"))
        .flat_map(|t| {
            // `LRF`, `RightTA`: a side letter or word glued to an abbreviation.
            let stripped = ["LEFT", "RIGHT", "L", "R"]
                .iter()
                .find_map(|p| t.strip_prefix(p).filter(|rest| MUSCLES.contains(rest)).map(str::to_string));
            std::iter::once(t).chain(stripped)
        })
        .collect()
}

/// A force-plate channel name: `Fx1`, `F1X`, `FP1_FZ`, `Mz2`, `PF2-MX`, `Cx`, …
fn is_force_plate_channel(name: &str) -> bool {
    let n: String = name.chars().filter(|c| c.is_ascii_alphanumeric()).collect::<String>().to_ascii_uppercase();
    let n = n.trim_start_matches("FP").trim_start_matches("PF").trim_start_matches(|c: char| c.is_ascii_digit());
    let b = n.as_bytes();
    let axis = |c: u8| matches!(c, b'X' | b'Y' | b'Z');
    let kind = |c: u8| matches!(c, b'F' | b'M' | b'C');
    let digits = |s: &[u8]| s.iter().all(u8::is_ascii_digit);
    match b {
        [k, a, rest @ ..] if kind(*k) && axis(*a) && digits(rest) => true,
        [k, rest @ .., a] if kind(*k) && axis(*a) && digits(rest) => true,
        _ => false,
    }
}

/// A generic unnamed input: `Pin 3`, `Channel_08`, `CH13`, `Sensor 12`, `Voltage.4`, `EMG7`.
fn is_generic_input(name: &str) -> bool {
    let upper = name.to_ascii_uppercase();
    let letters: String = upper.chars().filter(|c| c.is_ascii_alphabetic()).collect();
    let has_digit = upper.chars().any(|c| c.is_ascii_digit());
    has_digit && matches!(letters.as_str(), "PIN" | "CHANNEL" | "CH" | "SENSOR" | "VOLTAGE" | "ANALOG" | "AI" | "EMG")
}

/// Whether `c` looks like an EMG channel (the automatic rule of the module documentation).
pub fn looks_like_emg(c: &AnalogChannel) -> bool {
    if is_force_plate_channel(&c.name) {
        return false;
    }
    let name_up = c.name.to_ascii_uppercase();
    let desc = c.description.to_ascii_lowercase();
    name_up.contains("EMG")
        || desc.contains("emg")
        || name_tokens(&c.name).iter().any(|t| MUSCLES.contains(&t.as_str()))
        || MUSCLE_WORDS.iter().any(|w| desc.contains(w) || c.name.to_ascii_lowercase().contains(w))
        || (is_generic_input(&c.name) && matches!(c.unit.as_str(), "V" | "mV" | "uV" | "µV" | ""))
}

/// Indices of the EMG channels among `analogs`: the named ones in order, or the automatic pick.
///
/// Errors: a named channel the session does not have (the message lists what it has).
pub fn select_channels(analogs: &[AnalogChannel], names: &[String]) -> Result<Vec<usize>, String> {
    if names.is_empty() {
        return Ok(analogs.iter().enumerate().filter(|(_, c)| looks_like_emg(c)).map(|(i, _)| i).collect());
    }
    names
        .iter()
        .map(|n| {
            analogs.iter().position(|c| &c.name == n).ok_or_else(|| {
                format!(
                    "emg.channels names {n:?}, which the session does not have (analog channels: {})",
                    analogs.iter().map(|c| c.name.as_str()).collect::<Vec<_>>().join(", ")
                )
            })
        })
        .collect()
}

/// Mean of the finite samples (0 when there are none).
fn finite_mean(x: &[f64]) -> f64 {
    let (s, n) = x.iter().filter(|v| v.is_finite()).fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    if n == 0 { 0.0 } else { s / n as f64 }
}

/// The longest run of finite samples (the spectrum needs one without gaps).
fn longest_run(x: &[f64]) -> &[f64] {
    let runs = crate::signal::valid_runs(x);
    runs.into_iter().max_by_key(|r| r.len()).and_then(|r| x.get(r)).unwrap_or(&[])
}

/// Quality checks of one channel (see the module documentation); `x` has its offset removed.
pub fn channel_quality(x: &[f64], rate: Hz, config: &EmgConfig) -> ChannelQuality {
    let finite: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
    let n = finite.len();
    let rms = if n == 0 { 0.0 } else { (finite.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt() };
    let dead = |reason: String| ChannelQuality {
        status: ChannelStatus::Dead,
        reason,
        rms,
        mains_fraction: f64::NAN,
        flatness: f64::NAN,
        low_fraction: f64::NAN,
        median_frequency: f64::NAN,
    };
    if n < 16 {
        return dead(format!("only {n} valid samples"));
    }
    if rms <= 0.0 {
        return dead("no variance".into());
    }
    let repeats = finite.windows(2).filter(|w| w[0] == w[1]).count();
    let flat = repeats as f64 / (n - 1) as f64;
    if flat >= 0.9 {
        return dead(format!("flat: {:.0} % of samples repeat the previous one", 100.0 * flat));
    }
    let (lo, hi) = finite.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    let at_lo = finite.iter().filter(|&&v| v == lo).count() as f64 / n as f64;
    let at_hi = finite.iter().filter(|&&v| v == hi).count() as f64 / n as f64;
    if at_lo >= 0.005 && at_hi >= 0.005 && at_lo + at_hi >= 0.01 {
        return dead(format!(
            "clipped: {:.1} % of samples at the minimum and {:.1} % at the maximum",
            100.0 * at_lo,
            100.0 * at_hi
        ));
    }
    let segment = (rate.0 / 4.0).round().max(8.0) as usize;
    let spectrum = welch_power(longest_run(x), rate, segment).ok();
    let measure = |f: &dyn Fn(&crate::signal::spectrum::PowerSpectrum) -> f64| spectrum.as_ref().map_or(f64::NAN, f);
    let mains_fraction = measure(&|s| s.fraction_in(Hz(45.0), Hz(65.0)));
    let flatness = measure(&|s| s.flatness(Hz(20.0), Hz(0.45 * rate.0)));
    let low_fraction = measure(&|s| s.fraction_in(Hz(0.0), Hz(20.0)));
    let median_frequency = measure(&|s| s.median_frequency().0);
    let reason = if mains_fraction >= config.mains_fraction {
        Some(format!("{:.0} % of the power at 45–65 Hz (mains hum)", 100.0 * mains_fraction))
    } else if low_fraction >= config.low_frequency_fraction {
        Some(format!("{:.0} % of the power below 20 Hz (drift, no EMG-band signal)", 100.0 * low_fraction))
    } else if median_frequency >= config.max_median_frequency_hz {
        Some(format!("median frequency {median_frequency:.0} Hz, above any surface EMG (white or aliased noise)"))
    } else if flatness >= config.white_noise_flatness {
        Some(format!("spectrum flat like white noise (flatness {flatness:.2})"))
    } else {
        None
    };
    let (status, reason) = match reason {
        Some(r) => (ChannelStatus::Floating, r),
        None => (ChannelStatus::Ok, String::new()),
    };
    ChannelQuality { status, reason, rms, mains_fraction, flatness, low_fraction, median_frequency }
}

/// The filter applied before rectification.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandPass {
    pub low: Hz,
    /// `None`: the rate is too low for the configured upper edge, so only the high-pass runs.
    pub high: Option<Hz>,
}

/// Zero-lag band-pass: the 2nd-order zero-lag Butterworth low-pass at `band.high` (when given),
/// minus its own low-pass at `band.low` (the complement of a zero-phase low-pass is a zero-phase
/// high-pass). Runs between NaN gaps are filtered separately.
pub fn band_pass_zero_lag(x: &[f64], band: BandPass, rate: Hz) -> Result<Vec<f64>, crate::signal::FilterError> {
    let r = filter_valid_runs(x, 3, |run| {
        let low = match band.high {
            Some(hi) => butterworth_zero_lag(run, hi, rate)?,
            None => run.to_vec(),
        };
        let base = butterworth_zero_lag(&low, band.low, rate)?;
        Ok(low.iter().zip(&base).map(|(a, b)| a - b).collect())
    })?;
    Ok(r.values)
}

/// The band-pass the configuration asks for at `rate` (`None` when disabled), and a note when
/// the upper edge had to be dropped.
fn band_for(rate: Hz, config: &EmgConfig) -> (Option<BandPass>, Option<String>) {
    if !config.band_pass {
        return (None, Some("band-pass disabled (emg.band_pass = false)".into()));
    }
    let (lo, hi) = (config.band_low_hz, config.band_high_hz);
    // The dual-pass Butterworth correction raises the cut-off by 1.25: it must stay below Nyquist.
    let fits = |f: f64| f * 1.25 < 0.5 * rate.0;
    if !fits(lo) {
        return (None, Some(format!("band-pass skipped: the analog rate {} Hz is too low for {lo} Hz", rate.0)));
    }
    if !fits(hi) {
        let note = format!(
            "band-pass {lo}–{hi} Hz: the analog rate {} Hz is too low for the {hi} Hz edge, high-pass at {lo} Hz only",
            rate.0
        );
        return (Some(BandPass { low: Hz(lo), high: None }), Some(note));
    }
    (Some(BandPass { low: Hz(lo), high: Some(Hz(hi)) }), None)
}

/// Unnormalised linear envelope of one raw channel at its own rate: offset removal, the band-pass
/// when given, full-wave rectification, zero-lag critically damped low-pass (METHODS.md §6).
/// Also returns the offset-removed signal (for the quality checks).
pub fn raw_envelope(
    samples: &[f64],
    rate: Hz,
    band: Option<BandPass>,
    cutoff: Hz,
) -> Result<(Vec<f64>, Vec<f64>), crate::signal::FilterError> {
    let mean = finite_mean(samples);
    let centred: Vec<f64> = samples.iter().map(|v| v - mean).collect();
    let filtered = match band {
        Some(b) => band_pass_zero_lag(&centred, b, rate)?,
        None => centred.clone(),
    };
    let rectified: Vec<f64> = filtered.iter().map(|v| v.abs()).collect();
    let env = filter_valid_runs(&rectified, 3, |run| critically_damped_zero_lag(run, cutoff, rate))?;
    Ok((env.values, centred))
}

/// Maximum of the finite values (NaN when none).
fn finite_max(x: &[f64]) -> f64 {
    x.iter().copied().filter(|v| v.is_finite()).fold(f64::NAN, f64::max)
}

/// The maximum envelope of every EMG channel of an MVC session (channels that fail the quality
/// checks are left out), for [`Derived::emg_mvc`].
pub fn mvc_maxima(mvc: &Session, source: &str, config: &EmgConfig) -> Result<MvcMaxima, StageError> {
    let picked = select_channels(&mvc.analogs, &config.channels).unwrap_or_default();
    let mut max = BTreeMap::new();
    for i in picked {
        let Some(c) = mvc.analogs.get(i) else {
            continue;
        };
        let band = band_for(c.time.rate, config).0;
        let (env, centred) = raw_envelope(&c.samples, c.time.rate, band, Hz(config.cutoff_hz))
            .map_err(|e| failed(format!("MVC session {source}: channel {}: {e}", c.name)))?;
        if channel_quality(&centred, c.time.rate, config).status == ChannelStatus::Ok {
            let m = finite_max(&env);
            if m > 0.0 {
                max.insert(c.name.clone(), m);
            }
        }
    }
    Ok(MvcMaxima { source: source.to_string(), max })
}

/// The output time base: the markers' when the session has them, else `fallback` over the
/// analog channel's span.
fn output_time(session: &Session, analog: &TimeBase, fallback: Hz) -> TimeBase {
    if let Some(m) = session.markers().filter(|m| m.frames() > 0) {
        return m.time;
    }
    let len = (analog.duration().0 * fallback.0).floor() as usize + 1;
    TimeBase::new(fallback, analog.start, len.min(analog.len))
}

/// Runs the envelope chain over the picked channels of `session`.
pub fn envelopes(
    session: &Session,
    config: &EmgConfig,
    mvc: Option<&MvcMaxima>,
) -> Result<(EmgEnvelopes, Vec<String>, Vec<String>), StageError> {
    let picked = select_channels(&session.analogs, &config.channels).map_err(failed)?;
    let mut notes = Vec::new();
    let mut warnings = Vec::new();
    let first = picked.first().and_then(|&i| session.analogs.get(i)).ok_or_else(|| StageError::MissingInput {
        stage: NAME,
        what: "no EMG channels among the analog channels".into(),
    })?;
    let time = output_time(session, &first.time, Hz(config.rate_hz));
    let (band, why) = band_for(first.time.rate, config);
    notes.extend(why);
    let mut channels = Vec::new();
    for i in picked {
        let Some(c) = session.analogs.get(i) else {
            continue;
        };
        let rate = c.time.rate;
        let (env, centred) = raw_envelope(&c.samples, rate, band_for(rate, config).0, Hz(config.cutoff_hz))
            .map_err(|e| failed(format!("channel {}: {e}", c.name)))?;
        let quality = channel_quality(&centred, rate, config);
        let (values, normalisation) = if quality.status == ChannelStatus::Ok {
            let resampled = downsample(&env, c.time, time, None)
                .map_err(|e| failed(format!("channel {}: resampling to {} Hz: {e}", c.name, time.rate.0)))?;
            let session_max = finite_max(&env);
            let norm = match mvc.and_then(|m| m.max.get(&c.name)) {
                Some(&max) => Normalisation::Mvc { max },
                None if session_max > 0.0 => Normalisation::SessionMax { max: session_max },
                None => Normalisation::None,
            };
            let d = norm.divisor();
            let v = resampled.iter().map(|v| if d.is_finite() { v / d } else { f64::NAN }).collect();
            (v, norm)
        } else {
            warnings.push(format!(
                "channel {} is {}: {}; marked invalid",
                c.name,
                quality.status.as_str(),
                quality.reason
            ));
            (vec![f64::NAN; time.len], Normalisation::None)
        };
        let valid = values.iter().map(|v: &f64| v.is_finite()).collect();
        channels.push(ChannelEnvelope {
            name: c.name.clone(),
            unit: c.unit.clone(),
            quality,
            normalisation,
            values,
            valid,
        });
    }
    let by = |k: &str| channels.iter().filter(|c| c.normalisation.kind() == k).count();
    let (n_mvc, n_session) = (by("mvc"), by("session_max"));
    if n_session > 0 {
        warnings.push(format!(
            "{n_session} channels normalised by their session maximum (no MVC {}): values are not % MVC",
            if mvc.is_some() { "for these channels" } else { "session given" }
        ));
    }
    notes.push(format!(
        "{} EMG channels: {} ok, {} dead, {} floating; {n_mvc} normalised by MVC{}; envelope {} Hz, resampled to {} Hz",
        channels.len(),
        channels.iter().filter(|c| c.quality.status == ChannelStatus::Ok).count(),
        channels.iter().filter(|c| c.quality.status == ChannelStatus::Dead).count(),
        channels.iter().filter(|c| c.quality.status == ChannelStatus::Floating).count(),
        mvc.map(|m| format!(" ({})", m.source)).unwrap_or_default(),
        config.cutoff_hz,
        time.rate.0
    ));
    Ok((EmgEnvelopes { time, channels, band_pass: band }, warnings, notes))
}

impl Stage for EmgStage {
    fn name(&self) -> &'static str {
        NAME
    }
    fn about(&self) -> &'static str {
        "EMG linear envelope, normalised, with dead and floating channels flagged"
    }
    fn needs(&self) -> &'static [Product] {
        &[Product::Analogs]
    }
    fn produces(&self) -> &'static [Product] {
        &[Product::EmgEnvelope]
    }
    fn run(&self, session: &Session, derived: &Derived, config: &Config) -> Result<StageOutput, StageError> {
        let (env, warnings, notes) = envelopes(session, &config.emg, derived.emg_mvc.as_ref())?;
        let derived = Derived { emg: Some(env), ..Derived::default() };
        Ok(StageOutput { derived, warnings, notes })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::Seconds;

    fn analog(name: &str, desc: &str, unit: &str) -> AnalogChannel {
        AnalogChannel {
            name: name.into(),
            description: desc.into(),
            unit: unit.into(),
            time: TimeBase::new(Hz(1000.0), Seconds(0.0), 0),
            samples: vec![],
        }
    }

    #[test]
    fn automatic_pick() {
        let yes = ["R_RF", "L_TA", "SOL", "GMAX", "Pin 3", "Delt_ant.EMG1", "EMG7", "LGAS", "Channel_08"];
        for n in yes {
            assert!(looks_like_emg(&analog(n, "", "V")), "{n}");
        }
        assert!(looks_like_emg(&analog("A3", "Right Tibialis Anterior", "mV")));
        let no = ["Fx1", "F1X", "Mz2", "FP1_FZ", "PF2-MX", "Cx", "LeftFootSwitch", "TAPIS 3"];
        for n in no {
            assert!(!looks_like_emg(&analog(n, "", "N")), "{n}");
        }
        let a = [analog("Fz1", "", "N"), analog("R_TA", "", "V")];
        assert_eq!(select_channels(&a, &[]).unwrap(), vec![1]);
        assert_eq!(select_channels(&a, &["Fz1".into()]).unwrap(), vec![0]);
        assert!(select_channels(&a, &["X".into()]).unwrap_err().contains("R_TA"));
    }

    #[test]
    fn flat_and_clipped_channels_are_dead() {
        let cfg = EmgConfig::default();
        let rate = Hz(1000.0);
        // Stuck at one value with a rare step: flat.
        let stuck: Vec<f64> = (0..2000).map(|i| if i % 100 == 0 { 1.0 } else { 0.0 }).collect();
        let q = channel_quality(&stuck, rate, &cfg);
        assert_eq!(q.status, ChannelStatus::Dead, "{q:?}");
        assert!(q.reason.starts_with("flat"), "{}", q.reason);
        // A 40 Hz wave driven into the rails: 2 % of the samples at each extreme.
        let clipped: Vec<f64> = (0..2000)
            .map(|i| (3.0 * (2.0 * std::f64::consts::PI * 40.0 * i as f64 / 1000.0).sin()).clamp(-2.9, 2.9))
            .collect();
        let q = channel_quality(&clipped, rate, &cfg);
        assert_eq!(q.status, ChannelStatus::Dead, "{q:?}");
        assert!(q.reason.starts_with("clipped"), "{}", q.reason);
    }
}

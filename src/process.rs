//! `process` at the library level: load an MCAP session, run the configured stages, write a new
//! MCAP with the raw channels, the derived channels and a provenance record. The input file is
//! only read.

use std::collections::BTreeMap;
use std::path::Path;

use prost::Message as _;

use crate::import::sha256_hex;
use crate::mcap_io::channels::{
    RawChannels, RecordChannel, SessionChannel, session_metadata, session_record, source_record,
};
use crate::mcap_io::copy::RawCopy;
use crate::mcap_io::loader::load_bytes_with_copy;
use crate::mcap_io::{ChannelSource, FileContents, LoadedFile, McapIoError, WriteSummary, load_bytes, write_file};
use crate::pipeline::config::SubjectOverrides;
use crate::pipeline::{Config, Derived, InputFile, PipelineError, PipelineRun, Stage, StageInputs, StageName};
use crate::proto::v1 as pb;
use crate::session::{Session, Subject, SubjectField};
use crate::viz::scene::{SceneChannel, TransformChannel};

/// Why processing failed.
#[derive(Debug, thiserror::Error)]
pub enum ProcessError {
    #[error("{path}: cannot read: {source}")]
    Read {
        path: std::path::PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Mcap(#[from] McapIoError),
    /// A non-MCAP input to `process` that the importer rejected.
    #[error(transparent)]
    Import(Box<crate::import::ImportError>),
    #[error("emg.mvc_session {path}: {what}")]
    MvcSession { path: std::path::PathBuf, what: String },
    #[error("kinematics.static_trial {path}: {what}")]
    StaticTrial { path: std::path::PathBuf, what: String },
    #[error("kinematics.marker_model {path}: {what}")]
    MarkerModel { path: std::path::PathBuf, what: String },
    #[error("muscles.calibration_file {path}: {what}")]
    Calibration { path: std::path::PathBuf, what: String },
    /// A configured value does not fit this session (a cut-off at or above its Nyquist rate).
    #[error("{path}: {source}")]
    Config {
        path: std::path::PathBuf,
        #[source]
        source: crate::pipeline::config::ConfigError,
    },
    #[error("{path}: {source}")]
    Pipeline {
        path: std::path::PathBuf,
        #[source]
        source: PipelineError,
    },
}

/// What a `process` run did.
#[derive(Debug)]
pub struct ProcessReport {
    pub input_sha256: String,
    pub stages: Vec<&'static str>,
    pub warnings: Vec<String>,
    pub notes: Vec<String>,
    pub written: WriteSummary,
    /// Key figures of the derived products for a batch summary (gait cycles:
    /// [`crate::gait::cycles::cycle_figures`]).
    pub figures: BTreeMap<String, f64>,
    /// Per side and curve, the mean cycle over strides ([`crate::gait::cycles::mean_curves`]).
    pub cycle_curves: Vec<crate::gait::cycles::MeanCurve>,
}

/// Replaces the session's subject measurements with the configured ones.
pub(crate) fn apply_subject_overrides(subject: &mut Subject, o: &SubjectOverrides) {
    let pairs = [
        (&mut subject.body_mass, o.body_mass_kg),
        (&mut subject.height, o.height_m),
        (&mut subject.leg_length_left, o.leg_length_left_m),
        (&mut subject.leg_length_right, o.leg_length_right_m),
        (&mut subject.knee_width_left, o.knee_width_left_m),
        (&mut subject.knee_width_right, o.knee_width_right_m),
        (&mut subject.ankle_width_left, o.ankle_width_left_m),
        (&mut subject.ankle_width_right, o.ankle_width_right_m),
    ];
    for (slot, value) in pairs {
        if value.is_some() {
            *slot = value;
        }
    }
    for (k, v) in &o.other {
        subject.other.insert(k.clone(), *v);
    }
}

/// Makes the subject of a loaded session safe to use and applies the configured overrides: a
/// value that is not finite or ≤ 0 (written by an older import, or by another tool) becomes
/// unknown, so the stages that need it are skipped as for a missing value; a configured value
/// outside its plausible range is used with a warning (the configuration has already refused
/// non-finite and non-positive ones). Returns the warnings.
pub(crate) fn check_subject(subject: &mut Subject, o: &SubjectOverrides) -> Vec<String> {
    let mut warnings = Vec::new();
    for f in SubjectField::ALL {
        let slot = subject.field_mut(f);
        if let Some(why) = slot.and_then(|v| f.unusable(v)) {
            *slot = None;
            warnings.push(format!("session record subject.{}: {why}; treated as unknown", f.key()));
        }
    }
    apply_subject_overrides(subject, o);
    for f in SubjectField::ALL {
        if let Some(w) = o.value(f).and_then(|v| f.implausible(v)) {
            warnings.push(format!("configuration subject.{}: {w}", f.key()));
        }
    }
    warnings
}

/// The provenance record of a run, with every warning and note of the run (stage messages and
/// skipped stages), in the order the run produced them. Each stage's run records exactly the
/// configuration sections the stage declares it reads ([`Stage::reads`]).
pub(crate) fn provenance_record(
    input_sha256: &str,
    session: &Session,
    config: &Config,
    stages: &[&dyn Stage],
    warnings: &[String],
    notes: &[String],
) -> pb::Provenance {
    pb::Provenance {
        tool: "biomcap".to_string(),
        version: crate::VERSION.to_string(),
        input_sha256: input_sha256.to_string(),
        sources: session.meta.sources.iter().map(source_record).collect(),
        stages: stages
            .iter()
            .map(|s| pb::StageRun { name: s.name().to_string(), config_toml: config.sections_toml(s.reads()) })
            .collect(),
        config_toml: config.to_toml(),
        warnings: warnings.to_vec(),
        notes: notes.to_vec(),
    }
}

fn provenance_metadata(p: &pb::Provenance) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("tool".into(), p.tool.clone());
    m.insert("version".into(), p.version.clone());
    m.insert("input_sha256".into(), p.input_sha256.clone());
    m.insert("stages".into(), p.stages.iter().map(|s| s.name.as_str()).collect::<Vec<_>>().join(","));
    m.insert("config_toml".into(), p.config_toml.clone());
    m.insert("warnings".into(), p.warnings.len().to_string());
    m.insert("notes".into(), p.notes.len().to_string());
    for (i, w) in p.warnings.iter().enumerate() {
        m.insert(format!("warning.{i}"), w.clone());
    }
    for (i, n) in p.notes.iter().enumerate() {
        m.insert(format!("note.{i}"), n.clone());
    }
    for (i, s) in p.sources.iter().enumerate() {
        m.insert(format!("source.{i}.name"), s.name.clone());
        m.insert(format!("source.{i}.sha256"), s.sha256.clone());
    }
    m
}

/// Loads `bytes`, applies the subject overrides and runs the configured stages.
pub fn run_stages(
    bytes: &[u8],
    config: &Config,
    registry: &[&dyn Stage],
) -> Result<(LoadedFile, PipelineRun), ProcessError> {
    let mut loaded = load_bytes(bytes)?;
    let run = run_stages_on(&mut loaded.session, config, registry)?;
    Ok((loaded, run))
}

/// Applies the subject overrides to `session`, loads the files the configuration names
/// ([`load_inputs`]) and runs the configured stages with them.
pub fn run_stages_on(
    session: &mut Session,
    config: &Config,
    registry: &[&dyn Stage],
) -> Result<PipelineRun, ProcessError> {
    let (inputs, static_session) = load_inputs(config)?;
    run_stages_with(session, config, registry, &inputs, static_session.as_ref())
}

/// [`run_stages_on`] with the inputs already loaded.
fn run_stages_with(
    session: &mut Session,
    config: &Config,
    registry: &[&dyn Stage],
    inputs: &StageInputs,
    static_session: Option<&Session>,
) -> Result<PipelineRun, ProcessError> {
    let mut warnings = check_subject(&mut session.meta.subject, &config.subject);
    config.check_for_session(session).map_err(|source| ProcessError::Config { path: Default::default(), source })?;
    let (estimated, kinematics) = estimate_missing_subject(session, static_session, inputs, config, registry);
    warnings.extend(estimated);
    let mut run = crate::pipeline::run_with_prior(session, inputs, config, registry, kinematics)
        .map_err(|source| ProcessError::Pipeline { path: Default::default(), source })?;
    warnings.append(&mut run.warnings);
    run.warnings = warnings;
    Ok(run)
}

/// How `process` writes the raw channels of an MCAP input into the derived file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum RawWrite {
    /// Copy their schemas, channels and message bytes from the input as stored
    /// ([`crate::mcap_io::copy`]), when the input allows it; else encode them from the session.
    #[default]
    Copy,
    /// Always encode them again from the loaded session (what `process` did before the copy;
    /// kept to check that both write the same messages).
    Encode,
}

/// The session in `bytes` read from `input`: an MCAP session as written by `biomcap import`, or
/// any export `biomcap import` reads (imported in memory with the default options); with
/// [`RawWrite::Copy`], an MCAP input's raw channels as stored.
fn input_session<'a>(
    input: &Path,
    bytes: &'a [u8],
    raw: RawWrite,
) -> Result<(Session, Option<RawCopy<'a>>), ProcessError> {
    if crate::mcap_io::kind::is_mcap(bytes) {
        let with_path = |e: McapIoError| e.with_path(input);
        return Ok(match raw {
            RawWrite::Copy => {
                let (loaded, copy) = load_bytes_with_copy(bytes).map_err(with_path)?;
                (loaded.session, copy)
            }
            RawWrite::Encode => (load_bytes(bytes).map_err(with_path)?.session, None),
        });
    }
    if crate::mcap_io::kind::importable_kind(input, bytes).is_none() {
        crate::mcap_io::kind::require_mcap(input, bytes)?;
    }
    crate::import::import_path(input, &crate::import::ImportOptions::default())
        .map(|s| (s, None))
        .map_err(|source| ProcessError::Import(Box::new(source)))
}

/// The session in `bytes`, read from `path`: an MCAP session, or any file `import_path` reads
/// (the importer reads the file itself).
fn read_session(path: &Path, bytes: &[u8]) -> Result<Session, String> {
    if crate::mcap_io::kind::is_mcap(bytes) {
        Ok(load_bytes(bytes).map_err(|e| e.to_string())?.session)
    } else {
        crate::import::import_path(path, &crate::import::ImportOptions::default()).map_err(|e| e.to_string())
    }
}

/// The session of `kinematics.static_trial` (its markers, and its plates for the body mass); an
/// error when it cannot be read or has no marker trajectories.
fn static_session(path: &Path, bytes: &[u8]) -> Result<Session, String> {
    let session = read_session(path, bytes)?;
    if session.markers().is_none() {
        return Err("has no marker trajectories".into());
    }
    Ok(session)
}

/// The MVC maxima of `emg.mvc_session` (an MCAP session, or any file `import_path` reads).
fn mvc_maxima(path: &Path, bytes: &[u8], config: &Config) -> Result<crate::pipeline::products::MvcMaxima, String> {
    let session = read_session(path, bytes)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    crate::stages::emg::mvc_maxima(&session, &name, &config.emg).map_err(|e| e.to_string())
}

/// Fills in the body mass and height when neither the file nor the configuration gives them,
/// from the recording, and returns a warning for each value estimated (what it is, where it came
/// from, the key that sets a measured one). The estimates go into the session's subject, so the
/// output's session record carries them and every stage uses them.
///
/// Body mass, in this order: quiet standing on the static trial's plates
/// ([`crate::subject_estimate::mass_from_quiet_standing`]); else, in the walk itself, one
/// complete stance impulse per foot over the stride time
/// ([`crate::validate::grf::body_mass_from_walk`], after a `kinematics`-only pass). Only when a
/// stage that needs it (`kinetics`, `grf_estimate`) is configured. Height: from the static
/// trial's head or C7 markers ([`crate::subject_estimate::height_from_static`]).
///
/// Also returns the `kinematics` stage's output when the walk's mass estimate ran it: the stage
/// reads neither the body mass nor the height (only the markers, the subject's segment
/// measurements, the inputs and the configuration), so it is what the run would compute again
/// (a whole kinematics stage, ~9 % of `process` on the opensim-core walks, which have no mass).
pub(crate) fn estimate_missing_subject(
    session: &mut Session,
    static_session: Option<&Session>,
    inputs: &StageInputs,
    config: &Config,
    registry: &[&dyn Stage],
) -> (Vec<String>, Option<crate::pipeline::PriorOutput>) {
    use crate::subject_estimate::{height_from_static, mass_from_quiet_standing};
    let mut warnings = Vec::new();
    let mut kinematics = None;
    let static_markers = inputs.static_markers.as_ref();
    let static_path = config.kinematics.static_trial.trim();
    let needs_mass = config.runs(StageName::Kinetics) || config.runs(StageName::GrfEstimate);
    if session.meta.subject.body_mass.is_none() && needs_mass {
        let from_static = static_session.and_then(mass_from_quiet_standing);
        if let Some(q) = from_static {
            session.meta.subject.body_mass = Some(q.mass_kg);
            warnings.push(format!(
                "subject.body_mass_kg: none in the file or the configuration; {:.1} kg estimated from the plates: \
                 quiet standing in the static trial {static_path} (mean vertical force / g over its steadiest second, \
                 {:.2}–{:.2} s, {} plate(s)); set subject.body_mass_kg to use a measured mass",
                q.mass_kg, q.start_s, q.end_s, q.plates
            ));
        } else if !session.force_plates.is_empty() && session.markers().is_some() {
            // The stage with the run's own configuration (not a kinematics-only one: what it
            // makes for the later stages depends on which of them run), so its output serves the
            // run as is.
            kinematics = crate::pipeline::run_alone(session, inputs, config, registry, StageName::Kinematics);
            let segments = kinematics.as_ref().and_then(|k| k.derived().segments.as_deref());
            let estimate = segments.map(|s| crate::validate::grf::body_mass_from_walk(session, s, config));
            match estimate {
                Some(Ok(Some(m))) => {
                    session.meta.subject.body_mass = Some(m);
                    warnings.push(format!(
                        "subject.body_mass_kg: none in the file or the configuration; {m:.1} kg estimated from \
                         the plates: one complete stance impulse per foot over the stride time in this walk; set \
                         subject.body_mass_kg to use a measured mass"
                    ));
                }
                Some(Ok(None)) => warnings.push(
                    "subject.body_mass_kg: none in the file or the configuration, and the plates hold no quiet \
                     standing in a static trial nor a complete stance per foot to estimate it; set \
                     subject.body_mass_kg"
                        .into(),
                ),
                Some(Err(e)) => warnings.push(format!(
                    "subject.body_mass_kg: none in the file or the configuration, and it could not be estimated \
                     from the plates ({e}); set subject.body_mass_kg"
                )),
                None => {}
            }
        }
    }
    if session.meta.subject.height.is_none() {
        let vertical = static_session.map_or(session.meta.lab.vertical, |s| s.meta.lab.vertical);
        if let Some(h) = static_markers.and_then(|m| height_from_static(m, vertical)) {
            session.meta.subject.height = Some(h.height_m);
            warnings.push(format!(
                "subject.height_m: none in the file or the configuration; {:.3} m estimated from the static trial \
                 {static_path}: {} ({}); set subject.height_m to use a measured height",
                h.height_m,
                h.source.describe(),
                h.markers.join(", ")
            ));
        }
    }
    (warnings, kinematics)
}

/// The derived channels of a run, in a fixed order, with the Foxglove scene and transforms.
pub fn derived_channels<'a>(session: &'a Session, d: &'a Derived) -> Vec<Box<dyn ChannelSource + 'a>> {
    let mut v: Vec<Box<dyn ChannelSource + 'a>> = Vec::new();
    if let Some(markers) = d.filtered_markers.as_ref().or(session.markers()) {
        let estimated = d.estimated_grf.as_ref().map_or(&[][..], |g| g.plates.as_slice());
        v.push(Box::new(SceneChannel { session, markers, skeleton: d.segments.as_deref(), estimated }));
    }
    if let Some(s) = &d.segments {
        v.push(Box::new(TransformChannel { start_time_ns: session.meta.start_time_ns, segments: s }));
    }
    v.extend(crate::mcap_io::derived::DerivedChannels::new(d).into_boxes());
    v
}

/// The files the configuration names and the run reads, by provenance key, with their paths:
/// `static_trial` (stage `kinematics`), `marker_model` (a model file, not a shipped model name;
/// `kinematics`), `mvc_session` (`emg`), `calibration_file` (`muscles`).
fn configured_files(config: &Config) -> Vec<(&'static str, &str)> {
    let k = &config.kinematics;
    let model_file = k.marker_model != "auto"
        && crate::body::marker_model::builtin_models_ref().is_ok_and(|m| !m.iter().any(|m| m.name == k.marker_model));
    [
        ("static_trial", k.static_trial.trim(), config.runs(StageName::Kinematics)),
        ("marker_model", k.marker_model.as_str(), model_file && config.runs(StageName::Kinematics)),
        ("mvc_session", config.emg.mvc_session.trim(), config.runs(StageName::Emg)),
        ("calibration_file", config.muscles.calibration_file.as_str(), config.runs(StageName::Muscles)),
    ]
    .into_iter()
    .filter(|(_, path, read)| *read && !path.is_empty())
    .map(|(key, path, _)| (key, path))
    .collect()
}

/// The error for the file of provenance key `key`.
fn unreadable(key: &str, path: &Path, what: String) -> ProcessError {
    let path = path.to_path_buf();
    match key {
        "static_trial" => ProcessError::StaticTrial { path, what },
        "mvc_session" => ProcessError::MvcSession { path, what },
        "marker_model" => ProcessError::MarkerModel { path, what },
        _ => ProcessError::Calibration { path, what },
    }
}

/// Every file [`configured_files`] names, read and hashed (SHA-256 of its bytes).
fn read_configured_files(config: &Config) -> Result<Vec<(InputFile, Vec<u8>)>, ProcessError> {
    configured_files(config)
        .into_iter()
        .map(|(key, path)| {
            let bytes =
                std::fs::read(path).map_err(|e| unreadable(key, Path::new(path), format!("cannot read: {e}")))?;
            Ok((InputFile { key, path: path.to_string(), sha256: sha256_hex(&bytes) }, bytes))
        })
        .collect()
}

/// The SHA-256 of every file the configuration names and the run reads, by provenance key
/// (`static_trial.sha256`, `marker_model.sha256`, `mvc_session.sha256`,
/// `calibration_file.sha256`), with the path beside it (`static_trial`, …): a batch re-run
/// compares them, so a changed static trial reprocesses its sessions.
pub fn config_file_hashes(config: &Config) -> Result<BTreeMap<String, String>, ProcessError> {
    Ok(file_hashes(&read_configured_files(config)?.into_iter().map(|(f, _)| f).collect::<Vec<_>>()))
}

fn file_hashes(files: &[InputFile]) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    for f in files {
        out.insert(f.key.to_string(), f.path.clone());
        out.insert(format!("{}.sha256", f.key), f.sha256.clone());
    }
    out
}

/// Reads, once and before the stages, every file the configuration names and the run needs
/// ([`configured_files`]) into the stages' [`StageInputs`], each with its SHA-256; and returns
/// the static trial's session (its plates and markers estimate a missing body mass and height).
pub(crate) fn load_inputs(config: &Config) -> Result<(StageInputs, Option<Session>), ProcessError> {
    let files = read_configured_files(config)?;
    let mut inputs = StageInputs::default();
    let mut static_session = None;
    for (file, bytes) in &files {
        let path = Path::new(&file.path);
        let bad = |what: String| unreadable(file.key, path, what);
        let text = || String::from_utf8(bytes.clone()).map_err(|_| bad("is not UTF-8 text".into()));
        match file.key {
            "static_trial" => static_session = Some(self::static_session(path, bytes).map_err(bad)?),
            "mvc_session" => inputs.emg_mvc = Some(mvc_maxima(path, bytes, config).map_err(bad)?),
            "marker_model" => {
                let model = crate::body::marker_model::parse(&text()?, &file.path).map_err(|e| bad(e.to_string()))?;
                inputs.marker_model = Some(model);
            }
            _ => {
                let cal = crate::muscle::calibration::parse(&text()?, &file.path).map_err(|e| bad(e.to_string()))?;
                inputs.calibration = Some(cal);
            }
        }
    }
    inputs.static_markers = static_session.as_ref().and_then(|s| s.markers().cloned());
    inputs.files = files.into_iter().map(|(f, _)| f).collect();
    Ok((inputs, static_session))
}

/// Processes the session at `input` into `output` (atomically; the input is only read). The
/// input is an MCAP session, or any export `biomcap import` reads (imported in memory first); the
/// provenance's input hash is that of the file given, the import's sources keep their own.
///
/// Stages named by the configuration must run; the default list skips what cannot (see
/// [`crate::pipeline::run_with`]).
pub fn process_file(
    input: &Path,
    output: &Path,
    config: &Config,
    registry: &[&dyn Stage],
) -> Result<ProcessReport, ProcessError> {
    let bytes = std::fs::read(input).map_err(|source| ProcessError::Read { path: input.to_path_buf(), source })?;
    process_bytes(&bytes, input, output, config, registry)
}

/// [`process_file`] on an MCAP session already in memory; `origin` is the file errors name (in a
/// batch, the user's input rather than an intermediate import).
pub fn process_bytes(
    bytes: &[u8],
    origin: &Path,
    output: &Path,
    config: &Config,
    registry: &[&dyn Stage],
) -> Result<ProcessReport, ProcessError> {
    process_bytes_with(bytes, origin, output, config, registry, RawWrite::Copy)
}

/// [`process_bytes`], choosing how the raw channels are written.
pub fn process_bytes_with(
    bytes: &[u8],
    origin: &Path,
    output: &Path,
    config: &Config,
    registry: &[&dyn Stage],
    raw_write: RawWrite,
) -> Result<ProcessReport, ProcessError> {
    let input = origin;
    let input_sha256 = sha256_hex(bytes);
    let (inputs, static_session) = load_inputs(config)?;
    let (mut session, copy) = input_session(input, bytes, raw_write)?;
    let run =
        run_stages_with(&mut session, config, registry, &inputs, static_session.as_ref()).map_err(|e| match e {
            ProcessError::Pipeline { source, .. } => ProcessError::Pipeline { path: input.to_path_buf(), source },
            ProcessError::Config { source, .. } => ProcessError::Config { path: input.to_path_buf(), source },
            ProcessError::Mcap(m) => ProcessError::Mcap(m.with_path(input)),
            other => other,
        })?;
    let session = &session;
    let ran: Vec<&dyn Stage> =
        run.stages.iter().filter_map(|name| registry.iter().find(|s| s.name() == *name).copied()).collect();
    let provenance = provenance_record(&input_sha256, session, config, &ran, &run.warnings, &run.notes);

    // The raw channels: copied from the input as stored, or encoded from the session; the
    // `/session` record first either way (encoded again: the subject may have been filled in).
    let (raw, session_channel);
    let mut sources: Vec<&dyn ChannelSource> = match &copy {
        Some(copy) => {
            session_channel = SessionChannel { encoded: session_record(session).encode_to_vec() };
            let mut v: Vec<&dyn ChannelSource> = vec![&session_channel];
            v.extend(copy.sources());
            v
        }
        None => {
            raw = RawChannels::new(session);
            raw.sources()
        }
    };
    let derived = derived_channels(session, &run.derived);
    let prov = RecordChannel {
        topic: crate::topics::PROVENANCE,
        schema: "biomcap.v1.Provenance",
        encoded: provenance.encode_to_vec(),
    };
    sources.push(&prov);
    sources.extend(derived.iter().map(|b| b.as_ref()));

    let mut metadata = BTreeMap::new();
    metadata.insert("session".to_string(), session_metadata(session));
    let mut provenance_meta = provenance_metadata(&provenance);
    provenance_meta.extend(file_hashes(&inputs.files));
    metadata.insert("provenance".to_string(), provenance_meta);
    let contents = FileContents { start_time_ns: session.meta.start_time_ns, metadata, attachments: Vec::new() };
    let written = write_file(output, &sources, &contents)?;
    if copy.as_ref().is_some_and(|c| !c.replayed_all()) {
        // The input's bytes did not give the same messages twice: what was written is not a
        // faithful copy, so it is not left under the output's name.
        let _ = std::fs::remove_file(output);
        return Err(ProcessError::Mcap(McapIoError::Invalid {
            path: Some(input.to_path_buf()),
            what: "the raw channels could not be read again for copying (the file changed while it was read)".into(),
        }));
    }
    let figures = run.derived.gait_cycles.as_ref().map(crate::gait::cycles::cycle_figures).unwrap_or_default();
    let cycle_curves = run.derived.gait_cycles.as_ref().map(crate::gait::cycles::mean_curves).unwrap_or_default();
    Ok(ProcessReport {
        input_sha256,
        stages: run.stages,
        warnings: run.warnings,
        notes: run.notes,
        written,
        figures,
        cycle_curves,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A session record holding 0 kg (written before zero counted as unknown) is processed as
    /// having no mass; a configured mass of 47,500 kg or a leg length of 800 m is used but warned
    /// about, naming the key.
    #[test]
    fn subject_values_are_checked_before_the_stages() {
        let mut s = Subject { body_mass: Some(0.0), height: Some(1.7), ..Subject::default() };
        let w = check_subject(&mut s, &SubjectOverrides::default());
        assert_eq!(s.body_mass, None);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].contains("subject.body_mass_kg") && w[0].contains("unknown"), "{w:?}");

        let o = SubjectOverrides { body_mass_kg: Some(47_500.0), leg_length_left_m: Some(800.0), ..Default::default() };
        let mut s = Subject::default();
        let w = check_subject(&mut s, &o);
        assert_eq!(s.body_mass, Some(47_500.0));
        assert_eq!(w.len(), 2, "{w:?}");
        assert!(w[0].contains("subject.body_mass_kg") && w[0].contains("10–300 kg"), "{w:?}");
        assert!(w[1].contains("subject.leg_length_left_m") && w[1].contains("0.3–1.5 m"), "{w:?}");
        let mut s = Subject { body_mass: Some(61.0), ..Subject::default() };
        assert!(check_subject(&mut s, &SubjectOverrides::default()).is_empty());
    }
}

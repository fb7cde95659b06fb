//! Archive-scale batch processing: find the sessions under the given inputs, import raw exports,
//! run the configured stages, and write one derived file per session into an output tree that
//! mirrors the inputs — in parallel, resumably, and without ever stopping for one broken session.
//!
//! **Sessions.** A `.c3d`, a Nexus `.csv`, a raw `.mcap` (not `*.derived.mcap`) is one session.
//! A `.trc` is one session together with its OpenSim companions in the same folder: the
//! `<stem>_grf.mot` ground reactions and any `<stem>*.anc` analog file. A manifest (`@list.txt`)
//! lists one session per line; several files on a line (separated by `,` or tabs) are one
//! session; `#` starts a comment. Folder walks follow symbolic links but visit each real folder
//! and each real file once (a link loop ends).
//!
//! **Where outputs go.** Only ever under the output folder, each session at its *output path*
//! ([`SessionInput::relative`] with `.derived.mcap`):
//! - a folder input keeps its own name as the top level: `batch db/SubjA -o out` writes
//!   `out/SubjA/Session1/Walk01.derived.mcap`, so `batch db/SubjB` into the same `out` keeps both;
//! - a glob keeps the name of its literal folder prefix the same way (`"db/**/*.c3d"` → `out/db/…`);
//! - a single file is placed as if its folder had been given: `db/SubjA/Walk01.c3d` →
//!   `out/SubjA/Walk01.derived.mcap`;
//! - a manifest entry under the manifest's folder keeps its path relative to that folder
//!   (`S1/Walk01.c3d` → `out/S1/Walk01.derived.mcap`), one elsewhere is placed as a single file.
//!
//! Two sessions with one output path (compared case-insensitively), or one file reached twice, are
//! an error naming both before anything is written ([`gather`]). An existing output is replaced
//! only when it is one of ours — a derived file whose provenance names this session's inputs — or
//! with [`BatchOptions::force`].
//!
//! **Subjects.** Each session is paired with its subject's measurements and static trial, first
//! match wins: a `subject.toml` in the session's folder (`static_trial = "Static01.c3d"`, relative
//! to that folder, and any `[subject]` key of the configuration at top level: `body_mass_kg`,
//! `height_m`, `leg_length_left_m`, …, `[other]`); else the configuration's own
//! `kinematics.static_trial`; else the one file of the session's folder whose name contains
//! `static` or `cal` (any case) with a session extension — two such files are an error asking for
//! a `subject.toml`. The static trial's SHA-256 is recorded in the provenance (`static_trial.sha256`)
//! and compared on a re-run. Static trials are processed as sessions too (nothing in an input is
//! left out because of its name).
//!
//! **Resuming.** A session is skipped when its output exists and the output's provenance names
//! the same biomcap version, the same configuration (with the subject's values) and the same input
//! hashes (for raw exports, the SHA-256 of every source file; for MCAP inputs, of the input file;
//! and of the static trial and MVC session). A run killed at any point leaves only complete
//! outputs under their final names (outputs are written to a temporary file and renamed), so
//! re-running finishes the rest.
//!
//! **Runs at once.** Every run holds a shared lock on `OUT/.biomcap.lock` for its lifetime. The
//! clean of `.biomcap-*` leftovers of killed runs happens only while a run holds that lock alone,
//! so two runs on one output folder (shards of one job array, say) never delete each other's
//! in-flight files; the clean never follows a symbolic link. Summaries are merged under
//! `OUT/.biomcap.summary.lock`.
//!
//! **Reports.** With [`BatchOptions::report`], each processed session also gets its HTML report
//! ([`crate::report`]) beside the derived file (`X.derived.mcap` → `X.derived.html`, written
//! atomically), its key figures (GRF agreement, …) go into the summary, and
//! [`write_index`] lists every session with a link to its report. A skipped (up-to-date) session
//! keeps its report, which is rendered only when missing; its figures are read back from it.
//!
//! **Summaries.** `summary.json`, `summary.csv` and `index.html` are merged with the ones already
//! in the output folder ([`update_summary`]): rows of sessions not in this run are kept, and a
//! skipped session keeps its last real run's figures, run time, warnings and notes. Gait cycles
//! give per-trial columns (`cycles.<side>.<parameter>.mean`/`.sd` over strides) and
//! `cycles.csv` the mean ± SD of those over trials ([`cycles_over_trials`]); `cycle_curves.csv`
//! the mean ± SD over trials of each trial's mean curve over strides (joint angles and moments
//! at 0–100 % of the cycle), per side and per folder of the output tree: each session's folder
//! (`HC002D/Straight`: a subject's condition), each folder above it (`HC002D`: the subject over
//! its conditions) and `*` (every trial) ([`curves_over_trials`]).
//!
//! **Shards.** `--shard K/N` keeps the sessions whose stable hash of the relative path is `K`
//! modulo `N` (`0 ≤ K < N`): the same command runs as a Slurm job array or a Kubernetes indexed
//! job, every session in exactly one shard. Each shard writes `summary-K-of-N.json`;
//! [`merge_shards`] (`biomcap batch merge OUT`) joins them into `summary.json`.

mod gather;
mod lock;
mod subject;
mod summary;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::import::{ImportOptions, import_paths, sha256_hex};
use crate::pipeline::{Config, Stage};
use crate::process::{config_file_hashes, process_bytes};

use gather::has_ext;
pub use gather::{gather, output_path, parse_shard, shard};
pub use lock::lock_output;
pub use subject::session_config;
pub use summary::{counts, merge_shards, update_summary};

/// One session to process.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct SessionInput {
    /// The files of the session (one for C3D/MCAP; TRC plus companions for OpenSim).
    pub files: Vec<PathBuf>,
    /// Path under the output folder (module doc, "Where outputs go"), used for the output tree
    /// and for sharding; only plain (normal) components.
    pub relative: PathBuf,
}

impl SessionInput {
    fn is_mcap(&self) -> bool {
        self.files.len() == 1 && has_ext(&self.files[0], "mcap")
    }
}

/// Why the inputs could not be gathered or a summary written.
#[derive(Debug, thiserror::Error)]
pub enum BatchError {
    #[error("{path}: {what}")]
    Input { path: PathBuf, what: String },
    #[error("bad --shard {0:?}: expected K/N with 0 ≤ K < N")]
    Shard(String),
    #[error("{path}: cannot write: {source}")]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{first} and {second} {what}; nothing was written")]
    Collision { first: PathBuf, second: PathBuf, what: String },
    #[error("output folder {path}: {what}")]
    OutputDir { path: PathBuf, what: String },
    #[error("{path}: cannot read the summary: {what}")]
    Summary { path: PathBuf, what: String },
}

/// What happened to one session.
#[derive(Debug, Clone, Copy, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    Processed,
    Skipped,
    #[default]
    Failed,
}

impl Status {
    fn name(self) -> &'static str {
        match self {
            Status::Processed => "processed",
            Status::Skipped => "skipped",
            Status::Failed => "failed",
        }
    }
}

/// A list of strings, read also from the count older summaries held (as an empty list).
fn strings_or_count<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<String>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Either {
        List(Vec<String>),
        Count(serde::de::IgnoredAny),
    }
    Ok(match Either::deserialize(d)? {
        Either::List(v) => v,
        Either::Count(_) => Vec::new(),
    })
}

/// One row of `summary.json` / `summary.csv`.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct SessionResult {
    pub input: String,
    pub output: String,
    pub status: Status,
    pub error: String,
    /// Processing time of the session's last real run (s); a skip keeps it.
    #[serde(alias = "duration_s")]
    pub run_time_s: f64,
    pub stages: String,
    /// The stages' warnings of the last real run (clamped values, skipped stages, …).
    #[serde(deserialize_with = "strings_or_count")]
    pub warnings: Vec<String>,
    /// The stages' notes of the last real run.
    pub notes: Vec<String>,
    /// Extra figures by name (e.g. frames, `duration_s` of the recording).
    pub figures: BTreeMap<String, f64>,
    /// The session's HTML report, when one exists after this run.
    pub report: String,
    /// Why the report could not be made (the session itself is still processed).
    pub report_error: String,
    /// The trial's mean gait cycles per side and curve, for the curves over trials
    /// ([`curves_over_trials`]); a skip keeps the last real run's.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub cycle_curves: Vec<crate::gait::cycles::MeanCurve>,
}

impl SessionResult {
    fn new(s: &SessionInput, output: &Path, status: Status) -> Self {
        SessionResult {
            input: s.files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(";"),
            output: output.display().to_string(),
            status,
            ..SessionResult::default()
        }
    }
}

/// Where a derived file's report goes: `X.derived.mcap` → `X.derived.html`.
pub fn report_path(output: &Path) -> PathBuf {
    output.with_extension("html")
}

/// Renders the report of the derived file `output` into [`report_path`] (atomically) and returns
/// its key figures.
pub fn write_report(output: &Path) -> Result<(PathBuf, BTreeMap<String, f64>), String> {
    let bytes = std::fs::read(output).map_err(|e| format!("{}: cannot read: {e}", output.display()))?;
    let title = output.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let report = crate::report::build_report(&title, &bytes).map_err(|e| format!("{}: {e}", output.display()))?;
    let path = report_path(output);
    crate::mcap_io::writer::write_bytes_atomically(&path, report.html.as_bytes())
        .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    Ok((path, report.figures))
}

/// Makes sure `r` (a processed or skipped session) has its report: rendered after processing,
/// or when missing; an existing one's figures are read back from it.
fn attach_report(r: &mut SessionResult, output: &Path) {
    let path = report_path(output);
    let existing = (r.status == Status::Skipped).then(|| std::fs::read_to_string(&path).ok()).flatten();
    let figures = match existing {
        Some(html) => Ok((path, crate::report::read_figures(&html))),
        None => write_report(output),
    };
    match figures {
        Ok((path, figures)) => {
            r.report = path.display().to_string();
            for (k, v) in figures {
                r.figures.entry(k).or_insert(v);
            }
        }
        Err(e) => r.report_error = e,
    }
}

/// Options of a batch run.
#[derive(Debug, Clone)]
pub struct BatchOptions {
    pub out_dir: PathBuf,
    pub config: Config,
    pub jobs: usize,
    /// Reprocess up-to-date sessions, and replace existing outputs that are not ours.
    pub force: bool,
    pub import: ImportOptions,
    /// Write one HTML report per session (module doc).
    pub report: bool,
}

/// The hashes a session's output must record for it to be up to date.
fn expected_hashes(s: &SessionInput) -> Result<BTreeSet<String>, std::io::Error> {
    s.files.iter().map(|f| std::fs::read(f).map(|b| sha256_hex(&b))).collect()
}

/// The `provenance` metadata record of a derived file, when it has one.
fn provenance_of(output: &Path) -> Option<BTreeMap<String, String>> {
    let bytes = std::fs::read(output).ok()?;
    let summary = mcap::Summary::read(&bytes).ok()??;
    let index = summary.metadata_indexes.iter().find(|m| m.name == "provenance")?;
    let record = crate::mcap_io::read::metadata(&bytes, index).ok()?;
    Some(record.metadata)
}

fn file_name(p: &Path) -> String {
    p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
}

/// Whether `output` is one of ours for `s`: a derived file whose provenance names biomcap and,
/// for raw exports, this session's source files (by name).
pub fn is_ours(output: &Path, s: &SessionInput) -> bool {
    let Some(m) = provenance_of(output) else { return false };
    if m.get("tool").map(String::as_str) != Some("biomcap") {
        return false;
    }
    if s.is_mcap() {
        return true;
    }
    let recorded: BTreeSet<&str> =
        m.iter().filter(|(k, _)| k.starts_with("source.") && k.ends_with(".name")).map(|(_, v)| v.as_str()).collect();
    let names: Vec<String> = s.files.iter().map(|f| file_name(f)).collect();
    let expected: BTreeSet<&str> = names.iter().map(String::as_str).collect();
    recorded == expected
}

/// Whether `output` was produced from `s` with this version and configuration (and the same
/// static trial and MVC session, by hash).
pub fn up_to_date(output: &Path, s: &SessionInput, config: &Config) -> bool {
    let Some(m) = provenance_of(output) else { return false };
    if m.get("version").map(String::as_str) != Some(crate::VERSION) || m.get("config_toml") != Some(&config.to_toml()) {
        return false;
    }
    let Ok(files) = config_file_hashes(config) else { return false };
    for key in ["static_trial.sha256", "mvc_session.sha256"] {
        if files.get(key) != m.get(key) {
            return false;
        }
    }
    let Ok(expected) = expected_hashes(s) else { return false };
    let recorded: BTreeSet<String> = if s.is_mcap() {
        m.get("input_sha256").cloned().into_iter().collect()
    } else {
        m.iter().filter(|(k, _)| k.starts_with("source.") && k.ends_with(".sha256")).map(|(_, v)| v.clone()).collect()
    };
    recorded == expected
}

/// The raw MCAP of an imported session, in memory (processed like a file, never written).
fn raw_mcap(session: &crate::session::Session) -> Result<Vec<u8>, String> {
    use crate::mcap_io::channels::{RawChannels, session_metadata};
    let raw = RawChannels::new(session);
    let mut metadata = BTreeMap::new();
    metadata.insert("session".to_string(), session_metadata(session));
    let contents =
        crate::mcap_io::FileContents { start_time_ns: session.meta.start_time_ns, metadata, attachments: Vec::new() };
    let mut sink = std::io::Cursor::new(Vec::new());
    crate::mcap_io::write_to(&mut sink, &raw.sources(), &contents).map_err(|e| e.to_string())?;
    Ok(sink.into_inner())
}

/// Imports (if needed) and processes one session into `output`; errors name the session's
/// input file, never an intermediate one.
fn run_one(
    s: &SessionInput,
    output: &Path,
    config: &Config,
    opts: &BatchOptions,
    registry: &[&dyn Stage],
) -> Result<SessionResult, String> {
    let start = Instant::now();
    let origin = s.files.first().cloned().unwrap_or_default();
    if output.exists() && !opts.force && !is_ours(output, s) {
        return Err(format!(
            "{} exists and is not a derived file of {} (its provenance does not name it): not replaced; --force replaces it",
            output.display(),
            origin.display()
        ));
    }
    if let Some(dir) = output.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
        // A symbolic link inside OUTDIR must not carry an output out of it.
        let real = |p: &Path| p.canonicalize().map_err(|e| format!("{}: {e}", p.display()));
        if !real(dir)?.starts_with(real(&opts.out_dir)?) {
            return Err(format!(
                "{}: leads out of the output folder {} through a symbolic link: not written",
                dir.display(),
                opts.out_dir.display()
            ));
        }
    }
    let bytes = if s.is_mcap() {
        std::fs::read(&origin).map_err(|e| format!("{}: cannot read: {e}", origin.display()))?
    } else {
        let session = import_paths(&s.files, &opts.import).map_err(|e| e.to_string())?;
        raw_mcap(&session).map_err(|e| format!("{}: {e}", origin.display()))?
    };
    let report = process_bytes(&bytes, &origin, output, config, registry).map_err(|e| e.to_string())?;
    let mut figures = report.figures;
    figures.insert("messages".to_string(), report.written.messages as f64);
    Ok(SessionResult {
        run_time_s: start.elapsed().as_secs_f64(),
        stages: report.stages.join(","),
        warnings: report.warnings,
        notes: report.notes,
        figures,
        cycle_curves: report.cycle_curves,
        ..SessionResult::new(s, output, Status::Processed)
    })
}

/// Runs every session; `progress` is called once per finished session (from worker threads).
/// The caller holds the output folder's [`lock_output`].
pub fn run_batch(
    sessions: &[SessionInput],
    opts: &BatchOptions,
    registry: &[&dyn Stage],
    progress: &(dyn Fn(&SessionResult) + Sync),
) -> Vec<SessionResult> {
    let results = Mutex::new(Vec::with_capacity(sessions.len()));
    let work = |s: &SessionInput| {
        let output = output_path(&opts.out_dir, s);
        let start = Instant::now();
        let failed = |error: String| SessionResult {
            error,
            run_time_s: start.elapsed().as_secs_f64(),
            ..SessionResult::new(s, &output, Status::Failed)
        };
        let mut result = match session_config(s, &opts.config) {
            Err(e) => failed(e),
            Ok((config, note)) => {
                let mut r = if !opts.force && up_to_date(&output, s, &config) {
                    SessionResult::new(s, &output, Status::Skipped)
                } else {
                    run_one(s, &output, &config, opts, registry).unwrap_or_else(failed)
                };
                if let Some(note) = note.filter(|_| r.status == Status::Processed) {
                    r.notes.insert(0, format!("batch: {note}"));
                }
                r
            }
        };
        if opts.report && result.status != Status::Failed {
            let start = Instant::now();
            attach_report(&mut result, &output);
            if result.status == Status::Processed {
                result.run_time_s += start.elapsed().as_secs_f64();
            }
        }
        progress(&result);
        if let Ok(mut r) = results.lock() {
            r.push(result);
        }
    };
    // A shared queue, largest inputs first: every worker takes the next session as soon as it is
    // free, so no worker idles while another still has a backlog, and the long sessions do not
    // start last. (A parallel iterator over the slice split it in halves: one worker sat idle for
    // half the run while the other finished its half.)
    let size =
        |s: &SessionInput| s.files.iter().filter_map(|f| std::fs::metadata(f).ok()).map(|m| m.len()).sum::<u64>();
    let mut queue: Vec<(u64, &SessionInput)> = sessions.iter().map(|s| (size(s), s)).collect();
    queue.sort_by(|a, b| b.0.cmp(&a.0).then_with(|| a.1.relative.cmp(&b.1.relative)));
    let next = AtomicUsize::new(0);
    // Each session's writer gets its share of the cores for compression (one thread per session
    // once the jobs fill the cores): the jobs are the parallelism.
    let jobs = opts.jobs.max(1);
    let threads = (crate::mcap_io::writer::available_cores() / jobs).clamp(1, 4);
    let worker = || {
        crate::mcap_io::writer::with_compression_threads(threads, || {
            while let Some((_, s)) = queue.get(next.fetch_add(1, Ordering::Relaxed)) {
                work(s);
            }
        })
    };
    match rayon::ThreadPoolBuilder::new().num_threads(jobs).build() {
        Ok(pool) => {
            pool.broadcast(|_| worker());
        }
        Err(_) => worker(),
    }
    let mut results = results.into_inner().unwrap_or_default();
    results.sort_by(|a, b| a.input.cmp(&b.input));
    results
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_every_session_once() {
        let sessions: Vec<SessionInput> = (0..100)
            .map(|i| SessionInput {
                files: vec![PathBuf::from(format!("{i}.c3d"))],
                relative: PathBuf::from(format!("s/{i}.c3d")),
            })
            .collect();
        let mut seen = Vec::new();
        for k in 0..3 {
            seen.extend(shard(sessions.clone(), k, 3));
        }
        seen.sort();
        let mut all = sessions;
        all.sort();
        assert_eq!(seen, all);
        assert!(parse_shard("3/3").is_err() && parse_shard("a/2").is_err() && parse_shard("1/0").is_err());
        assert_eq!(parse_shard("2/4").unwrap(), (2, 4));
    }

    #[test]
    fn a_skip_keeps_the_last_real_run_and_other_sessions_stay() {
        let dir = Path::new("/o");
        let row = |output: &str, status: Status, run_time_s: f64, warnings: &[&str]| SessionResult {
            input: format!("{output}.c3d"),
            output: format!("/o/{output}.derived.mcap"),
            status,
            run_time_s,
            warnings: warnings.iter().map(|w| w.to_string()).collect(),
            figures: BTreeMap::from([("grf_r_v".to_string(), run_time_s)]),
            ..SessionResult::default()
        };
        let old = vec![row("a", Status::Processed, 2.5, &["clamped"]), row("b", Status::Processed, 1.0, &[])];
        let new = [row("a", Status::Skipped, 0.0, &[]), row("c", Status::Failed, 0.1, &[])];
        let merged = summary::merge_results(dir, old, &new);
        assert_eq!(merged.len(), 3);
        let a = &merged[0];
        assert_eq!((a.status, a.run_time_s, a.warnings.clone()), (Status::Skipped, 2.5, vec!["clamped".to_string()]));
        assert_eq!(a.figures["grf_r_v"], 2.5);
        assert_eq!(merged[1].output, "/o/b.derived.mcap");
        assert_eq!(merged[2].status, Status::Failed);
        // A summary of an older version (warnings as a count, `duration_s`) still reads.
        let old: Vec<SessionResult> =
            serde_json::from_str(r#"[{"input":"x","output":"/o/x","status":"skipped","duration_s":3.0,"warnings":2}]"#)
                .unwrap();
        assert_eq!((old[0].run_time_s, old[0].warnings.len()), (3.0, 0));
    }

    #[test]
    fn output_mirrors_input_tree() {
        let s = SessionInput { files: vec![], relative: PathBuf::from("HC002D/Straight/HC002D06.c3d") };
        assert_eq!(output_path(Path::new("/o"), &s), PathBuf::from("/o/HC002D/Straight/HC002D06.derived.mcap"));
    }
}

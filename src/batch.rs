//! Archive-scale batch processing: find the sessions under the given inputs, import raw exports,
//! run the configured stages, and write one derived file per session into an output tree that
//! mirrors the inputs — in parallel, resumably, and without ever stopping for one broken session.
//!
//! **Sessions.** A `.c3d`, a Nexus `.csv`, a raw `.mcap` (not `*.derived.mcap`) is one session.
//! A `.trc` is one session together with its OpenSim companions in the same folder: the
//! `<stem>_grf.mot` ground reactions and any `<stem>*.anc` analog file. A manifest (`@list.txt`)
//! lists one session per line; several files on a line (separated by `,` or tabs) are one
//! session; `#` starts a comment.
//!
//! **Resuming.** A session is skipped when its output exists and the output's provenance names
//! the same biomcap version, the same configuration and the same input hashes (for raw exports,
//! the SHA-256 of every source file; for MCAP inputs, of the input file). A run killed at any
//! point leaves only complete outputs under their final names (outputs are written to a
//! temporary file and renamed), so re-running finishes the rest.
//!
//! **Reports.** With [`BatchOptions::report`], each processed session also gets its HTML report
//! ([`crate::report`]) beside the derived file (`X.derived.mcap` → `X.derived.html`, written
//! atomically), its key figures (GRF agreement, …) go into the summary, and
//! [`write_index`] lists every session with a link to its report. A skipped (up-to-date) session
//! keeps its report, which is rendered only when missing; its figures are read back from it.
//!
//! **Shards.** `--shard K/N` keeps the sessions whose stable hash of the relative path is `K`
//! modulo `N` (`0 ≤ K < N`): the same command runs as a Slurm job array or a Kubernetes indexed
//! job, every session in exactly one shard.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use serde::Serialize;

use crate::import::{ImportOptions, import_paths, sha256_hex};
use crate::mcap_io::write_session;
use crate::pipeline::{Config, Stage};
use crate::process::process_file;

/// One session to process.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub struct SessionInput {
    /// The files of the session (one for C3D/MCAP; TRC plus companions for OpenSim).
    pub files: Vec<PathBuf>,
    /// Path relative to its input root, used for the output tree and for sharding.
    pub relative: PathBuf,
}

impl SessionInput {
    fn is_mcap(&self) -> bool {
        self.files.len() == 1 && has_ext(&self.files[0], "mcap")
    }
}

/// Why the inputs could not be gathered.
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
}

fn has_ext(p: &Path, ext: &str) -> bool {
    p.extension().is_some_and(|e| e.eq_ignore_ascii_case(ext))
}

fn is_derived(p: &Path) -> bool {
    p.file_name().is_some_and(|n| n.to_string_lossy().to_ascii_lowercase().ends_with(".derived.mcap"))
}

/// Every file under `dir`, recursively, sorted; hidden files and our temporary files skipped.
fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), BatchError> {
    let entries =
        std::fs::read_dir(dir).map_err(|e| BatchError::Input { path: dir.to_path_buf(), what: e.to_string() })?;
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for p in paths {
        if p.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.')) {
            continue;
        }
        if p.is_dir() {
            walk(&p, out)?;
        } else {
            out.push(p);
        }
    }
    Ok(())
}

/// Groups the files of one folder scan into sessions.
fn sessions_in(files: &[PathBuf], root: &Path) -> Vec<SessionInput> {
    let rel = |p: &Path| p.strip_prefix(root).map(Path::to_path_buf).unwrap_or_else(|_| p.to_path_buf());
    let mut out = Vec::new();
    for f in files {
        let single = has_ext(f, "c3d") || (has_ext(f, "mcap") && !is_derived(f)) || has_ext(f, "csv");
        if single {
            out.push(SessionInput { files: vec![f.clone()], relative: rel(f) });
        } else if has_ext(f, "trc") {
            let stem = f.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            let dir = f.parent().unwrap_or(Path::new("."));
            let mut group = vec![f.clone()];
            for g in files.iter().filter(|g| g.parent() == Some(dir) && *g != f) {
                let name = g.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                let grf = has_ext(g, "mot") && name.eq_ignore_ascii_case(&format!("{stem}_grf.mot"));
                let anc = has_ext(g, "anc") && name.starts_with(&stem);
                if grf || anc {
                    group.push(g.clone());
                }
            }
            out.push(SessionInput { files: group, relative: rel(f) });
        }
    }
    out
}

fn read_manifest(path: &Path) -> Result<Vec<SessionInput>, BatchError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| BatchError::Input { path: path.to_path_buf(), what: e.to_string() })?;
    let base = path.parent().unwrap_or(Path::new("."));
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let files: Vec<PathBuf> = line
            .split([',', '\t'])
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(|s| if Path::new(s).is_absolute() { PathBuf::from(s) } else { base.join(s) })
            .collect();
        for f in &files {
            if !f.is_file() {
                return Err(BatchError::Input {
                    path: path.to_path_buf(),
                    what: format!("line {}: {} is not a file", n + 1, f.display()),
                });
            }
        }
        let first = files[0].clone();
        let relative = first
            .strip_prefix(base)
            .map(Path::to_path_buf)
            .unwrap_or_else(|_| first.file_name().map(PathBuf::from).unwrap_or_default());
        out.push(SessionInput { files, relative });
    }
    Ok(out)
}

/// Expands folders, globs and `@manifest` files into sessions, sorted by relative path and
/// without duplicates.
pub fn gather(inputs: &[String]) -> Result<Vec<SessionInput>, BatchError> {
    let mut out = Vec::new();
    for input in inputs {
        if let Some(manifest) = input.strip_prefix('@') {
            out.extend(read_manifest(Path::new(manifest))?);
            continue;
        }
        let path = Path::new(input);
        if path.is_dir() {
            let mut files = Vec::new();
            walk(path, &mut files)?;
            out.extend(sessions_in(&files, path));
        } else if path.is_file() {
            let root = path.parent().unwrap_or(Path::new(""));
            let s = sessions_in(&[path.to_path_buf()], root);
            if s.is_empty() {
                return Err(BatchError::Input {
                    path: path.to_path_buf(),
                    what: "not a session file (.c3d, .csv, .trc, .mcap)".into(),
                });
            }
            out.extend(s);
        } else if input.contains(['*', '?', '[']) {
            let matches =
                glob::glob(input).map_err(|e| BatchError::Input { path: path.to_path_buf(), what: e.to_string() })?;
            let mut files: Vec<PathBuf> = matches.filter_map(Result::ok).filter(|p| p.is_file()).collect();
            files.sort();
            let prefix: PathBuf = Path::new(input)
                .components()
                .take_while(|c| !c.as_os_str().to_string_lossy().contains(['*', '?', '[']))
                .collect();
            out.extend(sessions_in(&files, &prefix));
        } else {
            return Err(BatchError::Input { path: path.to_path_buf(), what: "no such file or folder".into() });
        }
    }
    out.sort();
    out.dedup_by(|a, b| a.files == b.files);
    Ok(out)
}

/// Parses `K/N`.
pub fn parse_shard(s: &str) -> Result<(u64, u64), BatchError> {
    let bad = || BatchError::Shard(s.to_string());
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (u64, u64) = (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if n == 0 || k >= n {
        return Err(bad());
    }
    Ok((k, n))
}

/// FNV-1a of the relative path: stable across runs, machines and input order.
fn stable_hash(p: &Path) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in p.to_string_lossy().replace('\\', "/").bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The sessions of shard `k` of `n`.
pub fn shard(sessions: Vec<SessionInput>, k: u64, n: u64) -> Vec<SessionInput> {
    sessions.into_iter().filter(|s| stable_hash(&s.relative) % n == k).collect()
}

/// Output path of a session: the relative path under `out_dir` with `.derived.mcap`.
pub fn output_path(out_dir: &Path, s: &SessionInput) -> PathBuf {
    let mut rel = s.relative.clone();
    let stem = rel.file_stem().map(|x| x.to_string_lossy().into_owned()).unwrap_or_default();
    rel.set_file_name(format!("{stem}.derived.mcap"));
    out_dir.join(rel)
}

/// What happened to one session.
#[derive(Debug, Clone, Serialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    Processed,
    Skipped,
    Failed,
}

/// One row of `summary.json` / `summary.csv`.
#[derive(Debug, Clone, Serialize)]
pub struct SessionResult {
    pub input: String,
    pub output: String,
    pub status: Status,
    pub error: String,
    pub duration_s: f64,
    pub stages: String,
    pub warnings: usize,
    /// Extra figures by name (e.g. frames, duration of the recording).
    pub figures: BTreeMap<String, f64>,
    /// The session's HTML report, when one exists after this run.
    pub report: String,
    /// Why the report could not be made (the session itself is still processed).
    pub report_error: String,
}

impl SessionResult {
    fn new(s: &SessionInput, output: &Path, status: Status) -> Self {
        SessionResult {
            input: s.files.iter().map(|f| f.display().to_string()).collect::<Vec<_>>().join(";"),
            output: output.display().to_string(),
            status,
            error: String::new(),
            duration_s: 0.0,
            stages: String::new(),
            warnings: 0,
            figures: BTreeMap::new(),
            report: String::new(),
            report_error: String::new(),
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
    pub force: bool,
    pub import: ImportOptions,
    /// The configuration names its stages: each must run (see [`crate::pipeline::run`]).
    pub strict: bool,
    /// Write one HTML report per session (module doc).
    pub report: bool,
}

/// The hashes a session's output must record for it to be up to date.
fn expected_hashes(s: &SessionInput) -> Result<BTreeSet<String>, std::io::Error> {
    s.files.iter().map(|f| std::fs::read(f).map(|b| sha256_hex(&b))).collect()
}

/// Whether `output` was produced from `s` with this version and configuration.
pub fn up_to_date(output: &Path, s: &SessionInput, config: &Config) -> bool {
    let Ok(bytes) = std::fs::read(output) else { return false };
    let Ok(Some(summary)) = mcap::Summary::read(&bytes) else { return false };
    let Some(index) = summary.metadata_indexes.iter().find(|m| m.name == "provenance") else { return false };
    let Ok(record) = crate::mcap_io::read::metadata(&bytes, index) else { return false };
    let m = &record.metadata;
    if m.get("version").map(String::as_str) != Some(crate::VERSION) || m.get("config_toml") != Some(&config.to_toml()) {
        return false;
    }
    let Ok(expected) = expected_hashes(s) else { return false };
    let recorded: BTreeSet<String> = if s.is_mcap() {
        m.get("input_sha256").cloned().into_iter().collect()
    } else {
        m.iter().filter(|(k, _)| k.starts_with("source.") && k.ends_with(".sha256")).map(|(_, v)| v.clone()).collect()
    };
    recorded == expected
}

/// Imports (if needed) and processes one session into `output`.
fn run_one(
    s: &SessionInput,
    output: &Path,
    opts: &BatchOptions,
    registry: &[&dyn Stage],
) -> Result<SessionResult, String> {
    let start = Instant::now();
    if let Some(dir) = output.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
    }
    let tmp_dir;
    let mcap_input = if s.is_mcap() {
        s.files[0].clone()
    } else {
        let session = import_paths(&s.files, &opts.import).map_err(|e| e.to_string())?;
        tmp_dir = tempfile::Builder::new()
            .prefix(".biomcap-import-")
            .tempdir_in(output.parent().unwrap_or(Path::new(".")))
            .map_err(|e| e.to_string())?;
        let p = tmp_dir.path().join("raw.mcap");
        write_session(&session, &p, Vec::new()).map_err(|e| e.to_string())?;
        p
    };
    let report = process_file(&mcap_input, output, &opts.config, registry, opts.strict).map_err(|e| e.to_string())?;
    let mut figures = BTreeMap::new();
    figures.insert("messages".to_string(), report.written.messages as f64);
    Ok(SessionResult {
        duration_s: start.elapsed().as_secs_f64(),
        stages: report.stages.join(","),
        warnings: report.warnings.len(),
        figures,
        ..SessionResult::new(s, output, Status::Processed)
    })
}

/// Removes temporary files a killed run left in `dir` (ours only: `.biomcap-*`).
pub fn clean_partials(dir: &Path) {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else { continue };
        for e in entries.flatten() {
            let p = e.path();
            let ours = p.file_name().is_some_and(|n| n.to_string_lossy().starts_with(".biomcap-"));
            if ours {
                files.push(p);
            } else if p.is_dir() {
                stack.push(p);
            }
        }
    }
    for p in files {
        if p.is_dir() {
            let _ = std::fs::remove_dir_all(&p);
        } else {
            let _ = std::fs::remove_file(&p);
        }
    }
}

/// Runs every session; `progress` is called once per finished session (from worker threads).
pub fn run_batch(
    sessions: &[SessionInput],
    opts: &BatchOptions,
    registry: &[&dyn Stage],
    progress: &(dyn Fn(&SessionResult) + Sync),
) -> Vec<SessionResult> {
    clean_partials(&opts.out_dir);
    let results = Mutex::new(Vec::with_capacity(sessions.len()));
    let work = |s: &SessionInput| {
        let output = output_path(&opts.out_dir, s);
        let mut result = if !opts.force && up_to_date(&output, s, &opts.config) {
            SessionResult::new(s, &output, Status::Skipped)
        } else {
            let start = Instant::now();
            run_one(s, &output, opts, registry).unwrap_or_else(|error| SessionResult {
                error,
                duration_s: start.elapsed().as_secs_f64(),
                ..SessionResult::new(s, &output, Status::Failed)
            })
        };
        if opts.report && result.status != Status::Failed {
            let start = Instant::now();
            attach_report(&mut result, &output);
            result.duration_s += start.elapsed().as_secs_f64();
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
    let worker = || {
        while let Some((_, s)) = queue.get(next.fetch_add(1, Ordering::Relaxed)) {
            work(s);
        }
    };
    match rayon::ThreadPoolBuilder::new().num_threads(opts.jobs.max(1)).build() {
        Ok(pool) => {
            pool.broadcast(|_| worker());
        }
        Err(_) => worker(),
    }
    let mut results = results.into_inner().unwrap_or_default();
    results.sort_by(|a, b| a.input.cmp(&b.input));
    results
}

/// Writes `summary<suffix>.json` and `.csv` into `dir` (atomically).
pub fn write_summary(dir: &Path, suffix: &str, results: &[SessionResult]) -> Result<(), BatchError> {
    let write = |name: String, data: Vec<u8>| -> Result<(), BatchError> {
        let path = dir.join(name);
        crate::mcap_io::writer::write_bytes_atomically(&path, &data)
            .map_err(|source| BatchError::Write { path, source })
    };
    let json = serde_json::to_vec_pretty(results).unwrap_or_default();
    write(format!("summary{suffix}.json"), json)?;
    let figure_names: BTreeSet<&String> = results.iter().flat_map(|r| r.figures.keys()).collect();
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> =
        ["input", "output", "status", "error", "duration_s", "stages", "warnings", "report", "report_error"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    header.extend(figure_names.iter().map(|s| s.to_string()));
    w.write_record(&header).ok();
    for r in results {
        let status = match r.status {
            Status::Processed => "processed",
            Status::Skipped => "skipped",
            Status::Failed => "failed",
        };
        let mut row = vec![
            r.input.clone(),
            r.output.clone(),
            status.to_string(),
            r.error.clone(),
            format!("{:.3}", r.duration_s),
            r.stages.clone(),
            r.warnings.to_string(),
            r.report.clone(),
            r.report_error.clone(),
        ];
        row.extend(figure_names.iter().map(|k| r.figures.get(*k).map(|v| v.to_string()).unwrap_or_default()));
        w.write_record(&row).ok();
    }
    let csv = w.into_inner().unwrap_or_default();
    write(format!("summary{suffix}.csv"), csv)
}

/// `dir`-relative, `/`-separated form of `path` (for links in the index page).
fn relative_link(dir: &Path, path: &str) -> Option<String> {
    if path.is_empty() {
        return None;
    }
    let p = Path::new(path);
    let rel = p.strip_prefix(dir).unwrap_or(p);
    Some(rel.components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect::<Vec<_>>().join("/"))
}

/// Writes `index<suffix>.html` into `dir` (atomically): one row per session with its status,
/// error, duration, key figures and a link to its report ([`crate::report::index`]).
pub fn write_index(dir: &Path, suffix: &str, results: &[SessionResult]) -> Result<PathBuf, BatchError> {
    use crate::report::index::{IndexRow, render_index};
    let rows: Vec<IndexRow> = results
        .iter()
        .map(|r| {
            let status = match r.status {
                Status::Processed => "processed",
                Status::Skipped => "skipped",
                Status::Failed => "failed",
            };
            let error = if r.report_error.is_empty() {
                r.error.clone()
            } else if r.error.is_empty() {
                format!("report: {}", r.report_error)
            } else {
                format!("{}; report: {}", r.error, r.report_error)
            };
            let output = (r.status != Status::Failed).then(|| relative_link(dir, &r.output)).flatten();
            IndexRow {
                session: r.input.clone(),
                status: status.to_string(),
                error,
                duration_s: r.duration_s,
                figures: r.figures.clone(),
                report: relative_link(dir, &r.report),
                output,
            }
        })
        .collect();
    let title = match suffix.strip_prefix('-') {
        Some(shard) => format!("biomcap batch (shard {shard})"),
        None => "biomcap batch".to_string(),
    };
    let path = dir.join(format!("index{suffix}.html"));
    crate::mcap_io::writer::write_bytes_atomically(&path, render_index(&title, &rows).as_bytes())
        .map_err(|source| BatchError::Write { path: path.clone(), source })?;
    Ok(path)
}

/// Counts of a finished batch.
pub fn counts(results: &[SessionResult]) -> (usize, usize, usize) {
    let n = |s: Status| results.iter().filter(|r| r.status == s).count();
    (n(Status::Processed), n(Status::Skipped), n(Status::Failed))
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
    fn output_mirrors_input_tree() {
        let s = SessionInput { files: vec![], relative: PathBuf::from("HC002D/Straight/HC002D06.c3d") };
        assert_eq!(output_path(Path::new("/o"), &s), PathBuf::from("/o/HC002D/Straight/HC002D06.derived.mcap"));
    }
}

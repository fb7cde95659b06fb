//! Batch throughput with one and two workers in one run (sessions/s and their ratio), and the
//! peak memory of the process. Each measurement runs the `biomcap` binary (built in release by
//! `cargo bench`) in a child process over the gait sessions of `../shared/data`, so peak memory
//! (VmHWM) is per run: with `-j 1` it is the memory of one worker.
//! Run: `cargo bench --bench batch`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

fn binary() -> PathBuf {
    // target/release/deps/batch-… → target/release/biomcap
    let exe = std::env::current_exe().unwrap();
    let release = exe.parent().unwrap().parent().unwrap();
    let bin = release.join("biomcap");
    if !bin.exists() {
        let status = Command::new(env!("CARGO")).args(["build", "--release", "--bin", "biomcap"]).status().unwrap();
        assert!(status.success());
    }
    bin
}

/// Runs one batch under `/usr/bin/time -v` when available (peak memory), else plainly.
fn run(bin: &Path, input: &Path, out: &Path, jobs: usize) -> (f64, Option<u64>, usize) {
    let _ = std::fs::remove_dir_all(out);
    let args = ["batch", input.to_str().unwrap(), "-o", out.to_str().unwrap(), "-j", &jobs.to_string()];
    let start = Instant::now();
    let timed = Path::new("/usr/bin/time").exists();
    let output = if timed {
        Command::new("/usr/bin/time").arg("-v").arg(bin).args(args).output().unwrap()
    } else {
        Command::new(bin).args(args).output().unwrap()
    };
    let secs = start.elapsed().as_secs_f64();
    let err = String::from_utf8_lossy(&output.stderr);
    let peak_kb = err
        .lines()
        .find(|l| l.contains("Maximum resident set size"))
        .and_then(|l| l.rsplit(':').next())
        .and_then(|v| v.trim().parse().ok());
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap_or_default();
    let sessions = summary.matches("\"status\"").count();
    (secs, peak_kb, sessions)
}

fn main() {
    let bin = binary();
    let input = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/gait");
    let tmp = std::env::temp_dir().join(format!("biomcap-bench-batch-{}", std::process::id()));
    let (t1, m1, n) = run(&bin, &input, &tmp.join("j1"), 1);
    let (t2, m2, _) = run(&bin, &input, &tmp.join("j2"), 2);
    let _ = std::fs::remove_dir_all(&tmp);
    let mem =
        |m: Option<u64>| m.map_or("n/a (no /usr/bin/time)".to_string(), |kb| format!("{:.1} MiB", kb as f64 / 1024.0));
    println!("batch over {n} gait sessions:");
    println!("  -j 1: {t1:.2} s, {:.2} sessions/s, peak memory {}", n as f64 / t1, mem(m1));
    println!("  -j 2: {t2:.2} s, {:.2} sessions/s, peak memory {}", n as f64 / t2, mem(m2));
    println!("  speed-up -j 2 / -j 1: {:.2}x", t1 / t2);
}

#![allow(clippy::unwrap_used, clippy::expect_used)]
//! `biomcap report`: a processed PiG session (plates, moments, EMG) becomes one self-contained,
//! well-formed HTML page with its plots; headless Chromium opens it without errors and takes a
//! screenshot (skipped, saying so, when `/usr/bin/chromium` is absent).

mod common;

use std::path::Path;
use std::process::Command;

fn biomcap(args: &[&std::ffi::OsStr]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_biomcap")).args(args).output().unwrap();
    let t = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "{t}");
    t
}

/// Tags balance (void elements and self-closed tags aside), attributes are quoted, and no
/// stray `<`: a small well-formedness check of the XHTML-style output.
fn check_well_formed(html: &str) {
    const VOID: &[&str] = &["meta", "br", "hr", "img", "link", "input"];
    let mut stack: Vec<String> = Vec::new();
    let body = html.strip_prefix("<!DOCTYPE html>").expect("doctype first");
    let mut rest = body;
    while let Some(i) = rest.find('<') {
        let after = &rest[i + 1..];
        let end = after.find('>').expect("unclosed tag");
        let tag = &after[..end];
        rest = &after[end + 1..];
        if tag.starts_with("!--") || tag.starts_with('?') {
            continue;
        }
        let self_closed = tag.ends_with('/');
        let name: String = tag.trim_start_matches('/').chars().take_while(|c| c.is_ascii_alphanumeric()).collect();
        assert!(!name.is_empty(), "bad tag <{tag}>");
        if tag.starts_with('/') {
            let open = stack.pop().unwrap_or_else(|| panic!("</{name}> without an opening tag"));
            assert_eq!(open, name, "</{name}> closes <{open}>");
        } else if !self_closed && !VOID.contains(&name.as_str()) {
            stack.push(name);
        }
        assert_eq!(tag.matches('"').count() % 2, 0, "unbalanced quotes in <{tag}>");
    }
    assert!(stack.is_empty(), "unclosed: {stack:?}");
}

#[test]
fn report_of_a_processed_pig_session() {
    let dir = tempfile::tempdir().unwrap();
    let raw = dir.path().join("pig.mcap");
    let derived = dir.path().join("pig.derived.mcap");
    let html = dir.path().join("report.html");
    let c3d = common::data("c3d/vicon-pig/PiG_Motion-FlatFoot-Full.c3d");
    biomcap(&["import".as_ref(), c3d.as_os_str(), "-o".as_ref(), raw.as_os_str()]);
    biomcap(&[
        "process".as_ref(),
        raw.as_os_str(),
        "-o".as_ref(),
        derived.as_os_str(),
        "--stages".as_ref(),
        "kinematics,kinetics,emg".as_ref(),
    ]);
    biomcap(&["report".as_ref(), derived.as_os_str(), "-o".as_ref(), html.as_os_str()]);
    let text = std::fs::read_to_string(&html).unwrap();
    check_well_formed(&text);
    for needle in [
        "PiG_Motion-FlatFoot-Full.c3d",
        "Provenance",
        "Measured vertical force",
        "hip flexion moment",
        "knee flexion moment",
        "ankle flexion moment",
        "EMG envelopes, left",
        "EMG envelopes, right",
        "R_TA",
        "floating",
    ] {
        assert!(text.contains(needle), "report lacks {needle:?}");
    }
    assert!(text.matches("<svg").count() >= 5, "{} plots", text.matches("<svg").count());
    for external in ["src=\"http", "href=\"http", "<script", "<link", "url("] {
        assert!(!text.contains(external), "external resource {external:?}");
    }
    let keep = std::env::var_os("BIOMCAP_REPORT_SCREENSHOT").map(std::path::PathBuf::from);
    chromium_screenshot(&html, keep.as_deref());
}

/// Opens the page in headless Chromium, takes a screenshot and checks Chromium reported no error
/// about the page. Skips (printing why) when Chromium is not installed.
fn chromium_screenshot(html: &Path, keep: Option<&Path>) {
    let chromium = Path::new("/usr/bin/chromium");
    if !chromium.exists() {
        println!("SKIPPED: /usr/bin/chromium is absent (scripts/setup-checkers.sh installs it)");
        return;
    }
    let shot = html.with_file_name("report.png");
    let profile = tempfile::tempdir().unwrap();
    let o = Command::new(chromium)
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", "--window-size=1280,2400"])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg("--enable-logging=stderr")
        .arg("--v=0")
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", html.display()))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "chromium failed: {err}");
    let png = std::fs::read(&shot).unwrap();
    assert!(png.starts_with(b"\x89PNG") && png.len() > 10_000, "screenshot of {} bytes", png.len());
    // Page errors (bad markup, blocked resources) appear as console messages from the file URL.
    for line in err.lines() {
        let page_error = line.contains("CONSOLE") || line.contains("Uncaught") || line.contains("net::ERR_");
        assert!(!page_error, "chromium reported: {line}");
    }
    if let Some(dest) = keep {
        std::fs::copy(&shot, dest).unwrap();
    }
    println!("screenshot: {} bytes", png.len());
}

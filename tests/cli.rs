//! The binary as a technician uses it: import the sample log, describe it, export a topic; bad
//! input gives a clear message, a non-zero exit and no output file.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn biomcap(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_biomcap")).args(args).output().unwrap()
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

#[test]
fn import_info_export_on_the_sample_log() {
    let dir = tempfile::tempdir().unwrap();
    let sample = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_logs/PiG_Motion-FlatFoot-Full.c3d");
    let out = dir.path().join("s.mcap");
    let o = biomcap(&["import", sample.to_str().unwrap(), "-o", out.to_str().unwrap(), "--attach-source"]);
    assert!(o.status.success(), "{}", text(&o));
    common::check_both(&out, &["/markers", "/forceplate/1", "/forceplate/2", "/events"]);

    let o = biomcap(&["info", out.to_str().unwrap()]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    for needle in
        ["/markers", "/forceplate/1", "Foot Strike", "body_mass_kg=47.5", "PiG_Motion-FlatFoot-Full.c3d", "attachment:"]
    {
        assert!(t.contains(needle), "info lacks {needle}:\n{t}");
    }
    let o = biomcap(&["info", "--json", out.to_str().unwrap()]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["subject"]["body_mass_kg"], "47.5");
    assert!(v["channels"].as_array().unwrap().len() > 10);

    let csv = dir.path().join("m.csv");
    let o = biomcap(&["export", out.to_str().unwrap(), "--topic", "/markers", "-o", csv.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let body = std::fs::read_to_string(&csv).unwrap();
    let header = body.lines().next().unwrap();
    assert!(header.starts_with("time_s,frame,unit,") && header.contains("LASI.x,LASI.y,LASI.z"), "{header}");
    assert_eq!(body.lines().count(), 1 + 315);
}

#[test]
fn bad_input_is_a_clear_error_with_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.mcap");
    let empty = common::data("c3d/broken/Empty.c3d");
    let o = biomcap(&["import", empty.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains("Empty.c3d"), "{}", text(&o));
    assert!(!out.exists());

    let truncated = dir.path().join("truncated.c3d");
    let bytes = std::fs::read(common::data("c3d/c3d-org/sample01/Eb015pi.c3d")).unwrap();
    std::fs::write(&truncated, &bytes[..1000]).unwrap();
    let o = biomcap(&["import", truncated.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("truncated.c3d"));
    assert!(!out.exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "no temporary file left behind");

    let o = biomcap(&["info", truncated.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o).contains("truncated.c3d"));

    let o = biomcap(&["import"]);
    assert_eq!(o.status.code(), Some(2), "usage errors exit 2");
}

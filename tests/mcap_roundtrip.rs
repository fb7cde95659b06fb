//! The MCAP layer on a synthetic session with known values: write, check with both independent
//! decoders, read back, compare; determinism; atomic output; `export` columns.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use biomcap::mcap_io::{self, export::export_topic, inspect::inspect, load_file};
use biomcap::session::*;
use biomcap::units::{Hz, Seconds};

fn synthetic() -> Session {
    let frames = 50;
    let names = vec!["LASI".to_string(), "RASI".to_string()];
    let time = TimeBase::new(Hz(100.0), Seconds(0.0), frames);
    let mut markers = PointSeries::new_invalid(PointKind::Markers, time, names, "m");
    for f in 0..frames {
        for p in 0..2 {
            let i = f * 2 + p;
            // RASI is occluded in frames 10..15.
            if p == 1 && (10..15).contains(&f) {
                continue;
            }
            markers.values[i] = Vec3::new(f as f64 * 0.01, p as f64 * 0.25, 0.9);
            markers.valid[i] = true;
            markers.residual[i] = 0.0005;
            markers.camera_mask[i] = 0x3E;
        }
    }
    let n = frames * 10;
    let pt = TimeBase::new(Hz(1000.0), Seconds(0.0), n);
    let force: Vec<Vec3> = (0..n).map(|k| Vec3::new(1.0, -2.0, 700.0 + k as f64)).collect();
    let cop: Vec<Vec3> = (0..n).map(|k| Vec3::new(0.1 + k as f64 * 1e-4, 0.2, 0.0)).collect();
    let free: Vec<Vec3> = (0..n).map(|_| Vec3::new(0.0, 0.0, 1.5)).collect();
    let moment = (0..n).map(|k| cop[k].cross(&force[k]) + free[k]).collect();
    let plate = ForcePlate {
        name: "1".into(),
        plate_type: 2,
        corners: Some([
            Vec3::new(0.5, 0.3, 0.0),
            Vec3::new(0.0, 0.3, 0.0),
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(0.5, 0.0, 0.0),
        ]),
        time: pt,
        force,
        moment,
        cop,
        free_moment: free,
        valid: vec![true; n],
        cop_valid: vec![true; n],
    };
    let emg = AnalogChannel {
        name: "L_RF".into(),
        description: "EMG".into(),
        unit: "V".into(),
        time: pt,
        samples: (0..n).map(|k| if k == 7 { f64::NAN } else { (k as f64 * 0.1).sin() * 1e-4 }).collect(),
    };
    let mut s = Session::default();
    s.meta.start_time_ns = DEFAULT_START_TIME_NS;
    s.meta.first_frame = Some(63);
    s.meta.subject.body_mass = Some(47.5);
    s.meta.subject.name = Some("A22".into());
    s.meta.sources.push(SourceFile {
        name: "x.c3d".into(),
        sha256: "ab".repeat(32),
        size: 10,
        format: "c3d".into(),
        ..Default::default()
    });
    s.meta.warnings.push("a warning".into());
    s.points.push(markers);
    s.force_plates.push(plate);
    s.analogs.push(emg);
    s.events.push(Event {
        time: Seconds(0.215),
        context: "Left".into(),
        label: "Foot Strike".into(),
        description: String::new(),
        subject: "A22".into(),
    });
    s.events.push(Event {
        time: Seconds(-0.1),
        context: "Right".into(),
        label: "Foot Off".into(),
        description: String::new(),
        subject: "A22".into(),
    });
    s
}

fn same(a: f64, b: f64) -> bool {
    (a.is_nan() && b.is_nan()) || a == b
}

#[test]
fn roundtrip_checkers_and_determinism() {
    let dir = tempfile::tempdir().unwrap();
    let s = synthetic();
    let p1 = dir.path().join("a.mcap");
    let p2 = dir.path().join("b.mcap");
    let sum = mcap_io::write_session(&s, &p1, vec![]).unwrap();
    mcap_io::write_session(&s, &p2, vec![]).unwrap();
    assert_eq!(std::fs::read(&p1).unwrap(), std::fs::read(&p2).unwrap(), "same input, same bytes");
    // One message per frame for the 1 kHz data next to 100 Hz markers: 50 + 50 + 50 + 2 events + 1 session.
    assert_eq!(sum.messages, 50 + 50 + 50 + 2 + 1);
    // No temporary file left behind.
    let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(names.len(), 2, "{names:?}");

    common::check_both(&p1, &["/markers", "/forceplate/1", "/analog/L_RF", "/events", "/session"]);

    let back = load_file(&p1).unwrap().session;
    assert_eq!(back.meta, s.meta.clone());
    let (m0, m1) = (&s.points[0], &back.points[0]);
    assert_eq!(m0.names, m1.names);
    assert_eq!(m0.time, m1.time);
    assert_eq!(m0.valid, m1.valid);
    assert!(m0.values.iter().zip(&m1.values).all(|(a, b)| (0..3).all(|k| same(a[k], b[k]))));
    let (p0, q0) = (&s.force_plates[0], &back.force_plates[0]);
    assert_eq!(p0.time, q0.time);
    assert_eq!(p0.force, q0.force);
    assert_eq!(p0.corners, q0.corners);
    assert_eq!(p0.plate_type, q0.plate_type);
    let (a0, b0) = (&s.analogs[0], &back.analogs[0]);
    assert_eq!(a0.time, b0.time);
    assert!(a0.samples.iter().zip(&b0.samples).all(|(a, b)| same(*a, *b)));
    assert_eq!(back.events.len(), 2);
    assert_eq!(back.events[0].time, Seconds(-0.1), "events in time order");
}

#[test]
fn export_columns_and_invalid_cells() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("a.mcap");
    mcap_io::write_session(&synthetic(), &p, vec![]).unwrap();
    let bytes = std::fs::read(&p).unwrap();

    let mut out = Vec::new();
    export_topic(&bytes, "/markers", &mut out).unwrap();
    let text = String::from_utf8(out).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&header[..4], ["time_s", "frame", "unit", "LASI.x"]);
    assert!(
        header.contains(&"RASI.z") && header.contains(&"RASI.valid") && !header.iter().any(|h| h.ends_with(".name"))
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 50);
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    assert_eq!(rows[12][0], "0.12");
    assert_eq!(rows[12][col("RASI.x")], "", "occluded marker is an empty cell, not 0");
    assert_eq!(rows[12][col("RASI.valid")], "0");
    assert_eq!(rows[12][col("LASI.x")], "0.12");

    let mut out = Vec::new();
    let s = export_topic(&bytes, "/forceplate/1", &mut out).unwrap();
    assert_eq!(s.rows, 500, "blocks unpacked into one row per sample");
    let text = String::from_utf8(out).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    assert_eq!(&header[..4], ["time_s", "force_x", "force_y", "force_z"]);
    let row13: Vec<&str> = text.lines().nth(14).unwrap().split(',').collect();
    assert_eq!(row13[0], "0.013");
    assert_eq!(row13[3], "713");

    let mut out = Vec::new();
    export_topic(&bytes, "/events", &mut out).unwrap();
    let text = String::from_utf8(out).unwrap();
    assert!(text.lines().nth(1).unwrap().starts_with("-0.1,Right,Foot Off"), "{text}");

    assert!(export_topic(&bytes, "/nope", &mut Vec::new()).unwrap_err().to_string().contains("/markers"));
}

#[test]
fn info_reports_channels_subject_events() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("a.mcap");
    mcap_io::write_session(
        &synthetic(),
        &p,
        vec![mcap_io::Attachment { name: "x.c3d".into(), media_type: "application/x-c3d".into(), data: vec![1, 2, 3] }],
    )
    .unwrap();
    let info = inspect(&std::fs::read(&p).unwrap()).unwrap();
    assert_eq!(info.start_time_utc, "2000-01-01T00:00:00.000Z");
    assert!(info.library.starts_with("biomcap "));
    assert_eq!(info.subject.get("body_mass_kg").map(String::as_str), Some("47.5"));
    assert_eq!(info.events.len(), 2);
    assert_eq!(info.attachments, vec![("x.c3d".to_string(), "application/x-c3d".to_string(), 3)]);
    let fp = info.channels.iter().find(|c| c.topic == "/forceplate/1").unwrap();
    assert_eq!((fp.messages, fp.samples, fp.rate_hz), (50, Some(500), Some(1000.0)));
    let m = info.channels.iter().find(|c| c.topic == "/markers").unwrap();
    assert_eq!(m.items, Some(2));
    assert!((info.duration_s - 0.49).abs() < 1e-9);
}

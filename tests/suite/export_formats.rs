//! Issue 18, items 3–5: `export --format opensim` (Gait2354 and Rajagopal sessions round-trip
//! through our importers value for value, headers in OpenSim's format, our angles beside
//! OpenSim's inverse kinematics), the export options (several topics, time range, JSON lines,
//! per-kg, degrees, units in column names), and the Python reader against `export`, every
//! value of every topic, with the README's recipe run as written.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use crate::common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use biomcap::import::{ImportOptions, import_path};
use biomcap::mcap_io::load_file;
use biomcap::opensim::coordinates::coordinates;
use biomcap::session::Session;
use biomcap::validate::grf::pearson;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_biomcap"))
}

fn run(cmd: &mut Command) -> String {
    let o = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{cmd:?} failed:\n{err}");
    String::from_utf8(o.stdout).unwrap() + &err
}

/// Imports `inputs`, processes them (kinematics and kinetics, calibrated on `static_trial`, body
/// mass `mass`) into `dir/<stem>.derived.mcap`, and returns its path.
fn processed(dir: &Path, stem: &str, inputs: &[PathBuf], static_trial: &Path, mass: f64) -> PathBuf {
    let raw = dir.join(format!("{stem}.mcap"));
    run(bin().arg("import").args(inputs).arg("-o").arg(&raw));
    let config = dir.join(format!("{stem}.toml"));
    std::fs::write(
        &config,
        format!(
            "stages = [\"kinematics\", \"kinetics\"]\n[kinematics]\nstatic_trial = {:?}\n[subject]\nbody_mass_kg = {mass}\n",
            static_trial.to_string_lossy()
        ),
    )
    .unwrap();
    let derived = dir.join(format!("{stem}.derived.mcap"));
    run(bin().arg("process").arg(&raw).arg("-o").arg(&derived).arg("--config").arg(&config));
    derived
}

/// The decoded `/kinematics/angles` or `/kinetics/joints` of a file: joint → (times, x/y/z rows).
fn joint_series(bytes: &[u8], topic: &str) -> BTreeMap<String, Vec<(f64, [f64; 3])>> {
    let mut csv = Vec::new();
    biomcap::mcap_io::export::export_topic(bytes, topic, &mut csv).unwrap();
    let mut r = csv::Reader::from_reader(csv.as_slice());
    let header = r.headers().unwrap().clone();
    let fields: [&str; 3] =
        if topic == "/kinematics/angles" { ["x", "y", "z"] } else { ["flexion", "abduction", "rotation"] };
    let mut out: BTreeMap<String, Vec<(f64, [f64; 3])>> = BTreeMap::new();
    let joints: Vec<String> = header.iter().filter_map(|h| h.strip_suffix(".valid")).map(String::from).collect();
    for row in r.records() {
        let row = row.unwrap();
        let t: f64 = row[0].parse().unwrap();
        for j in &joints {
            let at = |f: &str| {
                let c = header.iter().position(|h| h == format!("{j}.{f}")).unwrap();
                row[c].parse::<f64>().unwrap_or(f64::NAN)
            };
            out.entry(j.clone()).or_default().push((t, fields.map(at)));
        }
    }
    out
}

/// Checks a MOT/STO header: title, version=1, nRows and nColumns that match the data, inDegrees,
/// endheader, then `time` and the labels.
fn check_storage_header(text: &str, in_degrees: bool) -> Vec<String> {
    let lines: Vec<&str> = text.lines().collect();
    let end = lines.iter().position(|l| *l == "endheader").expect("endheader");
    assert_eq!(lines[1], "version=1");
    let rows = lines.len() - end - 2;
    let labels: Vec<String> = lines[end + 1].split('\t').map(String::from).collect();
    assert_eq!(labels[0], "time");
    assert_eq!(lines[2], format!("nRows={rows}"));
    assert_eq!(lines[3], format!("nColumns={}", labels.len()));
    assert_eq!(lines[4], format!("inDegrees={}", if in_degrees { "yes" } else { "no" }));
    for l in &lines[end + 2..] {
        assert_eq!(l.split('\t').count(), labels.len(), "a data row of {} fields", labels.len());
    }
    labels
}

/// The storage file `path` through our importer: its columns as analog channels by label.
fn import_storage(path: &Path) -> Session {
    import_path(path, &ImportOptions::default()).unwrap()
}

/// An OpenSim result to set ours beside: the file, ours to compare (`_ik.mot`, `_id.sto`), the
/// columns, and the least Pearson r each must reach (a wrong sign or name gives r < 0).
type Reference<'a> = (&'a Path, &'a str, &'a [&'a str], f64);

/// One OpenSim export checked against the file it came from, then beside OpenSim's own results.
fn check_export(derived: &Path, out: &Path, stem: &str, references: &[Reference]) {
    run(bin().arg("export").arg(derived).args(["--format", "opensim", "-o"]).arg(out));
    let bytes = std::fs::read(derived).unwrap();
    let session = load_file(derived).unwrap().session;

    // Markers: the TRC reads back value for value (written Y-up, imported again Z-up).
    let trc_text = std::fs::read_to_string(out.join(format!("{stem}.trc"))).unwrap();
    let head: Vec<&str> = trc_text.lines().take(5).collect();
    assert_eq!(head[0], format!("PathFileType\t4\t(X/Y/Z)\t{stem}.trc"));
    assert_eq!(
        head[1],
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames"
    );
    assert!(head[3].starts_with("Frame#\tTime\t") && head[4].starts_with("\t\tX1\tY1\tZ1"));
    let back = import_path(&out.join(format!("{stem}.trc")), &ImportOptions::default()).unwrap();
    let (m0, m1) = (session.markers().unwrap(), back.markers().unwrap());
    assert_eq!(m0.names, m1.names);
    assert_eq!(m0.time.len, m1.time.len);
    assert!((m0.time.rate.0 - m1.time.rate.0).abs() < 1e-9 && (m0.time.start.0 - m1.time.start.0).abs() < 1e-12);
    let mut markers = 0;
    for (i, (a, b)) in m0.values.iter().zip(&m1.values).enumerate() {
        assert_eq!(m0.valid[i], m1.valid[i], "marker sample {i} validity");
        if m0.valid[i] {
            assert_eq!(a, b, "marker sample {i}");
            markers += 1;
        }
    }

    // Ground reactions: per foot, with the ExternalLoads file naming the feet.
    let grf = out.join(format!("{stem}_grf.mot"));
    let labels = check_storage_header(&std::fs::read_to_string(&grf).unwrap(), false);
    for side in ["r", "l"] {
        for s in ["vx", "vy", "vz", "px", "py", "pz"] {
            assert!(labels.contains(&format!("ground_force_{side}_{s}")), "{labels:?}");
        }
        assert!(labels.contains(&format!("ground_torque_{side}_y")));
    }
    let xml = std::fs::read_to_string(out.join(format!("{stem}_grf.xml"))).unwrap();
    assert!(
        xml.contains("<applied_to_body>calcn_r</applied_to_body>")
            && xml.contains("<applied_to_body>calcn_l</applied_to_body>")
    );
    assert!(xml.contains(&format!("<datafile>{stem}_grf.mot</datafile>")));
    let plates = import_storage(&grf).force_plates;
    assert_eq!(plates.len(), 2);
    let mut loads = 0;
    for p in &plates {
        let q = session.force_plates.iter().find(|q| q.name == p.name).unwrap();
        assert_eq!(p.time.len, q.time.len, "{}", p.name);
        for i in 0..q.time.len {
            if q.cop_valid[i] {
                assert_eq!(
                    (p.force[i], p.cop[i], p.free_moment[i]),
                    (q.force[i], q.cop[i], q.free_moment[i]),
                    "{} {i}",
                    p.name
                );
                loads += 1;
            } else if q.valid[i] {
                assert_eq!(p.force[i], biomcap::session::Vec3::zeros(), "{} {i}: swing is a zero load", p.name);
            }
        }
    }

    // Angles (degrees in the file) and moments (N·m): our values under OpenSim names and signs.
    let mut compared = 0;
    for (file, topic, degrees, suffix) in [
        (format!("{stem}_ik.mot"), "/kinematics/angles", true, ""),
        (format!("{stem}_id.sto"), "/kinetics/joints", false, "_moment"),
    ] {
        let path = out.join(&file);
        let labels = check_storage_header(&std::fs::read_to_string(&path).unwrap(), degrees);
        let back = import_storage(&path);
        let ours = joint_series(&bytes, topic);
        assert!(ours.contains_key("knee_r") && ours.contains_key("hip_l"), "{topic}: {:?}", ours.keys());
        for (joint, rows) in &ours {
            let Some(cs) = coordinates(joint) else { continue };
            for c in cs {
                let label = format!("{}{suffix}", c.name);
                assert!(labels.contains(&label), "{file}: no {label}");
                let a = back.analogs.iter().find(|a| a.name == label).unwrap();
                assert_eq!(a.samples.len(), rows.len(), "{file} {label}");
                for (k, (t, v)) in rows.iter().enumerate() {
                    let want = c.sign * v[c.component];
                    let got = a.samples[k];
                    assert!((a.time.time(k).0 - t).abs() < 1e-9, "{file} {label} row {k} time");
                    assert!(
                        (want.is_nan() && got.is_nan()) || (got - want).abs() <= 1e-12 * want.abs().max(1.0),
                        "{file} {label} row {k}: {got} read back, {want} ours"
                    );
                    compared += 1;
                }
            }
        }
    }
    println!("{stem}: {markers} marker samples, {loads} plate samples, {compared} angle/moment values read back");

    // OpenSim's own results beside ours: same names, same signs.
    for (reference, ours, columns, least) in references {
        let theirs = import_storage(reference);
        let mine = import_storage(&out.join(format!("{stem}{ours}")));
        for c in *columns {
            let a = theirs.analogs.iter().find(|a| a.name == *c).unwrap();
            let b = mine.analogs.iter().find(|b| b.name == *c).unwrap();
            let (mut x, mut y) = (Vec::new(), Vec::new());
            for k in 0..a.samples.len() {
                let t = a.time.time(k).0;
                let j = ((t - b.time.start.0) * b.time.rate.0).round();
                if j >= 0.0 && (j as usize) < b.samples.len() && b.samples[j as usize].is_finite() {
                    x.push(a.samples[k]);
                    y.push(b.samples[j as usize]);
                }
            }
            let r = pearson(&x, &y);
            let offset = y.iter().zip(&x).map(|(p, q)| p - q).sum::<f64>() / x.len() as f64;
            let offset = if ours.ends_with(".mot") {
                format!("{:.1} deg", offset.to_degrees())
            } else {
                format!("{offset:.1} N.m")
            };
            println!(
                "{stem} {c}: r = {r:.3} against OpenSim's {}, mean offset {offset}, {} samples",
                reference.file_name().unwrap().to_string_lossy(),
                x.len()
            );
            assert!(r >= *least, "{c}: r {r:.3} (a sign or a name is wrong)");
        }
    }
}

#[test]
fn opensim_export_of_gait2354_and_rajagopal_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let g = |f: &str| common::data(&format!("gait/gait2354/{f}"));
    let gait = processed(
        dir.path(),
        "gait2354",
        &[g("subject01_walk1.trc"), g("subject01_walk1_grf.mot")],
        &g("subject01_static.trc"),
        72.6,
    );
    // Gait2354 counts knee_angle the other way (negative in flexion): no IK comparison here.
    check_export(&gait, &dir.path().join("g"), "gait2354", &[]);
    let r = |f: &str| common::data(&format!("gait/rajagopal/{f}"));
    let raj = processed(
        dir.path(),
        "rajagopal",
        &[r("motion_capture_walk.trc"), r("grf_walk.mot")],
        &r("static_walk_1.trc"),
        77.4,
    );
    let (ik, id) = (r("opensim-4.6/ik_output_walk.mot"), r("opensim-4.6/inverse_dynamics.sto"));
    let angles = ["hip_flexion_r", "knee_angle_r", "ankle_angle_r", "hip_flexion_l", "knee_angle_l", "ankle_angle_l"];
    let adduction = ["hip_adduction_r", "hip_adduction_l"];
    let moments = [
        "hip_flexion_r_moment",
        "knee_angle_r_moment",
        "ankle_angle_r_moment",
        "hip_flexion_l_moment",
        "knee_angle_l_moment",
        "ankle_angle_l_moment",
        "hip_adduction_r_moment",
        "hip_adduction_l_moment",
    ];
    check_export(
        &raj,
        &dir.path().join("r"),
        "rajagopal",
        &[(&ik, "_ik.mot", &angles, 0.95), (&ik, "_ik.mot", &adduction, 0.85), (&id, "_id.sto", &moments, 0.7)],
    );

    // Existing files are not replaced without --force; with it they are.
    let again =
        bin().arg("export").arg(&raj).args(["--format", "opensim", "-o"]).arg(dir.path().join("r")).output().unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--force"));
    run(bin().arg("export").arg(&raj).args(["--format", "opensim", "--force", "-o"]).arg(dir.path().join("r")));
}

#[test]
fn opensim_export_of_a_vicon_session_is_y_up_with_plates_on_their_feet() {
    let dir = tempfile::tempdir().unwrap();
    let sample = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_logs/PiG_Motion-FlatFoot-Full.c3d");
    let derived = dir.path().join("pig.derived.mcap");
    run(bin().arg("process").arg(&sample).arg("-o").arg(&derived).args(["--stages", "kinematics,kinetics"]));
    let out = dir.path().join("os");
    run(bin().arg("export").arg(&derived).args(["--format", "opensim", "-o"]).arg(&out));
    let session = load_file(&derived).unwrap().session;
    // The file as written (Y-up), then as imported again (rotated back to Z-up, exactly).
    let trc = out.join("pig.trc");
    let written =
        biomcap::import::opensim::import_trc_bytes(&std::fs::read(&trc).unwrap(), &trc, &ImportOptions::default())
            .unwrap();
    assert_eq!(written.meta.lab.vertical, biomcap::session::Axis::PosY);
    let back = import_path(&trc, &ImportOptions::default()).unwrap();
    assert_eq!(back.meta.lab.vertical, biomcap::session::Axis::PosZ);
    let (m0, mw, m1) = (session.markers().unwrap(), written.markers().unwrap(), back.markers().unwrap());
    for (i, ((a, w), b)) in m0.values.iter().zip(&mw.values).zip(&m1.values).enumerate() {
        if m0.valid[i] {
            assert_eq!((w.x, w.y, w.z), (a.x, a.z, -a.y), "Z-up (x, y, z) is OpenSim's (x, z, -y)");
            assert_eq!(b, a, "imported again, Z-up as before");
        }
    }
    let mot = std::fs::read_to_string(out.join("pig_grf.mot")).unwrap();
    assert!(mot.contains("axes: OpenSim X, Y, Z = lab x, z, -y (Y up)"));
    // data README: FP1 right, FP2 left.
    let xml = std::fs::read_to_string(out.join("pig_grf.xml")).unwrap();
    let body = |name: &str| {
        let at = xml.find(&format!("<ExternalForce name=\"{name}\">")).unwrap();
        xml[at..].split("<applied_to_body>").nth(1).unwrap().split('<').next().unwrap().to_string()
    };
    assert_eq!((body("plate1").as_str(), body("plate2").as_str()), ("calcn_r", "calcn_l"));
    let mot_path = out.join("pig_grf.mot");
    let plates = biomcap::import::opensim::import_mot_bytes(mot.as_bytes(), &mot_path, &ImportOptions::default(), None)
        .unwrap()
        .force_plates;
    let vertical_peak = |p: &biomcap::session::ForcePlate| p.force.iter().map(|f| f.y).fold(f64::MIN, f64::max);
    for (p, q) in plates.iter().zip(&session.force_plates) {
        let want = q.force.iter().map(|f| f.z).fold(f64::MIN, f64::max);
        assert_eq!(vertical_peak(p), want, "plate {}: vertical force is OpenSim's Y", q.name);
    }
}

/// CSV and JSON lines of the options users expect, on the processed sample log.
#[test]
fn export_options_units_range_per_kg_degrees_jsonl() {
    let dir = tempfile::tempdir().unwrap();
    let sample = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_logs/PiG_Motion-FlatFoot-Full.c3d");
    let derived = dir.path().join("pig.derived.mcap");
    run(bin().arg("process").arg(&sample).arg("-o").arg(&derived).args(["--stages", "kinematics,kinetics"]));
    let f = derived.to_str().unwrap();
    let table = |args: &[&str]| -> (Vec<String>, Vec<Vec<String>>) {
        let o = bin().arg("export").arg(f).args(args).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let mut r = csv::Reader::from_reader(o.stdout.as_slice());
        let h = r.headers().unwrap().iter().map(String::from).collect();
        (h, r.records().map(|x| x.unwrap().iter().map(String::from).collect()).collect())
    };
    let (h, rows) = table(&["--topic", "/kinetics/joints"]);
    assert!(h.contains(&"knee_r.flexion_Nm".to_string()) && h.contains(&"knee_r.fz_N".to_string()), "{h:?}");
    let (hk, rows_kg) = table(&["--topic", "/kinetics/joints", "--per-kg"]);
    // Every N and N·m column divided by the file's 47.5 kg, every other column as it was.
    assert_eq!(h.len(), hk.len());
    let mut n = 0;
    for (c, name) in h.iter().enumerate() {
        let per_kg = name.ends_with("_N") || name.ends_with("_Nm");
        assert_eq!(hk[c], if per_kg { format!("{name}_per_kg") } else { name.clone() });
        for (a, b) in rows.iter().zip(&rows_kg) {
            match (a[c].parse::<f64>(), b[c].parse::<f64>()) {
                (Ok(x), Ok(y)) if per_kg => {
                    assert!((x / 47.5 - y).abs() <= 1e-12 * x.abs().max(1.0), "{name}: {x} / 47.5 kg is not {y}");
                    n += 1;
                }
                _ => assert_eq!(a[c], b[c], "{name}"),
            }
        }
    }
    assert!(n > 1000, "{n} values per kg");

    let (ha, rows_a) = table(&["--topic", "/kinematics/angles", "--degrees", "--start", "1", "--end", "1.5"]);
    assert!(ha.contains(&"knee_r.flexion_deg".to_string()));
    assert!(!ha.iter().any(|x| x.contains("residual") || x.contains("camera_mask") || x == "unit"), "{ha:?}");
    assert_eq!(rows_a.len(), 51, "1.0 to 1.5 s at 100 Hz");
    assert_eq!((rows_a[0][0].as_str(), rows_a[50][0].as_str()), ("1", "1.5"));
    let (hr, rows_r) = table(&["--topic", "/kinematics/angles"]);
    let (cr, cd) = (
        hr.iter().position(|x| x == "hip_l.flexion_rad").unwrap(),
        ha.iter().position(|x| x == "hip_l.flexion_deg").unwrap(),
    );
    let at1 = rows_r.iter().find(|r| r[0] == "1").unwrap();
    let (rad, deg): (f64, f64) = (at1[cr].parse().unwrap(), rows_a[0][cd].parse().unwrap());
    assert!((rad.to_degrees() - deg).abs() < 1e-9);

    let (h, _) = table(&["--topic", "/analog/R_RF"]);
    assert_eq!(h, ["time_s", "R_RF_V"]);
    let (h, _) = table(&["--topic", "/forceplate/1"]);
    assert_eq!(&h[..4], ["time_s", "force_x_N", "force_y_N", "force_z_N"]);

    // Several topics: JSON lines in one stream, CSV one file per topic in a folder.
    let o =
        bin().arg("export").arg(f).args(["--topic", "/events,/kinetics/joints", "--format", "jsonl"]).output().unwrap();
    assert!(o.status.success());
    let lines: Vec<serde_json::Value> =
        String::from_utf8(o.stdout).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    assert!(lines.iter().any(|l| l["topic"] == "/events") && lines.iter().any(|l| l["topic"] == "/kinetics/joints"));
    let joint = lines.iter().find(|l| l["topic"] == "/kinetics/joints" && l["knee_r.valid"] == 1).unwrap();
    assert!(joint["knee_r.flexion_Nm"].is_f64());
    let folder = dir.path().join("csv");
    run(bin().arg("export").arg(f).args(["--topic", "/markers,/kinetics/joints", "-o"]).arg(&folder));
    assert!(folder.join("markers.csv").exists() && folder.join("kinetics_joints.csv").exists());
    let o = bin().arg("export").arg(f).args(["--topic", "/markers,/kinetics/joints"]).output().unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("folder"));
    let o = bin().arg("export").arg(f).args(["--topic", "/markers", "--start", "2", "--end", "1"]).output().unwrap();
    assert!(!o.status.success());
}

fn python() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv-check/bin/python")
}

fn python_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("python")
}

/// Every topic of a processed session through the Python reader and through `export`: the same
/// columns, in the same order, and the same values (every cell).
#[test]
fn python_reader_matches_export_for_every_topic() {
    let dir = tempfile::tempdir().unwrap();
    let sample = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_logs/PiG_Motion-FlatFoot-Full.c3d");
    let derived = dir.path().join("s.derived.mcap");
    run(bin().arg("process").arg(&sample).arg("-o").arg(&derived));
    let script = r#"
import sys, json, math
import biomcap_reader
s = biomcap_reader.open(sys.argv[1])
with open(sys.argv[2], "w") as out:
    for t in s.topics:
        df = s.frame(t)
        rows = []
        for rec in df.itertuples(index=False):
            row = []
            for v in rec:
                if v is None or (isinstance(v, float) and math.isnan(v)):
                    row.append(None)
                elif isinstance(v, str):
                    row.append(v)
                else:
                    row.append(float(v))
            rows.append(row)
        out.write(json.dumps({"topic": t, "columns": list(df.columns), "rows": rows}) + "\n")
"#;
    let dump = dir.path().join("dump.jsonl");
    let o = Command::new(python())
        .env("PYTHONPATH", python_path())
        .arg("-c")
        .arg(script)
        .arg(&derived)
        .arg(&dump)
        .output()
        .unwrap();
    assert!(o.status.success(), "python reader failed: {}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&derived).unwrap();
    let mut values = 0usize;
    let mut topics = 0usize;
    for line in std::fs::read_to_string(&dump).unwrap().lines() {
        let v: serde_json::Value = serde_json::from_str(line).unwrap();
        let topic = v["topic"].as_str().unwrap();
        let mut csv_bytes = Vec::new();
        biomcap::mcap_io::export::export_topics(
            &bytes,
            &[topic.to_string()],
            &biomcap::mcap_io::export::ExportOptions::with_units(),
            biomcap::mcap_io::export::TableFormat::Csv,
            &mut csv_bytes,
        )
        .unwrap();
        let mut r = csv::Reader::from_reader(csv_bytes.as_slice());
        let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
        let columns: Vec<String> =
            v["columns"].as_array().unwrap().iter().map(|c| c.as_str().unwrap().to_string()).collect();
        assert_eq!(columns, header, "{topic}: the reader's columns and export's");
        let rows = v["rows"].as_array().unwrap();
        let records: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
        assert_eq!(rows.len(), records.len(), "{topic}: rows");
        for (i, (py, rec)) in rows.iter().zip(&records).enumerate() {
            for (k, (p, c)) in py.as_array().unwrap().iter().zip(rec.iter()).enumerate() {
                let same = match (p, c.parse::<f64>()) {
                    (serde_json::Value::Null, _) => c.is_empty(),
                    (serde_json::Value::String(s), _) => s == c,
                    (p, Ok(x)) => {
                        let y = p.as_f64().unwrap();
                        x == y || (x - y).abs() <= 1e-12 * x.abs().max(y.abs())
                    }
                    _ => false,
                };
                assert!(same, "{topic} row {i} column {}: reader {p}, export {c:?}", header[k]);
                values += 1;
            }
        }
        topics += 1;
    }
    assert!(topics > 40 && values > 100_000, "{topics} topics, {values} values");
    println!("python reader = export: {topics} topics, {values} cells");
}

/// The README's Python recipe, run as written on a processed file.
#[test]
fn readme_python_recipe_runs() {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let section = readme.split("### Export: OpenSim and Python").nth(1).expect("README section");
    let code = section.split("```python\n").nth(1).unwrap().split("```").next().unwrap();
    assert!(code.lines().filter(|l| !l.trim().is_empty()).count() <= 3, "the recipe is three lines");
    let dir = tempfile::tempdir().unwrap();
    let sample = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_logs/PiG_Motion-FlatFoot-Full.c3d");
    run(bin()
        .arg("process")
        .arg(&sample)
        .arg("-o")
        .arg(dir.path().join("walk.derived.mcap"))
        .args(["--stages", "kinematics,kinetics"]));
    let script =
        format!("{code}\nassert 'knee_r.flexion_Nm' in moments.columns, list(moments.columns)\nprint(len(moments))\n");
    let o = Command::new(python())
        .env("PYTHONPATH", python_path())
        .current_dir(dir.path())
        .arg("-c")
        .arg(&script)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(String::from_utf8_lossy(&o.stdout).trim(), "315");
}

/// The README's OpenSim recipe, run as written (the command taken from the README's text) on a
/// processed walk named as in the recipe: every file the paragraph names is written, and the
/// motion files load back through our importer.
#[test]
fn readme_opensim_recipe_runs() {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    let section = readme.split("### Export: OpenSim and Python").nth(1).expect("README section");
    let paragraph = section.split("\n\n").nth(1).expect("the OpenSim paragraph");
    let quoted: Vec<&str> = paragraph.split('`').skip(1).step_by(2).collect();
    let command = quoted.iter().find(|q| q.starts_with("biomcap export")).expect("the export command");
    let args: Vec<&str> = command.split_whitespace().skip(1).collect();
    assert!(args.windows(2).any(|w| w == ["--format", "opensim"]), "{command}");
    let input = args.iter().find(|a| a.ends_with(".derived.mcap")).expect("the recipe's input file");
    let out_dir = args.windows(2).find(|w| w[0] == "-o").map(|w| w[1]).expect("the recipe's -o");
    let named: Vec<&str> = quoted
        .iter()
        .copied()
        .filter(|q| q.starts_with("walk") && [".trc", ".mot", ".xml", ".sto"].iter().any(|e| q.ends_with(e)))
        .collect();
    assert!(named.len() >= 5, "files the recipe names: {named:?}");

    let dir = tempfile::tempdir().unwrap();
    let sample = Path::new(env!("CARGO_MANIFEST_DIR")).join("sample_logs/PiG_Motion-FlatFoot-Full.c3d");
    run(bin()
        .arg("process")
        .arg(&sample)
        .arg("-o")
        .arg(dir.path().join(input))
        .args(["--stages", "kinematics,kinetics"]));
    run(bin().current_dir(dir.path()).args(&args));
    for f in &named {
        let path = dir.path().join(out_dir).join(f);
        assert!(path.is_file(), "{command}: no {f}");
        if !f.ends_with(".xml") {
            let s = import_path(&path, &ImportOptions::default()).unwrap_or_else(|e| panic!("{f}: {e}"));
            assert!(s.markers().is_some() || !s.analogs.is_empty() || !s.force_plates.is_empty(), "{f}: empty");
        }
    }
    println!("README recipe `{command}` wrote {named:?}");
}

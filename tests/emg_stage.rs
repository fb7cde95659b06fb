#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Stage `emg`: the envelope of a synthetic modulated burst tracks its known amplitude; dead and
//! mains-only channels are flagged; on real recordings (Rajagopal 2016 ANC, Vicon PiG C3D) the
//! named EMG channels give plausible envelopes and the unconnected 'Pin n' inputs are flagged;
//! both sessions through `process` pass both MCAP checkers (Python and the Foxglove Node stack).

mod common;

use std::f64::consts::PI;
use std::process::Command;

use biomcap::import::{ImportOptions, import_path};
use biomcap::pipeline::Config;
use biomcap::session::{AnalogChannel, Session, TimeBase};
use biomcap::stages::emg::{BandPass, ChannelStatus, EmgEnvelopes, band_pass_zero_lag, envelopes, select_channels};
use biomcap::units::{Hz, Seconds};
use biomcap::validate::grf::pearson;

fn noise(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed.max(1);
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        })
        .collect()
}

fn channel(name: &str, rate: f64, samples: Vec<f64>) -> AnalogChannel {
    AnalogChannel {
        name: name.into(),
        description: String::new(),
        unit: "V".into(),
        time: TimeBase::new(Hz(rate), Seconds(0.0), samples.len()),
        samples,
    }
}

/// Amplitude of the synthetic burst: 0.2 … 1.0, 1 Hz.
fn amplitude(t: f64) -> f64 {
    0.6 - 0.4 * (2.0 * PI * t).cos()
}

#[test]
fn synthetic_burst_dead_and_mains_channels() {
    let fs = 2000.0;
    let n = 8000; // 4 s
    // EMG-like carrier: white noise band-limited to 30–250 Hz, unit RMS, offset 0.3 V.
    let carrier = band_pass_zero_lag(&noise(n, 3), BandPass { low: Hz(30.0), high: Some(Hz(250.0)) }, Hz(fs)).unwrap();
    let rms = (carrier.iter().map(|v| v * v).sum::<f64>() / n as f64).sqrt();
    let emg: Vec<f64> = carrier.iter().enumerate().map(|(i, c)| 0.3 + amplitude(i as f64 / fs) * c / rms).collect();
    let hum: Vec<f64> =
        noise(n, 5).iter().enumerate().map(|(i, e)| (2.0 * PI * 50.0 * i as f64 / fs).sin() + 0.01 * e).collect();
    let session = Session {
        analogs: vec![
            channel("Fz1", fs, vec![500.0; n]),
            channel("R_TA", fs, emg),
            channel("L_SOL", fs, vec![0.0; n]),
            channel("R_GAS", fs, hum),
            channel("Pin 1", fs, noise(n, 9)),
        ],
        ..Session::default()
    };
    let config = Config::default();
    assert_eq!(select_channels(&session.analogs, &[]).unwrap(), vec![1, 2, 3, 4], "plate channel not picked");
    let (e, warnings, notes) = envelopes(&session, &config.emg, None).unwrap();
    println!("{warnings:?}\n{notes:?}");
    // No markers: the fallback rate over the 4 s.
    assert_eq!(e.time.rate, Hz(100.0));
    assert_eq!(e.time.len, 400);
    let by = |name: &str| e.channels.iter().find(|c| c.name == name).unwrap();

    let ta = by("R_TA");
    assert_eq!(ta.quality.status, ChannelStatus::Ok, "{:?}", ta.quality);
    assert_eq!(ta.normalisation.kind(), "session_max");
    assert!(warnings.iter().any(|w| w.contains("session maximum")), "{warnings:?}");
    // Away from the ends (filter edge effects), the envelope follows the amplitude.
    let inner: Vec<usize> = (25..375).collect();
    let env: Vec<f64> = inner.iter().map(|&k| ta.values[k]).collect();
    let amp: Vec<f64> = inner.iter().map(|&k| amplitude(e.time.time(k).0)).collect();
    let r = pearson(&env, &amp);
    let max = ta.values.iter().copied().fold(f64::NAN, f64::max);
    let ratio = {
        let at = |t: f64| ta.values[(t * 100.0) as usize];
        (at(1.0) + at(2.0) + at(3.0)) / (at(1.5) + at(2.5) + at(3.5))
    };
    println!("R_TA: r = {r:.4}, max {max:.4}, trough/peak {ratio:.3} (amplitude 0.2)");
    // The 6 Hz envelope of 220 Hz-wide noise fluctuates by about √(6/220) ≈ 17 %: r ≈ 0.95.
    assert!(r > 0.93, "r = {r}");
    assert!((max - 1.0).abs() < 0.02, "session maximum normalised to 1, got {max}");
    assert!((ratio - 0.2).abs() < 0.08, "trough/peak {ratio}");
    assert!(ta.valid.iter().all(|&v| v));

    for (name, status) in
        [("L_SOL", ChannelStatus::Dead), ("R_GAS", ChannelStatus::Floating), ("Pin 1", ChannelStatus::Floating)]
    {
        let c = by(name);
        println!("{name}: {:?}", c.quality);
        assert_eq!(c.quality.status, status, "{name}: {:?}", c.quality);
        assert_eq!(c.normalisation.kind(), "none");
        assert!(c.valid.iter().all(|&v| !v) && c.values.iter().all(|v| v.is_nan()));
        assert!(warnings.iter().any(|w| w.contains(name)), "{warnings:?}");
    }
    assert!(by("R_GAS").quality.reason.contains("mains"));
    assert!(by("Pin 1").quality.reason.contains("white"), "{}", by("Pin 1").quality.reason);
}

#[test]
fn mvc_maxima_normalise_to_percent_mvc() {
    let fs = 1000.0;
    let n = 4000;
    let carrier = band_pass_zero_lag(&noise(n, 11), BandPass { low: Hz(30.0), high: Some(Hz(150.0)) }, Hz(fs)).unwrap();
    let session = Session { analogs: vec![channel("VL", fs, carrier.clone())], ..Session::default() };
    let mvc =
        Session { analogs: vec![channel("VL", fs, carrier.iter().map(|v| 4.0 * v).collect())], ..Session::default() };
    let config = Config::default();
    let maxima = biomcap::stages::emg::mvc_maxima(&mvc, "mvc.mcap", &config.emg).unwrap();
    let (e, warnings, _) = envelopes(&session, &config.emg, Some(&maxima)).unwrap();
    let vl = &e.channels[0];
    assert_eq!(vl.normalisation.kind(), "mvc");
    let max = vl.values.iter().copied().fold(f64::NAN, f64::max);
    // Same signal at a quarter of the MVC amplitude: the envelope peaks at 25 % MVC.
    assert!((max - 0.25).abs() < 0.01, "{max}");
    assert!(!warnings.iter().any(|w| w.contains("session maximum")), "{warnings:?}");
}

fn summary(e: &EmgEnvelopes) {
    for c in &e.channels {
        let max = c.values.iter().copied().fold(f64::NAN, f64::max);
        let mean = c.values.iter().copied().filter(|v| v.is_finite()).sum::<f64>() / e.time.len as f64;
        println!(
            "{:>8} {:>8} rms {:.3e} mains {:.3} <20Hz {:.3} median {:.0} Hz flat {:.3} max {:.3} mean {:.3} {}",
            c.name,
            c.quality.status.as_str(),
            c.quality.rms,
            c.quality.mains_fraction,
            c.quality.low_fraction,
            c.quality.median_frequency,
            c.quality.flatness,
            max,
            mean,
            c.quality.reason
        );
    }
}

/// An ok envelope is plausible: finite, in (0, 1], peaking at 1, with bursts (peak well above
/// the mean: muscles are not tonically active in walking).
fn assert_plausible(e: &EmgEnvelopes, name: &str) {
    let c = e.channels.iter().find(|c| c.name == name).unwrap_or_else(|| panic!("{name} not picked"));
    assert_eq!(c.quality.status, ChannelStatus::Ok, "{name}: {:?}", c.quality);
    let v: Vec<f64> = c.values.iter().copied().filter(|v| v.is_finite()).collect();
    assert!(v.len() >= e.time.len * 9 / 10, "{name}: {} of {} valid", v.len(), e.time.len);
    let max = v.iter().copied().fold(f64::NAN, f64::max);
    let mean = v.iter().sum::<f64>() / v.len() as f64;
    assert!((max - 1.0).abs() < 0.05, "{name}: max {max}");
    assert!(v.iter().all(|&x| x > -0.01), "{name}: negative envelope");
    assert!(max / mean > 1.5, "{name}: peak/mean {}", max / mean);
}

#[test]
fn rajagopal_anc_ten_emg_channels() {
    let s = import_path(&common::data("gait/rajagopal/emg_walk_raw.anc"), &ImportOptions::default()).unwrap();
    let (e, warnings, notes) = envelopes(&s, &Config::default().emg, None).unwrap();
    println!("{warnings:?}\n{notes:?}");
    summary(&e);
    let names: Vec<&str> = e.channels.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(
        names,
        ["SOL", "GAS", "TA", "MH", "BF", "VL", "VM", "RF", "GMAX", "GMED"],
        "raw plate channels not picked"
    );
    assert_eq!(e.band_pass, Some(BandPass { low: Hz(20.0), high: Some(Hz(450.0)) }));
    for n in names {
        assert_plausible(&e, n);
    }
    // 2.39 s at the 100 Hz fallback rate.
    assert_eq!(e.time.rate, Hz(100.0));
    assert!((e.time.len as f64 - 239.0).abs() <= 1.0, "{}", e.time.len);
}

#[test]
fn pig_c3d_named_emg_ok_pins_flagged() {
    let s =
        import_path(&common::data("c3d/vicon-pig/PiG_Motion-FlatFoot-Full.c3d"), &ImportOptions::default()).unwrap();
    for a in &s.analogs {
        println!("{:>8} {:?} {} {} Hz", a.name, a.description, a.unit, a.time.rate.0);
    }
    let (e, warnings, notes) = envelopes(&s, &Config::default().emg, None).unwrap();
    println!("{warnings:?}\n{notes:?}");
    summary(&e);
    // On the marker time base (100 Hz, 315 frames).
    assert_eq!(e.time, s.markers().unwrap().time);
    for side in ["R", "L"] {
        for m in ["RF", "ST", "TA", "GL", "PE"] {
            assert_plausible(&e, &format!("{side}_{m}"));
        }
    }
    let pins: Vec<_> = e.channels.iter().filter(|c| c.name.starts_with("Pin")).collect();
    assert_eq!(pins.len(), 16);
    for p in pins {
        assert_ne!(p.quality.status, ChannelStatus::Ok, "{}: {:?}", p.name, p.quality);
        assert_eq!(p.normalisation.kind(), "none");
        assert!(p.valid.iter().all(|&v| !v));
    }
}

/// Both sessions through `biomcap import` + `process`; the output passes the Python checker and
/// carries `/emg/envelope` and `/emg/channels`.
#[test]
fn process_writes_valid_emg_topics() {
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_biomcap");
    for (i, rel) in ["gait/rajagopal/emg_walk_raw.anc", "c3d/vicon-pig/PiG_Motion-FlatFoot-Full.c3d"].iter().enumerate()
    {
        let raw = dir.path().join(format!("{i}.mcap"));
        let out = dir.path().join(format!("{i}.derived.mcap"));
        let o = Command::new(bin).args(["import"]).arg(common::data(rel)).arg("-o").arg(&raw).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        // The ANC session has no markers: stage emg alone.
        let stages = if rel.ends_with(".anc") { "emg" } else { "kinematics,kinetics,emg" };
        let o =
            Command::new(bin).arg("process").arg(&raw).arg("-o").arg(&out).args(["--stages", stages]).output().unwrap();
        let text = format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
        assert!(o.status.success(), "{text}");
        println!("{rel}:\n{text}");
        common::check_both(&out, &["/emg/envelope", "/emg/channels"]);
        let loaded = biomcap::mcap_io::load_file(&out).unwrap();
        let p = loaded.provenance.unwrap();
        assert!(p.stages.iter().any(|s| s.name == "emg"), "{:?}", p.stages);
    }
}

/// Sessions whose 'EMG' inputs the data notes call implausible (unconnected): PlugInC3D (EMG1–16
/// at 5–8 V RMS, power near the Nyquist frequency) and FunctionalWalk (≈ 50 V RMS, white): every
/// one is flagged floating, none normalised.
#[test]
fn unconnected_emg_inputs_are_flagged() {
    for rel in ["c3d/c3d-org/sample09/PlugInC3D.c3d", "c3d/broken/FunctionalWalk.c3d"] {
        let s = import_path(&common::data(rel), &ImportOptions::default()).unwrap();
        let (e, _, notes) = envelopes(&s, &Config::default().emg, None).unwrap();
        println!("{rel}: {notes:?}");
        summary(&e);
        let emg: Vec<_> = e.channels.iter().filter(|c| c.name.starts_with("EMG")).collect();
        assert_eq!(emg.len(), 16, "{rel}");
        for c in emg {
            assert_eq!(c.quality.status, ChannelStatus::Floating, "{rel} {}: {:?}", c.name, c.quality);
            assert_eq!(c.normalisation.kind(), "none");
        }
    }
}

/// `emg.mvc_session` through `process`: the session used as its own MVC trial gives every ok
/// channel normalisation `mvc` and a peak of 1, and the `/emg/channels` record says so.
#[test]
fn process_normalises_by_the_configured_mvc_session() {
    use prost::Message as _;
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_biomcap");
    let raw = dir.path().join("emg.mcap");
    let out = dir.path().join("emg.derived.mcap");
    let o = Command::new(bin)
        .arg("import")
        .arg(common::data("gait/rajagopal/emg_walk_raw.anc"))
        .arg("-o")
        .arg(&raw)
        .output()
        .unwrap();
    assert!(o.status.success());
    let cfg = dir.path().join("mvc.toml");
    std::fs::write(&cfg, format!("stages = [\"emg\"]\n[emg]\nmvc_session = {:?}\n", raw.display().to_string()))
        .unwrap();
    let o = Command::new(bin).arg("process").arg(&raw).arg("-o").arg(&out).arg("--config").arg(&cfg).output().unwrap();
    let text = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{text}");
    assert!(text.contains("10 normalised by MVC (emg.mcap)"), "{text}");
    assert!(!text.contains("session maximum"), "{text}");

    let bytes = std::fs::read(&out).unwrap();
    let mut info = None;
    let mut peak = std::collections::BTreeMap::<String, f64>::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        match m.channel.topic.as_str() {
            "/emg/channels" => info = Some(biomcap::proto::v1::EmgChannels::decode(m.data.as_ref()).unwrap()),
            "/emg/envelope" => {
                for c in biomcap::proto::v1::EmgEnvelopeFrame::decode(m.data.as_ref()).unwrap().channels {
                    let p = peak.entry(c.name).or_insert(f64::NAN);
                    *p = p.max(c.value);
                }
            }
            _ => {}
        }
    }
    let info = info.unwrap();
    assert_eq!(info.channels.len(), 10);
    for c in &info.channels {
        assert_eq!(c.normalisation, "mvc", "{}", c.name);
        let p = peak[&c.name];
        // The 2 kHz envelope peak, resampled to 100 Hz (anti-alias filter: ≤ 1 % overshoot), is the MVC maximum.
        assert!(p > 0.9 && p < 1.01, "{}: peak {p}", c.name);
    }

    // A missing MVC file is an error naming the key.
    std::fs::write(&cfg, "stages = [\"emg\"]\n[emg]\nmvc_session = \"/nonexistent/mvc.mcap\"\n").unwrap();
    let o = Command::new(bin).arg("process").arg(&raw).arg("-o").arg(&out).arg("--config").arg(&cfg).output().unwrap();
    let text = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && text.contains("emg.mvc_session"), "{text}");
}

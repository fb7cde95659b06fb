//! Clock alignment of EMG, force plates and markers in C3D walks: is the EMG of the Schreiber &
//! Moissenet walks late or early against the plates and markers, and is any offset ours (import
//! time base, envelope filter) or the recording's?
//!
//! Three checks, each printed per file:
//! 1. **Time base** given by our import: analog (EMG, plates) and point series start at the
//!    same time and cover the same span (within one point frame).
//! 2. **Plates against markers**: the plate's vertical-force onset (20 N) against the nearest
//!    kinematic touch-down of the foot on it (default `hybrid` detector). Plates are analog
//!    channels: if they line up with the markers, the analog clock does.
//! 3. **EMG against the plates of the same leg**: the time of the tibialis anterior envelope
//!    peak after the plate onset (loading response) and the lead of the triceps surae envelope
//!    (soleus, gastrocnemius) over the plate's vertical force that maximises their correlation.
//!    The same measures on biomechZoo and Plug-in Gait walks give what other labs' EMG show.
//!
//! The envelope filter is checked to be zero-lag on a synthetic burst with a known centre.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use super::common;

use biomcap::dynamics::Side;
use biomcap::emg::channel_map::ChannelMap;
use biomcap::gait::events::{EventKind, compare_events, plate_contacts};
use biomcap::import::{ImportOptions, import_path};
use biomcap::pipeline::{Config, run};
use biomcap::session::Session;
use biomcap::stages::emg::{BandPass, channel_quality, raw_envelope};
use biomcap::stages::grf_estimate::gait_events;
use biomcap::units::Hz;

const SCHREIBER: [&str; 4] = [
    "gait/schreiber-moissenet-2019/2014001/2014001_C4_05.c3d",
    "gait/schreiber-moissenet-2019/2014001/2014001_C5_01.c3d",
    "gait/schreiber-moissenet-2019/2014004/2014004_C4_02.c3d",
    "gait/schreiber-moissenet-2019/2014004/2014004_C5_01.c3d",
];

/// Other labs' walks with plates and named shank EMG.
const OTHERS: [&str; 5] = [
    "gait/biomechzoo/HC002D/Straight/HC002D06.c3d",
    "gait/biomechzoo/HC030A/Straight/HC030A05.c3d",
    "gait/biomechzoo/HC032A/Straight/HC032A03.c3d",
    "gait/biomechzoo/HC036A/Straight/HC036A10.c3d",
    "c3d/vicon-pig/PiG_Motion-FlatFoot-Full.c3d",
];

/// Envelope low-pass (Hz): the `emg` stage's default.
const ENVELOPE_HZ: f64 = 6.0;

/// One plate contact assigned to a leg by the kinematic events.
struct Contact {
    side: Side,
    plate: usize,
    on: f64,
    off: f64,
    /// Kinematic touch-down − plate onset (ms).
    kinematic_ms: f64,
}

/// Per file: what the three checks measured.
#[derive(Default)]
struct Figures {
    /// Analog − point span (ms).
    span_diff_ms: f64,
    kinematic_ms: Vec<f64>,
    /// TA envelope peak − plate onset (ms), per contact and TA channel.
    ta_peak_ms: Vec<f64>,
    /// Best lead of the triceps surae envelope over the plate's vertical force (ms).
    triceps_lead_ms: Vec<f64>,
}

fn contacts(rel: &str, s: &Session) -> Vec<Contact> {
    use biomcap::pipeline::StageName;
    let config = Config { stages: Some(vec![StageName::Kinematics, StageName::GaitEvents]), ..Config::default() };
    let o = run(s, &config, &biomcap::stages::registry()).unwrap();
    let segs = o.derived.estimate_segments().unwrap_or_else(|| panic!("{rel}: no segments")).to_vec();
    let events = gait_events(s, &segs, &Config::default()).unwrap();
    let mut out = Vec::new();
    for (k, p) in s.force_plates.iter().enumerate() {
        let cs = plate_contacts(p, s.meta.lab.vertical, 20.0);
        for d in compare_events(&events, &cs, 0.15, None) {
            if d.kind != EventKind::TouchDown {
                continue;
            }
            let c = cs.iter().find(|c| c.on == d.plate_time).unwrap();
            out.push(Contact { side: d.side, plate: k, on: c.on, off: c.off, kinematic_ms: d.difference_ms });
        }
    }
    out
}

fn measure(rel: &str) -> Figures {
    let s = import_path(&common::data(rel), &ImportOptions::default()).unwrap();
    let mut fig = Figures::default();
    let points = s.markers().unwrap();
    let (pt, pr) = (points.time, points.time.rate.0);
    let analog = s.analogs.first().map(|a| a.time).or(s.force_plates.first().map(|p| p.time)).unwrap();
    for a in &s.analogs {
        assert_eq!(
            a.time.start.0, pt.start.0,
            "{rel}: {} starts at {} s, points at {} s",
            a.name, a.time.start.0, pt.start.0
        );
    }
    for p in &s.force_plates {
        assert_eq!(p.time.start.0, pt.start.0, "{rel}: plate {} starts at {} s", p.name, p.time.start.0);
    }
    let span = |t: biomcap::session::TimeBase| t.len as f64 / t.rate.0;
    fig.span_diff_ms = 1e3 * (span(analog) - span(pt));
    println!(
        "{rel}: points {} x {} Hz from {} s, analogs {} x {} Hz from {} s ({} per frame), first frame {:?}; \
         analog span − point span = {:.2} ms",
        pt.len,
        pr,
        pt.start.0,
        analog.len,
        analog.rate.0,
        analog.start.0,
        analog.rate.0 / pr,
        s.meta.first_frame,
        fig.span_diff_ms
    );
    for e in s.events.iter().filter(|e| e.label.contains("Strike")) {
        println!("  file event {} {} at {:.3} s", e.context, e.label, e.time.0);
    }

    let map = ChannelMap::builtin();
    let emg_config = Config::default().emg;
    let cs = contacts(rel, &s);
    for c in &cs {
        let plate = &s.force_plates[c.plate];
        println!(
            "  plate {} {:?} contact {:.3}–{:.3} s; kinematic touch-down − plate onset {:+.0} ms",
            plate.name, c.side, c.on, c.off, c.kinematic_ms
        );
        fig.kinematic_ms.push(c.kinematic_ms);
        let up = s.meta.lab.vertical.unit();
        let fz: Vec<f64> = plate
            .force
            .iter()
            .zip(&plate.valid)
            .map(|(f, ok)| if *ok { f.dot(&up).max(0.0) } else { f64::NAN })
            .collect();
        let prate = plate.time.rate.0;
        for a in &s.analogs {
            let Some(m) = map.map(&a.name) else { continue };
            let muscle = m.muscle.abbreviation();
            if m.side != c.side || !["TA", "SOL", "GAS"].contains(&muscle) {
                continue;
            }
            let rate = a.time.rate.0;
            assert_eq!(rate, prate, "{rel}: EMG and plates at different rates");
            let mean = a.samples.iter().filter(|v| v.is_finite()).sum::<f64>() / a.samples.len() as f64;
            let centred: Vec<f64> = a.samples.iter().map(|v| v - mean).collect();
            let q = channel_quality(&centred, Hz(rate), &emg_config);
            if q.status.flagged() {
                println!("    {} flagged ({}), skipped", a.name, q.reason);
                continue;
            }
            let band = BandPass { low: Hz(20.0), high: None };
            let (env, _) = raw_envelope(&a.samples, Hz(rate), Some(band), Hz(ENVELOPE_HZ)).unwrap();
            let idx = |t: f64| ((t - a.time.start.0) * rate).round().max(0.0) as usize;
            if muscle == "TA" {
                let (i0, i1) = (idx(c.on - 0.1), idx(c.on + 0.3).min(env.len() - 1));
                let peak = (i0..=i1).max_by(|&i, &j| env[i].total_cmp(&env[j])).unwrap();
                let ms = 1e3 * (a.time.time(peak).0 - c.on);
                println!("    {} ({muscle}) envelope peak {ms:+.0} ms after plate onset", a.name);
                fig.ta_peak_ms.push(ms);
            } else {
                // Window: the contact, 0.4 s before it and 0.2 s after it.
                let (i0, i1) = (idx(c.on - 0.4), idx(c.off + 0.2).min(env.len() - 1));
                let max_lag = (0.3 * rate) as isize;
                let mut best = (f64::NEG_INFINITY, 0isize);
                let mut at_zero = f64::NAN;
                for lag in -max_lag..=max_lag {
                    // EMG leads by `lag` samples: env[i] against fz[i + lag].
                    let (e, f): (Vec<f64>, Vec<f64>) = (i0..=i1)
                        .filter_map(|i| {
                            let j = i as isize + lag;
                            (j >= 0 && (j as usize) < fz.len()).then(|| (env[i], fz[j as usize]))
                        })
                        .unzip();
                    let r = common::finite_pearson(&e, &f);
                    if lag == 0 {
                        at_zero = r;
                    }
                    if r > best.0 {
                        best = (r, lag);
                    }
                }
                let ms = 1e3 * best.1 as f64 / rate;
                println!(
                    "    {} ({muscle}) against plate Fz: r {at_zero:.2} at lag 0, best r {:.2} with EMG leading by {ms:+.0} ms",
                    a.name, best.0
                );
                fig.triceps_lead_ms.push(ms);
            }
        }
    }
    fig
}

/// The envelope filter chain is zero-lag: a noise burst with a Gaussian amplitude centred at
/// 1.000 s gives an envelope whose peak is at 1.000 s (within 2 ms).
#[test]
fn envelope_is_zero_lag() {
    let rate = 1500.0;
    let n = 3000;
    let mut seed = 12345u64;
    let x: Vec<f64> = (0..n)
        .map(|i| {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let u = (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            let t = i as f64 / rate;
            u * (-((t - 1.0) / 0.08).powi(2)).exp()
        })
        .collect();
    let mut at = Vec::new();
    for band in
        [None, Some(BandPass { low: Hz(20.0), high: None }), Some(BandPass { low: Hz(20.0), high: Some(Hz(400.0)) })]
    {
        let (env, _) = raw_envelope(&x, Hz(rate), band, Hz(ENVELOPE_HZ)).unwrap();
        // Centroid of the envelope (the noise makes a single peak jittery).
        let (mut sw, mut st) = (0.0, 0.0);
        for (i, v) in env.iter().enumerate() {
            sw += v;
            st += v * i as f64 / rate;
        }
        at.push(st / sw);
    }
    println!("envelope centroid of a burst centred at 1.000 s: {at:.4?} s");
    for t in at {
        assert!((t - 1.0).abs() < 0.002, "envelope is shifted by {:.1} ms", 1e3 * (t - 1.0));
    }
}

/// The figures on every walk, and the verdict: our import gives analogs and points one time
/// base; on the Schreiber & Moissenet walks the plates line up with the markers and the EMG with
/// the plates (TA peak at the loading response as in the other labs): no clock offset. The
/// triceps surae envelope leads the plate force by 56–99 ms there (other labs 4–77 ms), the
/// EMG-to-force delay that `validate emg` finds as its best lead.
#[test]
fn schreiber_emg_against_plates_and_other_labs() {
    let mut s_fig = Vec::new();
    for rel in SCHREIBER {
        s_fig.push(measure(rel));
    }
    let mut o_fig = Vec::new();
    for rel in OTHERS {
        o_fig.push(measure(rel));
    }
    let all =
        |f: &[Figures], g: fn(&Figures) -> &Vec<f64>| common::median(f.iter().flat_map(|x| g(x).clone()).collect());
    let (sk, ok) = (all(&s_fig, |f| &f.kinematic_ms), all(&o_fig, |f| &f.kinematic_ms));
    let (sta, ota) = (all(&s_fig, |f| &f.ta_peak_ms), all(&o_fig, |f| &f.ta_peak_ms));
    let (str_, otr) = (all(&s_fig, |f| &f.triceps_lead_ms), all(&o_fig, |f| &f.triceps_lead_ms));
    println!("median kinematic touch-down − plate onset: Schreiber {sk:+.0} ms, other labs {ok:+.0} ms");
    println!("median TA envelope peak after plate onset: Schreiber {sta:+.0} ms, other labs {ota:+.0} ms");
    println!("median triceps surae lead over plate Fz: Schreiber {str_:+.0} ms, other labs {otr:+.0} ms");
    for f in s_fig.iter().chain(&o_fig) {
        assert!(f.span_diff_ms.abs() < 10.0 + 1e-9, "analog and point spans differ by {} ms", f.span_diff_ms);
    }
    // Measured: Schreiber contacts −18..+14 ms, TA peaks −14..+23 ms, triceps leads 56..99 ms.
    // An 80 ms late EMG clock would put the TA peaks near +90 ms and the leads near 0.
    for (rel, f) in SCHREIBER.iter().zip(&s_fig) {
        assert!(!f.kinematic_ms.is_empty() && !f.ta_peak_ms.is_empty() && !f.triceps_lead_ms.is_empty(), "{rel}");
        for d in &f.kinematic_ms {
            assert!(d.abs() <= 30.0, "{rel}: kinematic touch-down {d:+.0} ms from the plate onset");
        }
        for d in &f.ta_peak_ms {
            assert!((-40.0..=50.0).contains(d), "{rel}: TA envelope peak {d:+.0} ms from the plate onset");
        }
        for d in &f.triceps_lead_ms {
            assert!((20.0..=150.0).contains(d), "{rel}: triceps surae lead {d:+.0} ms over the plate force");
        }
    }
    assert!((sta - ota).abs() <= 40.0, "TA peak: Schreiber {sta:+.0} ms, other labs {ota:+.0} ms");
    assert!((sk - ok).abs() <= 40.0, "touch-down: Schreiber {sk:+.0} ms, other labs {ok:+.0} ms");
}

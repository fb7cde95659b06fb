//! Where the mediolateral ground reaction of the estimate is lost (issue 16): the whole body's
//! ML force m·a_CoM against the plates' total ML force over the frames where every foot on the
//! ground is on a plate, per walk, with each segment's share, and the estimate's ML force in
//! single support against m·a_ML.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop)]

use super::grf_estimate::{sessions, stride};

use biomcap::dynamics::body_model::body_model;
use biomcap::gait::split::Phase;
use biomcap::pipeline::Config;
use biomcap::session::Vec3;
use biomcap::stages::grf_estimate::{estimate_grf, gait_events};
use biomcap::validate::grf::{body_mass_from_plates, measured_feet, pearson};

const G: f64 = 9.80665;

fn accel(x: &[Vec3], rate: f64) -> Vec<Vec3> {
    let n = x.len();
    let mut a = vec![Vec3::from_element(f64::NAN); n];
    for f in 1..n.saturating_sub(1) {
        a[f] = (x[f + 1] - x[f] * 2.0 + x[f - 1]) * rate * rate;
    }
    a
}

fn stats(a: &[f64], b: &[f64]) -> String {
    let pairs: Vec<(f64, f64)> =
        a.iter().zip(b).filter(|(x, y)| x.is_finite() && y.is_finite()).map(|(x, y)| (*x, *y)).collect();
    let (x, y): (Vec<f64>, Vec<f64>) = pairs.into_iter().unzip();
    let rms = (x.iter().zip(&y).map(|(p, q)| (p - q).powi(2)).sum::<f64>() / x.len().max(1) as f64).sqrt();
    let sd = |v: &[f64]| {
        let m = v.iter().sum::<f64>() / v.len().max(1) as f64;
        (v.iter().map(|p| (p - m).powi(2)).sum::<f64>() / v.len().max(1) as f64).sqrt()
    };
    format!("r {:.3} rms {:.1} N sd est {:.1} meas {:.1} n {}", pearson(&x, &y), rms, sd(&x), sd(&y), x.len())
}

#[test]
fn com_ml_acceleration_against_plates() {
    for (name, session, segments) in &sessions() {
        let config = Config::default();
        let events = gait_events(session, segments, &config).unwrap();
        let measured = measured_feet(session, segments, &config).unwrap();
        let probe = estimate_grf(session, segments, &events, &config, 70.0).unwrap();
        let mass = session
            .meta
            .subject
            .body_mass
            .unwrap_or_else(|| body_mass_from_plates(&measured, &probe, stride(&events)).unwrap());
        let est = estimate_grf(session, segments, &events, &config, mass).unwrap();
        let dirs = est.directions;
        let (lat, up) = (dirs.lateral, dirs.up);
        let rate = est.time.rate.0;
        let n = est.time.len;
        // Frames where every foot on the ground is on a plate (by the kinematic contact).
        let v = |w: Option<biomcap::dynamics::Wrench>| w.map_or(f64::NAN, |w| w.force.dot(&up));
        let on = |f: usize| -> Option<&'static str> {
            match est.phase[f] {
                Phase::Single(s) => {
                    let k = usize::from(s == biomcap::dynamics::Side::Right);
                    (v(measured[k][f]) > 20.0
                        && v(measured[1 - k][f]).partial_cmp(&20.0) != Some(std::cmp::Ordering::Greater))
                    .then_some("single")
                }
                Phase::Double { .. } => (v(measured[0][f]) > 20.0 && v(measured[1][f]) > 20.0).then_some("double"),
                _ => None,
            }
        };
        let plate_ml: Vec<f64> = (0..n)
            .map(|f| {
                let s: f64 = (0..2).filter_map(|k| measured[k][f]).map(|w| w.force.dot(&lat)).sum();
                if on(f).is_some() { s } else { f64::NAN }
            })
            .collect();
        let plate_v: Vec<f64> = (0..n)
            .map(|f| {
                let s: f64 = (0..2).filter_map(|k| measured[k][f]).map(|w| w.force.dot(&up)).sum();
                if on(f).is_some() { s } else { f64::NAN }
            })
            .collect();
        let a = accel(&est.com, rate);
        let mal: Vec<f64> = a.iter().map(|a| mass * a.dot(&lat)).collect();
        let mav: Vec<f64> = a.iter().map(|a| mass * (a.dot(&up) + G)).collect();
        let est_ml: Vec<f64> = (0..n)
            .map(|f| match (est.feet[0][f], est.feet[1][f]) {
                (Some(l), Some(r)) => (l.force + r.force).dot(&lat),
                _ => f64::NAN,
            })
            .collect();
        let pick = |x: &[f64], which: &str| -> Vec<f64> {
            (0..n)
                .map(|f| if on(f) == Some(which) || (which == "all" && on(f).is_some()) { x[f] } else { f64::NAN })
                .collect()
        };
        println!("\n{name}: mass {mass:.1} kg, {} frames at {rate} Hz", n);
        for w in ["all", "single", "double"] {
            println!(
                "  {w:<6} m·a_ML vs plates ML: {} | estimate's feet ML vs plates: {} | m(a_V+g) vs plates V: {}",
                stats(&pick(&mal, w), &pick(&plate_ml, w)),
                stats(&pick(&est_ml, w), &pick(&plate_ml, w)),
                stats(&pick(&mav, w), &pick(&plate_v, w))
            );
        }
        // Lag: r of m·a_ML shifted by k frames.
        let lags: Vec<String> = (-6i64..=6)
            .step_by(2)
            .map(|k| {
                let sh: Vec<f64> = (0..n)
                    .map(|f| {
                        let g = f as i64 + k;
                        if g >= 0 && (g as usize) < n { mal[g as usize] } else { f64::NAN }
                    })
                    .collect();
                format!("{k:+}: {:.3}", {
                    let s = stats(&pick(&sh, "all"), &pick(&plate_ml, "all"));
                    s.split(' ').nth(1).unwrap().parse::<f64>().unwrap()
                })
            })
            .collect();
        println!("  lag (frames) → r: {}", lags.join("  "));
        // Per segment: mass, own pose or lumped, share of m·a_ML.
        let model =
            body_model(mass, segments, config.kinetics.segment_table.table(), &config.kinetics.segment_mass_kg, true)
                .unwrap();
        let names: Vec<&str> = segments.iter().map(|s| s.name.as_str()).collect();
        println!("  tracked segments: {names:?}");
        let total: f64 = model.poses.iter().filter(|(_, p)| p.is_some()).map(|(id, _)| model.inertia[id].mass).sum();
        println!("  mass in the CoM {total:.1} of {mass:.1} kg");
        let all_plate = pick(&plate_ml, "all");
        for (id, p) in model.poses.iter() {
            let Some(p) = p else {
                println!("    {:<14} m {:>5.1} kg  (absent)", id.short_name(), model.inertia[id].mass);
                continue;
            };
            let own = segments.iter().any(|s| s.name == id.short_name());
            let a = accel(&p.com, rate);
            let c: Vec<f64> = a.iter().map(|a| model.inertia[id].mass * a.dot(&lat)).collect();
            let without: Vec<f64> = (0..n).map(|f| mal[f] - c[f] * mass / total).collect();
            let mean_y: f64 = {
                let v: Vec<f64> = (0..n)
                    .filter(|&f| p.valid[f])
                    .map(|f| (p.com[f] - est.com[f]).dot(&lat))
                    .filter(|x| x.is_finite())
                    .collect();
                v.iter().sum::<f64>() / v.len().max(1) as f64
            };
            let mean_z: f64 = {
                let v: Vec<f64> =
                    (0..n).filter(|&f| p.valid[f]).map(|f| p.com[f].dot(&up)).filter(|x| x.is_finite()).collect();
                v.iter().sum::<f64>() / v.len().max(1) as f64
            };
            println!(
                "    {:<14} m {:>5.1} kg {} height {:.2} m lat from CoM {:+.3} m | m·a_ML alone vs plates {} | CoM without it {}",
                id.short_name(),
                model.inertia[id].mass,
                if own { "own   " } else { "lumped" },
                mean_z,
                mean_y,
                stats(&pick(&c, "all"), &all_plate),
                stats(&pick(&without, "all"), &all_plate).split(" rms").next().unwrap()
            );
        }
    }
}

/// The estimated CoP's place along each foot (0: the heel point 0.2 foot lengths behind the ankle
/// centre, 1: the toe) against the plates' CoP projected on that line, in double support, by
/// the time fraction of the double support, for the leading and the trailing foot; and a frame
/// dump of one walk's single support (GRF_DUMP = a part of the walk's name).
#[test]
fn cop_along_the_foot_in_double_support() {
    use biomcap::body::segments::SegmentId;
    use biomcap::dynamics::Side;
    use biomcap::dynamics::body_model::segment_by_id;
    let dump = std::env::var("GRF_DUMP").ok();
    for (name, session, segments) in &sessions() {
        let config = Config::default();
        let events = gait_events(session, segments, &config).unwrap();
        let measured = measured_feet(session, segments, &config).unwrap();
        let probe = estimate_grf(session, segments, &events, &config, 70.0).unwrap();
        let mass = session
            .meta
            .subject
            .body_mass
            .unwrap_or_else(|| body_mass_from_plates(&measured, &probe, stride(&events)).unwrap());
        let est = estimate_grf(session, segments, &events, &config, mass).unwrap();
        let dirs = est.directions;
        let n = est.time.len;
        // [leading, trailing] × 3 bins of tau: (sum s_est, sum s_plate, sum sq err (m), count)
        let mut bins = [[[0.0f64; 4]; 3]; 2];
        for f in 0..n {
            let Phase::Double { leading, start, end } = est.phase[f] else { continue };
            let tau = (f - start) as f64 / (end - start).max(1) as f64;
            let b = ((tau * 3.0) as usize).min(2);
            for (k, side) in [Side::Left, Side::Right].into_iter().enumerate() {
                let (Some(e), Some(m)) = (est.feet[k][f], measured[k][f]) else { continue };
                if !est.at_cop[k][f] || m.force.dot(&dirs.up) < 50.0 {
                    continue;
                }
                let Some(mc) = m.at_centre_of_pressure(session.meta.lab.vertical, 0.0, 50.0) else { continue };
                let foot = segment_by_id(segments, SegmentId::Foot(side)).unwrap();
                let heel = foot.proximal[f] + (foot.distal[f] - foot.proximal[f]) * -0.2;
                let toe = foot.distal[f];
                let flat = |p: Vec3| p - dirs.up * p.dot(&dirs.up);
                let (h, t) = (flat(heel), flat(toe));
                let along = |p: Vec3| (flat(p) - h).dot(&(t - h)) / (t - h).norm_squared();
                let role = usize::from(side != leading);
                let slot = &mut bins[role][b];
                slot[0] += along(e.point);
                slot[1] += along(mc.point);
                slot[2] += (flat(e.point) - flat(mc.point)).dot(&dirs.forward).powi(2);
                slot[3] += 1.0;
            }
        }
        let line = |role: usize| -> String {
            (0..3)
                .map(|b| {
                    let s = bins[role][b];
                    let c = s[3].max(1.0);
                    format!(
                        "τ{b}: est {:.2} plates {:.2} AP rms {:.0} mm n {}",
                        s[0] / c,
                        s[1] / c,
                        1000.0 * (s[2] / c).sqrt(),
                        s[3]
                    )
                })
                .collect::<Vec<_>>()
                .join(" | ")
        };
        println!("{name}: CoP along the foot in double support\n  leading  {}\n  trailing {}", line(0), line(1));
        if dump.as_deref().is_some_and(|d| name.contains(d)) {
            let lat = dirs.lateral;
            let up = dirs.up;
            for f in 0..n {
                let g = |w: Option<biomcap::dynamics::Wrench>, a: Vec3| w.map_or(f64::NAN, |w| w.force.dot(&a));
                let c = est.com[f];
                println!(
                    "  f {f:>3} {:?} meas V {:>6.1} {:>6.1} ML {:>6.1} {:>6.1} | est V {:>6.1} {:>6.1} ML {:>6.1} {:>6.1} | com lat {:+.3} cop lat {:+.3} {:+.3}",
                    est.phase[f],
                    g(measured[0][f], up),
                    g(measured[1][f], up),
                    g(measured[0][f], lat),
                    g(measured[1][f], lat),
                    g(est.feet[0][f], up),
                    g(est.feet[1][f], up),
                    g(est.feet[0][f], lat),
                    g(est.feet[1][f], lat),
                    c.dot(&lat),
                    est.feet[0][f].map_or(f64::NAN, |w| w.point.dot(&lat)),
                    est.feet[1][f].map_or(f64::NAN, |w| w.point.dot(&lat)),
                );
            }
        }
    }
}

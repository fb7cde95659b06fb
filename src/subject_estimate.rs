//! Subject measurements a file does not carry, estimated from the recording itself: body mass
//! from the force plates (quiet standing in the static trial), height from the static trial's
//! markers. `process` uses them only when neither the file nor the configuration gives the
//! value, and says so in a warning (see [`crate::process::run_stages_on`]); the walk's own
//! estimate (one stance impulse per foot over the stride time) is
//! [`crate::validate::grf::body_mass_from_walk`].

use crate::session::{Axis, PointSeries, Session};
use crate::validate::grf::G;

/// Length of the quiet-standing window (s): one second, long enough to average out sway.
pub const QUIET_WINDOW_S: f64 = 1.0;

/// Below this mean vertical force (N, about 10 kg) nobody stands on the plates.
const MIN_STANDING_N: f64 = 100.0;

/// A window whose vertical force varies by more than this fraction of its mean (standard
/// deviation) is not quiet standing (stepping on or off, shifting weight).
const MAX_STANDING_SWAY: f64 = 0.05;

/// Body mass from quiet standing on the plates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuietStanding {
    /// Mean vertical force over the window / g (kg).
    pub mass_kg: f64,
    /// The steadiest window (s from the session start).
    pub start_s: f64,
    pub end_s: f64,
    /// Number of plates summed.
    pub plates: usize,
}

/// Body mass from quiet standing: the vertical force summed over every plate, averaged over
/// the steadiest [`QUIET_WINDOW_S`] (the window of least standard deviation, every sample
/// valid), divided by g. The vertical is the session's lab vertical; the force's sign is not
/// trusted (vendors differ), its magnitude is. `None` when the plates share no time base, hold
/// less than one window, or no window is quiet standing (mean ≥ 100 N, standard deviation ≤ 5 %
/// of the mean).
pub fn mass_from_quiet_standing(session: &Session) -> Option<QuietStanding> {
    let first = session.force_plates.first()?;
    let n = first.time.len;
    let rate = first.time.rate.0;
    if session.force_plates.iter().any(|p| p.time.len != n || p.time.rate.0 != rate || p.force.len() != n) {
        return None;
    }
    let w = (QUIET_WINDOW_S * rate).round() as usize;
    if !(rate.is_finite() && rate > 0.0) || w < 2 || w > n {
        return None;
    }
    let v = session.meta.lab.vertical.index();
    // Total vertical force per sample; NaN where any plate is invalid.
    let total: Vec<f64> = (0..n)
        .map(|i| {
            session.force_plates.iter().try_fold(0.0, |acc, p| {
                let f = p.force[i][v];
                (p.valid[i] && f.is_finite()).then_some(acc + f)
            })
        })
        .map(|s| s.unwrap_or(f64::NAN))
        .collect();
    let (mut s1, mut s2, mut bad) = (vec![0.0; n + 1], vec![0.0; n + 1], vec![0usize; n + 1]);
    for i in 0..n {
        let x = if total[i].is_finite() { total[i] } else { 0.0 };
        s1[i + 1] = s1[i] + x;
        s2[i + 1] = s2[i] + x * x;
        bad[i + 1] = bad[i] + usize::from(!total[i].is_finite());
    }
    let mut best: Option<(f64, usize, f64)> = None;
    for a in 0..=n - w {
        let b = a + w;
        if bad[b] != bad[a] {
            continue;
        }
        let mean = (s1[b] - s1[a]) / w as f64;
        let var = ((s2[b] - s2[a]) / w as f64 - mean * mean).max(0.0);
        let sd = var.sqrt();
        if mean.abs() < MIN_STANDING_N || sd > MAX_STANDING_SWAY * mean.abs() {
            continue;
        }
        if best.is_none_or(|(s, _, _)| sd < s) {
            best = Some((sd, a, mean.abs()));
        }
    }
    let (_, a, mean) = best?;
    let t0 = first.time.start.0 + a as f64 / rate;
    Some(QuietStanding {
        mass_kg: mean / G,
        start_s: t0,
        end_s: t0 + QUIET_WINDOW_S,
        plates: session.force_plates.len(),
    })
}

/// Which markers a height estimate came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HeightSource {
    /// A marker on the vertex (`VERTEX`, `HEADTOP`, `TOPHEAD`, `VTX`): its height + 0.01 m
    /// (the marker's radius and the hair beneath it).
    Vertex,
    /// Head-band markers (`LFHD`, `RFHD`, `LBHD`, `RBHD`, Plug-in Gait): their mean height +
    /// [`HEAD_BAND_TO_VERTEX_M`].
    HeadBand,
    /// The C7 spinous process (`C7`, `CV7`): its height / [`C7_STATURE_RATIO`].
    C7,
}

/// Vertex above the mean of the four Plug-in Gait head markers (m): the band sits at the
/// temples, 8–9 cm below the top of the head (8.1–9.0 cm on the four biomechZoo static trials
/// against their recorded height).
pub const HEAD_BAND_TO_VERTEX_M: f64 = 0.085;

/// Height of the C7 spinous process (cervicale) as a fraction of stature in standing adults
/// and adolescents (0.82–0.84 on the static trials of the biomechZoo and Schreiber–Moissenet
/// subjects against their recorded height; anthropometric tables give cervicale at about 0.84 H).
pub const C7_STATURE_RATIO: f64 = 0.836;

/// A height estimated from a static trial's markers.
#[derive(Debug, Clone, PartialEq)]
pub struct HeightEstimate {
    pub height_m: f64,
    pub source: HeightSource,
    /// The markers used, as the file names them.
    pub markers: Vec<String>,
}

impl HeightSource {
    /// How the height follows from the markers, for the warning.
    pub fn describe(self) -> String {
        match self {
            Self::Vertex => "vertex marker height + 0.01 m".into(),
            Self::HeadBand => format!("mean head-band marker height + {HEAD_BAND_TO_VERTEX_M} m"),
            Self::C7 => format!("C7 height / {C7_STATURE_RATIO}"),
        }
    }
}

/// The name of a marker with separators removed, upper case.
fn bare(name: &str) -> String {
    name.chars().filter(|c| c.is_ascii_alphanumeric()).collect::<String>().to_ascii_uppercase()
}

/// Height from a static trial's markers, standing on the floor at the lab's zero level: the
/// vertex marker, else the head band, else C7 ([`HeightSource`]), the median over frames of
/// the group's mean height. `None` without such markers, or when the lowest marker is more than
/// 0.1 m from the zero level (the floor is not there: a treadmill, an uncalibrated origin).
pub fn height_from_static(markers: &PointSeries, vertical: Axis) -> Option<HeightEstimate> {
    let (v, sign) = (vertical.index(), vertical.sign());
    let n = markers.names.len();
    let group = |want: &[&str]| -> Vec<usize> {
        (0..n).filter(|&p| want.contains(&bare(&markers.names[p]).as_str())).collect()
    };
    let median_height = |idx: &[usize]| -> Option<f64> {
        let mut per_frame: Vec<f64> = (0..markers.frames())
            .filter_map(|f| {
                let hs: Vec<f64> = idx.iter().filter_map(|&p| markers.get(f, p)).map(|x| x[v] * sign).collect();
                (!hs.is_empty() && hs.iter().all(|h| h.is_finite())).then(|| hs.iter().sum::<f64>() / hs.len() as f64)
            })
            .collect();
        if per_frame.is_empty() {
            return None;
        }
        per_frame.sort_by(f64::total_cmp);
        Some(per_frame[per_frame.len() / 2])
    };
    // The floor: the lowest marker (median over frames) must sit within 0.1 m of the zero level.
    let lowest = (0..n).filter_map(|p| median_height(&[p])).min_by(f64::total_cmp)?;
    if lowest.abs() > 0.1 {
        return None;
    }
    let choices: [(HeightSource, &[&str]); 3] = [
        (HeightSource::Vertex, &["VERTEX", "HEADTOP", "TOPHEAD", "VTX"]),
        (HeightSource::HeadBand, &["LFHD", "RFHD", "LBHD", "RBHD"]),
        (HeightSource::C7, &["C7", "CV7"]),
    ];
    for (source, names) in choices {
        let idx = group(names);
        let Some(h) = median_height(&idx) else { continue };
        let height = match source {
            HeightSource::Vertex => h + 0.01,
            HeightSource::HeadBand => h + HEAD_BAND_TO_VERTEX_M,
            HeightSource::C7 => h / C7_STATURE_RATIO,
        };
        if height.is_finite() && height > 0.5 {
            let names = idx.iter().map(|&p| markers.names[p].clone()).collect();
            return Some(HeightEstimate { height_m: height, source, markers: names });
        }
    }
    None
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::session::{ForcePlate, PointKind, TimeBase, Vec3};
    use crate::units::{Hz, Seconds};

    fn plate(force_z: Vec<f64>, rate: f64) -> ForcePlate {
        let n = force_z.len();
        ForcePlate {
            name: "1".into(),
            plate_type: 2,
            corners: None,
            time: TimeBase { start: Seconds(0.0), rate: Hz(rate), len: n },
            force: force_z.iter().map(|z| Vec3::new(0.0, 0.0, *z)).collect(),
            moment: vec![Vec3::zeros(); n],
            cop: vec![Vec3::zeros(); n],
            free_moment: vec![Vec3::zeros(); n],
            valid: vec![true; n],
            cop_valid: vec![true; n],
        }
    }

    #[test]
    fn quiet_standing_takes_the_steadiest_second() {
        // 0.5 s stepping on (ramp), 2 s of 686.5 N with sway, then stepping off.
        let rate = 1000.0;
        let mut f: Vec<f64> = (0..500).map(|i| 700.0 * i as f64 / 500.0).collect();
        f.extend((0..2000).map(|i| 686.5 + if i < 1000 { 20.0 } else { 2.0 } * (i as f64 * 0.05).sin()));
        f.extend((0..500).map(|i| 686.5 * (1.0 - i as f64 / 500.0)));
        let s = Session { force_plates: vec![plate(f, rate)], ..Session::default() };
        let q = mass_from_quiet_standing(&s).unwrap();
        assert!((q.mass_kg - 686.5 / G).abs() < 0.05, "{q:?}");
        // Inside the steady second (the first sample of stepping off still holds the full force).
        assert!(q.start_s >= 1.5 - 1e-9 && q.end_s <= 2.5 + 1.5e-3, "{q:?}");
        // Nobody on the plates, or a trial shorter than the window: no estimate.
        let empty = Session { force_plates: vec![plate(vec![3.0; 3000], rate)], ..Session::default() };
        assert_eq!(mass_from_quiet_standing(&empty), None);
        let short = Session { force_plates: vec![plate(vec![700.0; 500], rate)], ..Session::default() };
        assert_eq!(mass_from_quiet_standing(&short), None);
    }

    #[test]
    fn height_prefers_the_head_band_to_c7_and_needs_the_floor_at_zero() {
        let names: Vec<String> = ["L_FHD", "RFHD", "LBHD", "RBHD", "C7", "LHEE"].map(String::from).to_vec();
        let z = [1.60, 1.60, 1.58, 1.58, 1.45, 0.03];
        let time = TimeBase { start: Seconds(0.0), rate: Hz(100.0), len: 3 };
        let mut m = PointSeries::new_invalid(PointKind::Markers, time, names, "m");
        for f in 0..3 {
            for (p, h) in z.iter().enumerate() {
                m.values[f * 6 + p] = Vec3::new(0.1, 0.2, *h);
                m.valid[f * 6 + p] = true;
            }
        }
        let h = height_from_static(&m, Axis::PosZ).unwrap();
        assert_eq!(h.source, HeightSource::HeadBand);
        assert!((h.height_m - (1.59 + HEAD_BAND_TO_VERTEX_M)).abs() < 1e-9, "{h:?}");
        for f in 0..3 {
            for p in 0..4 {
                m.valid[f * 6 + p] = false;
            }
        }
        let h = height_from_static(&m, Axis::PosZ).unwrap();
        assert_eq!(h.source, HeightSource::C7);
        assert!((h.height_m - 1.45 / C7_STATURE_RATIO).abs() < 1e-9);
        // Every marker 0.5 m higher: the floor is not at the zero level, no estimate.
        for v in m.values.iter_mut() {
            v[2] += 0.5;
        }
        assert_eq!(height_from_static(&m, Axis::PosZ), None);
    }
}

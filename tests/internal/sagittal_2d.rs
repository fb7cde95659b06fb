//! A plain 2D sagittal reference for the ISB normative tests (`static_trial::`), computed from the
//! raw markers and plates of a session and nothing of the pipeline: no marker model, no segment
//! frames, no filter, no hip regression, no plate assignment of ours. Where our 3D curve agrees
//! with it and both lie outside the normative band, the difference is the subject's gait, not
//! our computation.
//!
//! The sagittal plane is the lab's vertical (+Z, the Schreiber–Moissenet labs) and the
//! stride's direction of travel (the heel marker's horizontal displacement between the two foot
//! strikes); the mediolateral axis `ℓ = ẑ × d̂` points to the walker's left.

use biomcap::session::{Session, Vec3};

/// A marker of `session` (by name) at time `t` (s from the session start): the nearest frame;
/// `None` when the name is absent or the sample invalid.
pub fn marker_at(session: &Session, name: &str, t: f64) -> Option<Vec3> {
    let m = session.markers()?;
    let k = m.index_of(name)?;
    let f = ((t - m.time.start.0) * m.time.rate.0).round();
    if f < 0.0 {
        return None;
    }
    m.get(f as usize, k).filter(|v| v.iter().all(|c| c.is_finite()))
}

fn mid(session: &Session, a: &str, b: &str, t: f64) -> Option<Vec3> {
    Some((marker_at(session, a, t)? + marker_at(session, b, t)?) / 2.0)
}

/// The stride's unit direction of travel in the horizontal plane (heel `{side}_FCC` from `t0` to `t1`).
pub fn travel(session: &Session, side: &str, t0: f64, t1: f64) -> Option<Vec3> {
    let d = marker_at(session, &format!("{side}_FCC"), t1)? - marker_at(session, &format!("{side}_FCC"), t0)?;
    let h = Vec3::new(d.x, d.y, 0.0);
    (h.norm() > 0.1).then(|| h / h.norm())
}

/// The 2D sagittal knee flexion angle (deg, flexion > 0) of `side` (`L`/`R`) at `t`: the angle
/// between the thigh line (greater trochanter `FTC` → mid-epicondyles) and the shank line
/// (mid-epicondyles → mid-malleoli), both projected on the plane of `travel` and the vertical.
/// The trochanter stands in for the hip centre, so no hip regression enters.
pub fn knee_angle_2d(session: &Session, side: &str, d: Vec3, t: f64) -> Option<f64> {
    let n = |s: &str| format!("{side}_{s}");
    let knee = mid(session, &n("FLE"), &n("FME"), t)?;
    let ankle = mid(session, &n("FAL"), &n("TAM"), t)?;
    let troch = marker_at(session, &n("FTC"), t)?;
    let plane = |v: Vec3| (v.dot(&d), v.z);
    let (ux, uz) = plane(knee - troch);
    let (vx, vz) = plane(ankle - knee);
    // Thigh and shank both point down; flexion turns the shank backwards (against `d`), a
    // negative turn from the thigh line in the (d, z) plane.
    Some(-(ux * vz - uz * vx).atan2(ux * vx + uz * vz).to_degrees())
}

/// The plate under the foot of `side` over the stride `t0`–`t1`: the plate with a vertical
/// force above 20 N in the stride whose centre of pressure lies nearest, on average, the foot's
/// mid-foot point (heel `FCC` and the 2nd metatarsal head `FM2`); its index and first loaded
/// time (s), for comparing with the file's foot-strike event.
pub fn plate_under(session: &Session, side: &str, t0: f64, t1: f64) -> Option<(usize, f64)> {
    let mut best: Option<(f64, usize, f64)> = None;
    for (i, p) in session.force_plates.iter().enumerate() {
        let (mut sum, mut n, mut first) = (0.0, 0usize, None);
        for j in 0..p.time.len {
            let t = p.time.start.0 + j as f64 / p.time.rate.0;
            if t < t0 - 0.05 || t > t1 || !p.cop_valid[j] || p.force[j].z < 20.0 {
                continue;
            }
            first.get_or_insert(t);
            if let Some(foot) = mid(session, &format!("{side}_FCC"), &format!("{side}_FM2"), t) {
                let c = p.cop[j];
                sum += ((c.x - foot.x).powi(2) + (c.y - foot.y).powi(2)).sqrt();
                n += 1;
            }
        }
        if n > 20 {
            let mean = sum / n as f64;
            if best.is_none_or(|b| mean < b.0)
                && let Some(f) = first
            {
                best = Some((mean, i, f));
            }
        }
    }
    best.filter(|b| b.0 < 0.15).map(|b| (b.1, b.2))
}

/// The quasi-static 2D sagittal moments (N·m) of the ground reaction of plate `plate` about the
/// knee (mid-epicondyles) and the ankle (mid-malleoli) of `side` at `t`, internal (what the
/// muscles must oppose), in Plug-in Gait's signs: knee extensor > 0, ankle plantarflexor > 0.
/// Segment weights and inertia are left out (a few per cent of the stance moments); `None` where
/// the plate's centre of pressure is unknown or its vertical force below 20 N.
pub fn stance_moments_2d(session: &Session, side: &str, plate: usize, d: Vec3, t: f64) -> Option<(f64, f64)> {
    let p = session.force_plates.get(plate)?;
    let j = ((t - p.time.start.0) * p.time.rate.0).round();
    if j < 0.0 {
        return None;
    }
    let j = j as usize;
    if j >= p.time.len || !p.cop_valid[j] || p.force[j].z < 20.0 {
        return None;
    }
    let (f, c) = (p.force[j], p.cop[j]);
    let n = |s: &str| format!("{side}_{s}");
    let knee = mid(session, &n("FLE"), &n("FME"), t)?;
    let ankle = mid(session, &n("FAL"), &n("TAM"), t)?;
    let left = Vec3::z().cross(&d);
    // The ground reaction's moment about the joint along the left axis: with the foot on the
    // ground it equals the internal knee extensor moment and the internal ankle dorsiflexor one
    // (less the neglected segment terms), hence the ankle's minus.
    let about = |jc: Vec3| (c - jc).cross(&f).dot(&left);
    Some((about(knee), -about(ankle)))
}

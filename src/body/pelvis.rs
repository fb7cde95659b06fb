//! The anatomical pelvis frame of the ASIS–PSIS plane, from markers named as any lab names them.
//!
//! One definition for every user: the Plug-in Gait / ISB pelvis that the `pig` and `isb` output
//! conventions measure the hip against ([`crate::conventions::pelvis_tilt_rad`]) and the
//! Rajagopal model's pelvis ([`crate::muscle::coordinates::model_pelvis`], this frame as it is). The landmarks are found through [`crate::body::landmark_names`], so
//! `LASI`/`RASI`/`LPSI`/`RPSI`/`SACR` (Plug-in Gait), `L_IAS`/`R_IAS`/`L_IPS`/`R_IPS` (ISB) and the
//! OpenSim example names all give the same frame.
//!
//! Axes (Wu et al. 2002 pelvis, lab units): x anterior, from the mid-PSIS (or the single sacral
//! marker) towards the mid-ASIS, projected onto the plane normal to z; y up (z × x); z from the
//! left ASIS to the right ASIS. The ASIS and the back point lie in its x–z plane.

use nalgebra::Matrix3;

use crate::body::landmark_names::{Landmark, parse};
use crate::body::segments::Side;
use crate::session::{PointSeries, Vec3};

/// Lab-from-pelvis rotations of the ASIS–PSIS frame (module doc), one per marker frame, `None`
/// where a marker it needs is missing.
#[derive(Debug, Clone, PartialEq)]
pub struct AsisPsisPelvis {
    pub rotation: Vec<Option<Matrix3<f64>>>,
    /// The marker names used, in order: left ASIS, right ASIS, then the PSIS pair or the sacrum.
    pub markers: Vec<String>,
}

/// The index of the one marker of `markers` that denotes `landmark` on `side` (`None` if none or
/// several do).
fn find(markers: &PointSeries, side: Option<Side>, landmark: Landmark) -> Option<usize> {
    let mut hits = markers.names.iter().enumerate().filter(|(_, n)| parse(n) == Some((side, landmark)));
    match (hits.next(), hits.next()) {
        (Some((k, _)), None) => Some(k),
        _ => None,
    }
}

/// The ASIS–PSIS pelvis frame of `markers`: `None` when they lack either ASIS, or both a PSIS
/// pair and a single sacral marker (the PSIS pair is used when both are named).
pub fn asis_psis_pelvis(markers: &PointSeries) -> Option<AsisPsisPelvis> {
    let asis = [find(markers, Some(Side::Left), Landmark::Asis)?, find(markers, Some(Side::Right), Landmark::Asis)?];
    let back: Vec<usize> =
        match (find(markers, Some(Side::Left), Landmark::Psis), find(markers, Some(Side::Right), Landmark::Psis)) {
            (Some(l), Some(r)) => vec![l, r],
            _ => vec![find(markers, None, Landmark::Sacrum)?],
        };
    let rotation = (0..markers.time.len)
        .map(|f| {
            let la = markers.get(f, asis[0])?;
            let ra = markers.get(f, asis[1])?;
            let mut b = Vec3::zeros();
            for k in &back {
                b += markers.get(f, *k)?;
            }
            b /= back.len() as f64;
            let z = (ra - la).try_normalize(1e-9)?;
            let forward = 0.5 * (la + ra) - b;
            let x = (forward - z * z.dot(&forward)).try_normalize(1e-9)?;
            let y = z.cross(&x);
            Some(Matrix3::from_columns(&[x, y, z]))
        })
        .collect();
    let markers = asis.iter().chain(&back).map(|k| markers.names[*k].clone()).collect();
    Some(AsisPsisPelvis { rotation, markers })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::PointKind;
    use crate::units::{Hz, Seconds};
    use nalgebra::{Rotation3, Vector3};

    fn pelvis_markers(names: [&str; 4], tilt: f64) -> PointSeries {
        let time = crate::session::TimeBase::new(Hz(100.0), Seconds(0.0), 1);
        let names: Vec<String> = names.iter().map(|s| s.to_string()).collect();
        let mut m = PointSeries::new_invalid(PointKind::Markers, time, names, "m");
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), tilt);
        let local = [
            Vec3::new(0.0, 0.0, -0.12),
            Vec3::new(0.0, 0.0, 0.12),
            Vec3::new(-0.16, 0.0, -0.04),
            Vec3::new(-0.16, 0.0, 0.04),
        ];
        for (k, p) in local.iter().enumerate() {
            m.values[k] = r * p;
            m.valid[k] = true;
        }
        m
    }

    #[test]
    fn isb_and_plug_in_gait_names_give_the_same_frame() {
        let tilt = -0.2;
        let expect = *Rotation3::from_axis_angle(&Vector3::z_axis(), tilt).matrix();
        for names in [["LASI", "RASI", "LPSI", "RPSI"], ["L_IAS", "R_IAS", "L_IPS", "R_IPS"]] {
            let p = asis_psis_pelvis(&pelvis_markers(names, tilt)).unwrap();
            assert_eq!(p.markers, names);
            assert!((p.rotation[0].unwrap() - expect).norm() < 1e-12, "{names:?}");
        }
        assert!(asis_psis_pelvis(&pelvis_markers(["LASI", "RASX", "LPSI", "RPSI"], 0.0)).is_none());
    }
}

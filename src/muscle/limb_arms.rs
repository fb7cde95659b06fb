//! Per-frame sagittal moment arms of a limb model's six muscles from the model geometry
//! (issue 14): what stage `muscles` shares the joint moments with, so that the forces it
//! produces and the Hill inverse of stage `activation` read the same paths.
//!
//! For one of our muscles made of model heads ([`crate::muscle::heads`]) the arm at a joint of
//! the limb is the F_max-weighted mean of its heads' arms `r = −∂l_MT/∂q` about that joint's
//! flexion coordinate (the activation stage shares a muscle's force among its heads in
//! proportion to F_max, so `Σ_h (F_max,h / Σ F_max) r_h` is the arm of the lumped force), each
//! scaled by the head's length ratio to the subject. Signs follow [`crate::muscle::params`]
//! (positive: tension increases our joint coordinate — hip flexion, knee extension, ankle
//! dorsiflexion, shoulder elevation, elbow flexion): the model's `knee_angle` is knee flexion, so
//! its arms change sign ([`crate::muscle::heads::coordinate_source`]). A head's arms about
//! coordinates outside the limb's sagittal plane (hip adduction, rotation) are not used.
//!
//! Muscles the models lack (Da, Dp, the placeholder E5) keep their constant table arms. A frame
//! whose coordinates are unknown or outside a polynomial's fitted range has no arms (never
//! extrapolated): the stage leaves its forces invalid.

use crate::body::segments::Side;
use crate::muscle::coordinates::{ModelCoordinates, sided};
use crate::muscle::geometry::Evaluation;
use crate::muscle::heads::{ScaledHead, coordinate_source};
use crate::muscle::params::Joint;
use crate::session::TimeBase;
use crate::signal::FilterError;

/// Where one muscle's arms come from.
#[derive(Debug, Clone, Copy)]
pub enum ArmSource<'a> {
    /// The model heads behind it (scaled to the subject).
    Model(&'a [ScaledHead]),
    /// Constant signed arms (m) at the limb's two joints [P, Q].
    Constant([f64; 2]),
}

/// The six muscles' arms per frame and why frames have none.
#[derive(Debug, Clone, PartialEq)]
pub struct LimbArms {
    /// Per frame, signed arms (m) at [P, Q] of the muscles in channel order (f1, e1, …, e3);
    /// `None` where a coordinate is unknown or outside a fitted range.
    pub arms: Vec<Option<[[f64; 2]; 6]>>,
    /// Frames with a coordinate unknown (NaN).
    pub unknown: usize,
    /// Frames with a coordinate outside a polynomial's fitted range.
    pub out_of_range: usize,
    /// Model coordinates the muscles need that the session does not have (every frame invalid).
    pub missing: Vec<String>,
}

/// One head ready to evaluate: its coordinate series and, per limb joint, which of its
/// coordinates is that joint's flexion and the sign that turns the model's arm into ours.
struct HeadSeries<'a> {
    head: &'a ScaledHead,
    coordinates: Vec<Vec<f64>>,
    joint_coordinate: [Option<(usize, f64)>; 2],
    weight: f64,
}

/// The arms of the six muscles `sources` of a limb with joints `joints` [P, Q] on `side`, at
/// every frame of `time`, from the model coordinates `model`.
pub fn limb_arms(
    sources: &[ArmSource; 6],
    joints: [Joint; 2],
    side: Side,
    model: &ModelCoordinates,
    time: TimeBase,
) -> Result<LimbArms, FilterError> {
    let n = time.len;
    let mut missing = Vec::new();
    let mut muscles: Vec<Result<Vec<HeadSeries>, [f64; 2]>> = Vec::with_capacity(6);
    for source in sources {
        match source {
            ArmSource::Constant(a) => muscles.push(Err(*a)),
            ArmSource::Model(heads) => {
                let total: f64 = heads.iter().map(ScaledHead::f_max).sum();
                let mut series = Vec::with_capacity(heads.len());
                for head in heads.iter() {
                    let mut coordinates = Vec::with_capacity(head.muscle.coordinates.len());
                    let mut joint_coordinate = [None; 2];
                    for (j, c) in head.muscle.coordinates.iter().enumerate() {
                        let name = sided(c, side);
                        match model.on(&name, time)? {
                            Some(v) => coordinates.push(v),
                            None => {
                                if !missing.contains(&name) {
                                    missing.push(name);
                                }
                                coordinates.push(vec![f64::NAN; n]);
                            }
                        }
                        if let Some(s) = coordinate_source(c).filter(|s| s.component == 0) {
                            for (k, joint) in joints.iter().enumerate() {
                                if s.joint == *joint {
                                    let sign = if side == Side::Left { s.sign_left } else { s.sign_right };
                                    joint_coordinate[k] = Some((j, sign));
                                }
                            }
                        }
                    }
                    series.push(HeadSeries { head, coordinates, joint_coordinate, weight: head.f_max() / total });
                }
                muscles.push(Ok(series));
            }
        }
    }
    let mut out = LimbArms { arms: Vec::with_capacity(n), unknown: 0, out_of_range: 0, missing };
    let mut q = Vec::new();
    let mut r = Vec::new();
    for f in 0..n {
        let mut frame = [[0.0; 2]; 6];
        let mut status = Ok(());
        'muscles: for (arms, m) in frame.iter_mut().zip(&muscles) {
            let heads = match m {
                Err(constant) => {
                    *arms = *constant;
                    continue;
                }
                Ok(h) => h,
            };
            for h in heads {
                q.clear();
                q.extend(h.coordinates.iter().map(|c| c.get(f).copied().unwrap_or(f64::NAN)));
                r.resize(q.len(), 0.0);
                match h.head.muscle.evaluate(&q, &mut r) {
                    Evaluation::Length(_) => {
                        for (a, jc) in arms.iter_mut().zip(&h.joint_coordinate) {
                            if let Some((j, sign)) = jc {
                                *a += h.weight * h.head.length_scale * sign * r[*j];
                            }
                        }
                    }
                    Evaluation::OutOfRange { coordinate } => {
                        status = Err(q[coordinate].is_finite());
                        break 'muscles;
                    }
                }
            }
        }
        match status {
            Ok(()) => out.arms.push(Some(frame)),
            Err(out_of_range) => {
                if out_of_range {
                    out.out_of_range += 1;
                } else {
                    out.unknown += 1;
                }
                out.arms.push(None);
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::muscle::geometry::GeometryTable;
    use crate::units::{Hz, Seconds};

    fn head(table: &GeometryTable, name: &str, scale: f64) -> ScaledHead {
        ScaledHead {
            muscle: table.muscle(name).unwrap().clone(),
            length_scale: scale,
            force_scale: 1.0,
            table_file: table.file.clone(),
            passive: crate::muscle::curves::PassiveCurve::Millard2012,
            tendon: crate::muscle::curves::TendonCurve::Millard2012,
            active: crate::muscle::curves::ActiveCurve::Millard2012,
        }
    }

    #[test]
    fn lumped_arms_are_the_weighted_scaled_head_arms_with_our_signs() {
        let table = GeometryTable::rajagopal2016().unwrap();
        let time = TimeBase::new(Hz(100.0), Seconds(0.0), 3);
        let knee = [0.2, 0.8, f64::NAN];
        let model = ModelCoordinates {
            time,
            names: vec!["knee_angle_l".into()],
            values: vec![knee.to_vec()],
            notes: Vec::new(),
        };
        let vas = [head(&table, "vaslat_r", 1.1), head(&table, "vasmed_r", 1.1)];
        let sources = [
            ArmSource::Constant([0.01, 0.0]),
            ArmSource::Constant([-0.01, 0.0]),
            ArmSource::Constant([0.0, -0.02]),
            ArmSource::Model(&vas),
            ArmSource::Constant([0.0, 0.0]),
            ArmSource::Constant([0.0, 0.0]),
        ];
        let out = limb_arms(&sources, [Joint::Hip, Joint::Knee], Side::Left, &model, time).unwrap();
        assert_eq!((out.unknown, out.out_of_range), (1, 0));
        assert!(out.missing.is_empty());
        for (f, q) in knee.iter().enumerate().take(2) {
            let a = out.arms[f].unwrap();
            let total = vas[0].f_max() + vas[1].f_max();
            let mut expect = 0.0;
            for h in &vas {
                let mut r = [0.0];
                h.muscle.evaluate(&[*q], &mut r);
                expect += h.f_max() / total * 1.1 * -r[0];
            }
            assert!((a[3][1] - expect).abs() < 1e-15, "{} vs {expect}", a[3][1]);
            // The vasti extend the knee: positive in our convention.
            assert!(a[3][1] > 0.02 && a[3][0] == 0.0, "{:?}", a[3]);
            assert_eq!(a[0], [0.01, 0.0]);
        }
        assert_eq!(out.arms[2], None);
        assert_eq!(out.unknown, 1);
        // Outside the fitted range (knee hyperextended): no arms, counted.
        let model = ModelCoordinates { values: vec![vec![-0.3, 0.1, 0.1]], ..model };
        let out = limb_arms(&sources, [Joint::Hip, Joint::Knee], Side::Left, &model, time).unwrap();
        assert_eq!((out.arms[0], out.out_of_range), (None, 1));
        // A coordinate the session lacks: named, every frame invalid.
        let model = ModelCoordinates { names: vec!["knee_angle_r".into()], ..model };
        let out = limb_arms(&sources, [Joint::Hip, Joint::Knee], Side::Left, &model, time).unwrap();
        assert_eq!(out.missing, vec!["knee_angle_l".to_string()]);
        assert!(out.arms.iter().all(Option::is_none));
    }
}

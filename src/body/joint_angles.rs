//! Joint angles from segment frames: the rotation of the distal segment relative to the
//! proximal one, as Cardan angles in the order flexion (about the lateral axis z), then
//! ab/adduction (about the anterior axis x), then axial rotation (about the long axis y) — the
//! ISB/Grood–Suntay ordering expressed in our segment axes (x forward, y proximal, z right).
//! Signs follow the right-hand rule about those axes on both sides (no left/right mirroring), so
//! a left-side adduction reads with the opposite sign of a right-side one.

use nalgebra::Matrix3;

/// Cardan angles (rad) of `relative = proximalᵀ · distal` decomposed as Rz(a)·Rx(b)·Ry(c):
/// returns (a, b, c) = (flexion, ab/adduction, axial rotation). `None` for non-finite input.
pub fn cardan_zxy(relative: &Matrix3<f64>) -> Option<(f64, f64, f64)> {
    if !relative.iter().all(|x| x.is_finite()) {
        return None;
    }
    let b = relative[(2, 1)].clamp(-1.0, 1.0).asin();
    let a = (-relative[(0, 1)]).atan2(relative[(1, 1)]);
    let c = (-relative[(2, 0)]).atan2(relative[(2, 2)]);
    Some((a, b, c))
}

/// The relative rotation of `distal` in `proximal` (both lab-from-segment).
pub fn relative(proximal: &Matrix3<f64>, distal: &Matrix3<f64>) -> Matrix3<f64> {
    proximal.transpose() * distal
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Rotation3, Vector3};

    #[test]
    fn recovers_composed_angles() {
        let (a, b, c) = (0.7, -0.3, 0.25);
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), a)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), b)
            * Rotation3::from_axis_angle(&Vector3::y_axis(), c);
        let prox = Rotation3::from_axis_angle(&Vector3::y_axis(), 1.1);
        let dist = prox * r;
        let (x, y, z) = cardan_zxy(&relative(prox.matrix(), dist.matrix())).unwrap();
        assert!((x - a).abs() < 1e-12 && (y - b).abs() < 1e-12 && (z - c).abs() < 1e-12);
        assert_eq!(cardan_zxy(&Matrix3::from_element(f64::NAN)), None);
    }
}

//! The horizontal acceleration a tilt implies (beyond the paper): thrust along the body z axis
//! with its vertical component holding the weight, less linear drag. The localizer predicts
//! with it, and the integrity failsafe reckons with it.

use crate::scan::{level_from_body, mat_vec};

const G: f64 = 9.80665;

/// Acceleration in the map frame of an airframe at `roll`, `pitch` (FLU, radians) and heading
/// `psi`, flying at `vel` with drag `drag_per_s` (1/s); zero beyond 60 degrees of tilt, where
/// the model means nothing.
pub fn tilt_acceleration(
    roll: f64,
    pitch: f64,
    psi: f64,
    vel: [f64; 2],
    drag_per_s: f64,
) -> [f64; 2] {
    // Body z in the level frame (FLU, yaw-free).
    let bz = mat_vec(&level_from_body(roll, pitch), [0.0, 0.0, 1.0]);
    if bz[2] < 0.5 {
        return [0.0; 2];
    }
    let (ax, ay) = (G * bz[0] / bz[2], G * bz[1] / bz[2]);
    let (s, c) = psi.sin_cos();
    [
        c * ax - s * ay - drag_per_s * vel[0],
        s * ax + c * ay - drag_per_s * vel[1],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Level: no acceleration but the drag; pitched nose down at heading 90 degrees: along +y.
    #[test]
    fn level_drags_and_a_tilt_accelerates_along_the_heading() {
        assert_eq!(
            tilt_acceleration(0.0, 0.0, 0.0, [1.0, 0.0], 0.3),
            [-0.3, 0.0]
        );
        let a = tilt_acceleration(0.0, 0.1, std::f64::consts::FRAC_PI_2, [0.0; 2], 0.0);
        assert!(
            a[0].abs() < 1e-9 && (a[1].abs() - G * 0.1f64.tan()).abs() < 1e-9,
            "{a:?}"
        );
        assert_eq!(tilt_acceleration(0.0, 1.2, 0.0, [0.0; 2], 0.3), [0.0; 2]);
    }
}

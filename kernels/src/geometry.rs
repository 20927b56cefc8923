//! A scan's beams in the world: the vehicle's pose at each beam's time interpolated from its
//! recent history (`np.interp` per column, the yaw wrapped as `pose_at` does), the attitude as
//! a rotation (`harness/frames.py` `rpy_matrices`), the beam's direction rotated into the world
//! and the scanner's origin (`harness/raycast.py` `ScannerView.rays`). The same IEEE operations
//! in the same order as numpy's on this machine: `np.interp` with plain arithmetic (no fused
//! multiply-add), libm's sin and cos, and `einsum("nij,nj->ni")` summing a row's products as
//! ((0 + r0 b0) + r2 b2) + r1 b1 (tests/world/test_beam_geometry.py checks all three).

use crate::pymath::wrap_pi;

/// Columns of a history row: t, x, y, z, roll, pitch, yaw (emulators/pixhawk/vehicle.py).
const COLS: usize = 7;

/// `np.interp(x, xp, fp)` at one `x` for every column of `rows` (xp the first column, strictly
/// increasing, at least two rows): the six values, x through yaw.
fn interp_row(rows: &[f64], x: f64) -> [f64; 6] {
    let n = rows.len() / COLS;
    let xp = |i: usize| rows[i * COLS];
    let fp = |i: usize, c: usize| rows[i * COLS + c];
    let mut out = [0.0; 6];
    if x.is_nan() {
        return [x; 6];
    }
    // numpy's binary_search_with_guess: the largest j with xp[j] <= x, or the ends.
    let j = if x > xp(n - 1) {
        n
    } else if x < xp(0) {
        return std::array::from_fn(|c| fp(0, c + 1));
    } else {
        let (mut lo, mut hi) = (0, n); // xp[lo] <= x < xp[hi] (hi = n: beyond)
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if xp(mid) <= x {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    };
    for (c, v) in out.iter_mut().enumerate() {
        let c = c + 1;
        *v = if j >= n - 1 {
            fp(n - 1, c)
        } else if xp(j) == x {
            fp(j, c)
        } else {
            let slope = (fp(j + 1, c) - fp(j, c)) / (xp(j + 1) - xp(j));
            let r = slope * (x - xp(j)) + fp(j, c);
            if r.is_nan() {
                let r2 = slope * (x - xp(j + 1)) + fp(j + 1, c);
                if r2.is_nan() && fp(j, c) == fp(j + 1, c) {
                    fp(j, c)
                } else {
                    r2
                }
            } else {
                r
            }
        };
    }
    out
}

/// Rz(yaw) Ry(pitch) Rx(roll) as `rpy_matrices` builds it.
fn rotation(roll: f64, pitch: f64, yaw: f64) -> [[f64; 3]; 3] {
    let (cr, sr) = (roll.cos(), roll.sin());
    let (cp, sp) = (pitch.cos(), pitch.sin());
    let (cy, sy) = (yaw.cos(), yaw.sin());
    [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
}

/// Origin and direction of one beam: `beam` its direction in the body frame, the scanner at
/// height `mount_z` on the body's vertical axis, `rows` the history around `t`.
pub fn beam(rows: &[f64], t: f64, beam: [f64; 3], mount_z: f64) -> ([f64; 3], [f64; 3]) {
    let [x, y, z, roll, pitch, yaw] = interp_row(rows, t);
    let r = rotation(roll, pitch, wrap_pi(yaw));
    let dir = |i: usize| ((0.0 + r[i][0] * beam[0]) + r[i][2] * beam[2]) + r[i][1] * beam[1];
    let lever = |i: usize| (r[i][0] * 0.0 + r[i][1] * 0.0) + r[i][2] * mount_z;
    (
        [x + lever(0), y + lever(1), z + lever(2)],
        [dir(0), dir(1), dir(2)],
    )
}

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

/// The history as `np.interp` reads it, for one beam time after another: the slope of each
/// segment and column computed once, as numpy does when there are more times than rows (the
/// same expression, so the same figure), and the segment found from the previous one when the
/// times increase (a scan's do), by halving otherwise.
pub struct Track<'a> {
    rows: &'a [f64],
    n: usize,
    slopes: Vec<[f64; 6]>,
    guess: usize,
}

impl<'a> Track<'a> {
    /// `rows`: (n, 7), the first column strictly increasing, n >= 2.
    pub fn new(rows: &'a [f64]) -> Track<'a> {
        let n = rows.len() / COLS;
        let slopes = (0..n - 1)
            .map(|j| {
                let (a, b) = (&rows[j * COLS..(j + 1) * COLS], &rows[(j + 1) * COLS..]);
                std::array::from_fn(|c| (b[c + 1] - a[c + 1]) / (b[0] - a[0]))
            })
            .collect();
        Track {
            rows,
            n,
            slopes,
            guess: 0,
        }
    }

    fn xp(&self, i: usize) -> f64 {
        self.rows[i * COLS]
    }

    fn fp(&self, i: usize, c: usize) -> f64 {
        self.rows[i * COLS + c]
    }

    /// numpy's binary_search_with_guess for `xp[0] <= x <= xp[n - 1]`: the largest j with
    /// xp[j] <= x.
    fn segment(&mut self, x: f64) -> usize {
        let mut j = self.guess;
        if self.xp(j) <= x {
            while j + 1 < self.n && self.xp(j + 1) <= x {
                j += 1;
            }
        } else {
            let (mut lo, mut hi) = (0, self.n); // xp[lo] <= x < xp[hi] (hi = n: beyond)
            while hi - lo > 1 {
                let mid = (lo + hi) / 2;
                if self.xp(mid) <= x {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            j = lo;
        }
        self.guess = j;
        j
    }

    /// `np.interp(x, xp, fp)` at one `x` for every column (xp the first): x through yaw.
    pub fn at(&mut self, x: f64) -> [f64; 6] {
        let n = self.n;
        if x.is_nan() {
            return [x; 6];
        }
        if x < self.xp(0) {
            return std::array::from_fn(|c| self.fp(0, c + 1));
        }
        let j = if x > self.xp(n - 1) {
            n
        } else {
            self.segment(x)
        };
        std::array::from_fn(|c| {
            let c = c + 1;
            if j >= n - 1 {
                self.fp(n - 1, c)
            } else if self.xp(j) == x {
                self.fp(j, c)
            } else {
                let slope = self.slopes[j][c - 1];
                let r = slope * (x - self.xp(j)) + self.fp(j, c);
                if r.is_nan() {
                    let r2 = slope * (x - self.xp(j + 1)) + self.fp(j + 1, c);
                    if r2.is_nan() && self.fp(j, c) == self.fp(j + 1, c) {
                        self.fp(j, c)
                    } else {
                        r2
                    }
                } else {
                    r
                }
            }
        })
    }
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
/// height `mount_z` on the body's vertical axis, `track` the history around `t`.
pub fn beam(track: &mut Track, t: f64, beam: [f64; 3], mount_z: f64) -> ([f64; 3], [f64; 3]) {
    let [x, y, z, roll, pitch, yaw] = track.at(t);
    let r = rotation(roll, pitch, wrap_pi(yaw));
    let dir = |i: usize| ((0.0 + r[i][0] * beam[0]) + r[i][2] * beam[2]) + r[i][1] * beam[1];
    let lever = |i: usize| (r[i][0] * 0.0 + r[i][1] * 0.0) + r[i][2] * mount_z;
    (
        [x + lever(0), y + lever(1), z + lever(2)],
        [dir(0), dir(1), dir(2)],
    )
}

//! The horizontal velocity (beyond the paper): a Kalman filter on position and velocity, driven
//! by the tilt's acceleration and corrected by each frame's position along the directions its
//! matches observed.
//!
//! The paper differences positions. A low-pass of differenced positions with a time constant
//! has a noise that grows with the frame rate: at 40 Hz a few centimetres of position noise are
//! a few tenths of a m/s, and where the walls leave an axis unobserved (a corridor's far end wall
//! leaving the scan plane as the vehicle tilts to accelerate) that velocity is flown on, and its
//! error becomes a position error that frame-to-keyframe odometry never takes back (0.55 m along
//! the sweep's corridor at 40 Hz). A Kalman filter weighs each position by what it is worth
//! against the acceleration model: more frames a second average more noise away, and an axis
//! observed again after a stretch on the prediction alone corrects velocity by what the stretch
//! has built up, not by one frame's difference.

use crate::config::Config;

/// State `[x, y, vx, vy]` (map frame) and its covariance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct VelocityFilter {
    x: [f64; 4],
    p: [[f64; 4]; 4],
    /// Standard deviation of the acceleration model's error, m/s^2.
    accel_sigma: f64,
    /// Standard deviation of a frame's position along an observed direction, metres.
    position_sigma: f64,
    /// Standard deviation of the velocity a reset leaves, m/s.
    reset_velocity_sigma: f64,
}

impl VelocityFilter {
    pub(super) fn new(cfg: &Config) -> Self {
        let mut f = VelocityFilter {
            x: [0.0; 4],
            p: [[0.0; 4]; 4],
            accel_sigma: cfg.velocity_accel_sigma_mps2,
            position_sigma: cfg.velocity_position_sigma_m,
            reset_velocity_sigma: cfg.dead_reckon_velocity_sigma_mps,
        };
        f.reset([0.0; 2], [0.0; 2], 0.0);
        f
    }

    pub(super) fn velocity(&self) -> [f64; 2] {
        [self.x[2], self.x[3]]
    }

    /// Start again at `pos` with `vel`, the position uncertain by `pos_sigma` metres (a
    /// dead-reckoned pose) and the velocity by the reset's sigma.
    pub(super) fn reset(&mut self, pos: [f64; 2], vel: [f64; 2], pos_sigma: f64) {
        self.x = [pos[0], pos[1], vel[0], vel[1]];
        self.p = [[0.0; 4]; 4];
        let sp = pos_sigma.max(self.position_sigma);
        let sv = self.reset_velocity_sigma;
        self.p[0][0] = sp * sp;
        self.p[1][1] = sp * sp;
        self.p[2][2] = sv * sv;
        self.p[3][3] = sv * sv;
    }

    /// Advance by `dt` under the acceleration `acc` (map frame).
    pub(super) fn predict(&mut self, acc: [f64; 2], dt: f64) {
        if dt <= 0.0 {
            return;
        }
        for (i, a) in acc.iter().enumerate() {
            self.x[i] += self.x[i + 2] * dt + 0.5 * a * dt * dt;
            self.x[i + 2] += a * dt;
        }
        // P = F P F' + Q, F = [[I, dt I], [0, I]], Q of white acceleration noise per axis.
        let f: [[f64; 4]; 4] = std::array::from_fn(|r| {
            std::array::from_fn(|c| match (r, c) {
                _ if r == c => 1.0,
                (0, 2) | (1, 3) => dt,
                _ => 0.0,
            })
        });
        let fp = mul(&f, &self.p);
        let mut n = mul_transposed(&fp, &f);
        let q = self.accel_sigma * self.accel_sigma;
        for i in 0..2 {
            n[i][i] += q * dt.powi(4) / 4.0;
            n[i][i + 2] += q * dt.powi(3) / 2.0;
            n[i + 2][i] += q * dt.powi(3) / 2.0;
            n[i + 2][i + 2] += q * dt * dt;
        }
        self.p = n;
    }

    /// Correct with the measured position `z` along the unit direction `e`.
    pub(super) fn observe(&mut self, z: [f64; 2], e: [f64; 2]) {
        // h = [e, 0, 0]: P h' and h P h' read the position columns only.
        let ph: [f64; 4] = std::array::from_fn(|r| self.p[r][0] * e[0] + self.p[r][1] * e[1]);
        let s = e[0] * ph[0] + e[1] * ph[1] + self.position_sigma.powi(2);
        if s <= 0.0 || !s.is_finite() {
            return;
        }
        let innovation = e[0] * (z[0] - self.x[0]) + e[1] * (z[1] - self.x[1]);
        for (r, row) in self.p.iter_mut().enumerate() {
            let k = ph[r] / s;
            self.x[r] += k * innovation;
            for (v, phc) in row.iter_mut().zip(ph) {
                *v -= k * phc;
            }
        }
    }

    /// Correct with a frame's position: both directions when both were observed, only `axis`
    /// when one was, none otherwise.
    pub(super) fn observe_frame(&mut self, z: [f64; 2], observed: usize, axis: [f64; 2]) {
        match observed {
            2 => {
                self.observe(z, [1.0, 0.0]);
                self.observe(z, [0.0, 1.0]);
            }
            1 => self.observe(z, axis),
            _ => {}
        }
    }
}

/// `a b`.
fn mul(a: &[[f64; 4]; 4], b: &[[f64; 4]; 4]) -> [[f64; 4]; 4] {
    std::array::from_fn(|r| std::array::from_fn(|c| (0..4).map(|k| a[r][k] * b[k][c]).sum()))
}

/// `a b'`.
fn mul_transposed(a: &[[f64; 4]; 4], b: &[[f64; 4]; 4]) -> [[f64; 4]; 4] {
    std::array::from_fn(|r| std::array::from_fn(|c| (0..4).map(|k| a[r][k] * b[c][k]).sum()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn filter() -> VelocityFilter {
        VelocityFilter::new(&Config::default())
    }

    /// Positions of a vehicle at 1 m/s with alternating +-3 cm of noise: the velocity settles
    /// near 1 m/s, and its noise is smaller at 40 Hz than at 10 Hz (more frames average more).
    #[test]
    fn velocity_noise_falls_with_the_frame_rate() {
        let spread = |hz: f64| {
            let dt = 1.0 / hz;
            let mut f = filter();
            let mut worst: f64 = 0.0;
            for k in 0..(10.0 * hz) as usize {
                let t = k as f64 * dt;
                let noise = if k % 2 == 0 { 0.03 } else { -0.03 };
                f.predict([0.0; 2], dt);
                f.observe_frame([t + noise, 0.0], 2, [1.0, 0.0]);
                if t > 3.0 {
                    worst = worst.max((f.velocity()[0] - 1.0).abs());
                }
            }
            worst
        };
        let (at10, at40) = (spread(10.0), spread(40.0));
        assert!(at40 < 0.1, "40 Hz velocity error {at40}");
        assert!(at40 < at10, "40 Hz {at40} vs 10 Hz {at10}");
    }

    /// An axis unobserved for a stretch, then observed 0.3 m from the prediction: the velocity
    /// takes the error as built up over the stretch (0.3 m over 1 s), not over one frame.
    #[test]
    fn a_stretch_on_the_prediction_corrects_by_what_it_built_up() {
        let dt = 0.025;
        let mut f = filter();
        for k in 0..200 {
            f.predict([0.0; 2], dt);
            f.observe_frame([k as f64 * dt, 0.0], 2, [1.0, 0.0]);
        }
        let start = f.velocity()[0];
        for _ in 0..40 {
            f.predict([0.0; 2], dt);
            f.observe_frame([0.0; 2], 1, [0.0, 1.0]); // the axis is not observed
        }
        let predicted = f.x[0];
        f.predict([0.0; 2], dt);
        f.observe_frame([predicted + dt * start + 0.3, 0.0], 2, [1.0, 0.0]);
        let dv = f.velocity()[0] - start;
        assert!(dv > 0.05 && dv < 0.6, "velocity change {dv}");
    }

    /// Observed along one direction only, the other direction's state is untouched.
    #[test]
    fn one_observed_direction_leaves_the_other_on_the_prediction() {
        let mut f = filter();
        f.reset([0.0; 2], [0.5, 0.0], 0.0);
        f.predict([0.0; 2], 0.1);
        f.observe([9.0, 0.3], [0.0, 1.0]);
        assert!((f.x[0] - 0.05).abs() < 1e-12 && (f.velocity()[0] - 0.5).abs() < 1e-12);
        assert!(f.x[1] > 0.0 && f.velocity()[1] > 0.0);
    }
}

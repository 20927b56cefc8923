//! RPT outer loop (docs/METHOD.md section 5 step 9), in its stable form.
//!
//! Horizontal, per axis, plant `p'' = u`:
//! `u = Ki*int(pr - p) + Kp*(pr - p) + Kd*(vr - v) + ar`, `Ki = ki*w^2/e^3`,
//! `Kp = (w^2 + 2*z*w*ki)/e^2`, `Kd = (2*z*w + ki)/e`: closed-loop poles are the roots of
//! `(s + ki)(s^2 + 2 z w s + w^2)` scaled by 1/e.
//! Vertical, plant `p' = u` (the autopilot holds vertical speed):
//! `u = Ki*int(pr - p) + Kp*(pr - p) + vr`, `Kp = 2 z w / e`, `Ki = w^2 / e^2`.
//! The paper's integral sign disagrees between its text and matrices; read the other way the
//! integral feeds back positively and diverges, hence this form, checked by the pole test below.
//! Saturation: horizontal acceleration by norm, no push beyond the speed limit, vertical speed;
//! the integrators stop while saturated (conditional integration against windup).

use crate::config::Config;

/// Reference at one instant in the map frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RefPoint {
    pub p: [f64; 3],
    pub v: [f64; 3],
    pub a: [f64; 3],
    pub yaw: f64,
}

/// Output: horizontal acceleration (map x, y), vertical velocity (map z, up), yaw.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    pub ax: f64,
    pub ay: f64,
    pub vz: f64,
    pub yaw: f64,
}

pub struct Rpt {
    /// Horizontal Ki, Kp, Kd.
    xy: [f64; 3],
    /// Vertical Ki, Kp.
    z: [f64; 2],
    integral: [f64; 3],
    max_accel: f64,
    max_speed_xy: f64,
    max_speed_z: f64,
}

impl Rpt {
    pub fn new(cfg: &Config) -> Self {
        let (e, w, z, ki) = (cfg.rpt_xy_e, cfg.rpt_xy_w, cfg.rpt_xy_zeta, cfg.rpt_xy_ki);
        let xy = [
            ki * w * w / e.powi(3),
            (w * w + 2.0 * z * w * ki) / (e * e),
            (2.0 * z * w + ki) / e,
        ];
        let (e, w, z) = (cfg.rpt_z_e, cfg.rpt_z_w, cfg.rpt_z_zeta);
        Rpt {
            xy,
            z: [w * w / (e * e), 2.0 * z * w / e],
            integral: [0.0; 3],
            max_accel: cfg.max_accel_xy_mps2,
            max_speed_xy: cfg.max_speed_xy_mps,
            max_speed_z: cfg.max_speed_z_mps,
        }
    }

    /// Horizontal gains (Ki, Kp, Kd).
    pub fn gains_xy(&self) -> [f64; 3] {
        self.xy
    }

    /// Vertical gains (Ki, Kp).
    pub fn gains_z(&self) -> [f64; 2] {
        self.z
    }

    /// One control step of `dt` seconds from the current estimate (position, velocity).
    pub fn update(&mut self, dt: f64, r: &RefPoint, p: [f64; 3], v: [f64; 3]) -> Command {
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { 0.0 };
        let finite = |a: &[f64; 3]| a.iter().all(|v| v.is_finite());
        if !(finite(&r.p) && finite(&r.v) && finite(&r.a) && finite(&p) && finite(&v)) {
            // A bad estimate or reference must not wind NaN into the integrators: level
            // off and hold altitude until inputs are numbers again.
            let yaw = if r.yaw.is_finite() { r.yaw } else { 0.0 };
            return Command {
                ax: 0.0,
                ay: 0.0,
                vz: 0.0,
                yaw,
            };
        }
        let e = [r.p[0] - p[0], r.p[1] - p[1], r.p[2] - p[2]];
        let [ki, kp, kd] = self.xy;
        let law = |i: &[f64; 3], k: usize| ki * i[k] + kp * e[k] + kd * (r.v[k] - v[k]) + r.a[k];
        let trial = [
            self.integral[0] + e[0] * dt,
            self.integral[1] + e[1] * dt,
            self.integral[2] + e[2] * dt,
        ];

        let mut u = [law(&trial, 0), law(&trial, 1)];
        let (ux, uy, sat) = self.limit_xy(u, v);
        if sat {
            u = [law(&self.integral, 0), law(&self.integral, 1)];
            let (x, y, _) = self.limit_xy(u, v);
            u = [x, y];
        } else {
            self.integral[0] = trial[0];
            self.integral[1] = trial[1];
            u = [ux, uy];
        }

        let [zi, zp] = self.z;
        let vz_trial = zi * trial[2] + zp * e[2] + r.v[2];
        let vz = if vz_trial.abs() > self.max_speed_z {
            let vz = zi * self.integral[2] + zp * e[2] + r.v[2];
            vz.clamp(-self.max_speed_z, self.max_speed_z)
        } else {
            self.integral[2] = trial[2];
            vz_trial
        };
        Command {
            ax: u[0],
            ay: u[1],
            vz,
            yaw: r.yaw,
        }
    }

    /// Acceleration norm limit and no further push along the motion above the speed limit.
    /// Returns the limited command and whether any limit acted.
    fn limit_xy(&self, mut u: [f64; 2], v: [f64; 3]) -> (f64, f64, bool) {
        let mut sat = false;
        let speed = v[0].hypot(v[1]);
        if speed > self.max_speed_xy {
            let dir = [v[0] / speed, v[1] / speed];
            let along = u[0] * dir[0] + u[1] * dir[1];
            if along > 0.0 {
                u = [u[0] - along * dir[0], u[1] - along * dir[1]];
                sat = true;
            }
        }
        let n = u[0].hypot(u[1]);
        if n > self.max_accel {
            u = [u[0] * self.max_accel / n, u[1] * self.max_accel / n];
            sat = true;
        }
        (u[0], u[1], sat)
    }

    /// Clear the integrators (before take-off, after a hold).
    pub fn reset(&mut self) {
        self.integral = [0.0; 3];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Clone, Copy, PartialEq)]
    struct C(f64, f64);
    impl C {
        fn add(self, o: C) -> C {
            C(self.0 + o.0, self.1 + o.1)
        }
        fn sub(self, o: C) -> C {
            C(self.0 - o.0, self.1 - o.1)
        }
        fn mul(self, o: C) -> C {
            C(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
        }
        fn div(self, o: C) -> C {
            let n = o.0 * o.0 + o.1 * o.1;
            C(
                (self.0 * o.0 + self.1 * o.1) / n,
                (self.1 * o.0 - self.0 * o.1) / n,
            )
        }
        fn abs(self) -> f64 {
            self.0.hypot(self.1)
        }
    }

    /// Characteristic polynomial of a square matrix (Faddeev-LeVerrier): monic, highest first.
    fn charpoly(a: &[Vec<f64>]) -> Vec<f64> {
        let n = a.len();
        let mut coef = vec![1.0];
        let mut m = vec![vec![0.0; n]; n];
        for k in 1..=n {
            // M_k = A M_{k-1} + c_{k-1} I
            let prev = m.clone();
            for i in 0..n {
                for j in 0..n {
                    m[i][j] = (0..n).map(|l| a[i][l] * prev[l][j]).sum::<f64>()
                        + if i == j { coef[k - 1] } else { 0.0 };
                }
            }
            let am_trace: f64 = (0..n)
                .map(|i| (0..n).map(|l| a[i][l] * m[l][i]).sum::<f64>())
                .sum();
            coef.push(-am_trace / k as f64);
        }
        coef
    }

    /// Roots of a monic polynomial (Durand-Kerner).
    fn roots(c: &[f64]) -> Vec<C> {
        let n = c.len() - 1;
        let mut z: Vec<C> = (0..n)
            .map(|k| {
                let t = 0.4 + 0.9 * k as f64;
                C(t.cos() * 0.9, t.sin() * 0.9)
            })
            .collect();
        let eval = |x: C| {
            c.iter()
                .fold(C(0.0, 0.0), |acc, &ck| acc.mul(x).add(C(ck, 0.0)))
        };
        for _ in 0..500 {
            for i in 0..n {
                let mut den = C(1.0, 0.0);
                for j in 0..n {
                    if i != j {
                        den = den.mul(z[i].sub(z[j]));
                    }
                }
                z[i] = z[i].sub(eval(z[i]).div(den));
            }
        }
        z
    }

    fn same_roots(got: &[C], want: &[C]) {
        for w in want {
            assert!(
                got.iter().any(|g| g.sub(*w).abs() < 1e-7),
                "pole {w:?} not in {got:?}"
            );
        }
    }

    /// The gains as the controller applies them, probed through `update`.
    fn probe_xy(cfg: &Config) -> [f64; 3] {
        let mut big = cfg.clone();
        big.max_accel_xy_mps2 = 1e9;
        big.max_speed_xy_mps = 1e9;
        let r1 = RefPoint {
            p: [1.0, 0.0, 0.0],
            ..RefPoint::default()
        };
        let kp = Rpt::new(&big).update(0.0, &r1, [0.0; 3], [0.0; 3]).ax;
        let rv = RefPoint {
            v: [1.0, 0.0, 0.0],
            ..RefPoint::default()
        };
        let kd = Rpt::new(&big).update(0.0, &rv, [0.0; 3], [0.0; 3]).ax;
        let ki = Rpt::new(&big).update(1.0, &r1, [0.0; 3], [0.0; 3]).ax - kp;
        [ki, kp, kd]
    }

    #[test]
    fn closed_loop_poles_are_the_designed_ones() {
        for (e, w, z, ki) in [
            (1.0, 0.99, 0.707, 0.25),
            (2.0, 0.99, 0.707, 0.25),
            (0.5, 1.3, 1.5, 0.4),
        ] {
            let cfg = Config {
                rpt_xy_e: e,
                rpt_xy_w: w,
                rpt_xy_zeta: z,
                rpt_xy_ki: ki,
                ..Config::default()
            };
            let [gi, gp, gd] = probe_xy(&cfg);
            // state (int(pr - p), p, v) with pr = 0: int' = -p, p' = v, v' = u
            let a = vec![
                vec![0.0, -1.0, 0.0],
                vec![0.0, 0.0, 1.0],
                vec![gi, -gp, -gd],
            ];
            let got = roots(&charpoly(&a));
            let im = w * (1.0 - z * z).max(0.0).sqrt() / e;
            let re_sq = w * (z * z - 1.0).max(0.0).sqrt() / e;
            let want = [
                C(-ki / e, 0.0),
                C(-z * w / e + re_sq, im),
                C(-z * w / e - re_sq, -im),
            ];
            same_roots(&got, &want);
            assert!(got.iter().all(|p| p.0 < 0.0), "unstable: {got:?}");
        }
        // vertical: (int(pr - p), p), p' = u
        for (e, w, z) in [(1.0, 0.559, 2.0), (2.0, 0.559, 0.7)] {
            let cfg = Config {
                rpt_z_e: e,
                rpt_z_w: w,
                rpt_z_zeta: z,
                max_speed_z_mps: 1e9,
                ..Config::default()
            };
            let r1 = RefPoint {
                p: [0.0, 0.0, 1.0],
                ..RefPoint::default()
            };
            let kp = Rpt::new(&cfg).update(0.0, &r1, [0.0; 3], [0.0; 3]).vz;
            let ki = Rpt::new(&cfg).update(1.0, &r1, [0.0; 3], [0.0; 3]).vz - kp;
            let got = roots(&charpoly(&[vec![0.0, -1.0], vec![ki, -kp]]));
            let im = w * (1.0 - z * z).max(0.0).sqrt() / e;
            let re_sq = w * (z * z - 1.0).max(0.0).sqrt() / e;
            same_roots(
                &got,
                &[C(-z * w / e + re_sq, im), C(-z * w / e - re_sq, -im)],
            );
        }
    }

    #[test]
    fn saturates_and_does_not_wind_up() {
        let cfg = Config::default();
        let mut c = Rpt::new(&cfg);
        let r = RefPoint {
            p: [20.0, 0.0, 5.0],
            ..RefPoint::default()
        };
        // double integrator x/y, integrator z, 50 s at 40 Hz
        let (mut p, mut v) = ([0.0f64; 3], [0.0f64; 3]);
        let mut max_p = 0.0f64;
        for _ in 0..2000 {
            let u = c.update(0.025, &r, p, v);
            assert!(
                u.ax.hypot(u.ay) <= cfg.max_accel_xy_mps2 + 1e-12
                    && u.vz.abs() <= cfg.max_speed_z_mps + 1e-12
            );
            v[0] += u.ax * 0.025;
            p[0] += v[0] * 0.025;
            p[2] += u.vz * 0.025;
            v[2] = u.vz;
            max_p = max_p.max(p[0]);
        }
        assert!(
            (p[0] - 20.0).abs() < 0.05 && (p[2] - 5.0).abs() < 0.01,
            "{p:?}"
        );
        // a wound-up integrator would overshoot by metres
        assert!(max_p < 21.5, "overshoot to {max_p}");
        c.reset();
        let u = c.update(0.0, &RefPoint::default(), [0.0; 3], [0.0; 3]);
        assert_eq!((u.ax, u.ay, u.vz), (0.0, 0.0, 0.0));
    }

    #[test]
    fn nan_inputs_do_not_poison_the_integrators() {
        let mut c = Rpt::new(&Config::default());
        let r = RefPoint {
            p: [1.0, 0.0, 1.0],
            ..RefPoint::default()
        };
        let u = c.update(0.1, &r, [f64::NAN, 0.0, 0.0], [0.0; 3]);
        assert_eq!((u.ax, u.ay, u.vz), (0.0, 0.0, 0.0));
        let u = c.update(0.0, &r, [0.0; 3], [0.0; 3]);
        assert!(u.ax.is_finite() && u.vz.is_finite() && u.ax > 0.0);
    }
}

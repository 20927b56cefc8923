//! Step 10 (docs/METHOD.md section 5): waypoints to a smooth reference with position, velocity and
//! acceleration, all three of which the RPT controller uses.
//!
//! Each leg is a straight line with a trapezoidal speed profile (accelerate at `a_max`, cruise at
//! the waypoint's speed, brake at `a_max`; a triangle when the leg is too short to reach it).
//! Yaw follows the progress along the leg on the shortest angle; a turn on the spot, or one
//! slower than the leg at the yaw-rate limit, stretches the leg. Holds follow, and after the
//! end the reference stays at the last waypoint.

use crate::control::RefPoint;
use crate::modop::wrap_pi;

/// Yaw rate used by `Reference::new`, rad/s (30 degrees per second).
pub const DEFAULT_YAW_RATE: f64 = 0.5235987755982988;

/// A target for the reference generator, map frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Waypoint {
    pub p: [f64; 3],
    pub yaw: f64,
    /// Cruise speed to reach it, m/s.
    pub speed: f64,
    /// Time to hold at it once reached, s.
    pub hold_s: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Leg {
    t0: f64,
    duration: f64,
    from: [f64; 3],
    dir: [f64; 3],
    dist: f64,
    cruise: f64,
    accel: f64,
    /// Time to reach cruise (or peak) speed, and time cruising.
    t_acc: f64,
    t_flat: f64,
    yaw0: f64,
    dyaw: f64,
    /// Duration of the translation (<= duration).
    t_move: f64,
}

impl Leg {
    /// Distance along the leg, speed and acceleration at time `t` into it.
    fn profile(&self, t: f64) -> (f64, f64, f64) {
        let (ta, tf, a) = (self.t_acc, self.t_flat, self.accel);
        let vp = a * ta;
        if t <= 0.0 {
            (0.0, 0.0, 0.0)
        } else if t < ta {
            (0.5 * a * t * t, a * t, a)
        } else if t < ta + tf {
            (0.5 * a * ta * ta + vp * (t - ta), vp, 0.0)
        } else if t < self.t_move {
            let tr = self.t_move - t;
            (self.dist - 0.5 * a * tr * tr, a * tr, -a)
        } else {
            (self.dist, 0.0, 0.0)
        }
    }

    fn at(&self, t: f64) -> RefPoint {
        let (s, v, a) = self.profile(t);
        let d = self.dir;
        let progress = if self.duration <= 1e-9 {
            1.0 // a waypoint on the start point with the same yaw: nothing to do
        } else if self.duration > self.t_move || self.dist <= 0.0 {
            (t / self.duration).clamp(0.0, 1.0)
        } else {
            s / self.dist
        };
        RefPoint {
            p: [
                self.from[0] + d[0] * s,
                self.from[1] + d[1] * s,
                self.from[2] + d[2] * s,
            ],
            v: [d[0] * v, d[1] * v, d[2] * v],
            a: [d[0] * a, d[1] * a, d[2] * a],
            yaw: wrap_pi(self.yaw0 + self.dyaw * progress),
        }
    }
}

impl Leg {
    /// The leg from `from` (yaw `yaw0`) to `w` starting at `t0`: accelerate, cruise, brake
    /// along the line while turning, as long as the slower of the move and the turn takes.
    fn flight(t0: f64, from: [f64; 3], yaw0: f64, w: &Waypoint, accel: f64, yaw_rate: f64) -> Leg {
        let p = from;
        let delta = [w.p[0] - p[0], w.p[1] - p[1], w.p[2] - p[2]];
        let dist = (delta[0] * delta[0] + delta[1] * delta[1] + delta[2] * delta[2]).sqrt();
        let dir = if dist > 1e-9 {
            [delta[0] / dist, delta[1] / dist, delta[2] / dist]
        } else {
            [0.0; 3]
        };
        let cruise = if w.speed.is_finite() && w.speed > 0.0 {
            w.speed
        } else {
            0.5
        };
        let (t_acc, t_flat) = if dist >= cruise * cruise / accel {
            (cruise / accel, (dist - cruise * cruise / accel) / cruise)
        } else {
            ((dist / accel).sqrt(), 0.0)
        };
        let t_move = 2.0 * t_acc + t_flat;
        let dyaw = wrap_pi(w.yaw - yaw0);
        let duration = t_move.max(dyaw.abs() / yaw_rate);
        Leg {
            t0,
            duration,
            from: p,
            dir,
            dist,
            cruise,
            accel,
            t_acc,
            t_flat,
            yaw0,
            dyaw,
            t_move,
        }
    }

    /// Standing at `at` with yaw `yaw` for `hold_s` seconds from `t0`.
    fn hold(t0: f64, at: [f64; 3], yaw: f64, hold_s: f64, accel: f64) -> Leg {
        Leg {
            t0,
            duration: hold_s,
            from: at,
            dir: [0.0; 3],
            dist: 0.0,
            cruise: 0.0,
            accel,
            t_acc: 0.0,
            t_flat: 0.0,
            yaw0: yaw,
            dyaw: 0.0,
            t_move: 0.0,
        }
    }
}

pub struct Reference {
    legs: Vec<Leg>,
    end: RefPoint,
    duration: f64,
}

impl Reference {
    /// A reference starting at rest at `start`, flying through `waypoints` in order, with
    /// acceleration limit `a_max` (m/s^2).
    pub fn new(start: [f64; 3], start_yaw: f64, waypoints: &[Waypoint], a_max: f64) -> Self {
        Self::with_yaw_rate(start, start_yaw, waypoints, a_max, DEFAULT_YAW_RATE)
    }

    /// As `new`, with the yaw-rate limit of turns in rad/s.
    pub fn with_yaw_rate(
        start: [f64; 3],
        start_yaw: f64,
        waypoints: &[Waypoint],
        a_max: f64,
        yaw_rate: f64,
    ) -> Self {
        // Guards so that a bad mission value cannot make a NaN reference.
        let accel = if a_max.is_finite() && a_max > 0.0 {
            a_max
        } else {
            0.5
        };
        let yaw_rate = if yaw_rate.is_finite() && yaw_rate > 0.0 {
            yaw_rate
        } else {
            DEFAULT_YAW_RATE
        };
        let mut legs = Vec::with_capacity(2 * waypoints.len());
        let (mut t, mut p, mut yaw) = (0.0, start, start_yaw);
        for w in waypoints {
            let leg = Leg::flight(t, p, yaw, w, accel, yaw_rate);
            t += leg.duration;
            legs.push(leg);
            p = w.p;
            yaw = w.yaw;
            if w.hold_s > 0.0 && w.hold_s.is_finite() {
                legs.push(Leg::hold(t, p, yaw, w.hold_s, accel));
                t += w.hold_s;
            }
        }
        Reference {
            legs,
            end: RefPoint {
                p,
                yaw: wrap_pi(yaw),
                ..RefPoint::default()
            },
            duration: t,
        }
    }

    /// The reference at `t` seconds after the start.
    pub fn at(&self, t: f64) -> RefPoint {
        if t.is_nan() || t >= self.duration {
            return self.end;
        }
        let k = self.legs.partition_point(|l| l.t0 <= t).saturating_sub(1);
        match self.legs.get(k) {
            Some(l) => l.at(t - l.t0),
            None => self.end,
        }
    }

    /// Total duration including holds; `at` stays at the last waypoint afterwards.
    pub fn duration(&self) -> f64 {
        self.duration
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wp(x: f64, y: f64, z: f64, yaw: f64, speed: f64, hold: f64) -> Waypoint {
        Waypoint {
            p: [x, y, z],
            yaw,
            speed,
            hold_s: hold,
        }
    }

    #[test]
    fn trapezoid_leg_hold_and_end() {
        let r = Reference::new(
            [0.0, 0.0, 1.0],
            0.0,
            &[wp(4.0, 0.0, 1.0, 0.0, 1.0, 2.0)],
            0.5,
        );
        // 2 s up to 1 m/s (1 m), 2 s cruise (2 m), 2 s down (1 m), 2 s hold
        assert!((r.duration() - 8.0).abs() < 1e-12);
        let m = r.at(3.0);
        assert!((m.p[0] - 2.0).abs() < 1e-12 && (m.v[0] - 1.0).abs() < 1e-12 && m.a[0] == 0.0);
        assert!((r.at(1.0).a[0] - 0.5).abs() < 1e-12 && (r.at(5.0).a[0] + 0.5).abs() < 1e-12);
        assert_eq!(r.at(7.0).p, [4.0, 0.0, 1.0]);
        assert_eq!(r.at(100.0).p, [4.0, 0.0, 1.0]);
        assert_eq!(r.at(100.0).v, [0.0; 3]);
    }

    #[test]
    fn continuous_and_consistent() {
        let wps = [
            wp(3.0, 1.0, 1.5, 1.0, 0.6, 1.0),
            wp(3.2, 1.0, 1.5, -3.0, 0.8, 0.0),
            wp(0.0, 0.0, 1.0, 0.0, 0.5, 0.5),
        ];
        let r = Reference::new([0.0, 0.0, 0.0], 0.0, &wps, 0.5);
        let dt = 1e-3;
        let mut prev = r.at(0.0);
        let mut t = dt;
        while t < r.duration() + 1.0 {
            let m = r.at(t);
            for k in 0..3 {
                // velocity is the derivative of position, acceleration bounded
                let fd = (m.p[k] - prev.p[k]) / dt;
                assert!(
                    (fd - 0.5 * (m.v[k] + prev.v[k])).abs() < 1e-3,
                    "t={t} k={k}"
                );
                assert!(m.a[k].abs() <= 0.5 + 1e-12);
            }
            assert!(
                wrap_pi(m.yaw - prev.yaw).abs() <= DEFAULT_YAW_RATE * dt + 1e-9,
                "yaw jump at {t}"
            );
            prev = m;
            t += dt;
        }
        assert!((prev.yaw - 0.0).abs() < 1e-12);
        // the turn from 1.0 to -3.0 takes the short way (through pi), not 4 rad back
        let r2 = Reference::new([0.0; 3], 1.0, &[wp(0.0, 0.0, 0.0, -3.0, 1.0, 0.0)], 0.5);
        assert!(
            (r2.duration() - (2.0 * std::f64::consts::PI - 4.0) / DEFAULT_YAW_RATE).abs() < 1e-9
        );
    }

    #[test]
    fn degenerate_missions_stay_finite() {
        let here = wp(1.0, 2.0, 1.0, 0.5, 0.5, 0.0);
        let r = Reference::new([1.0, 2.0, 1.0], 0.5, &[here, here], 0.5);
        assert_eq!(r.duration(), 0.0);
        for t in [-1.0, 0.0, 1.0, f64::NAN] {
            let m = r.at(t);
            assert_eq!((m.p, m.v, m.yaw), ([1.0, 2.0, 1.0], [0.0; 3], 0.5));
        }
        // bad speeds and limits fall back instead of making NaN
        let r = Reference::new(
            [0.0; 3],
            0.0,
            &[wp(1.0, 0.0, 0.0, 0.0, 0.0, f64::NAN)],
            -1.0,
        );
        assert!(r.duration().is_finite() && r.at(0.5 * r.duration()).p[0].is_finite());
        let r = Reference::new([0.0; 3], 0.0, &[], 0.5);
        assert_eq!(r.at(3.0).p, [0.0; 3]);
    }
}

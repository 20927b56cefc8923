//! Waypoints to a smooth reference with position, velocity and acceleration.

use crate::control::RefPoint;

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

pub struct Reference {
    // filled by the implementation
}

impl Reference {
    /// A reference starting at rest at `start`, flying through `waypoints` in order, with
    /// acceleration limit `a_max` (m/s^2).
    pub fn new(start: [f64; 3], start_yaw: f64, waypoints: &[Waypoint], a_max: f64) -> Self {
        let _ = (start, start_yaw, waypoints, a_max);
        unimplemented!()
    }
    /// The reference at `t` seconds after the start.
    pub fn at(&self, t: f64) -> RefPoint {
        let _ = t;
        unimplemented!()
    }
    /// Total duration including holds; `at` stays at the last waypoint afterwards.
    pub fn duration(&self) -> f64 {
        unimplemented!()
    }
}

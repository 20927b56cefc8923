//! RPT outer loop (DESIGN.md section 5 step 9), in its stable form.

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
    // filled by the implementation
}

impl Rpt {
    pub fn new(cfg: &Config) -> Self {
        let _ = cfg;
        unimplemented!()
    }
    /// One control step of `dt` seconds from the current estimate (position, velocity).
    pub fn update(&mut self, dt: f64, r: &RefPoint, p: [f64; 3], v: [f64; 3]) -> Command {
        let _ = (dt, r, p, v);
        unimplemented!()
    }
    /// Clear the integrators (before take-off, after a hold).
    pub fn reset(&mut self) {
        unimplemented!()
    }
}

//! One frame of localization: scan -> points -> segments -> lines/features -> heading ->
//! association -> position; vertical scan -> height.
//! Map frame (DESIGN.md section 4): origin at the start position on the floor, x along the alpha-grid
//! wall direction nearest to the initial heading, y to its left, z up, yaw counter-clockwise.
//! The binary converts to NED (x, -y, -z, -yaw) at the MAVLink boundary.

use crate::config::Config;
use crate::scan::{Scan, ScanGeometry};

/// Attitude from the autopilot as MAVLink gives it (NED/FRD: roll right-wing-down positive,
/// pitch nose-up positive, yaw rate clockwise positive), radians and rad/s.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Attitude {
    pub roll: f64,
    pub pitch: f64,
    pub yaw_rate: Option<f64>,
}

/// The estimate after a horizontal frame, in the map frame (FLU-style, metres, radians).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Estimate {
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub yaw: f64,
    pub vx: f64,
    pub vy: f64,
    pub vz: f64,
    /// False when heading coasted (no usable line) this frame.
    pub heading_ok: bool,
    /// False when no floor was identified in the latest vertical scan.
    pub height_ok: bool,
    pub lines_used: usize,
    pub points_matched: usize,
    pub lines_matched: usize,
}

pub struct Localizer {
    // filled by the implementation
}

impl Localizer {
    pub fn new(cfg: &Config, horizontal: ScanGeometry, vertical: ScanGeometry) -> Self {
        let _ = (cfg, horizontal, vertical);
        unimplemented!()
    }

    /// Process one horizontal scan with the attitude matched to its time; returns the estimate.
    pub fn process_horizontal(&mut self, scan: &Scan, att: Attitude) -> Estimate {
        let _ = (scan, att);
        unimplemented!()
    }

    /// Process one vertical scan; updates the height used by the next estimates.
    pub fn process_vertical(&mut self, scan: &Scan, att: Attitude) {
        let _ = (scan, att);
        unimplemented!()
    }

    /// The latest estimate (zero pose before the first frame).
    pub fn estimate(&self) -> Estimate {
        unimplemented!()
    }
}

//! SCIP scan geometry and raw scans. Step i lies at (i - afrt) * 2*pi / ares, counter-clockwise
//! seen from the sensor's top, 0 = sensor front.

/// What the navigator learns from a scanner's PP reply (never hard-coded per model).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanGeometry {
    pub dmin_mm: u32,
    pub dmax_mm: u32,
    pub ares: u32,
    pub amin: u32,
    pub amax: u32,
    pub afrt: u32,
    /// Seconds per revolution (60 / SCAN rpm).
    pub scan_period_s: f64,
}

/// One decoded scan: raw range values as the device sent them (values below dmin are error codes).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Scan {
    /// Device timestamp, unwrapped, in seconds on the scanner's clock.
    pub timestamp_s: f64,
    pub first_step: u32,
    /// Cluster count (steps per value), >= 1.
    pub cluster: u32,
    pub ranges_mm: Vec<u32>,
}

impl ScanGeometry {
    /// Beam angle in radians of the value at `index` of a scan starting at `first_step` with `cluster`.
    pub fn angle_of(&self, first_step: u32, cluster: u32, index: usize) -> f64 {
        let c = cluster.max(1) as f64;
        // A cluster reports the group's steps; its angle is the group's centre.
        let step = first_step as f64 + index as f64 * c + (c - 1.0) / 2.0;
        (step - self.afrt as f64) * std::f64::consts::TAU / self.ares as f64
    }
}

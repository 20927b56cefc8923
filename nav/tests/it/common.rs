//! What the integration tests share: for the SCIP stream tests, a UTM-30LX MD message built by
//! the navigator's own encoder and the ranges of the scans a parser yielded; for the method
//! tests, the synthetic scanners' range noise and gravity.

use orthonav::scip::{encode_data_message, Encoding, Event};

/// Range noise of the synthetic scans (1 sigma, metres), as the emulators give it: UTM-30LX 30 mm
/// (data sheet), URG-04LX 10 mm + 1 %.
pub const UTM_NOISE: f64 = 0.03;
pub const URG_NOISE: f64 = 0.02;
/// Standard gravity, m/s^2 (the accelerometer's tilt reference).
pub const G: f64 = 9.80665;

pub fn md_message(ts: u32, values: &[u32]) -> Vec<u8> {
    let echo = format!("MD0000{:04}01000", values.len() - 1);
    encode_data_message(&echo, "99", ts, values, Encoding::Distance3)
}

pub fn scans(events: &[Event]) -> Vec<Vec<u32>> {
    events
        .iter()
        .filter_map(|e| match e {
            Event::Scan(s) => Some(s.ranges_mm.clone()),
            _ => None,
        })
        .collect()
}

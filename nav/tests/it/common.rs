//! What the SCIP stream tests share: a UTM-30LX MD message built by the navigator's own encoder,
//! and the ranges of the scans a parser yielded.

use orthonav::scip::{encode_data_message, Encoding, Event};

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

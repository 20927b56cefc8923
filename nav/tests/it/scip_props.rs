//! Property tests of the SCIP stream parser: garbage and corrupted scans never panic, a scan
//! whose bytes were damaged is never yielded with wrong data, and a valid MD message round-trips.

use orthonav::scip::{Event, StreamParser};
use proptest::prelude::*;

use crate::common::{md_message, scans};

/// Feed in chunks whose sizes come from `cuts`.
fn feed_chunked(bytes: &[u8], cuts: &[usize]) -> (Vec<Event>, StreamParser) {
    let mut p = StreamParser::new();
    let mut out = Vec::new();
    let mut i = 0;
    let mut k = 0;
    while i < bytes.len() {
        let n = cuts.get(k).copied().unwrap_or(64).clamp(1, 300);
        let j = (i + n).min(bytes.len());
        p.push(&bytes[i..j], &mut out);
        i = j;
        k += 1;
    }
    (out, p)
}

#[derive(Debug, Clone)]
enum Edit {
    Replace(usize, u8),
    Delete(usize),
    Insert(usize, u8),
}

fn apply(bytes: &mut Vec<u8>, edit: &Edit) -> bool {
    let n = bytes.len();
    match *edit {
        Edit::Replace(i, b) => {
            let i = i % n;
            if bytes[i] == b {
                return false;
            }
            bytes[i] = b;
        }
        Edit::Delete(i) => {
            bytes.remove(i % n);
        }
        Edit::Insert(i, b) => bytes.insert(i % (n + 1), b),
    }
    true
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Replace(i, b)),
        any::<usize>().prop_map(Edit::Delete),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Edit::Insert(i, b)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..4000),
                                cuts in proptest::collection::vec(1usize..200, 0..40)) {
        let _ = feed_chunked(&bytes, &cuts);
    }

    #[test]
    fn random_lines_of_scip_characters_never_panic(
        lines in proptest::collection::vec("[0-9A-Z;:]{0,70}", 0..200)) {
        let text = lines.join("\n");
        let _ = StreamParser::new().feed(text.as_bytes());
    }

    #[test]
    fn valid_md_round_trips(values in proptest::collection::vec(0u32..262_144, 1..1200),
                            ts in 0u32..(1 << 24),
                            cuts in proptest::collection::vec(1usize..300, 0..60)) {
        let bytes = md_message(ts, &values);
        let (events, p) = feed_chunked(&bytes, &cuts);
        prop_assert_eq!(scans(&events), vec![values]);
        prop_assert_eq!(p.dropped, 0);
        let Some(Event::Scan(s)) = events.first() else { panic!("no scan") };
        prop_assert!((s.timestamp_s - f64::from(ts) / 1000.0).abs() < 1e-9);
    }

    /// One edit (a substituted, deleted or inserted byte) anywhere in the middle scan of three:
    /// the neighbours always come through, and the damaged scan either is dropped or (for an
    /// edit the data does not depend on, such as the echo's remaining-scans digit) yields
    /// exactly its original values.
    #[test]
    fn one_corruption_never_yields_wrong_data(
        values in proptest::collection::vec(0u32..262_144, 1..400),
        e in edit(),
        cuts in proptest::collection::vec(1usize..300, 0..30)) {
        let a = md_message(1000, &values);
        let mut b = md_message(1025, &values);
        let c = md_message(1050, &values);
        prop_assume!(apply(&mut b, &e));
        let mut bytes = a.clone();
        bytes.extend_from_slice(&b);
        bytes.extend_from_slice(&c);
        let (events, _) = feed_chunked(&bytes, &cuts);
        let got = scans(&events);
        prop_assert!(got.len() >= 2 && got.len() <= 3, "{} scans", got.len());
        for s in &got {
            prop_assert_eq!(s, &values);
        }
    }

    /// Several edits: no panic, and a yielded scan always has the original length (data lines
    /// that fail their sum are never decoded).
    #[test]
    fn many_corruptions_never_panic(
        values in proptest::collection::vec(0u32..4096, 1..400),
        edits in proptest::collection::vec(edit(), 1..20)) {
        let mut bytes = md_message(5, &values);
        for e in &edits {
            if !bytes.is_empty() {
                apply(&mut bytes, e);
            }
        }
        let events = StreamParser::new().feed(&bytes);
        for s in scans(&events) {
            prop_assert!(s.len() == values.len());
        }
    }
}

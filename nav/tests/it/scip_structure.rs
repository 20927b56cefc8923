//! Structurally damaged SCIP messages (lines missing, doubled, cut, messages run together): the
//! parser reports them as dropped or as errors and never panics, and a scan it yields is always
//! one that was sent.

use orthonav::scip::{Event, Reply, StreamParser};
use proptest::prelude::*;

use crate::common::{md_message, scans};

fn dropped(events: &[Event]) -> usize {
    events
        .iter()
        .filter(|e| matches!(e, Event::Dropped(_)))
        .count()
}

/// The lines of a message without its empty terminator.
fn lines_of(msg: &[u8]) -> Vec<Vec<u8>> {
    let body = msg.strip_suffix(b"\n\n").unwrap_or(msg);
    body.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect()
}

fn message_of(lines: &[Vec<u8>]) -> Vec<u8> {
    let mut out = lines.join(&b'\n');
    out.extend_from_slice(b"\n\n");
    out
}

fn values(n: usize) -> Vec<u32> {
    (0..n as u32).map(|i| 500 + 7 * i).collect()
}

/// Found by `many_corruptions_never_panic` (and the fuzz driver): a data echo with status 99
/// and no timestamp or data lines indexed the missing timestamp line.
#[test]
fn data_echo_with_status_and_nothing_else_is_dropped() {
    let bytes = b"MD0000108001000\n99b\n\n";
    let events = StreamParser::new().feed(bytes);
    assert_eq!(scans(&events), Vec::<Vec<u32>>::new());
    assert_eq!(dropped(&events), 1, "{events:?}");
    let r = Reply::from_lines(&lines_of(bytes)).expect("framed");
    assert!(r.to_scan().is_err());
}

#[test]
fn data_echo_with_timestamp_and_no_data_is_an_error() {
    let msg = md_message(77, &values(1081));
    let lines = lines_of(&msg);
    let r = Reply::from_lines(&lines[..3]).expect("framed");
    assert!(r.to_scan().is_err());
    let events = StreamParser::new().feed(&message_of(&lines[..3]));
    assert!(
        scans(&events).is_empty() && dropped(&events) == 1,
        "{events:?}"
    );
}

#[test]
fn a_missing_timestamp_line_is_dropped() {
    let msg = md_message(77, &values(1081));
    let mut lines = lines_of(&msg);
    lines.remove(2);
    let events = StreamParser::new().feed(&message_of(&lines));
    assert!(
        scans(&events).is_empty() && dropped(&events) == 1,
        "{events:?}"
    );
}

#[test]
fn a_wrong_number_of_data_lines_is_dropped() {
    let msg = md_message(77, &values(1081));
    let lines = lines_of(&msg);
    for k in 3..lines.len() {
        let mut fewer = lines.clone();
        fewer.remove(k);
        let mut more = lines.clone();
        more.insert(k, lines[k].clone());
        for damaged in [fewer, more] {
            let events = StreamParser::new().feed(&message_of(&damaged));
            assert!(scans(&events).is_empty(), "line {k}: {events:?}");
        }
    }
}

#[test]
fn a_message_cut_at_any_line_boundary_is_dropped_and_the_next_comes_through() {
    let v = values(1081);
    let msg = md_message(77, &v);
    let next = md_message(102, &v);
    let lines = lines_of(&msg);
    for k in 1..lines.len() {
        // The cut message still ends with an empty line, as when the rest of it was lost.
        let mut bytes = message_of(&lines[..k]);
        bytes.extend_from_slice(&next);
        let events = StreamParser::new().feed(&bytes);
        assert_eq!(scans(&events), vec![v.clone()], "cut after line {k}");
    }
}

#[test]
fn two_echoes_run_together_keep_the_second_message() {
    let v = values(1081);
    let a = md_message(77, &v);
    let b = md_message(102, &v);
    // The first message loses its data and terminator: its echo and status run into the next.
    let mut bytes = a[..a.iter().position(|&x| x == b'\n').map_or(0, |i| i + 1)].to_vec();
    bytes.extend_from_slice(b"99b\n");
    bytes.extend_from_slice(&b);
    let events = StreamParser::new().feed(&bytes);
    assert_eq!(scans(&events), vec![v.clone()], "{events:?}");
    // Two whole messages without the terminator between them.
    let mut joined = a[..a.len() - 1].to_vec();
    joined.extend_from_slice(&b);
    let events = StreamParser::new().feed(&joined);
    for s in scans(&events) {
        assert_eq!(s, v);
    }
}

#[derive(Debug, Clone)]
enum LineEdit {
    Drop(usize),
    Duplicate(usize),
    Cut(usize),
    Join,
}

fn line_edit() -> impl Strategy<Value = LineEdit> {
    prop_oneof![
        any::<usize>().prop_map(LineEdit::Drop),
        any::<usize>().prop_map(LineEdit::Duplicate),
        any::<usize>().prop_map(LineEdit::Cut),
        Just(LineEdit::Join),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    /// One line-level edit to the middle of three scans: no panic, every scan yielded is the
    /// original, and the neighbours always come through. (Two edits can defeat SCIP's framing:
    /// a lost data line and a doubled one keep every sum and the value count.)
    #[test]
    fn one_line_edit_never_yields_wrong_data(
        n in 1usize..1200,
        edits in proptest::collection::vec(line_edit(), 1..2)) {
        let v = values(n);
        let mut lines = lines_of(&md_message(1025, &v));
        let mut join = false;
        for e in &edits {
            let len = lines.len();
            match *e {
                LineEdit::Drop(i) if len > 1 => { lines.remove(i % len); }
                LineEdit::Duplicate(i) => { let l = lines[i % len].clone(); lines.insert(i % len, l); }
                LineEdit::Cut(i) => lines.truncate(1 + i % len),
                LineEdit::Join => join = true,
                _ => {}
            }
        }
        let mut bytes = md_message(1000, &v);
        let mut mid = message_of(&lines);
        if join {
            mid.pop(); // runs into the next message
        }
        bytes.extend_from_slice(&mid);
        bytes.extend_from_slice(&md_message(1050, &v));
        let events = StreamParser::new().feed(&bytes);
        let got = scans(&events);
        prop_assert!(got.len() >= 2, "{} scans", got.len());
        for s in &got {
            prop_assert_eq!(s, &v);
        }
    }

    /// Several line edits: no panic, and a yielded scan has the length that was sent.
    #[test]
    fn line_edits_never_panic(
        n in 1usize..1200,
        edits in proptest::collection::vec(line_edit(), 1..8)) {
        let v = values(n);
        let mut lines = lines_of(&md_message(1025, &v));
        let mut bytes = Vec::new();
        for e in &edits {
            let len = lines.len();
            match *e {
                LineEdit::Drop(i) if len > 1 => { lines.remove(i % len); }
                LineEdit::Duplicate(i) => { let l = lines[i % len].clone(); lines.insert(i % len, l); }
                LineEdit::Cut(i) => lines.truncate(1 + i % len),
                LineEdit::Join => {
                    let mut m = message_of(&lines);
                    m.pop();
                    bytes.extend_from_slice(&m);
                }
                _ => {}
            }
        }
        bytes.extend_from_slice(&message_of(&lines));
        for s in scans(&StreamParser::new().feed(&bytes)) {
            prop_assert_eq!(s.len(), v.len());
        }
    }
}

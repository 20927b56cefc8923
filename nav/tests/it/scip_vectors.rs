//! The repository's SCIP exchange vectors (tests/vectors/*.txt, the real device replies of
//! docs/SCIP.md section 3) through the navigator's stream parser: every reply frames with a
//! verified status sum, nothing is dropped, and the PP replies give the models' geometry.

use orthonav::scip::{parse_pp, Event, StreamParser};
use std::path::PathBuf;

fn vectors_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/vectors")
}

/// The device's side of a vector file: the exact `<` lines, as bytes. Replies containing a
/// `<?` (pattern) line are left out, since their bytes are not given.
fn device_bytes(text: &str) -> Vec<u8> {
    let mut out = Vec::new();
    let mut reply: Vec<u8> = Vec::new();
    let mut exact = true;
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("<?") {
            let _ = rest;
            exact = false;
            continue;
        }
        if let Some(rest) = line.strip_prefix('<') {
            let body = rest.strip_prefix(' ').unwrap_or(rest);
            reply.extend_from_slice(body.as_bytes());
            reply.push(b'\n');
            if body.is_empty() {
                if exact {
                    out.extend_from_slice(&reply);
                }
                reply.clear();
                exact = true;
            }
        }
    }
    out
}

fn replies(name: &str) -> Vec<Event> {
    let path = vectors_dir().join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut p = StreamParser::new();
    let events = p.feed(&device_bytes(&text));
    assert_eq!(p.dropped, 0, "{name}: {events:?}");
    events
}

#[test]
fn utm30lx_info_replies_frame_and_pp_parses() {
    let events = replies("utm30lx_info.txt");
    assert!(events.len() >= 3);
    let pp = events
        .iter()
        .find_map(|e| match e {
            Event::Reply(r) if r.command() == b"PP" => Some(parse_pp(r)),
            _ => None,
        })
        .expect("a PP reply");
    let g = pp.expect("the captured PP parses");
    assert_eq!((g.amin, g.amax, g.afrt, g.ares), (0, 1080, 540, 1440));
    assert!((g.scan_period_s - 0.025).abs() < 1e-12);
}

#[test]
fn urg04lx_scip11_then_scip2_replies_frame_and_pp_parses() {
    let events = replies("urg04lx_scip11.txt");
    let statuses: Vec<Vec<u8>> = events
        .iter()
        .filter_map(|e| match e {
            Event::Reply(r) => Some(r.status.clone()),
            _ => None,
        })
        .collect();
    // SCIP 1.1 answers carry a one-character status; after SCIP2.0, two characters and a sum.
    assert!(statuses.iter().any(|s| s == b"E"));
    assert!(statuses.iter().any(|s| s == b"00"));
    let g = events
        .iter()
        .find_map(|e| match e {
            Event::Reply(r) if r.command() == b"PP" => parse_pp(r).ok(),
            _ => None,
        })
        .expect("a PP reply that parses");
    assert_eq!((g.amin, g.amax, g.afrt, g.ares), (44, 725, 384, 1024));
}

#[test]
fn every_exact_reply_of_every_vector_frames() {
    let mut n = 0;
    let dir = vectors_dir();
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".txt"))
        .collect();
    names.sort();
    for name in names {
        n += replies(&name).len();
    }
    assert!(n > 20, "only {n} replies in the vectors");
}

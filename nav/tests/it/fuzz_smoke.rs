//! A short run of the fuzz driver (`examples/fuzz_parsers.rs`) on every parser, so `cargo test`
//! catches a panic the seed corpus finds quickly; `make fuzz-parsers` runs the long one.

#[allow(dead_code)] // the command line's helpers (crash saving) are not used here
#[path = "../../fuzz/driver.rs"]
mod driver;

use orthonav::scip::{Event, StreamParser};

#[test]
fn every_parser_survives_a_short_fuzz() {
    for t in driver::TARGETS {
        let r = driver::fuzz(t, 20_000, 7).expect("corpus");
        assert_eq!(r.inputs, 20_000);
        assert!(r.first_crash.is_none(), "{t}: {:?}", r.first_crash);
    }
}

#[test]
fn scip_seeds_are_valid_messages() {
    for seed in driver::corpus("scip_stream").expect("corpus") {
        let events = StreamParser::new().feed(&seed);
        assert_eq!(events.len(), 1, "{events:?}");
        assert!(!matches!(events[0], Event::Dropped(_)), "{events:?}");
    }
}

#[test]
fn mavlink_seeds_are_read() {
    let mut m = orthonav::autopilot_input::AutopilotInput::default();
    let mut notes = Vec::new();
    for seed in driver::corpus("mavlink").expect("corpus") {
        m.push(&seed, &mut notes);
    }
    assert!(m.status.heartbeat_seen && m.status.armed && m.attitude.is_some());
    assert!(notes.iter().any(|n| n.contains("Failsafe")), "{notes:?}");
}

/// The structural SCIP cases of the fuzz driver's first finding, as the driver feeds them.
#[test]
fn empty_data_echo_survives_every_chunking() {
    for s in 0..200 {
        driver::run_one(
            "scip_stream",
            b"MD0000108001000\n99b\n\n",
            &mut driver::Rng::new(s),
        );
        driver::run_one(
            "scip_reply",
            b"MD0000108001000\n99b\n\n",
            &mut driver::Rng::new(s),
        );
    }
}

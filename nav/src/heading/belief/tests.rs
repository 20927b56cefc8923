//! The belief on made-up evidence: agreeing walls against a precise desk, and the spread.

use super::*;
use std::f64::consts::FRAC_PI_2;

fn deg(d: f64) -> f64 {
    d.to_radians()
}

fn ev(residual_deg: f64, sigma_deg: f64) -> Evidence {
    Evidence {
        residual: deg(residual_deg),
        sigma: deg(sigma_deg),
        count: 1.0,
    }
}

#[test]
fn several_agreeing_walls_outweigh_one_precise_desk() {
    let mut b = Belief::uniform(FRAC_PI_2);
    // Four short walls near +1 degree, one long desk edge at -16 degrees, far more precise.
    b.update(
        &[
            ev(1.5, 3.0),
            ev(0.5, 3.0),
            ev(1.0, 2.5),
            ev(1.2, 3.0),
            ev(-16.0, 0.3),
        ],
        0.5,
    );
    assert!(
        (b.best() - deg(1.0)).abs() < deg(0.5),
        "{}",
        b.best().to_degrees()
    );
}

#[test]
fn the_prior_holds_the_walls_through_a_frame_of_furniture() {
    let mut b = Belief::uniform(FRAC_PI_2);
    b.update(&[ev(0.0, 2.0), ev(0.3, 2.0), ev(-0.2, 2.0)], 0.5);
    b.shift(b.best());
    // The next frame sees only two pieces of a desk 16 degrees off; a prediction good to
    // a degree keeps the heading where the walls put it, a useless one does not.
    let desk = [ev(-16.0, 1.5), ev(-15.5, 1.5)];
    let mut held = b.clone();
    held.predict(deg(1.0));
    held.update(&desk, 0.5);
    assert!(held.best().abs() < deg(1.0), "{}", held.best().to_degrees());
    b.predict(f64::INFINITY);
    b.update(&desk, 0.5);
    assert!(
        (b.best() - deg(-15.75)).abs() < deg(0.5),
        "{}",
        b.best().to_degrees()
    );
}

/// A fitted segment of `length` metres, `n` points, fit rms `rms` metres.
fn fitted(length: f64, n: usize, rms: f64) -> Line {
    Line {
        length,
        rms,
        start: 0,
        end: n,
        ..Line::default()
    }
}

/// The development log's frame 1343, in short: a clean wall piece on the grid, and a
/// segment as long again that spans clutter and fits four times worse, 10 degrees off.
#[test]
fn a_segment_scattered_beyond_the_noise_does_not_outvote_a_straight_wall() {
    let wall = fitted(0.9, 50, 0.005);
    let ragged = fitted(1.5, 66, 0.045);
    let belief_of = |by_fit: bool| {
        let mut b = Belief::uniform(FRAC_PI_2);
        let ev = |l: &Line, r: f64| Evidence {
            residual: deg(r),
            sigma: shape_sigma(l).hypot(deg(2.0)),
            count: evidence_count(
                l,
                0.4,
                by_fit.then(|| scan_noise(&[wall, wall, ragged], 0.4, &mut Vec::new())),
            ),
        };
        b.update(&[ev(&wall, 0.5), ev(&ragged, -10.0)], 0.5);
        b.best().to_degrees()
    };
    assert!((belief_of(true) - 0.5).abs() < 1.0, "{}", belief_of(true));
    // Counted by length alone the ragged segment wins: the failure.
    assert!(
        (belief_of(false) + 10.0).abs() < 2.0,
        "{}",
        belief_of(false)
    );
    let noise = Some(scan_noise(&[wall, wall, ragged], 0.4, &mut Vec::new()));
    assert_eq!(
        noise,
        Some(FIT_NOISE_FLOOR_M),
        "the floor: the wall fits below it"
    );
    assert!(evidence_count(&wall, 0.4, noise) == evidence_count(&wall, 0.4, None));
    // At a UTM-30LX's 3 cm every straight line fits at 3 cm: none counts less.
    let utm = [fitted(0.9, 50, 0.03), fitted(1.5, 66, 0.032)];
    let noise = Some(scan_noise(&utm, 0.4, &mut Vec::new()));
    for l in &utm {
        let ratio = evidence_count(l, 0.4, noise) / evidence_count(l, 0.4, None);
        assert!(ratio > 0.9, "{ratio}");
    }
}

#[test]
fn shift_moves_the_peak_to_zero_and_wraps() {
    let mut b = Belief::uniform(FRAC_PI_2);
    b.update(&[ev(40.0, 1.0), ev(41.0, 1.0)], 0.5);
    let best = b.best();
    assert!((best - deg(40.5)).abs() < deg(0.5));
    b.shift(best);
    assert!(b.best().abs() < deg(0.3), "{}", b.best().to_degrees());
    b.shift(deg(-10.0));
    assert!((b.best() - deg(10.0)).abs() < deg(0.3));
}

#[test]
fn the_spread_narrows_with_evidence_and_never_below_a_bin() {
    let mut b = Belief::uniform(FRAC_PI_2);
    b.update(&[ev(1.0, 3.0)], 0.9);
    let wide = b.spread();
    b.update(&[ev(1.0, 3.0), ev(1.0, 3.0), ev(1.0, 3.0)], 0.9);
    let narrow = b.spread();
    assert!(
        narrow < wide,
        "{} then {} deg",
        wide.to_degrees(),
        narrow.to_degrees()
    );
    b.update(&[ev(1.0, 0.01)], 0.9);
    let bin = FRAC_PI_2 / BINS as f64;
    assert!(
        b.spread() >= bin / 12f64.sqrt() - 1e-12,
        "{} deg",
        b.spread().to_degrees()
    );
}

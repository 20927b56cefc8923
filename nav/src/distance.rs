//! A distance compared with a threshold exactly as `hypot` compares it, at a fraction of the
//! cost. The sum of squares decides wherever it is clearly on one side: all but a sliver of a
//! relative 1e-9 around the threshold, for thresholds within 1e-150..1e150. It is within a few
//! units of the last place of the true square, and `hypot` within one of the true distance, so
//! outside that sliver both say the same; inside it, and for any other threshold, `hypot` is
//! asked. NaN and infinities go to `hypot` or agree with it. (glibc's `hypot` was an eighth of
//! orthonav's time in a flight, nearly all of it in such comparisons.)

use std::cmp::Ordering;

/// How the distance `hypot(dx, dy)` compares with `r`, as `partial_cmp` of the two would say.
#[inline]
pub fn cmp(dx: f64, dy: f64, r: f64) -> Option<Ordering> {
    if (1e-150..=1e150).contains(&r) {
        // Squares order like the distances only for a threshold that is not negative, and
        // carry their rounding alone only where the threshold's square is a normal number.
        let (s, r2) = (dx * dx + dy * dy, r * r);
        if s < r2 * (1.0 - 1e-9) {
            return Some(Ordering::Less);
        }
        if s > r2 * (1.0 + 1e-9) {
            return Some(Ordering::Greater);
        }
    }
    dx.hypot(dy).partial_cmp(&r)
}

/// `hypot(dx, dy) < r`.
#[inline]
pub fn lt(dx: f64, dy: f64, r: f64) -> bool {
    cmp(dx, dy, r) == Some(Ordering::Less)
}

/// `hypot(dx, dy) >= r`.
#[inline]
pub fn ge(dx: f64, dy: f64, r: f64) -> bool {
    matches!(cmp(dx, dy, r), Some(Ordering::Greater | Ordering::Equal))
}

/// `hypot(dx, dy) > r`.
#[inline]
pub fn gt(dx: f64, dy: f64, r: f64) -> bool {
    cmp(dx, dy, r) == Some(Ordering::Greater)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn agree(dx: f64, dy: f64, r: f64) {
        let d = dx.hypot(dy);
        assert_eq!(cmp(dx, dy, r), d.partial_cmp(&r), "{dx} {dy} {r}");
        assert_eq!(lt(dx, dy, r), d < r);
        assert_eq!(ge(dx, dy, r), d >= r);
        assert_eq!(gt(dx, dy, r), d > r);
    }

    #[test]
    fn edges_agree_with_hypot() {
        let odd = [
            0.0,
            -0.0,
            1e-300,
            1e-160,
            1e160,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for &a in odd.iter().chain(&[f64::NAN, 3.0, -4.0]) {
            for &b in odd.iter().chain(&[f64::NAN, 4.0]) {
                for r in [0.0, 5.0, 1e-300, 1e300, f64::INFINITY, f64::NAN, -1.0] {
                    agree(a, b, r);
                }
            }
        }
    }

    #[test]
    fn thresholds_at_the_distance_itself_agree() {
        // Thresholds a few units of the last place either side of the distance.
        let mut x = 0.123_f64;
        for _ in 0..20_000 {
            x = (x * 7.3 + 0.377) % 3.1;
            let (dx, dy) = (x - 1.4, (x * 13.7) % 2.3 - 1.1);
            let d = dx.hypot(dy);
            let mut r = d;
            for _ in 0..4 {
                r = r.next_down();
            }
            for _ in 0..9 {
                agree(dx, dy, r);
                r = r.next_up();
            }
        }
    }

    proptest! {
        #[test]
        fn any_distance_agrees(dx in -1e3f64..1e3, dy in -1e3f64..1e3, r in 0.0f64..2e3) {
            agree(dx, dy, r);
            let d = dx.hypot(dy);
            agree(dx, dy, d);
        }
    }
}

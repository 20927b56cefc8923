//! The paper's `%` operator (equation 2): the signed distance from `a` to the nearest multiple
//! of `b`, with result in (-b/2, b/2]. Heading tracking (step 4) reads every wall direction
//! through it, so it must be exact for huge, tiny and negative inputs.

/// Signed distance from `a` to the nearest multiple of `b`, in (-b/2, b/2]; ties go to +b/2.
///
/// `b` must be positive and finite; otherwise the result is NaN.
/// The result is exact: `a - paper_mod(a, b)` is exactly an integer multiple of `b` in real
/// arithmetic. `%` (fmod) is exact, and the single correction `r -+ b` is exact too because `r`
/// then lies within a factor of two of `b` (Sterbenz). That makes the operator idempotent
/// bit for bit, which `rem_euclid` is not (it rounds `-1e-20 mod 1` up to `1`).
pub fn paper_mod(a: f64, b: f64) -> f64 {
    if !(b > 0.0 && b.is_finite() && a.is_finite()) {
        return f64::NAN;
    }
    let r = a % b; // sign of a, |r| < b
    let half = 0.5 * b;
    if r > half {
        r - b
    } else if r <= -half {
        r + b
    } else {
        r
    }
}

/// Wrap an angle to (-pi, pi].
pub fn wrap_pi(a: f64) -> f64 {
    paper_mod(a, std::f64::consts::TAU)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn known_values() {
        assert_eq!(paper_mod(0.0, 1.0), 0.0);
        assert_eq!(paper_mod(0.5, 1.0), 0.5);
        assert_eq!(paper_mod(-0.5, 1.0), 0.5, "ties go to +b/2");
        assert_eq!(paper_mod(0.75, 1.0), -0.25);
        assert_eq!(paper_mod(-0.75, 1.0), 0.25);
        assert_eq!(paper_mod(-1e-20, 1.0), -1e-20);
        assert_eq!(paper_mod(7.0, 2.0), 1.0, "7 = 3*2 + 1: a tie, goes to +b/2");
        assert_eq!(paper_mod(-7.0, 2.0), 1.0);
        assert!(paper_mod(1.0, 0.0).is_nan());
        assert!(paper_mod(1.0, -1.0).is_nan());
        assert!(paper_mod(f64::INFINITY, 1.0).is_nan());
    }

    fn in_range(r: f64, b: f64) -> bool {
        r > -b / 2.0 && r <= b / 2.0
    }

    proptest! {
        #[test]
        fn range_and_congruence(a in prop_oneof![-1e12f64..1e12, -10.0f64..10.0, -1e-12f64..1e-12,
                                                  -1e300f64..1e300],
                                b in prop_oneof![1e-6f64..1e3, 0.1f64..7.0]) {
            let r = paper_mod(a, b);
            prop_assert!(in_range(r, b), "a={a} b={b} r={r}");
            let k = (a - r) / b;
            // a - r is an exact multiple of b; the division rounds, so allow ulps of k.
            prop_assert!((k - k.round()).abs() <= 1e-9 * k.abs().max(1.0), "a={a} b={b} k={k}");
        }

        #[test]
        fn idempotent(a in -1e9f64..1e9, b in 1e-3f64..1e3) {
            let r = paper_mod(a, b);
            prop_assert_eq!(paper_mod(r, b), r);
        }

        #[test]
        fn periodic(a in -1e3f64..1e3, b in 0.01f64..10.0, k in -1000i32..1000) {
            let r1 = paper_mod(a, b);
            let r2 = paper_mod(a + k as f64 * b, b);
            // a + k*b rounds once; compare as points on the circle of circumference b.
            let d = paper_mod(r1 - r2, b).abs();
            prop_assert!(d <= 1e-9 * (a.abs() + (k as f64 * b).abs()).max(1.0), "r1={r1} r2={r2}");
        }

        #[test]
        fn nearest_multiple(a in -1e4f64..1e4, b in 0.01f64..10.0) {
            let r = paper_mod(a, b);
            let n = ((a - r) / b).round();
            for m in [n - 1.0, n + 1.0] {
                prop_assert!((a - m * b).abs() + 1e-9 * a.abs().max(1.0) >= r.abs());
            }
        }
    }
}

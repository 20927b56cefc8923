//! Python's own float operations where they are not one IEEE operation: `math.hypot` (CPython
//! 3.11's `vector_norm`, not libm's `hypot`), the float `%` (fmod and a sign fix-up), and the
//! builtins `min`/`max` of two floats (the first argument unless the second is strictly
//! smaller or larger, so a NaN never wins from the second place). The plant's kernel uses these
//! where the Python plant does, so its figures are Python's bit for bit.

use std::f64::consts::PI;

/// `math.hypot(x, y)` as CPython 3.11 computes it (Modules/mathmodule.c `vector_norm`, with
/// its fma-based `dl_mul`): scaling by a power of two, exact squares, a compensated sum and a
/// differential correction of the square root.
pub fn hypot(x: f64, y: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    let found_nan = ax.is_nan() || ay.is_nan();
    let mut max = 0.0;
    for v in [ax, ay] {
        if v > max {
            max = v;
        }
    }
    if max.is_infinite() {
        return max;
    }
    if found_nan {
        return f64::NAN;
    }
    if max == 0.0 {
        return max;
    }
    let max_e = frexp_exp(max);
    if max_e < -1023 {
        // Subnormal inputs: scaled up by DBL_MIN first, as CPython does.
        let m = f64::MIN_POSITIVE;
        return m * norm_scaled([ax / m, ay / m], frexp_exp(max / m));
    }
    norm_scaled([ax, ay], max_e)
}

/// The exponent `frexp` gives (`v` = m * 2^e with 0.5 <= m < 1), for finite `v` > 0.
fn frexp_exp(v: f64) -> i32 {
    let bits = v.to_bits();
    let e = ((bits >> 52) & 0x7ff) as i32;
    if e == 0 {
        // Subnormal: normalise by 2^64 first.
        let scaled = v * f64::from_bits(0x43f0_0000_0000_0000);
        return ((scaled.to_bits() >> 52) & 0x7ff) as i32 - 1022 - 64;
    }
    e - 1022
}

/// 2^e as a double, for the exponents `vector_norm`'s scaling needs.
fn ldexp1(e: i32) -> f64 {
    let mut r = 1.0f64;
    let step = if e >= 0 { 2.0 } else { 0.5 };
    for _ in 0..e.unsigned_abs() {
        r *= step;
    }
    r
}

fn dl_mul(x: f64, y: f64) -> (f64, f64) {
    let z = x * y;
    (z, x.mul_add(y, -z))
}

fn dl_fast_sum(a: f64, b: f64) -> (f64, f64) {
    let x = a + b;
    (x, (a - x) + b)
}

fn norm_scaled(vec: [f64; 2], max_e: i32) -> f64 {
    let scale = ldexp1(-max_e);
    let (mut csum, mut frac1, mut frac2) = (1.0f64, 0.0f64, 0.0f64);
    for v in vec {
        let x = v * scale;
        let (hi, lo) = dl_mul(x, x);
        let (s, e) = dl_fast_sum(csum, hi);
        csum = s;
        frac1 += lo;
        frac2 += e;
    }
    let mut h = (csum - 1.0 + (frac1 + frac2)).sqrt();
    let (hi, lo) = dl_mul(-h, h);
    let (s, e) = dl_fast_sum(csum, hi);
    csum = s;
    frac1 += lo;
    frac2 += e;
    let x = csum - 1.0 + (frac1 + frac2);
    h += x / (2.0 * h);
    h / scale
}

/// Python's float `a % b`: fmod, then the sign of the divisor.
pub fn py_mod(a: f64, b: f64) -> f64 {
    let m = a % b;
    if m != 0.0 {
        if (b < 0.0) != (m < 0.0) {
            m + b
        } else {
            m
        }
    } else {
        0.0f64.copysign(b)
    }
}

/// `emulators/pixhawk/vehicle.py` `wrap_pi`: an angle in [-pi, pi).
pub fn wrap_pi(a: f64) -> f64 {
    py_mod(a + PI, 2.0 * PI) - PI
}

/// Python's `min(a, b)` of two floats.
pub fn py_min(a: f64, b: f64) -> f64 {
    if b < a {
        b
    } else {
        a
    }
}

/// Python's `max(a, b)` of two floats.
pub fn py_max(a: f64, b: f64) -> f64 {
    if b > a {
        b
    } else {
        a
    }
}

/// `vehicle.py` `_clip`: `lo if x < lo else hi if x > hi else x`.
pub fn clip(x: f64, lo: f64, hi: f64) -> f64 {
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

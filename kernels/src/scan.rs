//! One revolution's ranges as the scanner reports them: noise, millimetres, error codes and
//! intensities (emulators/scip/scan.py `ScanSampler.revolution`, whose numpy path this is, bit
//! for bit: the same operations per beam, `np.rint` as rounding half to even).

/// The noise model and the codes of one scanner model (emulators/scip/models.py).
#[repr(C)]
pub struct ScanModelC {
    pub sigma_near_m: f64,
    pub sigma_far_m: f64,
    pub far_fraction: f64,
    pub knee_m: f64,
    pub dmin: f64,
    pub dmax: f64,
    pub no_return: i64,
    pub too_near: i64,
    pub out_of_range: i64,
    pub weak: i64,
}

/// Distance (mm or an error code) and intensity of one beam: `range_m` (inf: no return),
/// `weak` (a weak return), `normal` (a standard normal draw for its noise).
pub fn beam(m: &ScanModelC, range_m: f64, weak: bool, normal: f64) -> (i64, i64) {
    let finite = range_m.is_finite();
    let r = if finite { range_m } else { 0.0 };
    // `if n.far_fraction` in Python: any value but zero (NaN included) scales with range.
    let far = if m.far_fraction != 0.0 {
        m.far_fraction * r
    } else {
        m.sigma_far_m
    };
    let sigma = if r <= m.knee_m { m.sigma_near_m } else { far };
    let mm = ((r + normal * sigma) * 1000.0).round_ties_even();
    let mut dist = if mm < m.dmin { m.too_near as f64 } else { mm };
    if mm > m.dmax {
        dist = m.out_of_range as f64;
    }
    if weak {
        dist = m.weak as f64;
    }
    if !finite {
        dist = m.no_return as f64;
    }
    let dist = dist as i64;
    let inten = if finite && !weak {
        12000.0 / (1.0 + r)
    } else {
        150.0
    };
    let inten = inten.round_ties_even().clamp(0.0, 262143.0) as i64;
    (dist, if dist as f64 >= m.dmin { inten } else { 0 })
}

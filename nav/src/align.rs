//! Step 4 refined (beyond the paper, used without a gyro): the frame's rotation against the
//! surfaces of the reference frame's scan.
//!
//! Step 4 reads each frame's heading afresh from its lines on the alpha grid, so every frame
//! carries its own lines' direction noise: in a cluttered room a few short walls leave it off
//! by a degree one frame and not the next, and the motion between frames turns by that much
//! more or less than the vehicle did. Every point of the scan against the reference's
//! surfaces (as `refine::refine_on_surfaces`, with the rotation free as well as the
//! translation) gives the rotation since the reference to a fraction of that. The localizer
//! weighs it against step 4's (`keyframe_turn_weight`): the reference's heading carries the
//! frames between references, and the grid keeps the whole from drifting.

use crate::surfaces::{rot, Surfaces};

/// How the alignment pairs and weighs, metres and radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlignParams {
    /// The pairing gates, widest first; each runs up to `iterations` solves.
    pub gates: [f64; 4],
    pub iterations: usize,
    /// Scale of the Cauchy weight `1 / (1 + (r / c)^2)` of a residual `r`.
    pub cauchy: f64,
    /// Fewer paired points than this give no alignment.
    pub min_points: usize,
    /// A point pairs only with a reference point whose surface faces within this of its own
    /// (cosine of the angle between the normals).
    pub min_normal_cos: f64,
    /// A rotation beyond this is no small correction of step 4 but a wrong alignment.
    pub max_turn: f64,
}

/// The rotation that puts the frame's points on the reference's surfaces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Alignment {
    /// Counter-clockwise, radians: the heading is `turn` more than the frame's points assumed.
    pub turn: f64,
    /// How the best translation moves per radian of `turn` (map axes, metres per radian): the
    /// points far from the vehicle swing with the rotation.
    pub shift_per_turn: [f64; 2],
    /// The translation that goes with `turn` (map axes, from the reference's vehicle).
    pub t: [f64; 2],
    /// Standard deviation of `turn`, radians: the residuals' scatter through the solve's
    /// information (an optimistic figure: neighbouring points' errors are not independent).
    pub sigma: f64,
    /// How many more of the frame's points lie on the reference's surfaces (within the last
    /// gate) after the alignment than at its start, as a share of the frame's points.
    pub gain: f64,
    /// Points paired in the last solve.
    pub paired: usize,
}

/// The symmetric 3x3 normal equations of (rotation, x, y).
#[derive(Debug, Clone, Copy, Default)]
struct Normal3 {
    h: [[f64; 3]; 3],
    g: [f64; 3],
}

impl Normal3 {
    fn add(&mut self, w: f64, j: [f64; 3], r: f64) {
        for a in 0..3 {
            for b in 0..3 {
                self.h[a][b] += w * j[a] * j[b];
            }
            self.g[a] += w * j[a] * r;
        }
    }
}

/// `m^-1 v` for a symmetric 3x3 `m` (cofactors); None when singular.
fn solve3(m: &[[f64; 3]; 3], v: [f64; 3]) -> Option<[f64; 3]> {
    let c = |a: usize, b: usize, x: usize, y: usize| m[a][x] * m[b][y] - m[a][y] * m[b][x];
    let inv = [
        [c(1, 2, 1, 2), -c(0, 2, 1, 2), c(0, 1, 1, 2)],
        [-c(1, 2, 0, 2), c(0, 2, 0, 2), -c(0, 1, 0, 2)],
        [c(1, 2, 0, 1), -c(0, 2, 0, 1), c(0, 1, 0, 1)],
    ];
    let det = m[0][0] * inv[0][0] + m[0][1] * inv[1][0] + m[0][2] * inv[2][0];
    // A NaN determinant is singular too.
    if det.is_nan() || det.abs() <= 1e-12 {
        return None;
    }
    let row = |a: usize| (inv[a][0] * v[0] + inv[a][1] * v[1] + inv[a][2] * v[2]) / det;
    Some([row(0), row(1), row(2)])
}

/// One pass's normal equations at rotation `th` and translation `t`: every point paired with
/// the reference point nearest it within `gate` whose surface faces its own way; with the
/// points paired and their residuals' weighted variance.
fn pass(
    points: &Surfaces,
    surfaces: &Surfaces,
    (th, t): (f64, [f64; 2]),
    gate: f64,
    p: &AlignParams,
) -> (Normal3, usize, f64) {
    let mut ne = Normal3::default();
    let (mut n_used, mut sw, mut swrr) = (0, 0.0, 0.0);
    for (q, nq) in points.iter() {
        let qr = rot(th, q);
        let x = [qr[0] + t[0], qr[1] + t[1]];
        let Some((_, s, n)) = surfaces.nearest(x, gate) else {
            continue;
        };
        // A point the reference did not see lies nearest an edge facing another way.
        let nr = rot(th, nq);
        if (n[0] * nr[0] + n[1] * nr[1]).abs() < p.min_normal_cos {
            continue;
        }
        let r = n[0] * (x[0] - s[0]) + n[1] * (x[1] - s[1]);
        let w = 1.0 / (1.0 + (r / p.cauchy).powi(2));
        // d(n . x) / d(rotation) = n . (the point turned a quarter more).
        ne.add(w, [n[1] * qr[0] - n[0] * qr[1], n[0], n[1]], r);
        n_used += 1;
        sw += w;
        swrr += w * r * r;
    }
    (ne, n_used, swrr / sw.max(1e-12))
}

/// The rotation (about the vehicle) and translation that put `points` (this frame's, map
/// orientation, relative to its vehicle, with their surfaces' normals) on `surfaces` (the
/// reference's), from no rotation and translation `t0`. The translation is held to `t0`
/// along directions the surfaces leave unobserved (a weak prior, a thousandth of the
/// strongest information): a corridor's walls still say how the frame is turned. None when
/// too few points pair or the rotation is beyond `max_turn`.
pub fn align_on_surfaces(
    points: &Surfaces,
    surfaces: &Surfaces,
    t0: [f64; 2],
    p: &AlignParams,
) -> Option<Alignment> {
    let (mut th, mut t) = (0.0f64, t0);
    let mut last = None;
    for gate in p.gates {
        for _ in 0..p.iterations {
            let (ne, n_used, var_r) = pass(points, surfaces, (th, t), gate, p);
            if n_used < p.min_points {
                return None;
            }
            let lambda = 1e-3 * (ne.h[1][1] + ne.h[2][2]);
            let mut h = ne.h;
            h[1][1] += lambda;
            h[2][2] += lambda;
            let g = [
                ne.g[0],
                ne.g[1] + lambda * (t[0] - t0[0]),
                ne.g[2] + lambda * (t[1] - t0[1]),
            ];
            let d = solve3(&h, g)?;
            th -= d[0];
            t = [t[0] - d[1], t[1] - d[2]];
            last = Some((h, n_used, var_r));
            if !th.is_finite() || th.abs() > p.max_turn {
                return None;
            }
            if d[0].abs() < 1e-5 && d[1].hypot(d[2]) < 1e-3 {
                break;
            }
        }
    }
    let (h, paired, var_r) = last?;
    let sigma = solve3(&h, [1.0, 0.0, 0.0]).map_or(f64::INFINITY, |c| (c[0] * var_r).sqrt());
    let gate = p.gates[p.gates.len() - 1];
    let gained = surfaces.count_on(points, th, t, gate) as f64
        - surfaces.count_on(points, 0.0, t0, gate) as f64;
    Some(Alignment {
        turn: th,
        shift_per_turn: shift_per_turn(&h),
        t,
        sigma,
        gain: gained / points.len().max(1) as f64,
        paired,
    })
}

/// At the optimum of normal equations `h`, how the best translation moves per radian more of
/// rotation: `-H_tt^-1 H_t,rot`.
fn shift_per_turn(h: &[[f64; 3]; 3]) -> [f64; 2] {
    let (a, b, c) = (h[1][1], h[1][2], h[2][2]);
    let det = a * c - b * b;
    let (hx, hy) = (h[0][1], h[0][2]);
    [-(c * hx - b * hy) / det, -(a * hy - b * hx) / det]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::surfaces::tests::along;
    use crate::surfaces::FitParams;

    fn params() -> AlignParams {
        AlignParams {
            gates: [0.3, 0.16, 0.085, 0.045],
            iterations: 3,
            cauchy: 0.03,
            min_points: 20,
            min_normal_cos: 30f64.to_radians().cos(),
            max_turn: 5f64.to_radians(),
        }
    }

    fn surfaces_of(pts: &[crate::scan::BeamPoint], psi: f64, spacing: f64) -> Surfaces {
        let mut s = Surfaces::default();
        let fit = FitParams {
            radius: 0.25,
            straightness: 0.2,
            spacing,
        };
        s.build_fitted(pts, psi, &fit);
        s
    }

    /// A room's corner with a box and a slanted edge before it, seen from `pos`, in the body
    /// frame of a vehicle at heading `psi`.
    fn room(pos: [f64; 2], psi: f64) -> Vec<crate::scan::BeamPoint> {
        let mut pts = along([3.0, -2.0], [3.0, 2.0], pos, 0.01);
        pts.extend(along([3.0, 2.0], [-1.0, 2.0], pos, 0.01));
        pts.extend(along([1.5, -1.0], [2.0, -0.6], pos, 0.01));
        pts.extend(along([1.0, 0.5], [1.0, 1.0], pos, 0.01));
        for b in pts.iter_mut() {
            b.p = rot(-psi, b.p);
        }
        pts
    }

    #[test]
    fn the_rotation_step_4_missed_is_found() {
        let reference = surfaces_of(&room([0.0, 0.0], 0.0), 0.0, 0.05);
        let (truth_pos, truth_psi) = ([0.15, -0.05], 0.3f64.to_radians());
        // Step 4 read the heading a degree low; the translation is right.
        let assumed = truth_psi - 1f64.to_radians();
        let now = surfaces_of(&room(truth_pos, truth_psi), assumed, 0.0);
        let a = align_on_surfaces(&now, &reference, truth_pos, &params()).expect("aligned");
        assert!(a.paired > 100, "{} points paired", a.paired);
        let err = (a.turn - 1f64.to_radians()).abs().to_degrees();
        assert!(err < 0.05, "turn {} deg", a.turn.to_degrees());
    }

    #[test]
    fn a_corridor_still_gives_the_rotation_and_holds_its_axis() {
        let corridor = |pos: [f64; 2], psi: f64| {
            let mut p = along([-3.0, 1.0], [3.0, 1.0], pos, 0.01);
            p.extend(along([3.0, -1.0], [-3.0, -1.0], pos, 0.01));
            for b in p.iter_mut() {
                b.p = rot(-psi, b.p);
            }
            p
        };
        let reference = surfaces_of(&corridor([0.0, 0.0], 0.0), 0.0, 0.05);
        let now = surfaces_of(&corridor([0.3, 0.0], 0.0), -0.5f64.to_radians(), 0.0);
        let a = align_on_surfaces(&now, &reference, [0.25, 0.0], &params()).expect("aligned");
        assert!(
            (a.turn.to_degrees() - 0.5).abs() < 0.05,
            "turn {}",
            a.turn.to_degrees()
        );
    }

    proptest::proptest! {
        /// Whatever the scans (a few walls anywhere, short or long, crossing or parallel, with
        /// noise and stray points), an alignment is either refused or finite within its bound.
        #[test]
        fn an_alignment_is_refused_or_finite(
            walls in proptest::collection::vec(
                ((-5.0f64..5.0, -5.0f64..5.0), (-5.0f64..5.0, -5.0f64..5.0)), 1..6),
            strays in proptest::collection::vec((-20.0f64..20.0, -20.0f64..20.0), 0..40),
            noise in 0.0f64..0.05,
            shift in (-0.5f64..0.5, -0.5f64..0.5),
            turn in -0.2f64..0.2,
        ) {
            let mut beams = Vec::new();
            for ((ax, ay), (bx, by)) in walls {
                if (bx - ax).hypot(by - ay) > 0.02 {
                    beams.extend(along([ax, ay], [bx, by], [0.0, 0.0], noise));
                }
            }
            beams.extend(strays.iter().map(|&(x, y)| crate::scan::BeamPoint {
                p: [x, y],
                range: x.hypot(y),
                index: 0,
            }));
            let reference = surfaces_of(&beams, 0.0, 0.05);
            let now = surfaces_of(&beams, turn, 0.0);
            if let Some(a) = align_on_surfaces(&now, &reference, [shift.0, shift.1], &params()) {
                proptest::prop_assert!(a.turn.abs() <= params().max_turn);
                proptest::prop_assert!(a.t.iter().chain(&a.shift_per_turn).all(|v| v.is_finite()));
                proptest::prop_assert!(!a.sigma.is_nan() && a.gain.is_finite());
            }
        }
    }

    #[test]
    fn too_few_points_give_no_alignment() {
        let reference = surfaces_of(&room([0.0, 0.0], 0.0), 0.0, 0.05);
        let far = surfaces_of(&room([2.0, 2.0], 0.0), 0.0, 0.0);
        assert_eq!(
            align_on_surfaces(&far, &reference, [0.0, 0.0], &params()),
            None
        );
    }
}

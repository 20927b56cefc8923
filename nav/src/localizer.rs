//! One frame of localization: scan -> points -> segments -> lines/features -> heading ->
//! association -> position; vertical scan -> height.
//! Map frame (docs/METHOD.md section 4): origin at the start position on the floor, x along the alpha-grid
//! wall direction nearest to the initial heading, y to its left, z up, yaw counter-clockwise.
//! The binary converts to NED (x, -y, -z, -yaw) at the MAVLink boundary.
//!
//! Every buffer lives in the `Localizer` and is cleared, not reallocated, per frame; the
//! reference frame's buffers are swapped with the current ones when a keyframe is taken.
//!
//! Beyond the paper: beams are de-skewed to the scan's timestamp with the yaw rate and velocity
//! (`Config::deskew`); horizontal beams that hit the floor under tilt are dropped once the
//! height is known (`floor_clearance_m`); point features must sit on grid lines (always);
//! association runs against a keyframe (`keyframes`, off = the paper's frame to frame).

mod coast;
mod keyframe_turn;
mod position;
mod rotation;
mod velocity;
mod vertical;

use crate::association::{
    to_map_lines, to_map_points, Associator, Gates, LineMatch, MapLine, MapPoint, PointMatch,
};
use crate::config::Config;
use crate::heading::{HeadingTracker, HeadingUpdate, PointTurn, TurnTracker};
use crate::height::HeightEstimator;
use crate::lines::{extract_features, flag_off_grid_features, FeatureParams, Line, PointFeature};
use crate::odometry::Weights;
use crate::scan::{scan_to_points, BeamPoint, BeamTable, Plane, Projection, Scan, ScanGeometry};
use crate::segmentation::{split_and_merge, SegParams};
use crate::surfaces::Surfaces;

/// Attitude from the autopilot as MAVLink gives it (NED/FRD: roll right-wing-down positive,
/// pitch nose-up positive, yaw rate clockwise positive), radians and rad/s.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Attitude {
    pub roll: f64,
    pub pitch: f64,
    /// None when the autopilot has not sent one: no gyro prediction, no rotation de-skew.
    pub yaw_rate: Option<f64>,
}

/// The estimate after a horizontal frame, in the map frame (FLU-style, metres, radians).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Estimate {
    /// Timestamp of the horizontal scan (the scanner's clock, seconds): the pose holds at the
    /// sweep's start, every beam having been de-skewed to it.
    pub t: f64,
    /// Position of the body origin in the map frame, metres.
    pub x: f64,
    pub y: f64,
    /// Height of the body origin above the floor (latest vertical scan), metres.
    pub z: f64,
    /// Heading, counter-clockwise from map x, (-pi, pi].
    pub yaw: f64,
    /// Velocity in the map frame (filtered differences of positions), m/s.
    pub vx: f64,
    pub vy: f64,
    /// Vertical velocity (filtered differences of heights on the vertical scanner's clock).
    pub vz: f64,
    /// False when heading coasted (no usable line) this frame.
    pub heading_ok: bool,
    /// False when no floor was identified in the latest vertical scan.
    pub height_ok: bool,
    /// Lines that agreed on the heading this frame.
    pub lines_used: usize,
    /// Point and line matches that entered the position solution.
    pub points_matched: usize,
    pub lines_matched: usize,
}

/// The frame features are associated against.
#[derive(Default)]
struct Reference {
    valid: bool,
    pos: [f64; 2],
    psi: f64,
    points: Vec<MapPoint>,
    lines: Vec<MapLine>,
    /// Its scan's points and their surfaces (`surface_refine` only).
    surfaces: Surfaces,
    /// Variance of its heading, radians squared (`keyframe_turn` only).
    heading_var: f64,
}

pub struct Localizer {
    cfg: Config,
    alpha: f64,
    horizontal: ScanGeometry,
    seg: SegParams,
    features: FeatureParams,
    weights: Weights,
    gates: Gates,
    heading: HeadingTracker,
    /// The previous frame's lines, for the turn since it without a gyro.
    turn: TurnTracker,
    /// The previous frame's points, for that turn where the lines' is unsure.
    point_turn: PointTurn,
    height: HeightEstimator,
    assoc: Associator,
    // per-frame buffers
    table: BeamTable,
    pts: Vec<BeamPoint>,
    lines: Vec<Line>,
    feats: Vec<PointFeature>,
    cur_points: Vec<MapPoint>,
    cur_lines: Vec<MapLine>,
    /// Every point of the frame in map orientation (the dense refinement's).
    cur_dense: Vec<[f64; 2]>,
    /// The frame's points and their surfaces (the surface refinement's).
    cur_surfaces: Surfaces,
    point_matches: Vec<PointMatch>,
    line_matches: Vec<LineMatch>,
    reference: Reference,
    // state
    pos: [f64; 2],
    vel: [f64; 2],
    last_t: Option<f64>,
    /// Heading rate over the last frame with lines, rad/s (counter-clockwise): the prediction
    /// and de-skew rate without a gyro.
    heading_rate: f64,
    /// Variance of this frame's heading, radians squared (`keyframe_turn` only).
    heading_var: f64,
    /// Share of this frame's points the alignment with the reference paired (`keyframe_turn`;
    /// 0 where it did not run).
    aligned_share: f64,
    z: f64,
    vz: f64,
    height_ok: bool,
    /// Height of the ceiling above the floor, once the vertical scanner has seen it.
    ceiling: Option<f64>,
    last_vertical_t: Option<f64>,
    est: Estimate,
    /// The pose dead-reckoned since the last frame (`propagate`).
    coast: Option<coast::Coast>,
    /// Uncertainty of the pose the frame after a gap starts from, metres (0: normal gates).
    reacquire_sigma: f64,
    /// Time and position of the frames within `dead_reckon_velocity_window_s`, oldest first.
    recent: std::collections::VecDeque<(f64, [f64; 2])>,
    /// The velocity's filter (`vel` is its velocity after each frame).
    velocity: velocity::VelocityFilter,
}

impl Localizer {
    pub fn new(cfg: &Config, horizontal: ScanGeometry, vertical: ScanGeometry) -> Self {
        let beams = horizontal.amax.saturating_sub(horizontal.amin) as usize + 1;
        Localizer {
            cfg: cfg.clone(),
            alpha: cfg.alpha(),
            horizontal,
            seg: SegParams::from_config(cfg),
            features: FeatureParams::from_config(cfg),
            weights: Weights::from_config(cfg),
            gates: Gates {
                point: cfg.point_gate_m,
                line_offset: cfg.line_offset_gate_m,
                line_overlap: cfg.line_min_overlap_m,
                line_angle: cfg.line_angle_gate_deg.to_radians(),
            },
            heading: HeadingTracker::with_weighting(
                cfg.alpha(),
                cfg.heading_outlier_deg.to_radians(),
                cfg.heading_min_line_m,
                cfg.heading_weight,
            ),
            turn: TurnTracker::default(),
            point_turn: PointTurn::default(),

            height: HeightEstimator::new(cfg, vertical),
            assoc: Associator::default(),
            table: BeamTable::default(),
            pts: Vec::with_capacity(beams),
            lines: Vec::with_capacity(64),
            feats: Vec::with_capacity(128),
            cur_points: Vec::with_capacity(128),
            cur_lines: Vec::with_capacity(64),
            cur_dense: Vec::with_capacity(beams),
            cur_surfaces: Surfaces::default(),
            point_matches: Vec::with_capacity(128),
            line_matches: Vec::with_capacity(64),
            reference: Reference {
                points: Vec::with_capacity(128),
                lines: Vec::with_capacity(64),
                ..Reference::default()
            },
            pos: [0.0; 2],
            vel: [0.0; 2],
            last_t: None,
            heading_rate: 0.0,
            heading_var: 0.0,
            aligned_share: 0.0,
            z: 0.0,
            vz: 0.0,
            height_ok: false,
            ceiling: None,
            last_vertical_t: None,
            est: Estimate::default(),
            coast: None,
            reacquire_sigma: 0.0,
            recent: std::collections::VecDeque::new(),
            velocity: velocity::VelocityFilter::new(cfg),
        }
    }

    /// Process one horizontal scan with the attitude matched to its time; returns the estimate.
    pub fn process_horizontal(&mut self, scan: &Scan, att: Attitude) -> Estimate {
        let t = scan.timestamp_s;
        let att = level_if_unknown(att);
        let dt = self.frame_interval(t, att);
        // Steps 1-3.
        let proj = self.projection(att);
        self.extract_features(scan, &proj);
        // Step 4.
        let hu = self.track_heading(att, dt);
        let est = self.frame_estimate(t, &hu);
        if !self.heading.initialized() {
            // No wall yet: the map frame is not defined, stay at the origin.
            self.est = est;
            return est;
        }
        self.features_to_map(hu.psi);
        // Steps 5-7.
        let matched = self.track_position(att, hu.psi, dt);
        let refined = self.cfg.surface_refine
            && matched.0 + matched.1 < self.cfg.surface_refine_below_matches;
        let psi = self.turn_on_reference(att, hu.psi, refined);
        if psi != hu.psi {
            self.features_to_map(psi);
        }
        self.turn
            .remember(&self.lines, psi, self.cfg.heading_min_line_m);
        // Only where the next frame may need the points' turn: without a gyro (sorting a
        // UTM-30LX's points every frame doubled a frame's cost with one).
        if self.cfg.turn_from_points && self.cfg.turn_from_scans && self.gyro_rate(att).is_none() {
            self.point_turn.remember(&self.pts, psi);
        } else {
            // Points older than the previous frame are no previous frame to turn from.
            self.point_turn.forget();
        }
        self.update_reference(matched, psi);
        self.publish(est, psi, matched)
    }

    /// Seconds since the previous horizontal frame, 0 when there is none to extrapolate from.
    fn frame_interval(&mut self, t: f64, att: Attitude) -> f64 {
        // A gap longer than the scanner-loss timeout is dead-reckoned on the attitude stream
        // (beyond the paper): the frame predicts from there. Beyond that bound (or with time
        // going backwards after a re-enumeration) the velocity is void: predict from rest.
        let last_t = self.last_t;
        let dt = match last_t {
            Some(last) if t > last && t - last <= self.cfg.scanner_loss_timeout_s => t - last,
            Some(last) if t > last && self.resume_from_gap(t, att) => 0.0,
            _ => {
                self.restart_motion(self.pos, [0.0; 2], 0.0);
                0.0
            }
        };
        if dt == 0.0 {
            self.recent.clear(); // a mean velocity across a gap or a restart means nothing
        }
        if t.is_finite() {
            self.last_t = Some(t);
        }
        dt
    }

    /// Step 1's projection of this frame: tilt, floor and ceiling filters, de-skew.
    fn projection(&self, att: Attitude) -> Projection {
        let c = &self.cfg;
        let mut proj = Projection::new(
            &c.horizontal_mount,
            att.roll,
            att.pitch,
            Plane::Xy,
            c.dmin_m,
            c.dmax_m,
        );
        // Tilted, the scan plane meets the floor: a "wall" across the heading that moves with
        // pitch. Drop beams ending near it once the height is known, and near the ground always
        // (lifting off, the floor may be lost for a few frames), there within half the scanner's
        // height above it: a level plane keeps every beam, the floor's line under tilt goes.
        if self.height_ok || self.z <= c.floor_filter_min_height_m {
            let scanner_height = self.z + proj.offset[2];
            proj.min_z = -self.z + c.floor_clearance_m.min(0.5 * scanner_height);
        }
        // Likewise the ceiling, once the vertical scanner has seen it: tilted, the scan plane
        // meets it in a straight line across the heading (through a window or a door too) that
        // moves with the tilt, not with the vehicle.
        if let (true, Some(ceiling)) = (
            self.height_ok && self.z > c.floor_filter_min_height_m,
            self.ceiling,
        ) {
            proj.max_z = (ceiling - self.z - c.ceiling_clearance_m).max(c.ceiling_clearance_m);
        }
        if c.deskew {
            // A sweep takes a revolution; moving beams into the pose at the timestamp keeps a
            // wall straight while turning. MAVLink yaw rate is clockwise positive.
            // Without a gyro, the heading rate of the previous frames (beyond the paper).
            proj.yaw_rate = match self.gyro_rate(att) {
                Some(r) => -r,
                None if c.deskew_from_motion => self.heading_rate,
                None => 0.0,
            };
            let (s, co) = self.heading.psi().sin_cos();
            proj.velocity = [
                co * self.vel[0] + s * self.vel[1],
                -s * self.vel[0] + co * self.vel[1],
            ];
        }
        proj
    }

    /// Steps 1-3: points, lines, point features of the frame.
    fn extract_features(&mut self, scan: &Scan, proj: &Projection) {
        scan_to_points(&self.horizontal, scan, proj, &mut self.table, &mut self.pts);
        split_and_merge(&self.pts, &self.seg, &mut self.lines);
        extract_features(
            &self.pts,
            &self.lines,
            &self.seg,
            &self.features,
            &mut self.feats,
        );
    }

    /// The frame's estimate before the position step: time, height, heading status.
    fn frame_estimate(&self, t: f64, hu: &HeadingUpdate) -> Estimate {
        Estimate {
            // a timestamp that is no number keeps the last one (the frame still counts)
            t: if t.is_finite() { t } else { self.est.t },
            z: self.z,
            vz: self.vz,
            height_ok: self.height_ok,
            heading_ok: hu.ok,
            lines_used: hu.lines_used,
            ..self.est
        }
    }

    /// The frame's features in the map frame's orientation, off-grid point features flagged.
    fn features_to_map(&mut self, psi: f64) {
        flag_off_grid_features(&self.lines, &mut self.feats);
        to_map_points(&self.feats, psi, &mut self.cur_points);
        to_map_lines(
            &self.lines,
            psi,
            self.alpha,
            self.cfg.line_angle_gate_deg.to_radians(),
            self.cfg
                .off_grid_lines
                .then_some(self.cfg.heading_min_line_m),
            &mut self.cur_lines,
        );
    }

    /// The estimate with the frame's pose, velocity and match counts.
    fn publish(&mut self, mut est: Estimate, psi: f64, matched: (usize, usize)) -> Estimate {
        let (points_matched, lines_matched) = matched;
        est.x = self.pos[0];
        est.y = self.pos[1];
        est.yaw = psi;
        est.vx = self.vel[0];
        est.vy = self.vel[1];
        est.points_matched = points_matched;
        est.lines_matched = lines_matched;
        self.est = est;
        est
    }

    /// The latest estimate (zero pose before the first frame).
    pub fn estimate(&self) -> Estimate {
        let mut e = self.est;
        e.height_ok = self.height_ok;
        e
    }

    /// Lines of the last horizontal frame (body frame, level), for plotting and diagnostics.
    pub fn lines(&self) -> &[Line] {
        &self.lines
    }

    /// Point features of the last horizontal frame (body frame, level).
    pub fn features(&self) -> &[PointFeature] {
        &self.feats
    }
}

/// A NaN attitude (a bad message) must not poison every point: assume level.
fn level_if_unknown(att: Attitude) -> Attitude {
    if att.roll.is_finite() && att.pitch.is_finite() {
        att
    } else {
        Attitude {
            roll: 0.0,
            pitch: 0.0,
            ..att
        }
    }
}

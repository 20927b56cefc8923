//! Every tuning constant in one place, the paper's values as defaults, overridable from TOML.
//! Lengths in metres, angles in degrees (as in files), times in seconds.
//! An unknown key is an error that names it, so a typo never silently leaves a default in force.
//! Long because it is one table: every constant with its meaning, its default and its check.

use serde::Deserialize;

/// Which matches drive translation (docs/METHOD.md section 5 step 7; the paper's figures 4-6).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum TranslationMode {
    /// Point features (corners, end points) only.
    Points,
    /// Line offsets along their normals only.
    Lines,
    /// Both, in one weighted least-squares problem.
    Both,
}

/// How lines vote on heading (docs/METHOD.md section 5 step 4).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum HeadingWeight {
    /// By length, as the paper.
    Length,
    /// By the inverse variance of the line's direction: points times length squared.
    Information,
    /// As `Information`, with the fit's own rms as the noise: a bent or ragged segment
    /// (clutter, furniture) votes far less than a straight wall of the same size.
    Fit,
}

/// Where the yaw rate comes from (docs/METHOD.md section 5 step 4).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum GyroSource {
    /// The autopilot's rate when it reports a working gyro (SYS_STATUS, finite rates).
    Auto,
    /// Ignore any rate the autopilot sends, as if it had no gyro (a development switch for
    /// benches that report zeros instead of "no gyro").
    Absent,
}

/// A scanner's mount on the airframe (CONTRACT.md): body FLU <- scanner,
/// R = Rz(yaw) * Ry(pitch) * Rx(roll).
#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Mount {
    /// Position of the scanner's origin in the body frame (FLU), metres.
    pub position_m: [f64; 3],
    /// Roll, pitch, yaw of the scanner in the body frame, degrees.
    pub rpy_deg: [f64; 3],
}

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// The wall grid angle, degrees: every wall direction is a multiple of it.
    pub alpha_deg: f64,

    // --- step 1: scan to points ---
    /// Nearest range kept, metres (on top of the device's DMIN; values below DMIN are error codes).
    pub dmin_m: f64,
    /// Farthest range kept, metres (on top of the device's DMAX).
    pub dmax_m: f64,
    /// Move every beam into the pose at the scan's timestamp with the yaw rate and velocity
    /// (a sweep lasts a revolution: at 2 rad/s a 40 Hz scan bends by 2 degrees).
    pub deskew: bool,
    /// Mount of the horizontal scanner (UTM-30LX).
    pub horizontal_mount: Mount,
    /// Mount of the vertical scanner (URG-04LX).
    pub vertical_mount: Mount,

    /// Horizontal beams ending lower than this above the floor are dropped (they hit the floor
    /// when the airframe tilts), metres.
    pub floor_clearance_m: f64,
    /// The floor filter acts only above this height (on the ground every beam is near it), metres.
    pub floor_filter_min_height_m: f64,
    /// Horizontal beams ending higher than this below the ceiling are dropped (they hit the
    /// ceiling when the airframe tilts), once the vertical scanner has seen the ceiling, metres.
    pub ceiling_clearance_m: f64,

    // --- step 2: segmentation ---
    /// Range-jump threshold at zero range, metres: neighbours farther apart start a new cluster.
    pub jump_base_m: f64,
    /// Growth of the jump threshold per metre of range (beam spacing grows with range).
    pub jump_per_m: f64,
    /// Split while the largest perpendicular distance to the chord exceeds this, metres.
    pub split_threshold_m: f64,
    /// Growth of the split threshold per metre of range (range noise grows with range).
    pub split_per_m: f64,
    /// Merge adjacent segments whose directions differ by less than this, degrees ...
    pub merge_angle_deg: f64,
    /// ... and whose offsets (Hesse d) differ by less than this, metres.
    pub merge_offset_m: f64,
    /// Drop clusters and segments with fewer points.
    pub min_segment_points: usize,
    /// Drop segments shorter than this, metres.
    pub min_segment_length_m: f64,

    // --- step 3: features ---
    /// Adjacent segments meeting within this of a multiple of alpha make a corner, degrees.
    pub corner_angle_tol_deg: f64,
    /// The line intersection must lie this close to both end points to be a corner, metres.
    pub corner_max_gap_m: f64,
    /// End points of lines seen at a smaller angle between beam and line are unreliable
    /// (grazing incidence, a wall fading out of range) and flagged, degrees.
    pub feature_min_incidence_deg: f64,

    // --- step 4: heading ---
    /// Lines whose residual is farther than this from the consensus are outlier walls, degrees.
    pub heading_outlier_deg: f64,
    /// Lines shorter than this do not vote on heading, metres.
    pub heading_min_line_m: f64,
    /// How lines vote on the heading consensus.
    pub heading_weight: HeadingWeight,
    /// How they vote when there is no gyro rate: the consensus alone must then pick the mode,
    /// and ragged segments of clutter must not outvote straight walls.
    pub heading_weight_without_gyro: HeadingWeight,
    /// Predict the heading with the autopilot's yaw rate before reading the walls.
    pub gyro_prediction: bool,
    /// With the gyro prediction, lines whose residual is farther than this from it do not vote
    /// (the prediction is good to a degree per frame; a line far off it is no wall: the tilted
    /// scan plane meeting a ceiling, a floor or a table top), degrees.
    pub heading_max_step_deg: f64,
    /// Whether the autopilot's yaw rate is used at all (`absent`: never, as without a gyro).
    pub gyro: GyroSource,
    /// Without a gyro rate, predict the rotation from the previous frames' heading rate (a
    /// constant-rate model) and gate around it, instead of predicting no rotation.
    pub motion_prediction: bool,
    /// The yaw acceleration the motion prediction allows for: its gate is
    /// `heading_max_step_deg` plus this times the frame interval squared, degrees/s^2.
    pub motion_yaw_accel_dps2: f64,
    /// Without a gyro, de-skew with the heading rate of the previous frames (read from the
    /// scans' turn or the motion prediction, whichever is on; right for a
    /// scanner that sweeps at its declared rate; off by default: a log replayed at the
    /// recording's scan rate declares a slow sweep its fast scanner never had).
    pub deskew_from_motion: bool,
    /// Without a gyro rate, predict the rotation with the turn since the previous frame read
    /// from both frames' lines (every line, walls and furniture alike), and gate the grid
    /// consensus around it as around a gyro prediction (beyond the paper).
    pub turn_from_scans: bool,
    /// Without a gyro, choose the grid with an error belief carried between frames, each line
    /// a wall or clutter (`nav/src/heading/belief.rs`), instead of each frame's strongest mode.
    pub heading_belief: bool,
    /// Standard deviation of the turn read from the scans, per frame, degrees.
    pub turn_sigma_deg: f64,
    /// How far walls stray from the grid (added to a line's own direction noise), degrees.
    pub grid_sigma_deg: f64,
    /// Prior chance that a line is a wall rather than clutter.
    pub p_wall: f64,
    /// A line's evidence in the belief counts its length, divided by how many times its fit's
    /// rms exceeds the scan's noise (its straightest line's rms, at least 1 cm): a segment
    /// scattered well beyond the noise spans two surfaces or a bent one, and is no straight
    /// wall (`false`: its length alone).
    pub belief_count_by_fit: bool,
    /// Where fewer than two line pairs agree on the turn, or their turn's standard deviation
    /// is over `turn_points_sigma_deg`, take it from aligning every point of the two scans
    /// instead (`nav/src/heading/point_turn.rs`; beyond the paper).
    pub turn_from_points: bool,
    pub turn_points_sigma_deg: f64,
    /// The largest turn between two frames `turn_from_scans` looks for, degrees.
    pub turn_max_deg: f64,
    /// A line pair supports a turn when the line lands within this of the other's offset after
    /// the predicted translation, metres.
    pub turn_offset_gate_m: f64,
    /// Without a gyro, align every point of the frame with the reference's surfaces, the
    /// rotation free, and weigh step 4's heading against the one that alignment carries from
    /// the reference, by their variances (`nav/src/align.rs`, `localizer/keyframe_turn.rs`;
    /// beyond the paper; needs `surface_refine`'s surfaces and `heading_belief`).
    pub keyframe_turn: bool,
    /// The least standard deviation an alignment's turn is taken to have, degrees: its own
    /// figure counts every point as independent, and neighbouring points' errors are not.
    pub keyframe_turn_sigma_deg: f64,
    /// An alignment that turns the frame more than this is no correction of step 4, degrees.
    pub keyframe_turn_max_deg: f64,
    /// The alignment's translation is kept only where it puts at least this share more of the
    /// frame's points on the reference's surfaces than the feature solution (0: no fewer);
    /// elsewhere the feature solution stays, moved with the heading.
    pub keyframe_turn_min_gain: f64,

    // --- steps 5-6: association ---
    /// Mutual nearest point features must lie within this gate, metres.
    pub point_gate_m: f64,
    /// Matched lines' map normals must agree within this, degrees (also the grid-class gate).
    pub line_angle_gate_deg: f64,
    /// Matched lines' offsets must agree within this after prediction, metres.
    pub line_offset_gate_m: f64,
    /// Matched lines must overlap along their direction by at least this, metres.
    pub line_min_overlap_m: f64,
    /// Lines off the alpha grid (at least `heading_min_line_m` long) are associated too, each
    /// with a line of nearly the same map direction, along its own normal (beyond the paper:
    /// furniture and slanted partitions constrain the translation as walls do).
    pub off_grid_lines: bool,

    // --- step 7: position ---
    /// Which matches drive translation.
    pub translation_mode: TranslationMode,
    /// Associate against a keyframe (true) or the previous frame (false, the paper's way).
    pub keyframes: bool,
    /// Refine the translation with every point of the scan against the reference's lines
    /// (beyond the paper; `nav/src/refine.rs`).
    pub dense_refine: bool,
    /// The refinement's first pairing gate (the next passes halve it), metres.
    pub dense_gate_m: f64,
    /// Scale of the refinement's Cauchy weight on a point's residual, metres.
    pub dense_cauchy_m: f64,
    /// Where the feature solution rests on fewer than `surface_refine_below_matches` matches,
    /// refine the translation with every point of the scan against the surfaces of the
    /// reference's scan (beyond the paper; `refine_on_surfaces` in `nav/src/refine.rs`).
    pub surface_refine: bool,
    /// Refine on the surfaces only frames whose feature solution rests on fewer matches
    /// (with more, the features pin the translation better than points 3 cm noisy do).
    pub surface_refine_below_matches: usize,
    /// The surface refinement's first pairing gate, metres (the next passes narrow it).
    pub surface_gate_m: f64,
    /// ... and its last gate, metres (about three times the range noise: a narrower one cuts
    /// one side of the residuals off wherever the solution stands, and holds it there).
    pub surface_gate_min_m: f64,
    /// Each reference point's surface is fitted to the scan's points within this, metres.
    pub surface_normal_radius_m: f64,
    /// ... and kept only where their variance across the fit is under this share of that along.
    pub surface_straightness: f64,
    /// The surfaces keep one point every this far along the scan, metres.
    pub surface_spacing_m: f64,
    /// A point pairs with a reference point only when their surfaces face within this, degrees.
    pub surface_normal_gate_deg: f64,
    /// The refined translation is kept only when this share of the frame's points more lie on
    /// the reference's surfaces than at the feature solution (a plain corridor's walls say
    /// nothing along it: the points would move it by their noise).
    pub surface_min_gain: f64,
    /// Replace the keyframe when fewer matches than this remain.
    pub keyframe_min_matches: usize,
    /// Without a gyro, a frame whose keyframe alignment (`keyframe_turn`) paired at least this
    /// share of its points keeps the keyframe until it has moved or turned too far from it
    /// (above 1: the feature criteria always apply).
    pub keyframe_aligned_share: f64,
    /// Replace the keyframe after moving this far from it, metres.
    pub keyframe_max_distance_m: f64,
    /// Replace the keyframe after turning this far from it, degrees.
    pub keyframe_max_turn_deg: f64,
    /// Weight of a point match at zero range; falls as 1 / (1 + (r / point_weight_range_m)^2).
    pub point_weight: f64,
    /// Range at which a point match's weight has halved, metres.
    pub point_weight_range_m: f64,
    /// Weight of a line match per metre of (shorter) line length.
    pub line_weight_per_m: f64,
    /// An axis whose information is below this fraction of the strongest one is unobserved and
    /// follows the velocity prediction (a corridor's long axis).
    pub degeneracy_ratio: f64,
    /// Time constant of the low-pass filter on differenced headings (the heading rate without
    /// a gyro), seconds.
    pub velocity_tau_s: f64,
    /// The velocity's Kalman filter: error of the tilt's acceleration model, m/s^2 ...
    pub velocity_accel_sigma_mps2: f64,
    /// ... and of one frame's position along a direction its matches observe, metres.
    pub velocity_position_sigma_m: f64,
    /// Predict with the horizontal acceleration the tilt implies (thrust holding the weight),
    /// so that an axis the walls leave unobserved follows the vehicle instead of coasting.
    pub tilt_acceleration: bool,
    /// Linear drag of the airframe per unit mass, 1/s: acceleration = g tan(tilt) - drag * v.
    pub drag_per_s: f64,
    /// Below this height (the last one measured) the vehicle rests on its legs: its horizontal
    /// velocity is zero and a tilt accelerates nothing; above it the tilt model holds, metres.
    pub liftoff_height_m: f64,
    /// A gap between scans longer than this counts as scanner loss: the pose is dead-reckoned
    /// through it on the attitude stream (`dead_reckon_max_s`), else velocity and prediction
    /// restart from rest, seconds.
    pub scanner_loss_timeout_s: f64,
    /// Dead-reckon the pose through a scanner gap from the last velocity and the tilt-implied
    /// acceleration of every attitude sample, and re-acquire around that prediction (beyond
    /// the paper; off: the pose resumes from rest where the scans stopped).
    pub dead_reckon: bool,
    /// Gaps longer than this are not dead-reckoned: the pose restarts from rest, seconds.
    pub dead_reckon_max_s: f64,
    /// Growth of the dead-reckoned position's uncertainty: the acceleration model's error,
    /// m/s^2 (the bound grows as half of it times the gap squared) ...
    pub dead_reckon_accel_sigma_mps2: f64,
    /// ... plus the error of the velocity at the gap's start times the gap, m/s.
    pub dead_reckon_velocity_sigma_mps: f64,
    /// The velocity a gap starts from is the mean over this much of the frames before it, not
    /// the per-frame filter's (at 40 Hz that one carries a few tenths of a m/s of the
    /// positions' noise, a metre over 2 s of dead reckoning); 0 uses the filter's, seconds.
    pub dead_reckon_velocity_window_s: f64,
    /// After a gap, point and line gates widen by twice the uncertainty up to this, metres;
    /// never beyond half the spacing of the reference's own features along an axis (a
    /// repeated structure one period away must not fit).
    pub reacquire_gate_max_m: f64,
    /// A dead-reckoned pose more uncertain than this is no estimate to fly on, metres.
    pub dead_reckon_max_sigma_m: f64,
    /// While the scanner is silent, also send the dead-reckoned pose (within
    /// `dead_reckon_max_sigma_m`) as VISION_POSITION_ESTIMATE, for an autopilot that declares
    /// its position lost after half a second without vision (PX4's EKF2 dead-reckons on its
    /// own for EKF2_NOAID_TOUT). On by default: without it a 2 s gap at cruise lands the
    /// vehicle (docs/METHOD_NOTES.md, "Scanner gaps").
    pub coast_vision: bool,
    /// Judge the localization each frame and stop trusting it when it fails (beyond the paper,
    /// `nav/src/integrity.rs`): the flight then brakes on the pose dead-reckoned from the last
    /// trusted frame, holds and lands in place unless trust comes back.
    pub integrity: bool,
    /// Least share of the scan's valid beams on lines of `heading_min_line_m` or longer.
    pub integrity_min_line_share: f64,
    /// Below this share of beams on lines, their point-weighted rms may not exceed
    /// `integrity_max_line_rms_m` (metres): range noise scatters and bends, missing beams only
    /// shorten.
    pub integrity_noisy_line_share: f64,
    pub integrity_max_line_rms_m: f64,
    /// A heading change the gyro did not see is trusted up to alpha/2 less this, degrees
    /// (nearer the alias limit it cannot be told from its alias).
    pub integrity_alias_margin_deg: f64,
    /// Largest jump of the position from the last trusted frame's prediction, metres (plus
    /// half `max_accel_xy_mps2` times the interval squared).
    pub integrity_max_jump_m: f64,
    /// After distrust, a pose within this of the dead-reckoned one (or three of its sigmas)
    /// may be trusted again, metres ...
    pub integrity_recover_m: f64,
    /// ... with its heading within this of the dead-reckoned one, degrees ...
    pub integrity_recover_deg: f64,
    /// ... for this long, every frame passing, seconds.
    pub integrity_recover_s: f64,

    // --- step 8: height ---
    /// Lines within this of horizontal may be floor, degrees.
    pub floor_max_tilt_deg: f64,
    /// Lines within this of the farthest horizontal line belong to the floor group, metres.
    pub floor_group_m: f64,
    /// Floor candidates must be at least this long, metres.
    pub floor_min_length_m: f64,
    /// The floor may come nearer by this between vertical scans (plus the vertical speed
    /// limit times the time since the last height); a nearer farthest line is a table top or a
    /// sill with the floor out of view, metres.
    pub floor_jump_m: f64,
    /// Time constant of the low-pass filter on differenced heights (vertical velocity), seconds.
    pub vertical_velocity_tau_s: f64,

    // --- step 9: control (RPT) ---
    /// RPT x/y: epsilon (time scale; poles scale with 1/e).
    pub rpt_xy_e: f64,
    /// RPT x/y: natural frequency w, rad/s.
    pub rpt_xy_w: f64,
    /// RPT x/y: damping ratio zeta.
    pub rpt_xy_zeta: f64,
    /// RPT x/y: integral pole ki.
    pub rpt_xy_ki: f64,
    /// RPT z: epsilon.
    pub rpt_z_e: f64,
    /// RPT z: natural frequency w, rad/s.
    pub rpt_z_w: f64,
    /// RPT z: damping ratio zeta.
    pub rpt_z_zeta: f64,
    /// Saturation of the horizontal acceleration command (norm), m/s^2.
    pub max_accel_xy_mps2: f64,
    /// No further acceleration along the motion above this horizontal speed, m/s.
    pub max_speed_xy_mps: f64,
    /// Saturation of the vertical velocity command, m/s.
    pub max_speed_z_mps: f64,

    // --- step 10: reference ---
    /// Acceleration limit of the reference trajectory, m/s^2.
    pub reference_accel_mps2: f64,
    /// Yaw rate of the reference when turning, degrees per second.
    pub reference_yaw_rate_dps: f64,
}

impl Default for Config {
    /// Long because it is the one table of defaults, a line per constant.
    fn default() -> Self {
        Config {
            alpha_deg: 90.0,
            dmin_m: 0.10,
            dmax_m: 30.0,
            deskew: true,
            horizontal_mount: Mount {
                position_m: [0.0, 0.0, 0.10],
                rpy_deg: [0.0, 0.0, 0.0],
            },
            vertical_mount: Mount {
                position_m: [0.0, 0.0, 0.05],
                rpy_deg: [90.0, 90.0, 0.0],
            },
            floor_clearance_m: 0.15,
            floor_filter_min_height_m: 0.4,
            liftoff_height_m: 0.05,
            ceiling_clearance_m: 0.15,
            jump_base_m: 0.2,
            jump_per_m: 0.05,
            split_threshold_m: 0.12,
            split_per_m: 0.005,
            merge_angle_deg: 4.0,
            merge_offset_m: 0.08,
            min_segment_points: 6,
            min_segment_length_m: 0.25,
            corner_angle_tol_deg: 10.0,
            corner_max_gap_m: 0.25,
            feature_min_incidence_deg: 15.0,
            heading_outlier_deg: 4.0,
            heading_min_line_m: 0.4,
            heading_weight: HeadingWeight::Information,
            heading_weight_without_gyro: HeadingWeight::Information,
            gyro_prediction: true,
            heading_max_step_deg: 6.0,
            gyro: GyroSource::Auto,
            motion_prediction: false,
            motion_yaw_accel_dps2: 200.0,
            deskew_from_motion: false,
            turn_from_scans: true,
            heading_belief: true,
            turn_sigma_deg: 1.0,
            grid_sigma_deg: 2.0,
            p_wall: 0.5,
            belief_count_by_fit: true,
            turn_from_points: true,
            turn_points_sigma_deg: 2.0,
            turn_max_deg: 45.0,
            turn_offset_gate_m: 0.5,
            keyframe_turn: true,
            keyframe_turn_sigma_deg: 0.2,
            keyframe_turn_max_deg: 10.0,
            keyframe_turn_min_gain: 0.0,
            point_gate_m: 0.3,
            line_angle_gate_deg: 6.0,
            line_offset_gate_m: 0.3,
            line_min_overlap_m: 0.1,
            off_grid_lines: false,
            translation_mode: TranslationMode::Both,
            keyframes: true,
            dense_refine: false,
            dense_gate_m: 0.2,
            dense_cauchy_m: 0.03,
            surface_refine: true,
            surface_refine_below_matches: 5,
            surface_gate_m: 0.3,
            surface_gate_min_m: 0.045,
            surface_normal_radius_m: 0.25,
            surface_straightness: 0.2,
            surface_spacing_m: 0.05,
            surface_normal_gate_deg: 30.0,
            surface_min_gain: 0.02,
            keyframe_min_matches: 4,
            keyframe_aligned_share: 0.5,
            keyframe_max_distance_m: 0.5,
            keyframe_max_turn_deg: 15.0,
            point_weight: 1.0,
            point_weight_range_m: 5.0,
            line_weight_per_m: 1.0,
            degeneracy_ratio: 0.02,
            velocity_tau_s: 0.1,
            velocity_accel_sigma_mps2: 1.0,
            velocity_position_sigma_m: 0.02,
            tilt_acceleration: true,
            drag_per_s: 0.3,
            scanner_loss_timeout_s: 0.5,
            dead_reckon: true,
            dead_reckon_max_s: 8.0,
            dead_reckon_accel_sigma_mps2: 0.1,
            dead_reckon_velocity_sigma_mps: 0.05,
            dead_reckon_velocity_window_s: 0.5,
            reacquire_gate_max_m: 0.6,
            dead_reckon_max_sigma_m: 0.5,
            coast_vision: true,
            integrity: true,
            integrity_min_line_share: 0.1,
            integrity_noisy_line_share: 0.5,
            integrity_max_line_rms_m: 0.04,
            integrity_alias_margin_deg: 5.0,
            integrity_max_jump_m: 0.3,
            integrity_recover_m: 0.15,
            integrity_recover_deg: 10.0,
            integrity_recover_s: 1.0,
            floor_max_tilt_deg: 8.0,
            floor_group_m: 0.10,
            floor_min_length_m: 0.2,
            floor_jump_m: 0.25,
            vertical_velocity_tau_s: 0.2,
            rpt_xy_e: 1.0,
            rpt_xy_w: 0.99,
            rpt_xy_zeta: 0.707,
            rpt_xy_ki: 0.25,
            rpt_z_e: 1.0,
            rpt_z_w: 0.559,
            rpt_z_zeta: 2.0,
            max_accel_xy_mps2: 2.0,
            max_speed_xy_mps: 1.5,
            max_speed_z_mps: 0.8,
            reference_accel_mps2: 0.5,
            reference_yaw_rate_dps: 30.0,
        }
    }
}

impl Config {
    /// Parse a TOML override; unknown keys are an error naming the key.
    pub fn from_toml(text: &str) -> Result<Config, String> {
        let cfg: Config = toml::from_str(text).map_err(|e| e.to_string())?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Reject values the method cannot run with, naming the key.
    pub fn validate(&self) -> Result<(), String> {
        for (key, v) in self.positive_values() {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{key}: expected a positive number, got {v}"));
            }
        }
        if self.alpha_deg > 180.0 {
            return Err(format!(
                "alpha_deg: expected at most 180, got {}",
                self.alpha_deg
            ));
        }
        if !(self.dmin_m >= 0.0 && self.dmin_m < self.dmax_m) {
            return Err(format!(
                "dmin_m: expected 0 <= dmin_m < dmax_m, got {}",
                self.dmin_m
            ));
        }
        for (key, v) in self.non_negative_values() {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{key}: expected a number >= 0, got {v}"));
            }
        }
        if self.min_segment_points < 2 {
            return Err("min_segment_points: expected at least 2".to_string());
        }
        Ok(())
    }

    /// The keys that must be positive, with their values.
    fn positive_values(&self) -> [(&'static str, f64); 27] {
        [
            ("keyframe_turn_sigma_deg", self.keyframe_turn_sigma_deg),
            ("surface_spacing_m", self.surface_spacing_m),
            ("surface_gate_min_m", self.surface_gate_min_m),
            ("surface_straightness", self.surface_straightness),
            ("surface_normal_radius_m", self.surface_normal_radius_m),
            ("surface_gate_m", self.surface_gate_m),
            ("dense_gate_m", self.dense_gate_m),
            ("dense_cauchy_m", self.dense_cauchy_m),
            ("alpha_deg", self.alpha_deg),
            ("dmax_m", self.dmax_m),
            ("split_threshold_m", self.split_threshold_m),
            ("point_gate_m", self.point_gate_m),
            ("point_weight_range_m", self.point_weight_range_m),
            ("velocity_tau_s", self.velocity_tau_s),
            ("velocity_accel_sigma_mps2", self.velocity_accel_sigma_mps2),
            ("velocity_position_sigma_m", self.velocity_position_sigma_m),
            ("vertical_velocity_tau_s", self.vertical_velocity_tau_s),
            ("scanner_loss_timeout_s", self.scanner_loss_timeout_s),
            ("rpt_xy_e", self.rpt_xy_e),
            ("rpt_xy_w", self.rpt_xy_w),
            ("rpt_z_e", self.rpt_z_e),
            ("rpt_z_w", self.rpt_z_w),
            ("max_accel_xy_mps2", self.max_accel_xy_mps2),
            ("max_speed_xy_mps", self.max_speed_xy_mps),
            ("max_speed_z_mps", self.max_speed_z_mps),
            ("reference_accel_mps2", self.reference_accel_mps2),
            ("reference_yaw_rate_dps", self.reference_yaw_rate_dps),
        ]
    }

    /// The keys that must not be negative, with their values.
    fn non_negative_values(&self) -> [(&'static str, f64); 56] {
        [
            ("keyframe_aligned_share", self.keyframe_aligned_share),
            ("keyframe_turn_max_deg", self.keyframe_turn_max_deg),
            ("keyframe_turn_min_gain", self.keyframe_turn_min_gain),
            ("surface_min_gain", self.surface_min_gain),
            ("surface_normal_gate_deg", self.surface_normal_gate_deg),
            ("integrity_min_line_share", self.integrity_min_line_share),
            ("integrity_max_line_rms_m", self.integrity_max_line_rms_m),
            (
                "integrity_alias_margin_deg",
                self.integrity_alias_margin_deg,
            ),
            ("integrity_max_jump_m", self.integrity_max_jump_m),
            ("integrity_recover_m", self.integrity_recover_m),
            (
                "integrity_noisy_line_share",
                self.integrity_noisy_line_share,
            ),
            ("integrity_recover_deg", self.integrity_recover_deg),
            ("integrity_recover_s", self.integrity_recover_s),
            ("turn_max_deg", self.turn_max_deg),
            ("turn_offset_gate_m", self.turn_offset_gate_m),
            ("turn_points_sigma_deg", self.turn_points_sigma_deg),
            ("dead_reckon_max_s", self.dead_reckon_max_s),
            (
                "dead_reckon_accel_sigma_mps2",
                self.dead_reckon_accel_sigma_mps2,
            ),
            (
                "dead_reckon_velocity_sigma_mps",
                self.dead_reckon_velocity_sigma_mps,
            ),
            ("reacquire_gate_max_m", self.reacquire_gate_max_m),
            (
                "dead_reckon_velocity_window_s",
                self.dead_reckon_velocity_window_s,
            ),
            ("dead_reckon_max_sigma_m", self.dead_reckon_max_sigma_m),
            ("dmin_m", self.dmin_m),
            ("jump_base_m", self.jump_base_m),
            ("jump_per_m", self.jump_per_m),
            ("split_per_m", self.split_per_m),
            ("merge_angle_deg", self.merge_angle_deg),
            ("merge_offset_m", self.merge_offset_m),
            ("min_segment_length_m", self.min_segment_length_m),
            ("corner_angle_tol_deg", self.corner_angle_tol_deg),
            ("corner_max_gap_m", self.corner_max_gap_m),
            ("feature_min_incidence_deg", self.feature_min_incidence_deg),
            ("heading_outlier_deg", self.heading_outlier_deg),
            ("heading_min_line_m", self.heading_min_line_m),
            ("line_angle_gate_deg", self.line_angle_gate_deg),
            ("line_offset_gate_m", self.line_offset_gate_m),
            ("line_min_overlap_m", self.line_min_overlap_m),
            ("keyframe_max_distance_m", self.keyframe_max_distance_m),
            ("keyframe_max_turn_deg", self.keyframe_max_turn_deg),
            ("point_weight", self.point_weight),
            ("line_weight_per_m", self.line_weight_per_m),
            ("degeneracy_ratio", self.degeneracy_ratio),
            ("floor_clearance_m", self.floor_clearance_m),
            ("floor_filter_min_height_m", self.floor_filter_min_height_m),
            ("ceiling_clearance_m", self.ceiling_clearance_m),
            ("heading_max_step_deg", self.heading_max_step_deg),
            ("motion_yaw_accel_dps2", self.motion_yaw_accel_dps2),
            ("floor_jump_m", self.floor_jump_m),
            ("drag_per_s", self.drag_per_s),
            ("liftoff_height_m", self.liftoff_height_m),
            ("floor_max_tilt_deg", self.floor_max_tilt_deg),
            ("floor_group_m", self.floor_group_m),
            ("floor_min_length_m", self.floor_min_length_m),
            ("rpt_xy_zeta", self.rpt_xy_zeta),
            ("rpt_xy_ki", self.rpt_xy_ki),
            ("rpt_z_zeta", self.rpt_z_zeta),
        ]
    }

    /// The grid angle in radians.
    pub fn alpha(&self) -> f64 {
        self.alpha_deg.to_radians()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers() {
        let c = Config::default();
        assert_eq!(
            (c.rpt_xy_e, c.rpt_xy_w, c.rpt_xy_zeta, c.rpt_xy_ki),
            (1.0, 0.99, 0.707, 0.25)
        );
        assert_eq!((c.rpt_z_e, c.rpt_z_w, c.rpt_z_zeta), (1.0, 0.559, 2.0));
        assert_eq!(c.vertical_mount.rpy_deg, [90.0, 90.0, 0.0]);
        assert!(c.validate().is_ok());
    }

    #[test]
    fn toml_overrides_and_names_unknown_keys() {
        let c = Config::from_toml(
            "alpha_deg = 45.0\ntranslation_mode = \"points\"\nkeyframes = false\n",
        )
        .expect("valid");
        assert_eq!(c.alpha_deg, 45.0);
        assert_eq!(c.translation_mode, TranslationMode::Points);
        assert!(!c.keyframes);
        let e = Config::from_toml("alpha_degs = 45.0\n").expect_err("unknown key");
        assert!(e.contains("alpha_degs"), "{e}");
        let e = Config::from_toml("translation_mode = \"poinst\"\n").expect_err("bad mode");
        assert!(e.contains("poinst"), "{e}");
        let e = Config::from_toml("[vertical_mount]\nposition_m=[0,0,0]\nrpy_deg=[0,0,0]\nyaw=1\n")
            .expect_err("unknown nested key");
        assert!(e.contains("yaw"), "{e}");
        let e = Config::from_toml("rpt_xy_w = -1.0\n").expect_err("negative");
        assert!(e.contains("rpt_xy_w"), "{e}");
    }
}

//! orthonav: the method of the paper as a library free of I/O, one module per step.
//! The binary (`main.rs` and `app/`) wraps it with the serial devices and the command line.
//!
//! Dependencies point one way, in the order of the method (`distance` and `modop` below all):
//! scan -> surfaces -> line_fit ->
//! segmentation -> lines -> heading -> association -> odometry -> refine -> align -> localizer ->
//! integrity -> control/reference -> flight.

pub mod align; // the frame's rotation against the reference's surfaces (step 4 refined)
pub mod association; // point and line association
pub mod autopilot_input; // the autopilot's MAVLink messages, bytes in, status out
pub mod config; // every tuning constant, paper defaults, TOML override
pub mod control; // RPT outer loop
pub mod distance; // distances compared with thresholds as `hypot` would, cheaper
pub mod flight; // mission sequencing as a pure state machine
pub mod heading; // rotation tracking on the alpha grid
pub mod height; // height from the vertical scanner
pub mod integrity; // whether this frame's localization can be trusted, and what to fly on if not
pub mod line_fit; // the orthogonal least-squares line in Hesse form
pub mod lines; // end points, corners, occlusion flags
pub mod localizer; // one frame: the steps above glued together
pub mod mission; // mission file
pub mod modop; // the paper's `%` operator (equation 2)
pub mod odometry; // weighted least-squares position tracking, keyframes
pub mod reference; // waypoints to position, velocity, acceleration
pub mod refine; // every point against the reference's lines or surfaces (step 7 refined)
pub mod scan; // SCIP geometry, raw scans to points
pub mod scip; // SCIP 2.0 codec and stream parser (pure, no I/O)
pub mod segmentation; // break at jumps, split, merge
pub mod surfaces; // a scan's points with their surfaces' directions, for aligning scans
pub mod tilt; // the horizontal acceleration a tilt implies

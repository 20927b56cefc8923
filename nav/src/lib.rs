//! orthonav: the method of the paper as a library free of I/O, one module per step.
//! The binary (`main.rs` and `app/`) wraps it with the serial devices and the command line.

pub mod association; // point and line association
pub mod config; // every tuning constant, paper defaults, TOML override
pub mod control; // RPT outer loop
pub mod heading; // rotation tracking on the alpha grid
pub mod height; // height from the vertical scanner
pub mod lines; // orthogonal line fit, end points, corners, occlusion flags
pub mod localizer;
pub mod modop; // the paper's `%` operator (equation 2)
pub mod odometry; // weighted least-squares position tracking, keyframes
pub mod reference; // waypoints to position, velocity, acceleration
pub mod scan; // SCIP geometry, raw scans to points
pub mod segmentation; // break at jumps, split, merge // one frame: the steps above glued together

pub mod flight;
pub mod mission; // mission file
pub mod scip; // SCIP 2.0 codec and stream parser (pure, no I/O) // mission sequencing as a pure state machine

//! The binary's device side: command line, serial ports, the scanners, the autopilot link and
//! the main loop. Everything computed lives in the library; this only moves bytes and time.

/// A line on stderr that never panics: `eprintln!` panics when stderr is a closed pipe, and a
/// navigator must not fall out of the sky because its log reader went away.
macro_rules! note {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

pub mod autopilot;
pub mod cli;
pub mod cost;
pub mod lidar;
pub mod port;
pub mod run;
pub mod stop;
pub mod timeline;

//! SCIP 2.0 (Hokuyo) codec and stream parser, pure and free of I/O.
//!
//! - [`codec`]: the 2/3/4-character encodings, the line checksum, host commands and (for tests
//!   and emulation) the device's scan messages.
//! - [`reply`]: one framed reply (echo, status, payload lines), PP to [`ScanGeometry`], data
//!   replies to [`Scan`].
//! - [`stream`]: an incremental parser fed arbitrary byte chunks from a serial port; it checks
//!   every checksum, drops bad or torn messages and resynchronizes at the next echo line.
//!
//! Facts and their sources: `docs/SCIP.md` (sections 1, 2.12, 3, 5).
//!
//! [`ScanGeometry`]: crate::scan::ScanGeometry
//! [`Scan`]: crate::scan::Scan

pub mod codec;
pub mod reply;
pub mod stream;

pub use codec::{checksum, decode, encode, encode_data_message, Command, Encoding, ScipError};
pub use reply::{parse_pp, Reply};
pub use stream::{Event, StreamParser};

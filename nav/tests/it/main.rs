//! The navigator's integration tests as one crate, so their code is compiled and linked once
//! instead of once per file (a test binary each cost a link with debug info). One module per
//! group: `cargo test --release method_gap::` runs one. A new group is a module here, not a file
//! beside this directory.
//!
//! `tests/method_alloc.rs` stays a binary of its own: its global allocator counts the
//! allocations of every thread in the process, and here other tests run beside it.
//!
//! Proptest keeps a failing case of a module here in `tests/proptest-regressions/<module>.txt`
//! (it looks for the directory that holds `main.rs`, this one, and writes beside it).

mod common;

mod architecture;
mod cli_args;
mod cli_replay;
mod flight_sequences;
mod fuzz_smoke;
mod method_gap;
mod method_localize;
mod method_nogyro;
mod method_robust;
mod method_sequences;
mod method_tilt;
mod scip_props;
mod scip_structure;
mod scip_vectors;

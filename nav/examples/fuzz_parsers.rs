//! `fuzz_parsers [TARGET|all] [INPUTS] [SEED]`: fuzz the navigator's parsers on stable Rust
//! (targets: scip_reply, scip_stream, mavlink, mission, config; 10_000_000 inputs per target
//! by default). Exit status 1 when any input panicked (the first of each target is saved under
//! `fuzz/crashes/`). `fuzz_parsers seed` rewrites the seed corpus; `fuzz_parsers replay TARGET
//! FILE` runs one saved input with many chunkings.

#[path = "../fuzz/driver.rs"]
mod driver;
#[path = "../fuzz/seeds.rs"]
mod seeds;

use std::process::ExitCode;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("seed") => match seeds::write_all(&driver::fuzz_dir().join("corpus")) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("fuzz_parsers: seed: {e}");
                ExitCode::from(2)
            }
        },
        Some("replay") => replay(&args[1..]),
        _ => fuzz(&args),
    }
}

fn fuzz(args: &[String]) -> ExitCode {
    let which = args.first().map_or("all", String::as_str);
    let parse = |i: usize, default: u64| -> Result<u64, String> {
        match args.get(i) {
            None => Ok(default),
            Some(s) => s
                .replace('_', "")
                .parse()
                .map_err(|_| format!("not a number: {s}")),
        }
    };
    let (n, seed) = match (parse(1, 10_000_000), parse(2, 1)) {
        (Ok(n), Ok(s)) => (n, s),
        (Err(e), _) | (_, Err(e)) => {
            eprintln!("fuzz_parsers: {e}");
            return ExitCode::from(2);
        }
    };
    let targets: Vec<&str> = match which {
        "all" => driver::TARGETS.to_vec(),
        t if driver::TARGETS.contains(&t) => vec![t],
        t => {
            eprintln!(
                "fuzz_parsers: unknown target {t} (one of {:?} or all)",
                driver::TARGETS
            );
            return ExitCode::from(2);
        }
    };
    let mut failed = false;
    for t in targets {
        let r = match driver::fuzz(t, n, seed) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("fuzz_parsers: {t}: {e}");
                return ExitCode::from(2);
            }
        };
        println!(
            "{t:<12} {:>10} inputs {:>8.1} s {:>10.0} inputs/s {} panics",
            r.inputs,
            r.seconds,
            r.inputs as f64 / r.seconds.max(1e-9),
            r.panics
        );
        if let Some((input, msg)) = r.first_crash {
            failed = true;
            match driver::save_crash(t, &input) {
                Ok(p) => println!("{t:<12} first panic: {msg}; input saved to {}", p.display()),
                Err(e) => println!("{t:<12} first panic: {msg} (not saved: {e})"),
            }
        }
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}

/// Run a saved input with chunkings from seeds 0..1000; the panic, if any, is not caught.
fn replay(args: &[String]) -> ExitCode {
    let (Some(t), Some(file)) = (args.first(), args.get(1)) else {
        eprintln!("fuzz_parsers: replay TARGET FILE");
        return ExitCode::from(2);
    };
    let input = match std::fs::read(file) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("fuzz_parsers: {file}: {e}");
            return ExitCode::from(2);
        }
    };
    for s in 0..1000 {
        driver::run_one(t, &input, &mut driver::Rng::new(s));
    }
    println!("{t}: no panic in 1000 chunkings");
    ExitCode::SUCCESS
}

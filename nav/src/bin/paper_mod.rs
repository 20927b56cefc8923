//! A tiny entry point to the paper's `%` operator, so the harness can check it against its own
//! oracle on the same generated inputs: reads "a b" per line (hex-encoded f64 bits, so no value
//! is lost in decimal), writes the result's bits per line.

use std::io::{BufRead, Write};

fn parse(word: &str) -> Option<f64> {
    u64::from_str_radix(word, 16).ok().map(f64::from_bits)
}

fn main() {
    let stdin = std::io::stdin();
    let mut out = std::io::BufWriter::new(std::io::stdout());
    for (n, line) in stdin.lock().lines().enumerate() {
        let Ok(line) = line else { break };
        let mut words = line.split_whitespace();
        match (words.next().and_then(parse), words.next().and_then(parse)) {
            (Some(a), Some(b)) => {
                let r = orthonav::modop::paper_mod(a, b);
                if writeln!(out, "{:016x}", r.to_bits()).is_err() {
                    std::process::exit(1);
                }
            }
            _ => {
                eprintln!(
                    "paper_mod: line {}: expected two hex-encoded f64 values",
                    n + 1
                );
                std::process::exit(2);
            }
        }
    }
    let _ = out.flush();
}

//! A stable-Rust fuzz driver for every parser of the navigator (cargo-fuzz needs nightly).
//!
//! Each target starts from a seed corpus kept in the tree (`fuzz/corpus/<target>/`), applies
//! byte and structural mutations drawn from a seeded deterministic PRNG, and runs each input
//! under `catch_unwind`. A panic is counted, its first input saved to `fuzz/crashes/`.
//! Included by `examples/fuzz_parsers.rs` (the command line) and `tests/it/fuzz_smoke.rs`.

use orthonav::autopilot_input::AutopilotInput;
use orthonav::config::Config;
use orthonav::mission::Mission;
use orthonav::scip::{parse_pp, Reply, StreamParser};
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Every target, by name.
pub const TARGETS: [&str; 5] = ["scip_reply", "scip_stream", "mavlink", "mission", "config"];

/// splitmix64: small, fast, and the same sequence for the same seed everywhere.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Rng {
        Rng(seed)
    }
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in `0..n` (`n > 0`).
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    pub fn byte(&mut self) -> u8 {
        self.next() as u8
    }
}

/// Run one input through a target's parser. The chunking of streamed targets comes from `rng`.
pub fn run_one(target: &str, input: &[u8], rng: &mut Rng) {
    match target {
        "scip_reply" => scip_reply(input),
        "scip_stream" => scip_stream(input, rng),
        "mavlink" => mavlink(input, rng),
        "mission" => {
            if let Ok(m) = Mission::from_toml(&String::from_utf8_lossy(input)) {
                let _ = m.reference_waypoints();
            }
        }
        "config" => {
            if let Ok(c) = Config::from_toml(&String::from_utf8_lossy(input)) {
                let _ = c.alpha();
            }
        }
        _ => panic!("unknown target {target}"),
    }
}

fn scip_reply(input: &[u8]) {
    let body = input.strip_suffix(b"\n\n").unwrap_or(input);
    let lines: Vec<Vec<u8>> = body.split(|&b| b == b'\n').map(<[u8]>::to_vec).collect();
    if let Ok(r) = Reply::from_lines(&lines) {
        let _ = (r.command(), r.is_data(), r.ok());
        let _ = r.to_scan();
        let _ = parse_pp(&r);
    }
}

/// Chunk sizes: mostly small (serial reads), sometimes one byte, sometimes everything.
fn chunk_len(rng: &mut Rng, left: usize) -> usize {
    match rng.below(8) {
        0 => 1,
        1 => left,
        _ => 1 + rng.below(300),
    }
}

fn scip_stream(input: &[u8], rng: &mut Rng) {
    let mut p = StreamParser::new();
    let mut out = Vec::new();
    let mut i = 0;
    while i < input.len() {
        let j = (i + chunk_len(rng, input.len() - i)).min(input.len());
        p.push(&input[i..j], &mut out);
        i = j;
        if rng.below(64) == 0 {
            p.reset();
        }
    }
}

fn mavlink(input: &[u8], rng: &mut Rng) {
    let mut m = AutopilotInput::default();
    let mut notes = Vec::new();
    let mut i = 0;
    while i < input.len() {
        let j = (i + chunk_len(rng, input.len() - i)).min(input.len());
        m.push(&input[i..j], &mut notes);
        i = j;
        let _ = (m.take_acks(), m.take_fresh_boot_time());
    }
}

/// Where `fuzz/` lives.
pub fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz")
}

/// The seed inputs of a target, sorted by file name.
pub fn corpus(target: &str) -> std::io::Result<Vec<Vec<u8>>> {
    let dir = fuzz_dir().join("corpus").join(target);
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    paths.sort();
    paths.iter().map(std::fs::read).collect()
}

/// Line ranges (without their LF) of `b`.
fn lines(b: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, &c) in b.iter().enumerate() {
        if c == b'\n' {
            out.push((start, i + 1));
            start = i + 1;
        }
    }
    if start < b.len() {
        out.push((start, b.len()));
    }
    out
}

const INTERESTING: &[u8] = b"\n\n;:=[]\"'.-+0123456789eE_ \x00\xff\xfd\x09";

/// One mutation of `b` (possibly using another seed `other`).
fn mutate_once(b: &mut Vec<u8>, other: &[u8], rng: &mut Rng) {
    let n = b.len();
    match rng.below(14) {
        0 if n > 0 => {
            let i = rng.below(n);
            b[i] ^= 1 << rng.below(8);
        }
        1 if n > 0 => {
            let i = rng.below(n);
            b[i] = rng.byte();
        }
        2 => {
            let c = if rng.below(2) == 0 {
                rng.byte()
            } else {
                INTERESTING[rng.below(INTERESTING.len())]
            };
            b.insert(rng.below(n + 1), c);
        }
        3 if n > 0 => {
            let i = rng.below(n);
            let k = 1 + rng.below((n - i).min(16));
            b.drain(i..i + k);
        }
        4 if n > 0 => {
            // duplicate a chunk somewhere
            let i = rng.below(n);
            let k = 1 + rng.below((n - i).min(128));
            let chunk = b[i..i + k].to_vec();
            let at = rng.below(n + 1);
            b.splice(at..at, chunk);
        }
        5 if !other.is_empty() => {
            // splice a chunk of another seed in
            let i = rng.below(other.len());
            let k = 1 + rng.below((other.len() - i).min(256));
            let at = rng.below(n + 1);
            let end = (at + rng.below(k + 1)).min(n);
            b.splice(at..end, other[i..i + k].iter().copied());
        }
        6 => b.truncate(rng.below(n + 1)),
        7..=9 => {
            let ls = lines(b);
            if ls.is_empty() {
                return;
            }
            let (s, e) = ls[rng.below(ls.len())];
            match rng.below(3) {
                0 => b.truncate(e), // cut at a line boundary
                1 => {
                    b.drain(s..e); // drop a line
                }
                _ => {
                    let l = b[s..e].to_vec(); // duplicate a line
                    b.splice(e..e, l);
                }
            }
        }
        10 => {
            // join two messages: this one without its terminator, then another
            if b.ends_with(b"\n") {
                b.pop();
            }
            b.extend_from_slice(other);
        }
        11 => {
            let k = rng.below(64);
            b.clear();
            b.extend((0..k).map(|_| rng.byte()));
        }
        12 if n > 0 => {
            // overwrite with an interesting byte
            let i = rng.below(n);
            b[i] = INTERESTING[rng.below(INTERESTING.len())];
        }
        _ => {
            // swap two bytes
            if n > 1 {
                let (i, j) = (rng.below(n), rng.below(n));
                b.swap(i, j);
            }
        }
    }
}

/// The outcome of one target's run.
pub struct Report {
    pub inputs: u64,
    pub panics: u64,
    pub seconds: f64,
    /// The first panicking input and its message.
    pub first_crash: Option<(Vec<u8>, String)>,
}

/// Run `n` inputs of `target` from its corpus: each seed once unmutated, then mutants.
pub fn fuzz(target: &str, n: u64, seed: u64) -> std::io::Result<Report> {
    let seeds = corpus(target)?;
    if seeds.is_empty() {
        return Err(std::io::Error::other(format!("{target}: empty corpus")));
    }
    let mut rng = Rng::new(seed ^ (target.len() as u64) << 56);
    let prev_hook = panic::take_hook();
    panic::set_hook(Box::new(|_| {}));
    let started = Instant::now();
    let mut report = Report {
        inputs: 0,
        panics: 0,
        seconds: 0.0,
        first_crash: None,
    };
    let mut input = Vec::with_capacity(8192);
    for k in 0..n {
        input.clear();
        let base = &seeds[(k as usize) % seeds.len()];
        input.extend_from_slice(base);
        if k >= seeds.len() as u64 {
            let other = &seeds[rng.below(seeds.len())];
            for _ in 0..1 + rng.below(4) {
                mutate_once(&mut input, other, &mut rng);
            }
        }
        let mut chunks = Rng::new(rng.next());
        let r = panic::catch_unwind(AssertUnwindSafe(|| run_one(target, &input, &mut chunks)));
        report.inputs += 1;
        if let Err(payload) = r {
            report.panics += 1;
            if report.first_crash.is_none() {
                let msg = payload
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default();
                report.first_crash = Some((input.clone(), msg));
            }
        }
    }
    report.seconds = started.elapsed().as_secs_f64();
    panic::set_hook(prev_hook);
    Ok(report)
}

/// Save a crashing input under `fuzz/crashes/`, named by target and content hash.
pub fn save_crash(target: &str, input: &[u8]) -> std::io::Result<PathBuf> {
    let dir = fuzz_dir().join("crashes");
    std::fs::create_dir_all(&dir)?;
    let h = input.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
    });
    let path = dir.join(format!("{target}-{h:016x}"));
    std::fs::write(&path, input)?;
    Ok(path)
}

//! What one frame of localization costs on this computer, measured around the library call and
//! reported at exit. A measurement only: nothing the navigator computes or sends depends on it.
//! A fixed histogram (1 microsecond bins) keeps memory flat however long the flight.

use std::time::Duration;

const BINS: usize = 20_000; // up to 20 ms; slower frames land in the last bin

pub struct FrameCost {
    bins: Vec<u32>,
    frames: u64,
}

impl FrameCost {
    pub fn new() -> Self {
        FrameCost {
            bins: vec![0; BINS],
            frames: 0,
        }
    }

    pub fn add(&mut self, d: Duration) {
        let us = usize::try_from(d.as_micros()).unwrap_or(usize::MAX);
        self.bins[us.min(BINS - 1)] += 1;
        self.frames += 1;
    }

    /// The `q` quantile in microseconds (0 <= q <= 1), or None before the first frame.
    pub fn quantile_us(&self, q: f64) -> Option<usize> {
        if self.frames == 0 {
            return None;
        }
        let want = ((self.frames as f64) * q).ceil().max(1.0) as u64;
        let mut seen = 0u64;
        for (us, &n) in self.bins.iter().enumerate() {
            seen += u64::from(n);
            if seen >= want {
                return Some(us);
            }
        }
        Some(BINS - 1)
    }

    pub fn summary(&self) -> String {
        match (self.quantile_us(0.5), self.quantile_us(0.99)) {
            (Some(p50), Some(p99)) => format!(
                "localization per frame: median {p50} us, p99 {p99} us over {} frames",
                self.frames
            ),
            _ => "localization per frame: no frames".to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_of_known_costs() {
        let mut c = FrameCost::new();
        for us in 1..=100u64 {
            c.add(Duration::from_micros(us));
        }
        assert_eq!(c.quantile_us(0.5), Some(50));
        assert_eq!(c.quantile_us(0.99), Some(99));
        c.add(Duration::from_secs(1));
        assert_eq!(c.quantile_us(1.0), Some(BINS - 1));
    }
}

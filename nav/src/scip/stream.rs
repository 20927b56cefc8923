//! Incremental SCIP stream parser: arbitrary byte chunks in, complete replies and scans out.
//!
//! A message ends at an empty line. A message that fails any check (a status, timestamp or data
//! checksum, a line length, the value count) is dropped; when a lost terminator has merged it with
//! the next message, parsing restarts at the next line that looks like an echo followed by a valid
//! status line, so the next good scan is not lost with the torn one. Lines and messages are
//! bounded so that garbage without line ends cannot grow memory.

use super::reply::{looks_like_echo, parse_status, Reply};
use crate::scan::Scan;

/// Longest line kept; real lines are at most 71 characters (docs/SCIP.md 8.6).
const MAX_LINE: usize = 128;
/// Most lines kept for one message; an ME scan of a UTM-30LX has 105.
const MAX_LINES: usize = 256;
/// Half the 24-bit millisecond timer: a backward step larger than this is a wrap.
const HALF_RANGE_MS: u32 = 1 << 23;

/// What the parser found.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A complete, fully checked scan (MD/MS/ME status 99, or GD/GS/GE status 00 with data).
    Scan(Scan),
    /// Any other reply (PP, QT, an MD acknowledgement or error), status checksum verified.
    Reply(Reply),
    /// A message that failed a check and was dropped, with the reason.
    Dropped(String),
}

/// Unwraps the device's 24-bit millisecond timer into a monotonic count.
#[derive(Debug, Clone, Default)]
struct TimerUnwrap {
    last: Option<u32>,
    epochs: u64,
}

impl TimerUnwrap {
    fn unwrap(&mut self, raw: u32) -> u64 {
        if let Some(last) = self.last {
            // Only a large backward step is a wrap; a small one (a reordered or repeated stamp)
            // must not add 4.6 hours.
            if raw < last && last - raw > HALF_RANGE_MS {
                self.epochs += 1;
            }
        }
        self.last = Some(raw);
        self.epochs * (1u64 << 24) + u64::from(raw)
    }
}

/// The stream parser of one scanner link.
#[derive(Debug, Clone, Default)]
pub struct StreamParser {
    line: Vec<u8>,
    lines: Vec<Vec<u8>>,
    timer: TimerUnwrap,
    /// Messages dropped so far (bad checksum, torn, overflow).
    pub dropped: u64,
}

impl StreamParser {
    pub fn new() -> Self {
        Self::default()
    }

    /// Forget any partial message (after a reconnect); the timer unwrapping is kept so that scan
    /// time stays monotonic across a USB re-enumeration of the same device.
    pub fn reset(&mut self) {
        self.line.clear();
        self.lines.clear();
    }

    /// Feed bytes; returns what completed.
    pub fn feed(&mut self, bytes: &[u8]) -> Vec<Event> {
        let mut out = Vec::new();
        self.push(bytes, &mut out);
        out
    }

    /// Feed bytes, appending what completed to `out`.
    pub fn push(&mut self, bytes: &[u8], out: &mut Vec<Event>) {
        for &b in bytes {
            if b != b'\n' {
                // One byte beyond the bound is kept so that an overlong line stays invalid.
                if self.line.len() <= MAX_LINE {
                    self.line.push(b);
                }
                continue;
            }
            let line = std::mem::take(&mut self.line);
            if line.is_empty() {
                if !self.lines.is_empty() {
                    let lines = std::mem::take(&mut self.lines);
                    self.finish(&lines, out);
                }
                continue;
            }
            if self.lines.len() >= MAX_LINES {
                // No terminator for far too long: keep the newer half, in which any message
                // that is still arriving begins.
                self.lines.drain(..MAX_LINES / 2);
                self.dropped += 1;
                out.push(Event::Dropped("message longer than any SCIP reply".into()));
            }
            self.lines.push(line);
        }
    }

    fn finish(&mut self, lines: &[Vec<u8>], out: &mut Vec<Event>) {
        let mut start = 0;
        let mut dropped_reason: Option<String> = None;
        loop {
            match self.interpret(&lines[start..]) {
                Ok(ev) => {
                    if let Some(r) = dropped_reason {
                        self.dropped += 1;
                        out.push(Event::Dropped(r));
                    }
                    if let Some(ev) = ev {
                        out.push(ev);
                    }
                    return;
                }
                Err(reason) => {
                    dropped_reason.get_or_insert(reason);
                }
            }
            // Resynchronize at the next echo line followed by a valid status line. The echo may
            // carry garbage in front (a damaged terminator merged into it): keep its data-echo
            // tail.
            let next = (start + 1..lines.len().saturating_sub(1)).find_map(|i| {
                parse_status(&lines[i + 1])?;
                if looks_like_echo(&lines[i]) {
                    return Some((i, None));
                }
                data_echo_suffix(&lines[i]).map(|e| (i, Some(e.to_vec())))
            });
            match next {
                Some((i, None)) => start = i,
                Some((i, Some(echo))) => {
                    let mut rest = lines[i..].to_vec();
                    rest[0] = echo;
                    match self.interpret(&rest) {
                        Ok(ev) => {
                            self.dropped += 1;
                            out.push(Event::Dropped(
                                dropped_reason.unwrap_or_else(|| "torn message".into()),
                            ));
                            out.extend(ev);
                            return;
                        }
                        Err(_) => start = i,
                    }
                }
                None => {
                    self.dropped += 1;
                    out.push(Event::Dropped(
                        dropped_reason.unwrap_or_else(|| "unframed message".into()),
                    ));
                    return;
                }
            }
        }
    }

    fn interpret(&mut self, lines: &[Vec<u8>]) -> Result<Option<Event>, String> {
        let reply = Reply::from_lines(lines).map_err(|e| e.to_string())?;
        if !reply.is_data() {
            // At a clean message start any printable echo is a reply (the device echoes even
            // malformed commands with their error status); the strict echo shape is only
            // required where parsing resynchronizes inside a torn message.
            let printable =
                reply.echo.len() <= 64 && reply.echo.iter().all(|b| (0x20..0x7f).contains(b));
            if printable {
                return Ok(Some(Event::Reply(reply)));
            }
            return Err("unrecognized echo line".into());
        }
        if reply.status != b"99" && reply.status != b"00" {
            // An error status to a data command is a reply for the caller to act on.
            return Ok(Some(Event::Reply(reply)));
        }
        match reply.to_scan().map_err(|e| e.to_string())? {
            None => Ok(Some(Event::Reply(reply))),
            Some(d) => {
                let ms = self.timer.unwrap(d.timestamp_raw);
                Ok(Some(Event::Scan(Scan {
                    timestamp_s: ms as f64 / 1000.0,
                    first_step: d.first_step,
                    cluster: d.cluster,
                    ranges_mm: d.ranges_mm,
                })))
            }
        }
    }
}

/// The last 15 (M) or 12 (G) bytes of `line` if they form a data command's echo.
fn data_echo_suffix(line: &[u8]) -> Option<&[u8]> {
    [15usize, 12].into_iter().find_map(|n| {
        let tail = line.get(line.len().checked_sub(n)?..)?;
        let lead = if n == 15 { b'M' } else { b'G' };
        let ok = line.len() > n
            && tail[0] == lead
            && matches!(tail[1], b'D' | b'S' | b'E')
            && tail[2..].iter().all(u8::is_ascii_digit);
        ok.then_some(tail)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scip::codec::{encode_data_message, Encoding};

    fn scan_bytes(ts: u32, values: &[u32]) -> Vec<u8> {
        let echo = format!("MD0000{:04}01000", values.len() - 1);
        encode_data_message(&echo, "99", ts, values, Encoding::Distance3)
    }

    fn scans(events: &[Event]) -> Vec<&Scan> {
        events
            .iter()
            .filter_map(|e| match e {
                Event::Scan(s) => Some(s),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn byte_by_byte_feed_yields_the_scan() {
        let values: Vec<u32> = (0..1081).map(|i| 100 + i * 7).collect();
        let bytes = scan_bytes(4_821_609, &values);
        let mut p = StreamParser::new();
        let mut events = Vec::new();
        for b in &bytes {
            p.push(std::slice::from_ref(b), &mut events);
        }
        let s = scans(&events);
        assert_eq!(s.len(), 1);
        assert_eq!(s[0].ranges_mm, values);
        assert!((s[0].timestamp_s - 4821.609).abs() < 1e-9);
    }

    #[test]
    fn ack_then_scans_then_timer_wrap() {
        let values = vec![1000u32; 11];
        let mut bytes = b"MD0000001001000\n00P\n\n".to_vec();
        bytes.extend(scan_bytes((1 << 24) - 10, &values));
        bytes.extend(scan_bytes(15, &values));
        let ev = StreamParser::new().feed(&bytes);
        assert!(matches!(&ev[0], Event::Reply(r) if r.ok()));
        let s = scans(&ev);
        assert_eq!(s.len(), 2);
        assert!((s[1].timestamp_s - s[0].timestamp_s - 0.025).abs() < 1e-9);
    }

    #[test]
    fn lost_terminator_drops_one_and_keeps_the_next() {
        let values: Vec<u32> = (0..200).collect();
        let mut a = scan_bytes(1000, &values);
        a.pop(); // the empty line's LF
        let mut b = scan_bytes(1025, &values);
        b.extend(scan_bytes(1050, &values));
        a.extend(b);
        let mut p = StreamParser::new();
        let ev = p.feed(&a);
        let s = scans(&ev);
        assert_eq!(s.len(), 2);
        assert!((s[0].timestamp_s - 1.025).abs() < 1e-9);
        assert_eq!(p.dropped, 1);
    }

    #[test]
    fn bad_data_sum_is_dropped() {
        let values: Vec<u32> = (0..200).collect();
        let mut a = scan_bytes(1000, &values);
        a[30] = if a[30] == b'0' { b'1' } else { b'0' };
        let mut p = StreamParser::new();
        let ev = p.feed(&a);
        assert!(scans(&ev).is_empty());
        assert_eq!(p.dropped, 1);
    }
}

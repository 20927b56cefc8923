//! One framed SCIP reply and what it carries: a PP geometry or a scan.
//!
//! Framing (docs/SCIP.md 1.1): echo line, status line (2 characters + sum, or 1 character from a
//! SCIP 1.1 sensor), payload lines each ending in its sum, then an empty line. The empty line is
//! consumed by the stream parser; a [`Reply`] holds the lines before it, without their LFs.

use super::codec::{checksum, decode, Encoding, ScipError};
use crate::scan::ScanGeometry;

/// A reply as framed on the wire. The status line's checksum has been verified.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reply {
    /// The echo of the command, including any `;tag`.
    pub echo: Vec<u8>,
    /// The status characters without their sum: 2 in SCIP 2.0 (`00`, `99`, `0E`, ...), 1 from a
    /// SCIP 1.1 sensor (`0`, `E`).
    pub status: Vec<u8>,
    /// Payload lines, each still ending in its checksum character.
    pub payload: Vec<Vec<u8>>,
}

/// A decoded data reply before its timestamp is unwrapped.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DataReply {
    /// The device's 24-bit millisecond timer at step 0 of the scan.
    pub timestamp_raw: u32,
    pub first_step: u32,
    pub cluster: u32,
    pub ranges_mm: Vec<u32>,
}

/// A status line: 2 characters + a valid sum (SCIP 2.0) or a single character (SCIP 1.1).
pub fn parse_status(line: &[u8]) -> Option<Vec<u8>> {
    match line.len() {
        3 if checksum(&line[..2]) == line[2] => Some(line[..2].to_vec()),
        1 => Some(line.to_vec()),
        _ => None,
    }
}

/// Whether `line` can be the echo of a command this navigator sends or expects: two upper-case
/// letters (or `SCIP2.0`) then digits or a `;tag`. Used to find where a message begins again
/// after a torn one.
pub fn looks_like_echo(line: &[u8]) -> bool {
    if line.len() < 2 || line.len() > 40 {
        return false;
    }
    if !(line[0].is_ascii_uppercase() && line[1].is_ascii_uppercase()) {
        return false;
    }
    let body = match line.iter().position(|&b| b == b';') {
        Some(i) => &line[2..i],
        None => &line[2..],
    };
    line.starts_with(b"SCIP") || body.iter().all(|b| b.is_ascii_digit())
}

impl Reply {
    /// Frame the lines of one message (the empty terminator excluded).
    pub fn from_lines(lines: &[Vec<u8>]) -> Result<Reply, ScipError> {
        if lines.len() < 2 {
            return Err(ScipError::Malformed("reply shorter than echo and status"));
        }
        let status = parse_status(&lines[1]).ok_or(ScipError::Checksum)?;
        Ok(Reply {
            echo: lines[0].clone(),
            status,
            payload: lines[2..].to_vec(),
        })
    }

    /// The echo without its `;tag`.
    pub fn command(&self) -> &[u8] {
        match self.echo.iter().position(|&b| b == b';') {
            Some(i) => &self.echo[..i],
            None => &self.echo,
        }
    }

    /// Whether the echo is that of a data command (`GD`, `GS`, `GE`, `MD`, `MS`, `ME`).
    pub fn is_data(&self) -> bool {
        let c = self.command();
        let len_ok = match c.first() {
            Some(b'G') => c.len() == 12,
            Some(b'M') => c.len() == 15,
            _ => false,
        };
        len_ok && Encoding::from_letter(c[1]).is_some() && c[2..].iter().all(u8::is_ascii_digit)
    }

    /// Whether this is an accepted (`00`) status.
    pub fn ok(&self) -> bool {
        self.status == b"00"
    }

    /// Decode a data reply carrying a scan: status `99` (streamed) or `00` with data (a single
    /// scan). Every line's checksum is checked, the value count must match the echo's step range,
    /// and every line but the last must be full (64 characters), so a torn line is caught even
    /// when its sum happens to match. Returns `Ok(None)` for an `MD` acknowledgement (`00`,
    /// no payload).
    pub fn to_scan(&self) -> Result<Option<DataReply>, ScipError> {
        if !self.is_data() {
            return Err(ScipError::Malformed("not a data echo"));
        }
        if self.status != b"99" && self.status != b"00" {
            return Err(ScipError::Status(
                String::from_utf8_lossy(&self.status).into_owned(),
            ));
        }
        if self.payload.is_empty() && self.status == b"00" {
            return Ok(None);
        }
        let c = self.command();
        let encoding = Encoding::from_letter(c[1]).ok_or(ScipError::Malformed("encoding"))?;
        let num = |a: usize, b: usize| -> u32 {
            c[a..b]
                .iter()
                .fold(0u32, |v, d| v * 10 + u32::from(d - b'0'))
        };
        let (start, end, cluster) = (num(2, 6), num(6, 10), num(10, 12).max(1));
        if end < start {
            return Err(ScipError::Malformed("end step before start step"));
        }
        // A status with its timestamp or data lines missing (a message cut short, a lost line)
        // is an error of the message, never an index out of range.
        let Some((ts_line, blocks)) = self.payload.split_first() else {
            return Err(ScipError::Malformed("data reply without a timestamp line"));
        };
        if ts_line.len() != 5 || checksum(&ts_line[..4]) != ts_line[4] {
            return Err(ScipError::Checksum);
        }
        let timestamp_raw = decode(&ts_line[..4]).ok_or(ScipError::Malformed("timestamp"))?;
        if blocks.is_empty() {
            return Err(ScipError::Malformed("data reply without data lines"));
        }
        let mut data = Vec::with_capacity(blocks.len() * 64);
        for (i, line) in blocks.iter().enumerate() {
            let n = line.len();
            if !(2..=65).contains(&n) || (i + 1 < blocks.len() && n != 65) {
                return Err(ScipError::Malformed("data line length"));
            }
            if checksum(&line[..n - 1]) != line[n - 1] {
                return Err(ScipError::Checksum);
            }
            data.extend_from_slice(&line[..n - 1]);
        }
        let chunk = encoding.width() * encoding.per_step();
        if data.len() % chunk != 0 {
            return Err(ScipError::Malformed("data length"));
        }
        let steps = end - start + 1;
        let count = data.len() / chunk;
        // Devices disagree whether a partial last cluster is sent (docs/SCIP.md 2.12): accept both.
        let (floor, ceil) = (steps / cluster, steps.div_ceil(cluster));
        if count != floor as usize && count != ceil as usize {
            return Err(ScipError::Malformed(
                "value count does not match the step range",
            ));
        }
        let mut ranges_mm = Vec::with_capacity(count);
        for value in data.chunks(chunk) {
            let d = decode(&value[..encoding.width()]).ok_or(ScipError::Malformed("character"))?;
            if encoding == Encoding::DistanceIntensity3 {
                decode(&value[3..]).ok_or(ScipError::Malformed("character"))?;
            }
            ranges_mm.push(d);
        }
        Ok(Some(DataReply {
            timestamp_raw,
            first_step: start,
            cluster,
            ranges_mm,
        }))
    }
}

/// The geometry from a PP reply (docs/SCIP.md 2.2, 3): DMIN, DMAX, ARES, AMIN, AMAX, AFRT, SCAN.
/// Every line's checksum is checked, over the text before `;` (the device's rule); a sum that
/// includes the `;` is also accepted, as Hokuyo's own library does.
pub fn parse_pp(reply: &Reply) -> Result<ScanGeometry, ScipError> {
    if reply.command() != b"PP" {
        return Err(ScipError::Malformed("not a PP reply"));
    }
    if !reply.ok() {
        return Err(ScipError::Status(
            String::from_utf8_lossy(&reply.status).into_owned(),
        ));
    }
    let mut keys: [(&'static str, Option<u32>); 7] = [
        ("DMIN", None),
        ("DMAX", None),
        ("ARES", None),
        ("AMIN", None),
        ("AMAX", None),
        ("AFRT", None),
        ("SCAN", None),
    ];
    for line in &reply.payload {
        let semi = line
            .iter()
            .rposition(|&b| b == b';')
            .ok_or(ScipError::Malformed("PP line without ';'"))?;
        if semi + 2 != line.len() {
            return Err(ScipError::Malformed("PP line sum"));
        }
        let sum = line[semi + 1];
        if checksum(&line[..semi]) != sum && checksum(&line[..=semi]) != sum {
            return Err(ScipError::Checksum);
        }
        let text = &line[..semi];
        let Some(colon) = text.iter().position(|&b| b == b':') else {
            return Err(ScipError::Malformed("PP line without ':'"));
        };
        let (key, value) = (&text[..colon], &text[colon + 1..]);
        for (name, slot) in keys.iter_mut() {
            if key == name.as_bytes() {
                let v = std::str::from_utf8(value)
                    .ok()
                    .and_then(|s| s.trim().parse::<u32>().ok())
                    .ok_or(ScipError::Malformed("PP value not a number"))?;
                *slot = Some(v);
            }
        }
    }
    let mut vals = [0u32; 7];
    for (i, (name, slot)) in keys.iter().enumerate() {
        vals[i] = slot.ok_or(ScipError::MissingKey(name))?;
    }
    let [dmin_mm, dmax_mm, ares, amin, amax, afrt, scan_rpm] = vals;
    if scan_rpm == 0 || ares == 0 || amax < amin {
        return Err(ScipError::Malformed("PP geometry"));
    }
    Ok(ScanGeometry {
        dmin_mm,
        dmax_mm,
        ares,
        amin,
        amax,
        afrt,
        scan_period_s: 60.0 / f64::from(scan_rpm),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(text: &str) -> Vec<Vec<u8>> {
        text.lines().map(|l| l.as_bytes().to_vec()).collect()
    }

    #[test]
    fn real_utm_pp_reply_gives_its_geometry() {
        let r = Reply::from_lines(&lines(
            "PP\n00P\nMODL:UTM-30LX(Hokuyo Automatic Co.,Ltd.);U\nDMIN:23;7\nDMAX:60000;J\n\
             ARES:1440;^\nAMIN:0;?\nAMAX:1080;Z\nAFRT:540;0\nSCAN:2400;U",
        ))
        .unwrap();
        let g = parse_pp(&r).unwrap();
        assert_eq!((g.dmin_mm, g.dmax_mm, g.ares), (23, 60000, 1440));
        assert_eq!((g.amin, g.amax, g.afrt), (0, 1080, 540));
        assert!((g.scan_period_s - 0.025).abs() < 1e-12);
    }

    #[test]
    fn real_urg_pp_reply_gives_its_geometry() {
        let r = Reply::from_lines(&lines(
            "PP\n00P\nMODL:URG-04LX(Hokuyo Automatic Co.,Ltd.);N\nDMIN:20;4\nDMAX:5600;_\n\
             ARES:1024;\\\nAMIN:44;7\nAMAX:725;o\nAFRT:384;6\nSCAN:600;e",
        ))
        .unwrap();
        let g = parse_pp(&r).unwrap();
        assert_eq!((g.amin, g.amax, g.afrt, g.ares), (44, 725, 384, 1024));
        assert!((g.scan_period_s - 0.1).abs() < 1e-12);
    }

    #[test]
    fn pp_with_a_bad_sum_or_missing_key_is_refused() {
        let bad = Reply::from_lines(&lines("PP\n00P\nDMIN:23;8")).unwrap();
        assert_eq!(parse_pp(&bad), Err(ScipError::Checksum));
        let missing = Reply::from_lines(&lines("PP\n00P\nDMIN:23;7")).unwrap();
        assert_eq!(parse_pp(&missing), Err(ScipError::MissingKey("DMAX")));
    }

    #[test]
    fn scip11_status_and_errors_frame() {
        let r = Reply::from_lines(&lines("QT\nE")).unwrap();
        assert_eq!(r.status, b"E");
        let r = Reply::from_lines(&lines("SCIP2.0\n0Ee")).unwrap();
        assert_eq!(r.status, b"0E");
        assert!(Reply::from_lines(&lines("QT\n00Q")).is_err());
    }

    #[test]
    fn md_ack_is_not_a_scan() {
        let r = Reply::from_lines(&lines("MD0000108001000\n00P")).unwrap();
        assert_eq!(r.to_scan(), Ok(None));
        let r = Reply::from_lines(&lines("MD0000108001000\n0Cc")).unwrap();
        assert!(matches!(r.to_scan(), Err(ScipError::Status(_))));
    }

    #[test]
    fn echo_shapes() {
        assert!(looks_like_echo(b"MD0000108001000"));
        assert!(looks_like_echo(b"PP"));
        assert!(looks_like_echo(b"QT;tag1"));
        assert!(looks_like_echo(b"SCIP2.0"));
        assert!(!looks_like_echo(b"06806806706105m0"));
        assert!(!looks_like_echo(b"00P"));
    }
}

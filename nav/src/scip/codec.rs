//! SCIP character encodings, the line checksum, and the host's commands.
//!
//! Each character carries 6 bits as value + 0x30, most significant first (docs/SCIP.md 1.3); the
//! checksum of a line is `(sum of its bytes) & 0x3f` + 0x30 (docs/SCIP.md 1.2).

use std::fmt;

/// Why a command could not be encoded or a reply could not be decoded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ScipError {
    /// A parameter outside what the command's fixed-width fields can carry.
    Parameter(&'static str),
    /// A tag (string characters) longer than 16 or with characters SCIP refuses.
    Tag,
    /// A reply line that does not have the expected shape.
    Malformed(&'static str),
    /// A line whose checksum character does not match its content.
    Checksum,
    /// The device answered with an error status (neither 00 nor 99).
    Status(String),
    /// A PP reply without one of the keys the geometry needs.
    MissingKey(&'static str),
}

impl fmt::Display for ScipError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScipError::Parameter(p) => write!(f, "SCIP parameter out of range: {p}"),
            ScipError::Tag => write!(f, "SCIP tag longer than 16 or with invalid characters"),
            ScipError::Malformed(what) => write!(f, "malformed SCIP reply: {what}"),
            ScipError::Checksum => write!(f, "SCIP checksum mismatch"),
            ScipError::Status(s) => write!(f, "SCIP error status {s:?}"),
            ScipError::MissingKey(k) => write!(f, "SCIP PP reply lacks {k}"),
        }
    }
}

impl std::error::Error for ScipError {}

/// The checksum character of `bytes`.
pub fn checksum(bytes: &[u8]) -> u8 {
    let sum: u32 = bytes.iter().map(|&b| u32::from(b)).sum();
    (sum & 0x3f) as u8 + 0x30
}

/// Decode a 2-, 3- or 4-character value; `None` if any character is outside 0x30..=0x6f
/// (such a byte can only come from corruption, and rejecting it makes every single-byte
/// substitution in a data line detectable: in-range characters differ by less than 64).
pub fn decode(chars: &[u8]) -> Option<u32> {
    if chars.len() > 5 {
        return None;
    }
    let mut v: u32 = 0;
    for &c in chars {
        if !(0x30..=0x6f).contains(&c) {
            return None;
        }
        v = (v << 6) | u32::from(c - 0x30);
    }
    Some(v)
}

/// Encode `value` in `width` characters (most significant first); high bits beyond the width
/// are dropped, as the device does for its 24-bit timer.
pub fn encode(value: u32, width: usize) -> Vec<u8> {
    (0..width)
        .rev()
        .map(|i| ((value >> (6 * i as u32)) & 0x3f) as u8 + 0x30)
        .collect()
}

/// How the values of a data reply are encoded, from the command's second letter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Encoding {
    /// `D`: 3 characters of distance per value.
    Distance3,
    /// `S`: 2 characters of distance per value (max 4095).
    Distance2,
    /// `E`: 3 characters of distance then 3 of intensity per value.
    DistanceIntensity3,
}

impl Encoding {
    pub fn from_letter(c: u8) -> Option<Encoding> {
        match c {
            b'D' => Some(Encoding::Distance3),
            b'S' => Some(Encoding::Distance2),
            b'E' => Some(Encoding::DistanceIntensity3),
            _ => None,
        }
    }
    fn letter(self) -> char {
        match self {
            Encoding::Distance3 => 'D',
            Encoding::Distance2 => 'S',
            Encoding::DistanceIntensity3 => 'E',
        }
    }
    /// Characters per encoded value (a distance, or an intensity for `E`).
    pub fn width(self) -> usize {
        match self {
            Encoding::Distance2 => 2,
            _ => 3,
        }
    }
    /// Encoded values per step (2 for distance + intensity).
    pub fn per_step(self) -> usize {
        match self {
            Encoding::DistanceIntensity3 => 2,
            _ => 1,
        }
    }
}

/// A host-to-sensor command (docs/SCIP.md section 2).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Command {
    /// Switch a SCIP 1.1 sensor (URG-04LX) to SCIP 2.0.
    Scip2,
    Vv,
    Pp,
    Ii,
    /// Laser on.
    Bm,
    /// Laser off, stops a running MD.
    Qt,
    /// Reset (laser off, timer reset).
    Rs,
    /// One scan (`GD`/`GS`/`GE`).
    Get {
        encoding: Encoding,
        start: u32,
        end: u32,
        cluster: u32,
    },
    /// Continuous scans (`MD`/`MS`/`ME`): `skip` scans are skipped between transmitted ones,
    /// `count` 0 means unlimited.
    Measure {
        encoding: Encoding,
        start: u32,
        end: u32,
        cluster: u32,
        skip: u32,
        count: u32,
    },
}

fn field(value: u32, width: usize, name: &'static str) -> Result<String, ScipError> {
    let s = format!("{value:0width$}");
    if s.len() != width {
        return Err(ScipError::Parameter(name));
    }
    Ok(s)
}

fn valid_tag(tag: &str) -> bool {
    tag.len() <= 16
        && tag
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b' ' | b'.' | b'_' | b'+' | b'@'))
}

impl Command {
    /// The command line without terminator (what the device echoes back).
    pub fn text(&self, tag: Option<&str>) -> Result<String, ScipError> {
        let mut s = match self {
            Command::Scip2 => "SCIP2.0".to_string(),
            Command::Vv => "VV".to_string(),
            Command::Pp => "PP".to_string(),
            Command::Ii => "II".to_string(),
            Command::Bm => "BM".to_string(),
            Command::Qt => "QT".to_string(),
            Command::Rs => "RS".to_string(),
            Command::Get {
                encoding,
                start,
                end,
                cluster,
            } => format!(
                "G{}{}{}{}",
                encoding.letter(),
                field(*start, 4, "start step")?,
                field(*end, 4, "end step")?,
                field(*cluster, 2, "cluster")?
            ),
            Command::Measure {
                encoding,
                start,
                end,
                cluster,
                skip,
                count,
            } => format!(
                "M{}{}{}{}{}{}",
                encoding.letter(),
                field(*start, 4, "start step")?,
                field(*end, 4, "end step")?,
                field(*cluster, 2, "cluster")?,
                field(*skip, 1, "scan interval")?,
                field(*count, 2, "scan count")?
            ),
        };
        if let Some(t) = tag {
            // SCIP 1.1 has no tags; SCIP2.0 is sent to such a sensor.
            if !valid_tag(t) || *self == Command::Scip2 {
                return Err(ScipError::Tag);
            }
            s.push(';');
            s.push_str(t);
        }
        Ok(s)
    }

    /// The bytes to write: the command line terminated by LF.
    pub fn encode(&self, tag: Option<&str>) -> Result<Vec<u8>, ScipError> {
        let mut v = self.text(tag)?.into_bytes();
        v.push(b'\n');
        Ok(v)
    }
}

/// The device's reply to a data command: echo, status + sum, timestamp + sum, the values cut
/// into 64-character lines each with its sum, and the empty line (docs/SCIP.md 2.11, 2.12).
/// `values` are steps' distances (and intensities interleaved for `E`).
pub fn encode_data_message(
    echo: &str,
    status: &str,
    timestamp_ms: u32,
    values: &[u32],
    encoding: Encoding,
) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(echo.as_bytes());
    out.push(b'\n');
    out.extend_from_slice(status.as_bytes());
    out.push(checksum(status.as_bytes()));
    out.push(b'\n');
    let ts = encode(timestamp_ms & 0xff_ffff, 4);
    out.extend_from_slice(&ts);
    out.push(checksum(&ts));
    out.push(b'\n');
    let data: Vec<u8> = values
        .iter()
        .flat_map(|&v| encode(v, encoding.width()))
        .collect();
    for chunk in data.chunks(64) {
        out.extend_from_slice(chunk);
        out.push(checksum(chunk));
        out.push(b'\n');
    }
    out.push(b'\n');
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encodings_match_the_spec_examples() {
        assert_eq!(encode(1234, 2), b"CB");
        assert_eq!(encode(5432, 3), b"1Dh");
        assert_eq!(encode(16_000_000, 4), b"m2@0");
        assert_eq!(decode(b"CB"), Some(1234));
        assert_eq!(decode(b"1Dh"), Some(5432));
        assert_eq!(decode(b"m2@0"), Some(16_000_000));
        // The real UTM-30LX scan timestamp of the capture (docs/SCIP.md 2.12).
        assert_eq!(decode(b"BI9Y"), Some(4_821_609));
        assert_eq!(decode(b"0p"), None);
    }

    #[test]
    fn checksums_match_real_lines() {
        assert_eq!(checksum(b"00"), b'P');
        assert_eq!(checksum(b"99"), b'b');
        assert_eq!(checksum(b"0E"), b'e');
        assert_eq!(checksum(b"DMIN:23"), b'7');
        assert_eq!(checksum(b"SCAN:2400"), b'U');
        assert_eq!(checksum(b"JUGn"), b'D');
    }

    #[test]
    fn commands_encode_as_clients_send_them() {
        let md = Command::Measure {
            encoding: Encoding::Distance3,
            start: 0,
            end: 1080,
            cluster: 1,
            skip: 0,
            count: 0,
        };
        assert_eq!(md.encode(None).unwrap(), b"MD0000108001000\n");
        let md = Command::Measure {
            encoding: Encoding::Distance3,
            start: 450,
            end: 630,
            cluster: 3,
            skip: 2,
            count: 3,
        };
        assert_eq!(md.text(None).unwrap(), "MD0450063003203");
        let gd = Command::Get {
            encoding: Encoding::Distance3,
            start: 44,
            end: 725,
            cluster: 1,
        };
        assert_eq!(gd.text(None).unwrap(), "GD0044072501");
        assert_eq!(Command::Scip2.encode(None).unwrap(), b"SCIP2.0\n");
        assert_eq!(Command::Qt.encode(Some("a")).unwrap(), b"QT;a\n");
        assert_eq!(Command::Qt.encode(Some("bad;tag")), Err(ScipError::Tag));
        assert_eq!(
            Command::Qt.encode(Some("12345678901234567")),
            Err(ScipError::Tag)
        );
        let bad = Command::Measure {
            encoding: Encoding::Distance3,
            start: 0,
            end: 1080,
            cluster: 1,
            skip: 10,
            count: 0,
        };
        assert_eq!(bad.text(None), Err(ScipError::Parameter("scan interval")));
    }
}

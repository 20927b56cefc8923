//! The command line, and loading what it names. Every failure is one line naming the argument
//! or file, and makes the program exit with status 2.

use clap::{Parser, ValueEnum};
use orthonav::config::{Config, TranslationMode};
use orthonav::mission::Mission;
use std::path::PathBuf;

use super::port::is_network;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Translation {
    Points,
    Lines,
    Both,
}

/// orthonav: laser-scanner navigator for small indoor multirotors (SCIP 2.0 scanners, MAVLink 2
/// autopilot, PX4 semantics).
#[derive(Debug, Parser)]
#[command(name = "orthonav", version)]
pub struct Args {
    /// Horizontal scanner (UTM-30LX) serial device, or `tcp:HOST:PORT` (an Ethernet model).
    #[arg(long, value_name = "PATH")]
    pub lidar_h: PathBuf,
    /// Vertical scanner (URG-04LX) serial device, or `tcp:HOST:PORT`.
    #[arg(long, value_name = "PATH")]
    pub lidar_v: PathBuf,
    /// Autopilot link: `serial:PATH:BAUD` (or `serial:PATH`, 921600 baud), `udp:HOST:PORT`
    /// (listen there, answer the sender), `udpout:HOST:PORT` or `tcp:HOST:PORT`.
    #[arg(long, value_name = "serial:PATH:BAUD")]
    pub mavlink: String,
    /// Mission file (TOML, map frame).
    #[arg(long, value_name = "FILE")]
    pub mission: PathBuf,
    /// Tuning overrides (TOML).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Wall grid angle in degrees (overrides the config file).
    #[arg(long, value_name = "DEG")]
    pub alpha: Option<f64>,
    /// Which matches drive translation (overrides the config file).
    #[arg(long, value_enum)]
    pub translation: Option<Translation>,
    /// Horizontal scan rate, Hz (the scanner's MD scan interval gives it).
    #[arg(long, default_value_t = 40, value_parser = parse_rate)]
    pub rate: u32,
    /// Write the estimated trajectory here (TUM: t x y z qx qy qz qw, map frame).
    #[arg(long, value_name = "FILE.tum")]
    pub trajectory_out: Option<PathBuf>,
    /// Only localize: send HEARTBEAT and VISION_POSITION_ESTIMATE, never fly.
    #[arg(long)]
    pub localize_only: bool,
}

/// `--rate`: the paper's two rates.
fn parse_rate(s: &str) -> Result<u32, String> {
    match s {
        "40" => Ok(40),
        "10" => Ok(10),
        _ => Err(format!("{s:?} is not 40 or 10")),
    }
}

/// The autopilot link: a serial path and its rate, or a network link (`path` is then the whole
/// `udp:`/`udpout:`/`tcp:` string, for `Port::open`, and `baud` is 0).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SerialLink {
    pub path: String,
    pub baud: u32,
}

const LINK_FORMS: &str =
    "expected serial:PATH:BAUD, udp:HOST:PORT, udpout:HOST:PORT or tcp:HOST:PORT";

/// Parse `serial:PATH:BAUD`, `serial:PATH`, or a network link with HOST:PORT.
pub fn parse_link(text: &str) -> Result<SerialLink, String> {
    if is_network(text) {
        let (_, addr) = text.split_once(':').unwrap_or_default();
        let ok = addr
            .rsplit_once(':')
            .is_some_and(|(h, p)| !h.is_empty() && p.parse::<u16>().is_ok());
        if !ok {
            return Err(format!("--mavlink {text:?}: {LINK_FORMS}"));
        }
        return Ok(SerialLink {
            path: text.to_string(),
            baud: 0,
        });
    }
    let rest = text
        .strip_prefix("serial:")
        .ok_or_else(|| format!("--mavlink {text:?}: {LINK_FORMS}"))?;
    if let Some((path, baud)) = rest.rsplit_once(':') {
        if let Ok(b) = baud.parse::<u32>() {
            if b == 0 || path.is_empty() {
                return Err(format!("--mavlink {text:?}: expected serial:PATH:BAUD"));
            }
            return Ok(SerialLink {
                path: path.to_string(),
                baud: b,
            });
        }
    }
    if rest.is_empty() {
        return Err(format!("--mavlink {text:?}: expected serial:PATH:BAUD"));
    }
    Ok(SerialLink {
        path: rest.to_string(),
        baud: 921_600,
    })
}

/// Everything the run needs, loaded and checked.
pub struct Setup {
    pub args: Args,
    pub link: SerialLink,
    pub mission: Mission,
    pub config: Config,
}

fn read(what: &str, path: &PathBuf) -> Result<String, String> {
    std::fs::read_to_string(path).map_err(|e| format!("{what} {}: {e}", path.display()))
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// Load and check the files the arguments name.
pub fn load(args: Args) -> Result<Setup, String> {
    let link = parse_link(&args.mavlink)?;
    let mission = Mission::from_toml(&read("--mission", &args.mission)?)
        .map_err(|e| format!("--mission {}: {}", args.mission.display(), one_line(&e)))?;
    let mut config = match &args.config {
        Some(p) => Config::from_toml(&read("--config", p)?)
            .map_err(|e| format!("--config {}: {}", p.display(), one_line(&e)))?,
        None => Config::default(),
    };
    if let Some(a) = args.alpha {
        if !(a.is_finite() && a > 0.0 && a <= 180.0) {
            return Err(format!("--alpha {a}: expected degrees in (0, 180]"));
        }
        config.alpha_deg = a;
    }
    if let Some(t) = args.translation {
        config.translation_mode = match t {
            Translation::Points => TranslationMode::Points,
            Translation::Lines => TranslationMode::Lines,
            Translation::Both => TranslationMode::Both,
        };
    }
    config
        .validate()
        .map_err(|e| format!("configuration: {}", one_line(&e)))?;
    for (flag, p) in [("--lidar-h", &args.lidar_h), ("--lidar-v", &args.lidar_v)] {
        let text = p.to_string_lossy();
        if text.starts_with("tcp:") {
            // A network scanner is connected (and reconnected) by the run, like a device path
            // that comes and goes.
            continue;
        }
        if !p.exists() {
            return Err(format!("{flag} {}: no such device", p.display()));
        }
    }
    if !is_network(&link.path) && !std::path::Path::new(&link.path).exists() {
        return Err(format!("--mavlink {}: no such device", link.path));
    }
    Ok(Setup {
        args,
        link,
        mission,
        config,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn links_parse() {
        assert_eq!(
            parse_link("serial:/dev/pts/3:921600"),
            Ok(SerialLink {
                path: "/dev/pts/3".into(),
                baud: 921_600
            })
        );
        assert_eq!(parse_link("serial:/tmp/x").map(|l| l.baud), Ok(921_600));
        assert_eq!(
            parse_link("udp:127.0.0.1:14540").map(|l| l.path),
            Ok("udp:127.0.0.1:14540".into())
        );
        assert!(parse_link("tcp:127.0.0.1:5760").is_ok());
        assert!(parse_link("udpout:127.0.0.1:14580").is_ok());
        assert!(parse_link("udp:1.2.3.4").is_err());
        assert!(parse_link("tcp::5760").is_err());
        assert!(parse_link("ttyS1").is_err());
        assert!(parse_link("serial:").is_err());
    }
}

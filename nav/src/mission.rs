//! The mission file (docs/CONTRACT.md): TOML in the map frame, metres, degrees, seconds.
//!
//! Unknown keys are errors so that a misspelt `hold_s` does not silently become 0; every error
//! names the key (the TOML parser's message says which key and where).

use crate::reference::Waypoint;
use serde::Deserialize;

/// One `[[waypoint]]` table as written in the file.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionWaypoint {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub yaw_deg: f64,
    /// Cruise speed on the leg to this waypoint.
    pub speed_mps: f64,
    /// Time to hold here before the next leg.
    #[serde(default)]
    pub hold_s: f64,
}

/// A parsed and checked mission.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mission {
    /// Climb to this height above the start point before the first waypoint.
    pub takeoff_height_m: f64,
    pub climb_speed_mps: f64,
    pub land_speed_mps: f64,
    #[serde(rename = "waypoint", default)]
    pub waypoints: Vec<MissionWaypoint>,
}

impl Mission {
    /// Parse and check a mission; the error names the offending key.
    pub fn from_toml(text: &str) -> Result<Mission, String> {
        let m: Mission = toml::from_str(text).map_err(|e| e.to_string().trim().to_string())?;
        m.check()?;
        Ok(m)
    }

    fn check(&self) -> Result<(), String> {
        let positive = |key: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{key} must be a positive number, got {v}"))
            }
        };
        positive("takeoff_height_m", self.takeoff_height_m)?;
        positive("climb_speed_mps", self.climb_speed_mps)?;
        positive("land_speed_mps", self.land_speed_mps)?;
        if self.waypoints.is_empty() {
            return Err("the mission has no [[waypoint]]".into());
        }
        for (i, w) in self.waypoints.iter().enumerate() {
            for (key, v) in [("x", w.x), ("y", w.y), ("z", w.z), ("yaw_deg", w.yaw_deg)] {
                if !v.is_finite() {
                    return Err(format!("waypoint {}: {key} is not finite", i + 1));
                }
            }
            positive(&format!("waypoint {}: speed_mps", i + 1), w.speed_mps)?;
            if !(w.hold_s.is_finite() && w.hold_s >= 0.0) {
                return Err(format!("waypoint {}: hold_s must be >= 0", i + 1));
            }
        }
        Ok(())
    }

    /// The waypoints as the reference generator takes them (radians).
    pub fn reference_waypoints(&self) -> Vec<Waypoint> {
        self.waypoints
            .iter()
            .map(|w| Waypoint {
                p: [w.x, w.y, w.z],
                yaw: w.yaw_deg.to_radians(),
                speed: w.speed_mps,
                hold_s: w.hold_s,
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
takeoff_height_m = 1.0
climb_speed_mps = 0.5
land_speed_mps = 0.3

[[waypoint]]
x = 4.0
y = 0.0
z = 1.0
yaw_deg = 90.0
speed_mps = 0.6
hold_s = 2.0
"#;

    #[test]
    fn contract_example_parses() {
        let m = Mission::from_toml(GOOD).unwrap();
        assert_eq!(m.waypoints.len(), 1);
        let w = m.reference_waypoints();
        assert!((w[0].yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(w[0].p, [4.0, 0.0, 1.0]);
    }

    #[test]
    fn unknown_key_is_named() {
        let e = Mission::from_toml(&GOOD.replace("hold_s", "hold_time")).unwrap_err();
        assert!(e.contains("hold_time"), "{e}");
        let e = Mission::from_toml(&format!("cruise = 1\n{GOOD}")).unwrap_err();
        assert!(e.contains("cruise"), "{e}");
    }

    #[test]
    fn missing_and_bad_values_are_named() {
        let e = Mission::from_toml(&GOOD.replace("land_speed_mps = 0.3", "")).unwrap_err();
        assert!(e.contains("land_speed_mps"), "{e}");
        let e = Mission::from_toml(&GOOD.replace("speed_mps = 0.6", "speed_mps = -1")).unwrap_err();
        assert!(e.contains("speed_mps"), "{e}");
        let e = Mission::from_toml(&GOOD.replace("x = 4.0", "x = \"four\"")).unwrap_err();
        assert!(e.contains('x'), "{e}");
        let e = Mission::from_toml(
            "takeoff_height_m = 1.0\nclimb_speed_mps = 0.5\nland_speed_mps = 0.3\n",
        )
        .unwrap_err();
        assert!(e.contains("waypoint"), "{e}");
    }
}

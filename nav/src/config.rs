//! Every tuning constant in one place, the paper's values as defaults, overridable from TOML.
//! (The implementation fills in the fields; this file fixes the type's name and loading API.)

use serde::Deserialize;

#[derive(Debug, Clone, Deserialize, PartialEq)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// The wall grid angle, degrees.
    pub alpha_deg: f64,
}

impl Default for Config {
    fn default() -> Self {
        Config { alpha_deg: 90.0 }
    }
}

impl Config {
    /// Parse a TOML override; unknown keys are an error naming the key.
    pub fn from_toml(text: &str) -> Result<Config, String> {
        toml::from_str(text).map_err(|e| e.to_string())
    }
}

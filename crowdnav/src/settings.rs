//! The settings of a table run: everything that decides its episodes (robot, phase, scenario,
//! time step, solver, tuning overrides, rows and cases), as `settings.json` and each shard's
//! `shard.json` record them, so that the shards of one table can be told from another's.
//!
//! Numbers that are not counts are written as strings in Rust's shortest round-trip form
//! (`"0.2"`, `"inf"`), so that they read back to the same `f64` bit for bit.

use crate::controllers::{ControllerError, ControllerKind};
use crate::table::Row;
use serde::{Deserialize, Serialize};

/// `f64` as a string that reads back exactly (`{}` formatting, `str::parse`), non-finite
/// values included; for `#[serde(with = "exact")]`.
pub mod exact {
    use serde::de::Error;
    use serde::{Deserialize, Deserializer, Serializer};

    /// Writes `v` as its shortest round-trip string.
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&v.to_string())
    }

    /// Reads a string written by [`serialize`].
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        let text = String::deserialize(d)?;
        text.parse()
            .map_err(|_| D::Error::custom(format!("'{text}' is not a number")))
    }

    /// `Option<f64>`: `null`, or the value as [`serialize`] writes it.
    pub mod option {
        use serde::de::Error;
        use serde::{Deserialize, Deserializer, Serializer};

        /// Writes `null` or the value's shortest round-trip string.
        pub fn serialize<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
            match v {
                Some(v) => s.serialize_str(&v.to_string()),
                None => s.serialize_none(),
            }
        }

        /// Reads what [`serialize`] writes.
        pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
            Option::<String>::deserialize(d)?
                .map(|text| {
                    text.parse()
                        .map_err(|_| D::Error::custom(format!("'{text}' is not a number")))
                })
                .transpose()
        }
    }
}

/// One tuning override (`--set NAME=VALUE`, but `gamma`, which the rows carry).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OverrideSetting {
    /// The parameter.
    pub name: String,
    /// Its value.
    #[serde(with = "exact")]
    pub value: f64,
}

/// One row of the table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RowSetting {
    /// Controller name as the tables print it.
    pub controller: String,
    /// Gamma, `null` where the controller has none.
    #[serde(with = "exact::option")]
    pub gamma: Option<f64>,
}

/// Everything that decides the episodes of a table run. The number of worker threads is not
/// part of it: results do not depend on it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableSettings {
    /// The version of `crowdnav` that ran it.
    pub crowdnav: String,
    /// `--robot`.
    pub robot: String,
    /// `--phase`.
    pub phase: String,
    /// `--crossing`.
    pub crossing: String,
    /// `--humans`.
    pub humans: u32,
    /// `--circle-radius` (m), when given (CrowdNav's 4 m otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub circle_radius: Option<f64>,
    /// `--randomize-attributes`.
    pub randomize_attributes: bool,
    /// `--visible`.
    pub visible: bool,
    /// `--time-step` (s).
    #[serde(with = "exact")]
    pub time_step: f64,
    /// The episodes' time limit (s).
    #[serde(with = "exact")]
    pub time_limit: f64,
    /// `--solver`.
    pub solver: String,
    /// `--multistart`.
    pub multistart: String,
    /// `--budget-ms`: the wall-clock budget of one MPC step, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub budget_ms: Option<f64>,
    /// `--set`, by name.
    pub overrides: Vec<OverrideSetting>,
    /// The rows, in table order (`--controllers` with `--gammas` or `--set gamma`).
    pub rows: Vec<RowSetting>,
    /// `--cases`: cases `0..cases` of the phase.
    pub cases: u32,
}

/// The version of this crate, as [`TableSettings::crowdnav`] records it.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

impl TableSettings {
    /// The settings' rows as [`RowSetting`]s.
    pub fn row_settings(rows: &[Row]) -> Vec<RowSetting> {
        rows.iter()
            .map(|r| RowSetting {
                controller: r.controller.name().to_string(),
                gamma: r.gamma,
            })
            .collect()
    }

    /// The overrides sorted by name, as the settings hold them.
    pub fn override_settings(overrides: &[(String, f64)]) -> Vec<OverrideSetting> {
        let mut out: Vec<OverrideSetting> = overrides
            .iter()
            .map(|(name, value)| OverrideSetting {
                name: name.clone(),
                value: *value,
            })
            .collect();
        out.sort_by(|a, b| a.name.cmp(&b.name));
        out
    }

    /// The table's rows, their controllers parsed from their names.
    pub fn table_rows(&self) -> Result<Vec<Row>, ControllerError> {
        self.rows
            .iter()
            .map(|r| {
                Ok(Row {
                    controller: ControllerKind::parse(&r.controller)?,
                    gamma: r.gamma,
                })
            })
            .collect()
    }

    /// The names of the settings in which `self` and `other` differ, sorted.
    pub fn differences(&self, other: &TableSettings) -> Vec<String> {
        let (Ok(serde_json::Value::Object(a)), Ok(serde_json::Value::Object(b))) =
            (serde_json::to_value(self), serde_json::to_value(other))
        else {
            return vec!["(unreadable)".to_string()];
        };
        let mut names: Vec<String> = a
            .iter()
            .filter(|(name, value)| b.get(*name) != Some(value))
            .map(|(name, _)| name.clone())
            .collect();
        names.sort();
        names
    }

    /// `settings.json`: the settings as indented JSON, one field a line, with a final newline.
    pub fn to_json(&self) -> String {
        let mut text = serde_json::to_string_pretty(self).unwrap_or_default();
        text.push('\n');
        text
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example() -> TableSettings {
        TableSettings {
            crowdnav: VERSION.to_string(),
            robot: "double-integrator".into(),
            phase: "test".into(),
            crossing: "circle".into(),
            humans: 5,
            circle_radius: None,
            randomize_attributes: false,
            visible: false,
            time_step: 0.2,
            time_limit: 25.0,
            solver: "sqp".into(),
            multistart: "off".into(),
            budget_ms: None,
            overrides: vec![OverrideSetting {
                name: "a_max".into(),
                value: 0.1 + 0.2,
            }],
            rows: vec![
                RowSetting {
                    controller: "ORCA".into(),
                    gamma: None,
                },
                RowSetting {
                    controller: "Ours".into(),
                    gamma: Some(1.0 / 3.0),
                },
            ],
            cases: 8,
        }
    }

    #[test]
    fn settings_read_back_exactly() {
        let s = example();
        let back: TableSettings = serde_json::from_str(&s.to_json()).expect("reads back");
        assert_eq!(back, s);
        assert_eq!(
            back.rows[1].gamma.map(f64::to_bits),
            Some((1.0f64 / 3.0).to_bits())
        );
        assert!(
            s.to_json().contains("\"time_step\": \"0.2\""),
            "{}",
            s.to_json()
        );
    }

    #[test]
    fn differences_name_the_fields() {
        let a = example();
        let mut b = example();
        assert!(a.differences(&b).is_empty());
        b.time_step = 0.25;
        b.rows.pop();
        assert_eq!(a.differences(&b), ["rows", "time_step"]);
    }

    #[test]
    fn unknown_controllers_are_refused() {
        let mut s = example();
        assert_eq!(s.table_rows().expect("rows").len(), 2);
        s.rows[0].controller = "PID".into();
        assert!(matches!(s.table_rows(), Err(ControllerError::Unknown(_))));
    }
}

//! The scenario of a run, read from `[scenario]` in a TOML file (and, in
//! `glide-tools`, from the command line's scenario flags): both go through
//! the kernel's one scenario specification ([`glide_kernel::spec`]), so every
//! field it has can be set from either, under one name, and an invalid one is
//! named the same way.
//!
//! A configuration saves its scenario whole (the preset's name and every
//! field that applies), so that a run's `config.toml` says exactly what it
//! flew, whatever later presets become.

use glide_kernel::Scenario;
use glide_kernel::comm::Links;
use glide_kernel::spec::{self, Access, FIELDS, PRESETS, Problem, ScenarioSpec, SpecError, Value};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::error::ConfigError;

/// `[scenario]`: a preset and the fields set on it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScenarioConfig {
    preset: &'static str,
    spec: ScenarioSpec,
}

impl Default for ScenarioConfig {
    /// The paper's scenario, perfect links.
    fn default() -> Self {
        Self::preset("paper").expect("a built-in preset")
    }
}

/// A specification error as the configuration file names it
/// (`scenario.<field>`).
fn config_error(e: &SpecError) -> ConfigError {
    ConfigError {
        field: format!("scenario.{}", e.field),
        problem: e.problem.to_string(),
    }
}

impl ScenarioConfig {
    /// A preset by name (`paper`, `reference`, `paper-mission`), perfect links.
    pub fn preset(name: &str) -> Result<Self, ConfigError> {
        let spec = ScenarioSpec::preset(name).map_err(|e| config_error(&e))?;
        let preset = PRESETS
            .iter()
            .copied()
            .find(|p| *p == name)
            .expect("the preset was found");
        Ok(Self { preset, spec })
    }

    /// Sets fields from text, as the command line writes them, in the
    /// specification's order, all or nothing
    /// ([`glide_kernel::spec::ScenarioSpec::apply_text`]).
    pub fn apply_text<'v>(
        &mut self,
        texts: &mut dyn Iterator<Item = (&'v str, &'v str)>,
    ) -> Result<(), ConfigError> {
        self.spec.apply_text(texts).map_err(|e| config_error(&e))
    }

    /// Sets one field by its name in [`glide_kernel::spec::FIELDS`].
    pub fn set(&mut self, name: &str, value: Value<'_>) -> Result<(), ConfigError> {
        self.spec.set(name, value).map_err(|e| config_error(&e))
    }

    /// [`Self::set`], chained.
    pub fn with(mut self, name: &str, value: Value<'_>) -> Result<Self, ConfigError> {
        self.set(name, value)?;
        Ok(self)
    }

    /// The preset's name.
    pub fn preset_name(&self) -> &'static str {
        self.preset
    }

    /// The kernel scenario (not yet validated).
    pub fn scenario(&self) -> Scenario {
        self.spec.scenario
    }

    /// The D-GLIDE links' models.
    pub fn links(&self) -> Links {
        self.spec.links
    }

    /// The whole specification.
    pub fn spec(&self) -> &ScenarioSpec {
        &self.spec
    }

    /// Checks the scenario and the links, naming the field as the file does.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.spec.validate().map_err(|e| config_error(&e))
    }

    /// [`Self::validate`] for missions of capacities `capacity`
    /// ([`ScenarioSpec::validate_for`]).
    pub fn validate_for(&self, capacity: glide_kernel::Counts) -> Result<(), ConfigError> {
        self.spec
            .validate_for(capacity)
            .map_err(|e| config_error(&e))
    }

    /// From a `[scenario]` table: `preset` first, then the other keys in
    /// the specification's order (`[scenario.reward_weights]` as
    /// `reward_weights.<term>`).
    pub(crate) fn from_table(table: &toml::Table) -> Result<Self, ConfigError> {
        let mut config = match table.get("preset") {
            None => Self::default(),
            Some(toml::Value::String(name)) => Self::preset(name)?,
            Some(_) => {
                return Err(ConfigError {
                    field: "scenario.preset".into(),
                    problem: Problem::UnknownPreset.to_string(),
                });
            }
        };
        let mut given: Vec<(String, &toml::Value)> = Vec::new();
        for (key, value) in table {
            match (key.as_str(), value) {
                ("preset", _) => {}
                ("reward_weights", toml::Value::Table(weights)) => {
                    given.extend(
                        weights
                            .iter()
                            .map(|(k, v)| (format!("reward_weights.{k}"), v)),
                    );
                }
                ("reward_weights", _) => {
                    return Err(ConfigError {
                        field: "scenario.reward_weights".into(),
                        problem: "expected a table of weights ([scenario.reward_weights])".into(),
                    });
                }
                _ => given.push((key.clone(), value)),
            }
        }
        let mut values = Vec::with_capacity(given.len());
        for (name, v) in &given {
            let bad = |problem: String| ConfigError {
                field: format!("scenario.{name}"),
                problem,
            };
            let field = spec::field(name).ok_or_else(|| bad(Problem::UnknownField.to_string()))?;
            let value = match v {
                toml::Value::Boolean(b) => Value::Bool(*b),
                toml::Value::Integer(i) => Value::Int(*i),
                toml::Value::Float(f) => Value::Real(*f),
                toml::Value::String(s) => Value::Text(s),
                _ => {
                    return Err(bad(format!(
                        "expected {}",
                        expected(field.access, field.kind())
                    )));
                }
            };
            values.push((name.as_str(), value));
        }
        config
            .spec
            .apply(&mut values.into_iter())
            .map_err(|e| config_error(&e))?;
        Ok(config)
    }

    /// The table `Self::from_table` reads back to this: the preset and
    /// every field that applies, reals at their shortest f32 spelling.
    pub fn to_table(&self) -> toml::Table {
        let mut table = toml::Table::new();
        table.insert("preset".into(), self.preset.into());
        let mut weights = toml::Table::new();
        for f in FIELDS {
            let Some(v) = self.spec.get(f.name) else {
                continue;
            };
            let v = match v {
                Value::Bool(b) => toml::Value::Boolean(b),
                Value::Int(i) => toml::Value::Integer(i),
                // The f32's shortest decimal, so that 0.3 is written 0.3.
                Value::Real(r) => toml::Value::Float(
                    (r as f32)
                        .to_string()
                        .parse()
                        .expect("an f32 prints as a number"),
                ),
                Value::Text(t) => toml::Value::String(t.into()),
            };
            match f.name.strip_prefix("reward_weights.") {
                Some(term) => weights.insert(term.into(), v),
                None => table.insert(f.name.into(), v),
            };
        }
        table.insert("reward_weights".into(), weights.into());
        table
    }
}

/// What a field takes, in words (a choice lists its names).
fn expected(access: Access, kind: &str) -> String {
    match access {
        Access::Choice(choices, ..) => {
            let names: Vec<String> = choices.iter().map(|c| format!("\"{c}\"")).collect();
            format!("one of {}", names.join(", "))
        }
        _ => kind.to_string(),
    }
}

impl Serialize for ScenarioConfig {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.to_table().serialize(s)
    }
}

impl<'de> Deserialize<'de> for ScenarioConfig {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let table = toml::Table::deserialize(d)?;
        Self::from_table(&table).map_err(|e| serde::de::Error::custom(format!("{e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_saved_table_reads_back_to_the_same_scenario() {
        let mut c = ScenarioConfig::preset("paper-mission").unwrap();
        c.set("report_drop_probability", Value::Real(0.3)).unwrap();
        c.set("reward_weights.time", Value::Real(0.25)).unwrap();
        let table = c.to_table();
        assert_eq!(table["report_drop_probability"].as_float(), Some(0.3));
        assert_eq!(ScenarioConfig::from_table(&table).unwrap(), c);
        // Without a battery its fields are not written (they would not apply).
        let paper = ScenarioConfig::default().to_table();
        assert!(!paper.contains_key("battery_capacity_j"));
        assert_eq!(
            ScenarioConfig::from_table(&paper).unwrap(),
            ScenarioConfig::default()
        );
    }

    #[test]
    fn the_file_names_its_fields_as_the_specification_does() {
        let table: toml::Table = "uavs = 0\n".parse().unwrap();
        let c = ScenarioConfig::from_table(&table).unwrap();
        assert_eq!(c.validate().unwrap_err().field, "scenario.uavs");
        for (text, field) in [
            ("nope = 1", "scenario.nope"),
            ("threat = 2", "scenario.threat"),
            ("preset = \"moon\"", "scenario.preset"),
            ("hover_power_w = 100.0", "scenario.hover_power_w"),
            (
                "[reward_weights]\nspeed = 1.0",
                "scenario.reward_weights.speed",
            ),
            ("length_m = [1]", "scenario.length_m"),
        ] {
            let table: toml::Table = text.parse().unwrap();
            assert_eq!(
                ScenarioConfig::from_table(&table).unwrap_err().field,
                field,
                "{text}"
            );
        }
    }
}

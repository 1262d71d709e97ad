//! One scenario specification: every field a user can set, by name, with its
//! unit, its check and its place in [`Scenario`] or [`Links`]. The TOML
//! configuration, the command line, Python's keyword arguments and the C ABI
//! all set fields through [`ScenarioSpec::set`] (or [`ScenarioSpec::set_text`]
//! for text), so that a field has one name everywhere and an unknown or
//! invalid one names itself the same way everywhere.
//!
//! A specification starts from a preset ([`ScenarioSpec::preset`]); fields are
//! then applied in the order of [`FIELDS`] ([`ScenarioSpec::apply`] sorts them
//! so), which puts `battery` before the battery's capacity whatever order a
//! file lists them in. [`ScenarioSpec::validate`] checks the result. No heap:
//! the C ABI and the firmware use it too.

use core::fmt;

use heapless::String;

use crate::comm::{LinkModel, Links, MAX_LINK_DELAY_STEPS};
use crate::scenario::rules::{Battery, Homecoming, ThreatModel};
use crate::scenario::{ConfigError, Scenario};
use crate::{Counts, Fidelity, MAX_MINES, MAX_TARGETS, MAX_UAVS};

/// A value given to a field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value<'a> {
    /// `true` or `false`.
    Bool(bool),
    /// A whole number.
    Int(i64),
    /// A real number (a whole number is accepted where a real is wanted).
    Real(f64),
    /// A name (of a choice).
    Text(&'a str),
}

/// What a field holds, and how it is read and written.
#[derive(Clone, Copy)]
pub enum Access {
    /// A count, `0..` (checked against the kernel's capacities by validation).
    Count(fn(&ScenarioSpec) -> usize, fn(&mut ScenarioSpec, usize)),
    /// A number of steps or draws, `0..=u32::MAX`.
    Steps(fn(&ScenarioSpec) -> u32, fn(&mut ScenarioSpec, u32)),
    /// An f32 (a value beyond f32's range is refused, never rounded to
    /// infinity); the getter gives `None` and the setter refuses where the
    /// field does not apply (a battery's, without one).
    Real(
        fn(&ScenarioSpec) -> Option<f32>,
        fn(&mut ScenarioSpec, f32) -> Result<(), Problem>,
    ),
    /// A switch.
    Bool(fn(&ScenarioSpec) -> bool, fn(&mut ScenarioSpec, bool)),
    /// One of the names listed; the index into them (`None` from the
    /// getter where no name covers the value, a fidelity of mixed switches).
    Choice(
        &'static [&'static str],
        fn(&ScenarioSpec) -> Option<usize>,
        fn(&mut ScenarioSpec, usize),
    ),
}

/// One settable field.
#[derive(Clone, Copy)]
pub struct Field {
    /// Its name everywhere: TOML key, command-line flag (`_` as `-`), Python
    /// keyword, C ABI setting.
    pub name: &'static str,
    /// What [`Scenario::validate`] calls it, where that differs.
    pub kernel_name: &'static str,
    /// Its unit (`""` where it has none).
    pub unit: &'static str,
    /// One line on what it is.
    pub doc: &'static str,
    /// Its type, getter and setter.
    pub access: Access,
}

impl Field {
    /// The kind of value, in words, for messages and help.
    pub const fn kind(&self) -> &'static str {
        match self.access {
            Access::Count(..) => "a whole number from 0",
            Access::Steps(..) => "a whole number from 0 to 4294967295",
            Access::Real(..) => "a number",
            Access::Bool(..) => "true or false",
            Access::Choice(..) => "one of the names listed",
        }
    }
}

/// The presets a specification starts from.
pub const PRESETS: [&str; 3] = ["paper", "reference", "paper-mission"];

/// A settable field's name, as given (at most 64 bytes kept).
pub type FieldName = String<64>;

/// What is wrong with a field.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Problem {
    /// No field has this name.
    UnknownField,
    /// No preset has this name.
    UnknownPreset,
    /// A value of another type.
    WrongType {
        /// What the field holds, in words.
        expected: &'static str,
    },
    /// A name that is not one of the field's choices.
    NotAChoice {
        /// The names accepted.
        choices: &'static [&'static str],
    },
    /// A whole number beyond the field's range, or a real beyond f32's.
    OutOfRange,
    /// A battery's field on a scenario without a battery.
    NoBattery,
    /// A probability outside [0, 1].
    NotAProbability {
        /// The value given.
        value: f32,
    },
    /// A link delay beyond [`MAX_LINK_DELAY_STEPS`].
    DelayTooLong {
        /// The value given.
        value: u32,
    },
    /// What [`Scenario::validate`] refuses.
    Invalid(ConfigError),
}

/// A field that cannot be set or does not validate, by its name.
#[derive(Clone, Debug, PartialEq)]
pub struct SpecError {
    /// The field (or preset) as named by the caller, or the field validation
    /// blames (`preset` where no one field is to blame).
    pub field: FieldName,
    /// What is wrong.
    pub problem: Problem,
}

impl SpecError {
    fn new(field: &str, problem: Problem) -> Self {
        let mut name = FieldName::new();
        for c in field.chars() {
            if name.push(c).is_err() {
                break;
            }
        }
        Self {
            field: name,
            problem,
        }
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let list = |f: &mut fmt::Formatter<'_>, names: &mut dyn Iterator<Item = &str>| {
            for (i, n) in names.enumerate() {
                write!(f, "{}\"{n}\"", if i == 0 { "" } else { ", " })?;
            }
            Ok(())
        };
        match *self {
            Self::UnknownField => {
                f.write_str("not a scenario field; the fields are ")?;
                list(f, &mut FIELDS.iter().map(|d| d.name))
            }
            Self::UnknownPreset => {
                f.write_str("not one of the presets ")?;
                list(f, &mut PRESETS.iter().copied())
            }
            Self::WrongType { expected } => write!(f, "expected {expected}"),
            Self::NotAChoice { choices } => {
                f.write_str("expected one of ")?;
                list(f, &mut choices.iter().copied())
            }
            Self::OutOfRange => f.write_str("out of the field's range"),
            Self::NoBattery => f.write_str(
                "applies to a battery: set battery = true, or use preset = \"paper-mission\"",
            ),
            Self::NotAProbability { value } => write!(f, "a probability in [0, 1], got {value}"),
            Self::DelayTooLong { value } => {
                write!(f, "at most {MAX_LINK_DELAY_STEPS} steps, got {value}")
            }
            Self::Invalid(e) => write!(f, "{e}"),
        }
    }
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.field, self.problem)
    }
}

impl core::error::Error for SpecError {}

/// A scenario and the links its D-GLIDE messages cross: what a specification
/// builds, and what every caller that runs a mission takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScenarioSpec {
    /// The simulator's parameters.
    pub scenario: Scenario,
    /// The report and broadcast links (perfect unless set).
    pub links: Links,
}

fn battery(s: &mut ScenarioSpec) -> Result<&mut Battery, Problem> {
    s.scenario.rules.battery.as_mut().ok_or(Problem::NoBattery)
}

const FIDELITIES: &[&str] = &["reference", "corrected"];
const FIDELITY_VALUES: [Fidelity; 2] = [Fidelity::REFERENCE, Fidelity::CORRECTED];
/// The threat models' names, from `ThreatModel::ALL`.
const THREATS: &[&str] = &{
    let mut names = [""; ThreatModel::ALL.len()];
    let mut i = 0;
    while i < names.len() {
        names[i] = ThreatModel::ALL[i].name();
        i += 1;
    }
    names
};

/// A real field of the scenario that always applies.
macro_rules! real {
    ($name:literal, $unit:literal, $doc:literal, $($path:ident).+) => {
        Field {
            name: $name,
            kernel_name: $name,
            unit: $unit,
            doc: $doc,
            access: Access::Real(
                |s| Some(s.$($path).+),
                |s, v| {
                    s.$($path).+ = v;
                    Ok(())
                },
            ),
        }
    };
}

/// The table, with the reward weights from the table of terms.
macro_rules! fields {
    ($($(#[$tdoc:meta])* $term:ident = $label:literal ($default:literal),)*) => {
        /// Every settable field, in the order they are applied.
        pub const FIELDS: &[Field] = &[
            Field {
                name: "uavs",
                kernel_name: "num_uavs",
                unit: "",
                doc: "UAVs in the fleet",
                access: Access::Count(|s| s.scenario.num_uavs, |s, v| s.scenario.num_uavs = v),
            },
            Field {
                name: "mines",
                kernel_name: "num_mines",
                unit: "",
                doc: "hidden mines",
                access: Access::Count(|s| s.scenario.num_mines, |s, v| s.scenario.num_mines = v),
            },
            Field {
                name: "targets",
                kernel_name: "num_targets",
                unit: "",
                doc: "ground targets",
                access: Access::Count(
                    |s| s.scenario.num_targets,
                    |s, v| s.scenario.num_targets = v,
                ),
            },
            Field {
                name: "uavs_per_plane",
                kernel_name: "uavs_per_plane",
                unit: "",
                doc: "UAVs per horizontal plane of the start grid",
                access: Access::Count(
                    |s| s.scenario.uavs_per_plane,
                    |s, v| s.scenario.uavs_per_plane = v,
                ),
            },
            Field {
                name: "fidelity",
                kernel_name: "fidelity",
                unit: "",
                doc: "the reference simulator's quirks, or the model the paper describes",
                access: Access::Choice(
                    FIDELITIES,
                    |s| FIDELITY_VALUES.iter().position(|f| *f == s.scenario.fidelity),
                    |s, i| s.scenario.fidelity = FIDELITY_VALUES[i],
                ),
            },
            real!("length_m", "m", "arena length along x", scenario.length_m),
            real!("breadth_m", "m", "arena breadth along y", scenario.breadth_m),
            real!("height_m", "m", "arena height along z", scenario.height_m),
            real!("detection_range_m", "m", "radius within which a UAV finds a mine", scenario.detection_range_m),
            real!("destruction_range_m", "m", "radius within which a UAV destroys a target", scenario.destruction_range_m),
            real!("mine_radar_range_m", "m", "radius of a mine's radar", scenario.mine_radar_range_m),
            real!("target_height_m", "m", "height of a target box", scenario.target_height_m),
            real!("target_footprint_m", "m", "side of a target box's footprint", scenario.target_footprint_m),
            real!("target_clearance_m", "m", "least distance from a mine to a target in drawn layouts, beyond the radar", scenario.target_clearance_m),
            real!("body_radius_m", "m", "radius of a UAV's and a mine's body", scenario.body_radius_m),
            real!("contact_push_m", "m", "displacement of a UAV per UAV-UAV contact", scenario.contact_push_m),
            real!("max_speed_mps", "m/s", "speed limit per axis", scenario.max_speed_mps),
            real!("max_accel_mps2", "m/s^2", "acceleration limit per axis", scenario.max_accel_mps2),
            real!("dt_s", "s", "duration of a step", scenario.dt_s),
            Field {
                name: "max_steps",
                kernel_name: "max_steps",
                unit: "steps",
                doc: "step limit of an episode",
                access: Access::Steps(|s| s.scenario.max_steps, |s, v| s.scenario.max_steps = v),
            },
            Field {
                name: "layout_attempts_per_mine",
                kernel_name: "layout_attempts_per_mine",
                unit: "draws",
                doc: "candidate draws per mine before a seeded layout gives up",
                access: Access::Steps(
                    |s| s.scenario.layout_attempts_per_mine,
                    |s, v| s.scenario.layout_attempts_per_mine = v,
                ),
            },
            Field {
                name: "broadcast_period_steps",
                kernel_name: "broadcast_period_steps",
                unit: "steps",
                doc: "D-GLIDE broadcast period K (1: C-GLIDE's continuous contact)",
                access: Access::Steps(
                    |s| s.scenario.broadcast_period_steps,
                    |s, v| s.scenario.broadcast_period_steps = v,
                ),
            },
            Field {
                name: "return_to_base",
                kernel_name: "rules.homecoming",
                unit: "",
                doc: "UAVs must land in the base after the last target",
                access: Access::Bool(
                    |s| s.scenario.rules.homecoming == Homecoming::ReturnToBase,
                    |s, v| {
                        s.scenario.rules.homecoming =
                            if v { Homecoming::ReturnToBase } else { Homecoming::EndAtLastTarget }
                    },
                ),
            },
            Field {
                name: "threat",
                kernel_name: "rules.threat",
                unit: "",
                doc: "what a mine reaches: a sphere (altitude is safe), a cylinder up to the ceiling, or a cone that widens with altitude",
                access: Access::Choice(
                    THREATS,
                    |s| ThreatModel::ALL.iter().position(|t| *t == s.scenario.rules.threat),
                    |s, i| s.scenario.rules.threat = ThreatModel::ALL[i],
                ),
            },
            Field {
                name: "battery",
                kernel_name: "rules.battery",
                unit: "",
                doc: "UAVs fly on batteries (true on a preset without one: the paper mission's)",
                access: Access::Bool(
                    |s| s.scenario.rules.battery.is_some(),
                    |s, v| {
                        let r = &mut s.scenario.rules;
                        match (v, r.battery) {
                            (false, _) => r.battery = None,
                            (true, None) => r.battery = Some(Battery::SMALL_QUADROTOR),
                            (true, Some(_)) => {}
                        }
                    },
                ),
            },
            Field {
                name: "battery_capacity_j",
                kernel_name: "rules.battery.capacity_j",
                unit: "J",
                doc: "battery capacity",
                access: Access::Real(
                    |s| s.scenario.rules.battery.map(|b| b.capacity_j),
                    |s, v| {
                        battery(s)?.capacity_j = v;
                        Ok(())
                    },
                ),
            },
            Field {
                name: "hover_power_w",
                kernel_name: "rules.battery.hover_power_w",
                unit: "W",
                doc: "power drawn while hovering",
                access: Access::Real(
                    |s| s.scenario.rules.battery.map(|b| b.hover_power_w),
                    |s, v| {
                        battery(s)?.hover_power_w = v;
                        Ok(())
                    },
                ),
            },
            $(
                Field {
                    name: concat!("reward_weights.", stringify!($term)),
                    kernel_name: concat!("reward_weights.", stringify!($term)),
                    unit: "",
                    doc: concat!("weight of the reward's ", $label, " term"),
                    access: Access::Real(
                        |s| Some(s.scenario.reward_weights.$term),
                        |s, v| {
                            s.scenario.reward_weights.$term = v;
                            Ok(())
                        },
                    ),
                },
            )*
            real!("report_drop_probability", "", "probability that a UAV's report is lost", links.reports.drop_probability),
            Field {
                name: "report_delay_steps",
                kernel_name: "report_delay_steps",
                unit: "steps",
                doc: "steps a report takes",
                access: Access::Steps(
                    |s| s.links.reports.delay_steps,
                    |s, v| s.links.reports.delay_steps = v,
                ),
            },
            real!("broadcast_drop_probability", "", "probability that a broadcast is lost, per receiving UAV", links.broadcasts.drop_probability),
            Field {
                name: "broadcast_delay_steps",
                kernel_name: "broadcast_delay_steps",
                unit: "steps",
                doc: "steps a broadcast takes",
                access: Access::Steps(
                    |s| s.links.broadcasts.delay_steps,
                    |s, v| s.links.broadcasts.delay_steps = v,
                ),
            },
        ];
    };
}

crate::reward_terms!(fields);

/// The field named `name`.
pub fn field(name: &str) -> Option<&'static Field> {
    FIELDS.iter().find(|f| f.name == name)
}

/// The value the text `text` gives the field `name`, read as its type (see
/// [`ScenarioSpec::set_text`]); not yet checked against the field's range.
fn text_value<'t>(name: &str, text: &'t str) -> Result<Value<'t>, SpecError> {
    let f = field(name).ok_or_else(|| SpecError::new(name, Problem::UnknownField))?;
    let wrong = |expected| SpecError::new(name, Problem::WrongType { expected });
    let text = text.trim_ascii();
    Ok(match f.access {
        Access::Count(..) | Access::Steps(..) => Value::Int(text.parse().map_err(|_| {
            // All digits but beyond i64: out of range, not of the wrong type.
            let digits = text.strip_prefix(['-', '+']).unwrap_or(text);
            if !digits.is_empty() && digits.bytes().all(|c| c.is_ascii_digit()) {
                SpecError::new(name, Problem::OutOfRange)
            } else {
                wrong(f.kind())
            }
        })?),
        Access::Real(..) => Value::Real(parse_real(text).ok_or(wrong(REAL_TEXT))?),
        Access::Bool(..) => match text {
            "true" => Value::Bool(true),
            "false" => Value::Bool(false),
            _ => return Err(wrong(f.kind())),
        },
        Access::Choice(..) => Value::Text(text),
    })
}

/// The index in [`FIELDS`] of the field named `name`.
fn index(name: &str) -> Result<usize, SpecError> {
    FIELDS
        .iter()
        .position(|f| f.name == name)
        .ok_or_else(|| SpecError::new(name, Problem::UnknownField))
}

impl ScenarioSpec {
    /// A preset by name ([`PRESETS`]), with perfect links; the error names
    /// the field `preset`.
    pub fn preset(name: &str) -> Result<Self, SpecError> {
        let scenario = match name {
            "paper" => Scenario::paper(),
            "reference" => Scenario::reference(),
            "paper-mission" => Scenario::paper_mission(),
            _ => return Err(SpecError::new("preset", Problem::UnknownPreset)),
        };
        Ok(Self {
            scenario,
            links: Links::PERFECT,
        })
    }

    /// Sets the field `name` to `value`.
    pub fn set(&mut self, name: &str, value: Value<'_>) -> Result<(), SpecError> {
        let f = field(name).ok_or_else(|| SpecError::new(name, Problem::UnknownField))?;
        self.set_field(f, value)
            .map_err(|problem| SpecError::new(name, problem))
    }

    fn set_field(&mut self, f: &Field, value: Value<'_>) -> Result<(), Problem> {
        let wrong = Problem::WrongType { expected: f.kind() };
        match (f.access, value) {
            (Access::Count(_, set), Value::Int(v)) => {
                set(self, usize::try_from(v).map_err(|_| Problem::OutOfRange)?);
            }
            (Access::Steps(_, set), Value::Int(v)) => {
                set(self, u32::try_from(v).map_err(|_| Problem::OutOfRange)?);
            }
            (Access::Real(_, set), Value::Real(v)) => set(self, to_f32(v)?)?,
            (Access::Real(_, set), Value::Int(v)) => set(self, to_f32(v as f64)?)?,
            (Access::Bool(_, set), Value::Bool(v)) => set(self, v),
            (Access::Choice(choices, _, set), v) => {
                let i = match v {
                    Value::Text(t) => choices.iter().position(|c| *c == t),
                    _ => None,
                };
                set(self, i.ok_or(Problem::NotAChoice { choices })?);
            }
            _ => return Err(wrong),
        }
        Ok(())
    }

    /// Sets the field `name` from text (the command line, the C ABI): read
    /// as the field's type (`true`/`false`, a whole number, a number as
    /// [`parse_real`] reads it, a name), spaces and tabs around it ignored.
    pub fn set_text(&mut self, name: &str, text: &str) -> Result<(), SpecError> {
        let value = text_value(name, text)?;
        self.set(name, value)
    }

    /// Applies `(name, value)` pairs in the order of [`FIELDS`], whatever
    /// order they come in (a name given twice: its last value). All or
    /// nothing: on an error (an unknown name, a value that does not set)
    /// `self` is as it was.
    pub fn apply<'v>(
        &mut self,
        values: &mut dyn Iterator<Item = (&'v str, Value<'v>)>,
    ) -> Result<(), SpecError> {
        let mut given: [Option<Value<'v>>; FIELDS.len()] = [None; FIELDS.len()];
        for (name, v) in values {
            given[index(name)?] = Some(v);
        }
        self.apply_given(given)
    }

    /// [`Self::apply`] for `(name, text)` pairs, each read as
    /// [`Self::set_text`] reads it: the command line's flags, the C ABI's
    /// settings.
    pub fn apply_text<'v>(
        &mut self,
        texts: &mut dyn Iterator<Item = (&'v str, &'v str)>,
    ) -> Result<(), SpecError> {
        let mut given: [Option<Value<'v>>; FIELDS.len()] = [None; FIELDS.len()];
        for (name, t) in texts {
            given[index(name)?] = Some(text_value(name, t)?);
        }
        self.apply_given(given)
    }

    /// Sets each given value in table order, on a copy kept only if all set.
    fn apply_given(&mut self, given: [Option<Value<'_>>; FIELDS.len()]) -> Result<(), SpecError> {
        let mut next = *self;
        for (f, v) in FIELDS.iter().zip(given) {
            if let Some(v) = v {
                next.set_field(f, v)
                    .map_err(|problem| SpecError::new(f.name, problem))?;
            }
        }
        *self = next;
        Ok(())
    }

    /// The field `name`'s value (a count or step number as `Int`, a real as
    /// `Real`, a choice by its name); `None` for an unknown name or a field
    /// that does not apply (a battery's, without one).
    pub fn get(&self, name: &str) -> Option<Value<'static>> {
        let f = field(name)?;
        Some(match f.access {
            Access::Count(get, _) => Value::Int(get(self) as i64),
            Access::Steps(get, _) => Value::Int(i64::from(get(self))),
            Access::Real(get, _) => Value::Real(f64::from(get(self)?)),
            Access::Bool(get, _) => Value::Bool(get(self)),
            Access::Choice(choices, get, _) => Value::Text(choices[get(self)?]),
        })
    }

    /// Checks the links (probabilities in [0, 1], delays up to
    /// [`MAX_LINK_DELAY_STEPS`]), then the scenario ([`Scenario::validate`])
    /// and its counts against the default capacities ([`MAX_UAVS`] of each:
    /// the missions training, the Python and the C environments fly), naming
    /// the field as [`FIELDS`] does (`preset` where no one field is to blame).
    pub fn validate(&self) -> Result<(), SpecError> {
        self.validate_for(Counts {
            uavs: MAX_UAVS,
            mines: MAX_MINES,
            targets: MAX_TARGETS,
        })
    }

    /// [`Self::validate`] for a tool that flies missions of capacities
    /// `capacity` (each at most [`crate::MAX_ENTITIES`]): evaluation flies
    /// fleets of up to 64 of each.
    pub fn validate_for(&self, capacity: Counts) -> Result<(), SpecError> {
        let links = [
            (
                self.links.reports,
                "report_drop_probability",
                "report_delay_steps",
            ),
            (
                self.links.broadcasts,
                "broadcast_drop_probability",
                "broadcast_delay_steps",
            ),
        ];
        for (link, drop_name, delay_name) in links {
            let LinkModel {
                drop_probability: p,
                delay_steps: d,
            } = link;
            if !(0.0..=1.0).contains(&p) {
                return Err(SpecError::new(
                    drop_name,
                    Problem::NotAProbability { value: p },
                ));
            }
            if d > MAX_LINK_DELAY_STEPS {
                return Err(SpecError::new(
                    delay_name,
                    Problem::DelayTooLong { value: d },
                ));
            }
        }
        let c = capacity;
        self.scenario
            .validate()
            .and_then(|()| self.scenario.check_capacity(c.uavs, c.mines, c.targets))
            .map_err(|e| {
                let name = e
                    .field()
                    .and_then(|k| FIELDS.iter().find(|f| f.kernel_name == k))
                    .map_or("preset", |f| f.name);
                SpecError::new(name, Problem::Invalid(e))
            })
    }
}

impl From<Scenario> for ScenarioSpec {
    /// A scenario with perfect links.
    fn from(scenario: Scenario) -> Self {
        Self {
            scenario,
            links: Links::PERFECT,
        }
    }
}

/// What [`parse_real`] reads, in words.
pub const REAL_TEXT: &str = "a decimal number of at most 15 significant digits (`-0.25`, \
    `5e4`, `1.5E-3`) that is an integer times a power of ten from 1e-22 to 1e22 (digits \
    after the point counted; up to 1e38 where the product is an exact integer), or one \
    out of an f32's range either way (at least 1e39, below 1e-46), or `inf`, \
    `infinity`, `nan` (any case, either sign)";

/// A decimal number read from text with the bits Rust's `str::parse::<f64>`
/// gives (the nearest f64), on the inputs it accepts ([`REAL_TEXT`]),
/// without the general parser and its tables (about 15 KB of a firmware's
/// flash).
///
/// Clinger's fast path: a mantissa `m < 2^53` and a power `10^e` with
/// `|e| <= 22` are both exact in f64, so `m * 10^e` (or `m / 10^-e`) is one
/// correctly rounded operation; beyond 22, `m * 10^(e - 22)` may still be an
/// exact integer below 2^53. Two ranges are not computed but stand for what
/// every f32 rounding makes of them, since the fields hold f32: magnitudes of
/// at least `1e39` come back as `1e39` times their sign (beyond f32, so the
/// field refuses them), those below `1e-46` as zero of their sign (f32
/// rounds them to zero). Anything else is `None`.
pub fn parse_real(text: &str) -> Option<f64> {
    // No slicing by index (its panic path would bring the formatter into a
    // firmware): prefixes and splits only.
    let (negative, body) = match text.strip_prefix('-') {
        Some(rest) => (true, rest),
        None => (false, text.strip_prefix('+').unwrap_or(text)),
    };
    let signed = |v: f64| if negative { -v } else { v };
    if body.eq_ignore_ascii_case("inf") || body.eq_ignore_ascii_case("infinity") {
        return Some(signed(f64::INFINITY));
    }
    if body.eq_ignore_ascii_case("nan") {
        return Some(signed(f64::NAN));
    }
    let (digits, exponent) = match body.split_once(['e', 'E']) {
        Some((d, e)) => (d, Some(e)),
        None => (body, None),
    };
    let (int, frac) = digits.split_once('.').unwrap_or((digits, ""));
    if int.is_empty() && frac.is_empty() {
        return None;
    }
    let mut exp: i64 = match exponent {
        Some(e) => e.parse::<i32>().ok()?.into(),
        None => 0,
    };
    // The significant digits as one integer, counting where the point was;
    // trailing zeros go to the exponent, not the digits.
    let mut m: u64 = 0;
    let mut significant = 0;
    let mut zeros = 0;
    for (k, c) in int.bytes().chain(frac.bytes()).enumerate() {
        if !c.is_ascii_digit() {
            return None;
        }
        if k >= int.len() {
            exp -= 1;
        }
        if c == b'0' {
            zeros += i64::from(m != 0);
            continue;
        }
        significant += zeros + 1;
        if significant > 15 {
            return None;
        }
        for _ in 0..zeros {
            m *= 10;
        }
        zeros = 0;
        m = m * 10 + u64::from(c - b'0');
    }
    exp += zeros;
    if m == 0 {
        return Some(signed(0.0));
    }
    // `significant` digits times 10^exp: at least 10^(exp + significant - 1).
    let magnitude = exp + significant - 1;
    if magnitude >= 39 {
        return Some(signed(1e39));
    }
    if magnitude < -46 {
        return Some(signed(0.0));
    }
    const POW10: [f64; 23] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
        1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
    ];
    let v = if (0..=22).contains(&exp) {
        m as f64 * POW10[exp as usize]
    } else if (-22..0).contains(&exp) {
        m as f64 / POW10[(-exp) as usize]
    } else if exp > 22 {
        // m * 10^(exp - 22) exactly, below 2^53, then one rounding.
        let mut exact = m;
        for _ in 0..exp - 22 {
            exact = exact.checked_mul(10).filter(|x| *x < 1 << 53)?;
        }
        exact as f64 * POW10[22]
    } else {
        return None;
    };
    Some(signed(v))
}

/// The nearest f32, refusing a finite value beyond f32's range (which would
/// round to infinity); NaN and infinities pass, for validation to name.
fn to_f32(v: f64) -> Result<f32, Problem> {
    let f = v as f32;
    if v.is_finite() && !f.is_finite() {
        Err(Problem::OutOfRange)
    } else {
        Ok(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_field_reads_back_what_it_was_set_to() {
        for preset in PRESETS {
            let base = ScenarioSpec::preset(preset).unwrap();
            for f in FIELDS {
                let mut s = base;
                // On a preset without a battery, the battery's fields need one.
                if f.name != "battery" {
                    s.set("battery", Value::Bool(true)).unwrap();
                }
                let v = s.get(f.name).unwrap();
                let changed = match v {
                    Value::Int(i) => Value::Int(i + 1),
                    Value::Real(r) => Value::Real(r + 0.5),
                    Value::Bool(b) => Value::Bool(!b),
                    Value::Text(t) => {
                        let Access::Choice(choices, ..) = f.access else {
                            panic!("{}: text from a non-choice", f.name)
                        };
                        Value::Text(choices.iter().find(|c| **c != t).unwrap())
                    }
                };
                s.set(f.name, changed).unwrap();
                assert_eq!(s.get(f.name), Some(changed), "{}", f.name);
                let mut others = s;
                others.set(f.name, v).unwrap();
                assert_eq!(others.get(f.name), Some(v), "{}", f.name);
            }
        }
    }

    #[test]
    fn every_choice_reads_back_and_a_mixed_fidelity_has_no_name() {
        for f in FIELDS {
            if let Access::Choice(choices, ..) = f.access {
                for c in choices {
                    let mut s = ScenarioSpec::preset("paper").unwrap();
                    s.set(f.name, Value::Text(c)).unwrap();
                    assert_eq!(s.get(f.name), Some(Value::Text(c)), "{}", f.name);
                }
            }
        }
        let mut mixed = Scenario::paper();
        mixed.fidelity.mine_proximity = Fidelity::CORRECTED.mine_proximity;
        assert_ne!(mixed.fidelity, Fidelity::REFERENCE);
        assert_eq!(ScenarioSpec::from(mixed).get("fidelity"), None);
    }

    #[test]
    fn texts_apply_in_table_order_and_all_or_nothing() {
        let mut s = ScenarioSpec::preset("paper").unwrap();
        let mut texts = [("battery_capacity_j", "60000"), ("battery", "true")].into_iter();
        s.apply_text(&mut texts).unwrap();
        assert_eq!(s.scenario.rules.battery.unwrap().capacity_j, 60_000.0);
        let before = s;
        let mut bad = [("uavs", "2"), ("length_m", "x")].into_iter();
        assert_eq!(
            s.apply_text(&mut bad).unwrap_err().field.as_str(),
            "length_m"
        );
        assert_eq!(s, before, "nothing set when one fails");
        let mut bad = [("uavs", Value::Int(2)), ("threat", Value::Int(1))].into_iter();
        assert!(s.apply(&mut bad).is_err());
        assert_eq!(s, before);
    }

    #[test]
    fn names_are_unique_and_every_validation_field_is_one_of_them() {
        for (i, f) in FIELDS.iter().enumerate() {
            assert!(
                FIELDS[i + 1..].iter().all(|g| g.name != f.name),
                "{}",
                f.name
            );
        }
        // A scenario broken in each field the kernel validates is blamed on
        // that field by its spec name.
        let cases: [(&str, Value<'_>); 6] = [
            ("uavs", Value::Int(0)),
            ("mines", Value::Int(MAX_MINES as i64 + 1)),
            ("length_m", Value::Real(f64::NAN)),
            ("battery_capacity_j", Value::Real(-1.0)),
            ("reward_weights.time", Value::Real(2e6)),
            ("report_drop_probability", Value::Real(1.5)),
        ];
        for (name, v) in cases {
            let mut s = ScenarioSpec::preset("paper-mission").unwrap();
            s.set(name, v).unwrap();
            assert_eq!(s.validate().unwrap_err().field.as_str(), name);
        }
        // Over the default capacities (docs/scenario.md's example), though
        // the kernel's scenario takes up to 64.
        let mut s = ScenarioSpec::preset("paper").unwrap();
        s.set("uavs", Value::Int(40)).unwrap();
        assert_eq!(s.scenario.validate(), Ok(()));
        let e = s.validate().unwrap_err();
        assert_eq!(
            format!("{e}"),
            "uavs: num_uavs = 40 exceeds the capacity of 32"
        );
    }

    #[test]
    fn errors_name_the_field_and_refuse_rather_than_round() {
        let mut s = ScenarioSpec::preset("paper").unwrap();
        let e = s.set("uav", Value::Int(3)).unwrap_err();
        assert_eq!(
            (e.field.as_str(), e.problem),
            ("uav", Problem::UnknownField)
        );
        let e = s.set("uavs", Value::Real(3.0)).unwrap_err();
        assert!(matches!(e.problem, Problem::WrongType { .. }));
        assert_eq!(
            s.set("uavs", Value::Int(-1)).unwrap_err().problem,
            Problem::OutOfRange
        );
        assert_eq!(
            s.set("length_m", Value::Real(1e39)).unwrap_err().problem,
            Problem::OutOfRange
        );
        assert_eq!(
            s.set("hover_power_w", Value::Real(100.0))
                .unwrap_err()
                .problem,
            Problem::NoBattery
        );
        let e = s.set("threat", Value::Text("dome")).unwrap_err();
        assert!(matches!(e.problem, Problem::NotAChoice { .. }));
        let e = s.set("threat", Value::Int(3)).unwrap_err();
        assert!(matches!(e.problem, Problem::NotAChoice { .. }));
        assert_eq!(
            s.get("battery_capacity_j"),
            None,
            "no battery on the paper preset"
        );
        assert_eq!(
            ScenarioSpec::preset("papers").unwrap_err().problem,
            Problem::UnknownPreset
        );
        s.set_text("threat", "cylinder").unwrap();
        s.set_text("return_to_base", "true").unwrap();
        s.set_text("report_delay_steps", "2").unwrap();
        s.set_text("length_m", "800").unwrap();
        assert_eq!(s.scenario.rules.threat, ThreatModel::Cylinder);
        assert_eq!(s.links.reports.delay_steps, 2);
        assert_eq!(s.scenario.length_m, 800.0);
        assert!(s.set_text("uavs", "four").is_err());
        assert_eq!(
            s.set_text("uavs", "99999999999999999999")
                .unwrap_err()
                .problem,
            Problem::OutOfRange
        );
        assert_eq!(
            s.set_text("length_m", "1e39").unwrap_err().problem,
            Problem::OutOfRange
        );
        assert!(matches!(
            s.set_text("length_m", "0.12345678901234567")
                .unwrap_err()
                .problem,
            Problem::WrongType { .. }
        ));
    }

    #[test]
    fn apply_follows_the_table_order_whatever_the_input_order() {
        let mut s = ScenarioSpec::preset("paper").unwrap();
        let mut given = [
            ("battery_capacity_j", Value::Int(50_000)),
            ("battery", Value::Bool(true)),
        ]
        .into_iter();
        s.apply(&mut given).unwrap();
        assert_eq!(s.scenario.rules.battery.unwrap().capacity_j, 50_000.0);
        let mut s = ScenarioSpec::preset("paper").unwrap();
        let before = s;
        let mut unknown = [("uavs", Value::Int(2)), ("nope", Value::Int(1))].into_iter();
        assert_eq!(s.apply(&mut unknown).unwrap_err().field.as_str(), "nope");
        assert_eq!(s, before, "nothing set before the unknown name is refused");
    }

    /// `parse_real` gives `str::parse::<f64>`'s bits on what it accepts:
    /// every mantissa length 1..=15 and exponent, in several spellings, of
    /// pseudo-random digits, and the edges.
    #[test]
    fn reals_read_as_rust_reads_them() {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let mut checked = 0;
        for _ in 0..20_000 {
            let digits = 1 + next() % 15;
            let m = next() % 10u64.pow(digits as u32);
            let e = (next() % 61) as i64 - 30;
            let point = (next() % (digits + 1)) as usize;
            let mut text: heapless::String<64> = heapless::String::new();
            let mut buf = itoa(m);
            while buf.len() < digits as usize {
                buf.insert(0, '0').unwrap();
            }
            let (a, b) = buf.split_at(buf.len() - point);
            let _ = core::fmt::write(&mut text, format_args!("{a}.{b}e{e}"));
            let want: f64 = text.parse().unwrap();
            if let Some(got) = parse_real(&text) {
                checked += 1;
                if want.abs() >= 1e39 {
                    assert_eq!(got, 1e39, "{text}");
                } else if want.abs() < 1e-46 {
                    assert_eq!(got, 0.0, "{text}");
                } else {
                    assert_eq!(got.to_bits(), want.to_bits(), "{text}");
                }
            }
        }
        assert!(checked > 15_000, "{checked} of 20000 accepted");
        for (text, want) in [
            ("0.3", Some(0.3)),
            ("-0", Some(-0.0)),
            (".5", Some(0.5)),
            ("5.", Some(5.0)),
            ("1E3", Some(1000.0)),
            ("+2.5e-3", Some(0.0025)),
            ("9007199254740993", None),
            ("100000000000000000000", Some(1e20)),
            ("2.50000000000000000000", Some(2.5)),
            ("1000000000000001", None),
            ("1e-30", None),
            ("", None),
            (".", None),
            ("1e", None),
            ("1.2.3", None),
            ("0x10", None),
        ] {
            assert_eq!(parse_real(text), want, "{text}");
        }
        for text in ["nan", "NaN", "-nan", "inf", "-Infinity", "+INF"] {
            let want: f64 = text.parse().unwrap();
            assert_eq!(
                parse_real(text).unwrap().to_bits(),
                want.to_bits(),
                "{text}"
            );
        }
    }

    fn itoa(mut v: u64) -> heapless::String<24> {
        let mut s = heapless::String::new();
        loop {
            s.insert(0, char::from(b'0' + (v % 10) as u8)).unwrap();
            v /= 10;
            if v == 0 {
                return s;
            }
        }
    }

    #[test]
    fn the_presets_validate() {
        for p in PRESETS {
            ScenarioSpec::preset(p).unwrap().validate().unwrap();
        }
    }
}

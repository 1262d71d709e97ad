//! The run configuration: one TOML file, every hyper-parameter documented
//! beside its default (CleanRL style). Defaults are the paper's Table 4 and
//! the reference code's PPO settings, changed where the D-GLIDE ablations of
//! docs/training.md found better (`configs/dglide-reference.toml` keeps the
//! reference code's).

pub use glide_policy_runtime::Architecture;
use serde::{Deserialize, Serialize};

use crate::engine::EngineKind;
pub use crate::error::ConfigError;
use crate::nets::InputChoice;
pub use crate::scenario::ScenarioConfig;

/// The architecture by its name (`cglide`, `dglide`, `dglide-shared`) in
/// TOML: the runtime's [`Architecture`] is the one vocabulary, and it has no
/// serde (it is `no_std` without dependencies).
mod architecture_name {
    use super::Architecture;
    use serde::{Deserialize, Deserializer, Serializer, de::Error};

    pub fn serialize<S: Serializer>(a: &Architecture, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(a.name())
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Architecture, D::Error> {
        let name = String::deserialize(d)?;
        super::parse_architecture(&name).map_err(D::Error::custom)
    }
}

/// Reads and parses the configuration file `path` (not validated).
pub fn load(path: &std::path::Path) -> Result<TrainConfig, crate::error::TrainError> {
    load_with(path, TrainConfig::from_toml)
}

/// Reads a configuration that glide saved (a run's `config.toml`), older
/// formats included ([`TrainConfig::from_saved_toml`]).
pub fn load_saved(path: &std::path::Path) -> Result<TrainConfig, crate::error::TrainError> {
    load_with(path, TrainConfig::from_saved_toml)
}

/// The longest configuration or sweep file read, bytes: every one glide
/// writes or ships is a few kilobytes; a longer one (or `/dev/zero`) is refused
/// after this many, not read on.
pub const MAX_CONFIG_LEN: usize = 1 << 20;

/// The text of a configuration or sweep file, at most [`MAX_CONFIG_LEN`] bytes.
pub fn read_config_text(path: &std::path::Path) -> Result<String, crate::error::TrainError> {
    use crate::error::TrainError;
    let bytes = glide_eval::read_bounded(path, MAX_CONFIG_LEN, "configuration file").map_err(
        |e| match e.kind() {
            std::io::ErrorKind::InvalidData => TrainError::ConfigFile {
                path: Some(path.to_path_buf()),
                message: e.to_string(),
            },
            _ => TrainError::io(path, e),
        },
    )?;
    String::from_utf8(bytes).map_err(|e| TrainError::ConfigFile {
        path: Some(path.to_path_buf()),
        message: format!("not UTF-8 text ({e})"),
    })
}

fn load_with(
    path: &std::path::Path,
    parse: fn(&str) -> Result<TrainConfig, String>,
) -> Result<TrainConfig, crate::error::TrainError> {
    use crate::error::TrainError;
    let text = read_config_text(path)?;
    parse(&text).map_err(|message| TrainError::ConfigFile {
        path: Some(path.to_path_buf()),
        message,
    })
}

/// The full TOML path (`ppo.gamma`) of the field a deserialization error
/// is about: serde's messages name only the key and toml's only the line,
/// and a key alone does not say which table it is in (`coef` is a field of
/// `[teacher]` and of `[shaping]`).
fn field_path(e: &serde_path_to_error::Error<toml::de::Error>) -> String {
    match e.path().to_string() {
        p if p == "." => "(top level)".to_owned(),
        p => p,
    }
}

/// The architecture called `name`, or an error listing the names.
pub fn parse_architecture(name: &str) -> Result<Architecture, String> {
    Architecture::from_name(name).ok_or_else(|| {
        let names: Vec<_> = Architecture::ALL.iter().map(|a| a.name()).collect();
        format!(
            "unknown architecture `{name}`; expected one of {}",
            names.join(", ")
        )
    })
}

/// How the surrogate's probability ratio is taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RatioScope {
    /// One ratio of the joint action per sample (the reference code).
    Joint,
    /// One ratio per live UAV and sample, each clipped on its own (MAPPO).
    PerUav,
}

/// Over what the gradient norm is clipped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClipScope {
    /// One norm over every parameter (PyTorch's `clip_grad_norm_` on the whole model).
    Global,
    /// Each actor (with its log-stds) and the critic clipped on its own.
    PerNetwork,
}

/// PPO hyper-parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    /// Parallel environments (Table 4's buffer of 3072 = 6 x 512).
    pub num_envs: usize,
    /// Steps per environment per rollout.
    pub num_steps: usize,
    /// Samples per gradient step (Table 4: 768, so 4 minibatches).
    pub minibatch_size: usize,
    /// Passes over each rollout (Table 4: 10).
    pub update_epochs: usize,
    /// Adam learning rate (Table 4: 2.5e-4).
    pub learning_rate: f64,
    /// Anneal the learning rate linearly to 0 over the run (CleanRL's option,
    /// the default since the ablations of docs/training.md; off: the
    /// reference code's constant rate).
    pub anneal_lr: bool,
    /// Adam epsilon (CleanRL: 1e-5).
    pub adam_eps: f64,
    /// Discount factor (Table 4: 0.99).
    pub gamma: f64,
    /// GAE lambda (Table 4: 0.95).
    pub gae_lambda: f64,
    /// Surrogate clip range (Table 4: 0.2), also used for the value clip.
    pub clip_coef: f64,
    /// Clip the value loss around the rollout's values.
    pub clip_vloss: bool,
    /// Entropy bonus coefficient (0.01).
    pub ent_coef: f64,
    /// Value loss coefficient (0.5).
    pub vf_coef: f64,
    /// Gradient-norm clip (0.5).
    pub max_grad_norm: f64,
    /// What the gradient-norm clip spans: `global` or `per_network`.
    pub grad_clip: ClipScope,
    /// The surrogate's ratio: `joint` or `per_uav`.
    pub ratio: RatioScope,
    /// Train the critic on returns normalized by their running mean and
    /// standard deviation (MAPPO's value normalization).
    pub normalize_value: bool,
    /// Normalize advantages per minibatch.
    pub norm_adv: bool,
    /// Scale rewards by a running standard deviation of the discounted return
    /// (gym's NormalizeReward, which CleanRL uses for continuous control).
    pub normalize_reward: bool,
    /// Hidden widths of the actor and the critic (Table 4: 256, 256).
    pub hidden: Vec<usize>,
    /// Width of each entity encoder of the set body (`actor_input =
    /// "entities"`; unused otherwise).
    pub encoder_width: usize,
    /// Initial log standard deviation of the action noise.
    pub init_log_std: f64,
    /// Upper bound of the log standard deviations, kept by projecting them
    /// onto it after every Adam step; `inf` leaves them unbounded, the
    /// reference code's way. Actions are clipped to [-1, 1], so past a std of
    /// about 1 more noise costs the policy little and the entropy bonus can
    /// grow it without end (docs/training.md, the 25M-step runs); the default,
    /// 0, keeps every std at most 1. Configurations glide saved before this
    /// field existed trained unbounded and are read as `inf`
    /// ([`TrainConfig::from_saved_toml`]).
    pub max_log_std: f64,
}

impl Default for PpoConfig {
    fn default() -> Self {
        Self {
            num_envs: 6,
            num_steps: 512,
            minibatch_size: 768,
            update_epochs: 10,
            learning_rate: 2.5e-4,
            anneal_lr: true,
            adam_eps: 1e-5,
            gamma: 0.99,
            gae_lambda: 0.95,
            clip_coef: 0.2,
            clip_vloss: true,
            ent_coef: 0.01,
            vf_coef: 0.5,
            max_grad_norm: 0.5,
            grad_clip: ClipScope::Global,
            ratio: RatioScope::Joint,
            normalize_value: false,
            norm_adv: true,
            normalize_reward: true,
            hidden: vec![256, 256],
            encoder_width: crate::nets::DEFAULT_ENCODER_WIDTH,
            init_log_std: 0.0,
            max_log_std: 0.0,
        }
    }
}

impl PpoConfig {
    /// Samples per rollout.
    pub fn batch_size(&self) -> usize {
        self.num_envs * self.num_steps
    }
}

/// One field where two configurations differ ([`TrainConfig::differences`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FieldDifference {
    /// The field's TOML path, e.g. `ppo.max_log_std`.
    pub field: String,
    /// Its value in the first configuration, as TOML.
    pub this: Option<String>,
    /// Its value in the second configuration, as TOML.
    pub other: Option<String>,
}

/// Everything a training run needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Run name: the run lives in `<runs_dir>/<name>/`.
    pub name: String,
    /// `cglide` (one actor over the global state, every UAV's action),
    /// `dglide` (one actor per UAV over its local view, as the paper) or
    /// `dglide-shared` (D-GLIDE with one actor every UAV runs, its input the
    /// local view and a one-hot UAV id). Both D-GLIDE architectures train
    /// with a centralized critic over the global state.
    #[serde(with = "architecture_name")]
    pub architecture: Architecture,
    /// The actors' input: `observation` (the observation alone, as the
    /// paper), `egocentric` (D-GLIDE: the local view, then each target and
    /// mine seen from the UAV in its direction of flight) or `entities`
    /// (`dglide-shared`: the view's targets, mines and teammates as sets, read
    /// by the set body); `docs/policy-format.md`, "Input stages".
    pub actor_input: InputChoice,
    /// Total environment steps (one step of one environment moves all its UAVs).
    pub total_steps: u64,
    /// Seed of the initial weights, the layouts, the action noise and the minibatches.
    pub seed: u64,
    /// Threads of the rollout and the update; 0: one per core. Results do not depend on it.
    pub threads: usize,
    /// The engine of the batched passes: `fused` (fast, the same bits on every
    /// x86_64 CPU) or `burn` (its autodiff on the flex CPU backend).
    pub engine: EngineKind,
    /// The arithmetic of the fused engine's loss ([`ENGINE_VERSION`]): 1, the
    /// runs published up to 2026-12-24; 2, the clipped value loss's exact
    /// gradient. The default is the current one; a saved configuration
    /// without the field was trained with version 1 and is read so
    /// ([`Self::from_saved_toml`]), and every published configuration says
    /// which it trained with.
    pub engine_version: u32,
    /// Write a checkpoint every this many updates (and at the end).
    pub checkpoint_every: u64,
    /// The scenario.
    pub scenario: ScenarioConfig,
    /// PPO hyper-parameters.
    pub ppo: PpoConfig,
    /// A teacher the actor's means are pulled towards (none by default).
    pub teacher: TeacherConfig,
    /// Potential-based reward shaping of the learner's reward (none by default).
    pub shaping: ShapingConfig,
    /// The fleets the run trains on (the scenario's counts in every episode
    /// by default; written to a saved configuration only where they vary).
    #[serde(skip_serializing_if = "FleetConfig::is_fixed")]
    pub fleet: FleetConfig,
}

/// Mixed fleets (`[fleet]`, issue 27): each episode of each environment draws
/// its counts uniformly from `min_*` to the scenario's counts
/// ([`crate::rollout::Fleet`]); a field left out is the scenario's count.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FleetConfig {
    /// The fewest UAVs, 1 to `scenario.uavs`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_uavs: Option<usize>,
    /// The fewest mines, 0 to `scenario.mines`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_mines: Option<usize>,
    /// The fewest targets, 1 to `scenario.targets`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_targets: Option<usize>,
}

impl FleetConfig {
    /// Whether every episode flies the scenario's counts.
    pub(crate) fn is_fixed(&self) -> bool {
        *self == Self::default()
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            name: "dglide-paper".into(),
            // The D-GLIDE ablations (docs/training.md): a shared actor halves
            // the return's gap to the scripted pilot.
            architecture: Architecture::Shared,
            actor_input: InputChoice::Observation,
            // About 20 minutes of D-GLIDE on the 2-core development machine
            // (the main job's budget before it trained the taught
            // configuration, `job::MAIN_JOB_CONFIG`).
            total_steps: 9_000_000,
            seed: 1,
            threads: 0,
            engine: EngineKind::Fused,
            engine_version: ENGINE_VERSION,
            checkpoint_every: 10,
            scenario: ScenarioConfig::default(),
            ppo: PpoConfig::default(),
            teacher: TeacherConfig::default(),
            shaping: ShapingConfig::default(),
            fleet: FleetConfig::default(),
        }
    }
}

/// The potential of the shaping term (`shaping.potential`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PotentialChoice {
    /// No shaping: the reward as the kernel pays it.
    None,
    /// Progress (`crate::shaping::Progress`): minus the operational targets
    /// and the UAVs' mean distance to their next goal.
    Progress,
}

/// Potential-based shaping (`[shaping]`, Ng, Harada and Russell 1999): the
/// learner's reward gains `coef (gamma Phi(s') - Phi(s))`, which sums over an
/// episode to `coef (gamma^T Phi(s_T) - Phi(s_0))` and so changes no optimal
/// policy. Only the learner sees it: the metrics, evaluations and returns
/// reported are the kernel's reward.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShapingConfig {
    /// `none` or `progress`.
    pub potential: PotentialChoice,
    /// The term's weight, reward units per unit of potential (> 0 with a
    /// potential).
    pub coef: f64,
}

/// The largest shaping weight.
pub(crate) const MAX_SHAPING_COEF: f64 = 1e4;

impl Default for ShapingConfig {
    fn default() -> Self {
        Self {
            potential: PotentialChoice::None,
            coef: 1.0,
        }
    }
}

/// Who teaches the actor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TeacherChoice {
    /// No teacher: PPO alone.
    None,
    /// The planner baseline (`glide_eval::planner`), on each UAV's local view.
    Planner,
    /// The scripted pilot (`glide_kernel::scripted`), on each UAV's local view.
    Scripted,
}

/// The teacher term (`[teacher]`): the loss adds `coef(t) mean_i sum_j
/// m (mu_ij - a*_ij)^2 / 2`, pulling the actor's means towards the teacher's
/// actions `a*` in the states the learner itself visits (DAgger's data, the
/// decaying term of kickstarting). The teacher never flies.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TeacherConfig {
    /// `none` or `planner`.
    pub policy: TeacherChoice,
    /// The term's weight at the first update (> 0 with a teacher).
    pub coef: f64,
    /// Environment steps over which the weight falls linearly to
    /// `final_coef` (at 0 the teacher is no longer asked); 0 keeps it constant.
    pub decay_steps: u64,
    /// The weight the decay ends at and keeps, in [0, coef]: a floor that
    /// keeps the teacher's pull while PPO improves on it (0: the teacher
    /// lets go); set only with `decay_steps`.
    pub final_coef: f64,
    /// The planner's side shift, metres (`Planner::with_side_shift`): it passes
    /// known mines on their left unless they lie more than this to the left of
    /// its way, so that the side it picks does not flip where a mine lies on
    /// the straight line; 0 is the planner as flown.
    pub side_shift_m: f64,
    /// How much more the term weighs where the UAV's known mines bend the
    /// teacher's command: each UAV's components weigh `1 + swerve_weight d`,
    /// `d` in [0, 2] the largest change those mines make to it
    /// (`Planner::act_unaware`); 0 weighs every state alike.
    pub swerve_weight: f64,
}

/// The largest swerve weight.
pub(crate) const MAX_SWERVE_WEIGHT: f64 = 1e4;

/// The largest side shift, metres.
pub(crate) const MAX_SIDE_SHIFT_M: f64 = 10_000.0;

impl Default for TeacherConfig {
    fn default() -> Self {
        Self {
            policy: TeacherChoice::None,
            coef: 1.0,
            decay_steps: 0,
            final_coef: 0.0,
            side_shift_m: 0.0,
            swerve_weight: 0.0,
        }
    }
}

impl TeacherConfig {
    /// The term's weight for an update that starts after `env_steps`
    /// environment steps; 0 without a teacher or once decayed.
    pub(crate) fn coef_at(&self, env_steps: u64) -> f64 {
        match self.policy {
            TeacherChoice::None => 0.0,
            TeacherChoice::Planner | TeacherChoice::Scripted if self.decay_steps == 0 => self.coef,
            TeacherChoice::Planner | TeacherChoice::Scripted => {
                let left = (1.0 - env_steps as f64 / self.decay_steps as f64).max(0.0);
                // With final_coef = 0: coef * left, bit for bit.
                self.final_coef + (self.coef - self.final_coef) * left
            }
        }
    }
}

/// The longest run name, bytes: a run names a directory and the files
/// `<name>.log` and `<name>.lock` beside it, and a file name has at most 255
/// bytes on the common file systems; the rest is margin for suffixes.
pub(crate) const MAX_NAME_LEN: usize = 200;
/// Most environment steps a run may ask for (`total_steps`).
pub const MAX_TOTAL_STEPS: u64 = 1_000_000_000_000_000;
/// Most parallel environments (`ppo.num_envs`).
pub(crate) const MAX_ENVS: usize = 4096;
/// Most steps per environment per rollout (`ppo.num_steps`).
pub(crate) const MAX_ROLLOUT_STEPS: usize = 1_000_000;
/// Most passes over one rollout (`ppo.update_epochs`).
pub(crate) const MAX_EPOCHS: usize = 10_000;
/// Most threads (`threads`).
pub(crate) const MAX_THREADS: usize = 1024;
/// How much resident memory the allocator may hold per byte of live
/// buffers: mimalloc keeps freed pages for reuse instead of returning them.
/// Measured once while writing this (not held by a test): on a shape of
/// `tests/update_memory.rs` the peak resident set was 1.3 times the heap's
/// peak, and heaptrack (on a glibc build) put that peak within 1% of the
/// buffers [`TrainConfig::update_memory_bytes`] counts. Two is the bound of
/// an allocator that retains no more than it has live; the test measures
/// that it holds.
pub(crate) const ALLOCATOR_FACTOR: u64 = 2;

/// Most memory an update may need ([`TrainConfig::update_memory_bytes`]),
/// bytes (8 GiB): a larger `num_envs x num_steps` is refused before it
/// starts, not left to swap the machine.
pub const MAX_UPDATE_BYTES: u64 = 8 << 30;

fn bad(field: &str, problem: impl Into<String>) -> ConfigError {
    ConfigError {
        field: field.into(),
        problem: problem.into(),
    }
}

/// The newest arithmetic of the loss (`TrainConfig::engine_version`).
///
/// - **1**: a clipped value loss (`ppo.clip_vloss`) gives a sample no value
///   gradient wherever its clipped term is the larger. Inside the clip range
///   the clipped value `v_old + (v - v_old)` is `v` rounded, so where rounding
///   puts that term an ulp above the unclipped one (values of both signs or
///   near zero), the sample's gradient was dropped.
/// - **2**: there the gradient is the clipped term's, `v_old + (v - v_old) - R`,
///   as autodiff gives it (burn's engine computes that in both versions).
pub(crate) const ENGINE_VERSION: u32 = 2;

impl TrainConfig {
    /// The network layout this configuration asks for.
    pub fn net_layout(&self) -> crate::nets::NetLayout {
        crate::nets::NetLayout::with_encoders(
            &self.scenario.scenario(),
            self.architecture,
            self.actor_input,
            &self.ppo.hidden,
            self.ppo.encoder_width,
        )
    }

    /// The model this configuration trains.
    pub fn model(&self) -> Box<dyn crate::model::Model> {
        crate::model::for_layout(self.net_layout())
    }

    /// Parses a TOML document; unknown keys are errors.
    pub fn from_toml(text: &str) -> Result<Self, String> {
        let de = toml::Deserializer::parse(text).map_err(|e| e.to_string())?;
        serde_path_to_error::deserialize(de).map_err(|e| {
            let path = field_path(&e);
            let message = format!("field `{path}`: {}", e.inner());
            if message.contains("unknown field `algorithm`")
                || message.contains("unknown field `shared_actor`")
            {
                format!(
                    "{message}\n`algorithm` and `shared_actor` are now one field: \
                     architecture = \"cglide\", \"dglide\" or \"dglide-shared\""
                )
            } else {
                message
            }
        })
    }

    /// Parses the configuration a checkpoint or a run directory saved, older
    /// formats included, so that old runs still resume, export and evaluate
    /// as they trained; configuration files the user writes get the error
    /// (or the current default) instead:
    /// - written before `architecture` replaced `algorithm` and
    ///   `shared_actor`: read as the architecture they trained (`cglide`;
    ///   `dglide`, or `dglide-shared` with `shared_actor = true`);
    /// - without `ppo.max_log_std` (glide saves it now, `inf` included; before,
    ///   it did not exist or was left out when unbounded): those runs trained
    ///   with unbounded log stds, so they are read with `max_log_std = inf`,
    ///   not with the bounded default;
    /// - without `engine_version` (saved before engine version 2): read as
    ///   version 1, the arithmetic they trained with.
    pub fn from_saved_toml(text: &str) -> Result<Self, String> {
        let Ok(mut table) = text.parse::<toml::Table>() else {
            return Self::from_toml(text);
        };
        if let Some(algorithm) = table.remove("algorithm") {
            let shared = table.remove("shared_actor");
            let architecture = match (
                algorithm.as_str(),
                shared.as_ref().and_then(|v| v.as_bool()),
            ) {
                (Some("cglide"), None | Some(false)) => "cglide",
                (Some("dglide"), None | Some(false)) => "dglide",
                (Some("dglide"), Some(true)) => "dglide-shared",
                _ => return Self::from_toml(text),
            };
            table.insert("architecture".into(), architecture.into());
        }
        table.entry("engine_version").or_insert(1.into());
        let ppo = table
            .entry("ppo")
            .or_insert_with(|| toml::Table::new().into());
        if let Some(ppo) = ppo.as_table_mut() {
            ppo.entry("max_log_std").or_insert(f64::INFINITY.into());
        }
        Self::from_toml(&table.to_string())
    }

    /// The differences ([`Self::differences`]) that forbid resuming a run
    /// of this configuration with `other`: all but `total_steps` and
    /// `threads`, which may change on resume.
    pub fn resume_differences(&self, other: &TrainConfig) -> Vec<FieldDifference> {
        let comparable = |c: &TrainConfig| TrainConfig {
            total_steps: 0,
            threads: 0,
            ..c.clone()
        };
        comparable(self).differences(&comparable(other))
    }

    /// The fields whose values differ from `other`'s, by TOML path
    /// (`ppo.max_log_std`), in name order, each with both values as TOML
    /// (`None` where a side lacks the field).
    pub fn differences(&self, other: &TrainConfig) -> Vec<FieldDifference> {
        fn walk(
            at: &str,
            a: Option<&toml::Value>,
            b: Option<&toml::Value>,
            out: &mut Vec<FieldDifference>,
        ) {
            if let (Some(toml::Value::Table(x)), Some(toml::Value::Table(y))) = (a, b) {
                let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
                keys.sort();
                keys.dedup();
                for k in keys {
                    let path = if at.is_empty() {
                        k.clone()
                    } else {
                        format!("{at}.{k}")
                    };
                    walk(&path, x.get(k), y.get(k), out);
                }
            } else if a != b {
                out.push(FieldDifference {
                    field: at.to_string(),
                    this: a.map(|v| v.to_string()),
                    other: b.map(|v| v.to_string()),
                });
            }
        }
        let value =
            |c: &TrainConfig| toml::Value::try_from(c).expect("the configuration serializes");
        let mut out = Vec::new();
        walk("", Some(&value(self)), Some(&value(other)), &mut out);
        out
    }

    /// The configuration as TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("the configuration serializes")
    }

    /// Checks every field; the error names the first offending one as the
    /// TOML file writes it. Every limit below keeps the run's arithmetic
    /// free of overflow and its memory within reach.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(1..=ENGINE_VERSION).contains(&self.engine_version) {
            return Err(bad(
                "engine_version",
                format!("1 or {ENGINE_VERSION} (this build's arithmetic)"),
            ));
        }
        self.validate_run()?;
        self.validate_scenario()?;
        self.validate_ppo_sizes()?;
        self.validate_ppo_numbers()?;
        self.validate_teacher()?;
        self.validate_shaping()?;
        self.validate_fleet()
    }

    fn validate_fleet(&self) -> Result<(), ConfigError> {
        let s = self.scenario.scenario();
        let f = &self.fleet;
        let ranges = [
            ("fleet.min_uavs", f.min_uavs, 1, s.num_uavs, "uavs"),
            ("fleet.min_mines", f.min_mines, 0, s.num_mines, "mines"),
            (
                "fleet.min_targets",
                f.min_targets,
                1,
                s.num_targets,
                "targets",
            ),
        ];
        for (field, value, lo, hi, of) in ranges {
            if value.is_some_and(|v| !(lo..=hi).contains(&v)) {
                return Err(bad(
                    field,
                    format!("from {lo} to the scenario's {of} ({hi}), the largest fleet's"),
                ));
            }
        }
        Ok(())
    }

    fn validate_shaping(&self) -> Result<(), ConfigError> {
        let c = self.shaping.coef;
        if self.shaping.potential != PotentialChoice::None
            && !(c.is_finite() && c > 0.0 && c <= MAX_SHAPING_COEF)
        {
            return Err(bad(
                "shaping.coef",
                format!(
                    "must be a number in (0, {MAX_SHAPING_COEF}] with a potential \
                     (potential = \"none\" turns it off)"
                ),
            ));
        }
        Ok(())
    }

    fn validate_teacher(&self) -> Result<(), ConfigError> {
        let t = &self.teacher;
        if t.policy != TeacherChoice::None && !(t.coef.is_finite() && t.coef > 0.0) {
            return Err(bad(
                "teacher.coef",
                "must be a positive number with a teacher (policy = \"none\" turns it off)",
            ));
        }
        if t.decay_steps > MAX_TOTAL_STEPS {
            return Err(bad(
                "teacher.decay_steps",
                format!("at most {MAX_TOTAL_STEPS} (0: constant)"),
            ));
        }
        if !(0.0..=MAX_SIDE_SHIFT_M).contains(&t.side_shift_m) {
            return Err(bad(
                "teacher.side_shift_m",
                format!("must be a number of metres in [0, {MAX_SIDE_SHIFT_M}]"),
            ));
        }
        if t.final_coef != 0.0 && !(t.final_coef > 0.0 && t.final_coef <= t.coef) {
            return Err(bad(
                "teacher.final_coef",
                "must be a number in [0, teacher.coef]",
            ));
        }
        if t.final_coef != 0.0 && t.decay_steps == 0 {
            return Err(bad(
                "teacher.final_coef",
                "is where teacher.decay_steps ends; set decay_steps or remove it",
            ));
        }
        if !(0.0..=MAX_SWERVE_WEIGHT).contains(&t.swerve_weight) {
            return Err(bad(
                "teacher.swerve_weight",
                format!("must be a number in [0, {MAX_SWERVE_WEIGHT}]"),
            ));
        }
        if t.policy != TeacherChoice::Planner && t.swerve_weight != 0.0 {
            return Err(bad(
                "teacher.swerve_weight",
                "weighs the planner teacher's swerves; set policy = \"planner\" or remove it",
            ));
        }
        if t.policy != TeacherChoice::Planner && t.side_shift_m != 0.0 {
            return Err(bad(
                "teacher.side_shift_m",
                "shifts the planner teacher's passing side; set policy = \"planner\" or remove it",
            ));
        }
        Ok(())
    }

    fn validate_run(&self) -> Result<(), ConfigError> {
        let name_ok = !self.name.is_empty()
            && self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
            && !self.name.starts_with('.');
        if !name_ok {
            return Err(bad(
                "name",
                "use letters, digits, '-', '_' or '.' (not first)",
            ));
        }
        if self.name.len() > MAX_NAME_LEN {
            return Err(bad(
                "name",
                format!(
                    "{} characters; at most {MAX_NAME_LEN}, so that the run's files \
                     (<name>.log, <name>.lock beside its directory) fit a file name",
                    self.name.len()
                ),
            ));
        }
        if !(1..=MAX_TOTAL_STEPS).contains(&self.total_steps) {
            return Err(bad("total_steps", format!("from 1 to {MAX_TOTAL_STEPS}")));
        }
        if self.checkpoint_every == 0 {
            return Err(bad("checkpoint_every", "must be at least 1"));
        }
        if self.threads > MAX_THREADS {
            return Err(bad(
                "threads",
                format!("at most {MAX_THREADS} (0: one per core)"),
            ));
        }
        Ok(())
    }

    fn validate_scenario(&self) -> Result<(), ConfigError> {
        self.scenario.validate()
    }

    /// Counts and sizes: bounded before any product of them is formed.
    fn validate_ppo_sizes(&self) -> Result<(), ConfigError> {
        let p = &self.ppo;
        let counts = [
            ("ppo.num_envs", p.num_envs, MAX_ENVS),
            ("ppo.num_steps", p.num_steps, MAX_ROLLOUT_STEPS),
            (
                "ppo.minibatch_size",
                p.minibatch_size,
                MAX_ENVS * MAX_ROLLOUT_STEPS,
            ),
            ("ppo.update_epochs", p.update_epochs, MAX_EPOCHS),
        ];
        for (field, v, max) in counts {
            if !(1..=max).contains(&v) {
                return Err(bad(field, format!("from 1 to {max}")));
            }
        }
        if p.hidden.is_empty() || p.hidden.len() > glide_policy_runtime::MAX_HIDDEN_LAYERS {
            return Err(bad("ppo.hidden", "1 to 4 hidden layers"));
        }
        if p.hidden
            .iter()
            .any(|&w| w == 0 || w > glide_policy_runtime::MAX_WIDTH)
        {
            return Err(bad(
                "ppo.hidden",
                format!("widths from 1 to {}", glide_policy_runtime::MAX_WIDTH),
            ));
        }
        if self.actor_input != InputChoice::Observation {
            if !self.architecture.is_decentralized() {
                return Err(bad(
                    "actor_input",
                    format!(
                        "`{}` reads a D-GLIDE local view; architecture `{}` reads the global \
                         state (use `observation`, or dglide / dglide-shared)",
                        self.actor_input.name(),
                        self.architecture
                    ),
                ));
            }
            if self.actor_input == InputChoice::Entities {
                if self.architecture != Architecture::Shared {
                    return Err(bad(
                        "actor_input",
                        format!(
                            "`entities` feeds the set body, whose one actor every UAV runs: \
                             use architecture `dglide-shared` (not `{}`)",
                            self.architecture
                        ),
                    ));
                }
                let own = glide_policy_runtime::Entities::own_width(
                    self.scenario.scenario().rules.extends_observation(),
                );
                let max = (glide_policy_runtime::MAX_WIDTH - own) / 3;
                if p.encoder_width == 0 || p.encoder_width > max {
                    return Err(bad(
                        "ppo.encoder_width",
                        format!(
                            "from 1 to {max} (the dense layers read the own {own} values and \
                             3 pooled encodings, at most {} values)",
                            glide_policy_runtime::MAX_WIDTH
                        ),
                    ));
                }
            }
            let width = self.net_layout().actor_in;
            // A batch row, not a layer's input, where the set body reads it.
            if self.actor_input != InputChoice::Entities && width > glide_policy_runtime::MAX_WIDTH
            {
                return Err(bad(
                    "actor_input",
                    format!(
                        "`{}` makes the actors' input {width} values wide, more than the \
                         runtime's {} (fewer UAVs, mines or targets, or `observation`)",
                        self.actor_input.name(),
                        glide_policy_runtime::MAX_WIDTH
                    ),
                ));
            }
        }
        let s = self.scenario.scenario();
        if p.num_envs as u64 * Self::env_bytes(&s) > MAX_UPDATE_BYTES {
            return Err(bad(
                "scenario.max_steps",
                format!(
                    "ppo.num_envs = {} environments of scenario.max_steps = {} steps need more \
                     than {} GiB for their missions and episode actions",
                    p.num_envs,
                    s.max_steps,
                    MAX_UPDATE_BYTES >> 30
                ),
            ));
        }
        let bytes = self.update_memory_bytes();
        if bytes > MAX_UPDATE_BYTES {
            return Err(bad(
                "ppo.num_steps",
                format!(
                    "ppo.num_envs x ppo.num_steps = {} x {} samples (ppo.minibatch_size {}) \
                     need up to {:.1} GiB of memory in an update; at most {} GiB",
                    p.num_envs,
                    p.num_steps,
                    p.minibatch_size,
                    bytes as f64 / (1u64 << 30) as f64,
                    MAX_UPDATE_BYTES >> 30
                ),
            ));
        }
        if !p.batch_size().is_multiple_of(p.minibatch_size) {
            return Err(bad(
                "ppo.minibatch_size",
                format!(
                    "must divide ppo.num_envs x ppo.num_steps = {} x {} = {}",
                    p.num_envs,
                    p.num_steps,
                    p.batch_size()
                ),
            ));
        }
        Ok(())
    }

    /// An upper bound on the memory an update of the fused engine holds at
    /// its peak, bytes, beyond what the process holds with a tiny batch
    /// (`tools/tests/update_memory.rs` measures both): `ALLOCATOR_FACTOR`
    /// times the buffers live at the peak, counted buffer by buffer in f32s
    /// (a `usize` or `f64` as two):
    /// - per sample: the rollout as collected and flattened (observations
    ///   twice, actions twice, the mask, liveness, rewards twice, the
    ///   teacher's actions twice), its targets (values twice, advantages,
    ///   returns, value targets, old values, joint and per-UAV
    ///   log-probabilities, the returns in f64 for their statistics), and
    ///   the two index lists (all samples, the epoch's permutation);
    /// - per environment: its `Env` (the mission at the kernel's
    ///   capacities) and its episode's actions;
    /// - per row of the evaluation chunk and of the minibatch (both kept):
    ///   the gathered inputs and actions, the live-row copy of the actors'
    ///   inputs, every layer's activations and (minibatch) gradients, the
    ///   means and the minibatch's targets.
    ///
    /// Call only on sizes [`Self::validate`] has bounded.
    pub fn update_memory_bytes(&self) -> u64 {
        let p = &self.ppo;
        let l = self.net_layout();
        let (n, dg, dl) = (l.num_uavs as u64, l.global_dim as u64, l.local_dim as u64);
        let local = if l.architecture.is_decentralized() {
            n * dl
        } else {
            0
        };
        let teacher = match (self.teacher.policy, self.teacher.swerve_weight > 0.0) {
            (TeacherChoice::None, _) => 0,
            (_, false) => 6 * n, // actions collected and flattened
            (_, true) => 12 * n, // and their weights
        };
        let per_sample = 2 * (dg + local) + 6 * n + 3 * n + n + 2 + 1 + teacher // rollout
            + 6 + 1 + n + 2 // targets
            + 2 * 2; // index lists
        let actor_rows = if l.architecture.is_decentralized() {
            n
        } else {
            1
        };
        let actor_in = l.actor_in as u64 * actor_rows;
        let widths =
            |layers: &[crate::nets::Dense]| layers.iter().map(|d| d.d_out as u64).sum::<u64>();
        let activations = widths(&l.actor) * actor_rows + widths(&l.critic);
        // The set body's fused pass (`model::mean_field`), per actor row: every slot's
        // row, its presence, its code; the counts and the dense input; in a
        // minibatch the codes' and the input's gradients too.
        let (set_forward, set_backward) = l.set.as_ref().map_or((0, 0), |set| {
            let slots = |per: &dyn Fn(usize) -> usize| -> u64 {
                (0..set.slots.len())
                    .map(|k| (set.slots[k] * per(k)) as u64)
                    .sum()
            };
            let (e, dense_in) = (set.width, (set.own + 3 * set.width) as u64);
            let forward = slots(&|k| set.encoders[k].d_in + 1 + e) + 3 + dense_in;
            (
                forward * actor_rows,
                (slots(&|_| e) + dense_in) * actor_rows,
            )
        });
        let per_row = dg + 6 * n + 2 * actor_in + activations + 3 * n + set_forward;
        let per_minibatch_row = per_row + activations + (n + 4 + 3 * n) + set_backward;
        let batch = p.batch_size() as u64;
        let chunk = batch.min(crate::train::EVAL_CHUNK_ROWS as u64);
        // A minibatch larger than the batch (refused later) holds the batch.
        let minibatch = (p.minibatch_size as u64).min(batch);
        let buffers = 4 * (batch * per_sample + chunk * per_row + minibatch * per_minibatch_row)
            + p.num_envs as u64 * Self::env_bytes(&self.scenario.scenario());
        ALLOCATOR_FACTOR * buffers
    }

    /// Bytes of one environment: its mission (the kernel's capacities,
    /// whatever the counts: `size_of::<Env>()`) and its episode's actions,
    /// grown by doubling.
    fn env_bytes(s: &glide_kernel::Scenario) -> u64 {
        let n = s.num_uavs as u64;
        std::mem::size_of::<crate::rollout::Env>() as u64 + 2 * 4 * 3 * n * u64::from(s.max_steps)
    }

    fn validate_ppo_numbers(&self) -> Result<(), ConfigError> {
        let p = &self.ppo;
        let unit = [("ppo.gamma", p.gamma), ("ppo.gae_lambda", p.gae_lambda)];
        for (field, v) in unit {
            if !(0.0..=1.0).contains(&v) {
                return Err(bad(field, "must be in [0, 1]"));
            }
        }
        let positive = [
            ("ppo.learning_rate", p.learning_rate),
            ("ppo.adam_eps", p.adam_eps),
            ("ppo.clip_coef", p.clip_coef),
            ("ppo.max_grad_norm", p.max_grad_norm),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(field, "must be a positive number"));
            }
        }
        let non_negative = [("ppo.ent_coef", p.ent_coef), ("ppo.vf_coef", p.vf_coef)];
        for (field, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(field, "must be a number >= 0"));
            }
        }
        if !(-20.0..=5.0).contains(&p.init_log_std) {
            return Err(bad(
                "ppo.init_log_std",
                "must be in [-20, 5] (a noise std from 2e-9 to 148)",
            ));
        }
        let max = p.max_log_std;
        if !((-20.0..=5.0).contains(&max) || max == f64::INFINITY) {
            return Err(bad(
                "ppo.max_log_std",
                "must be in [-20, 5] (a noise std from 2e-9 to 148) or inf (unbounded)",
            ));
        }
        if p.init_log_std > max {
            return Err(bad(
                "ppo.max_log_std",
                "must be at least ppo.init_log_std (the bound would move the initial std)",
            ));
        }
        Ok(())
    }

    /// Updates needed to reach `total_steps` (the last may overshoot).
    pub fn num_updates(&self) -> u64 {
        self.total_steps.div_ceil(self.ppo.batch_size() as u64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glide_kernel::comm::Links;
    use glide_kernel::spec::Value;
    use glide_kernel::{Battery, Homecoming, RewardWeights, Scenario, ThreatModel};

    #[test]
    fn the_teacher_weight_decays_linearly_to_zero() {
        let mut t = TeacherConfig {
            policy: TeacherChoice::Planner,
            coef: 2.0,
            decay_steps: 1000,
            ..TeacherConfig::default()
        };
        assert_eq!(t.coef_at(0), 2.0);
        assert_eq!(t.coef_at(250), 1.5);
        assert_eq!(t.coef_at(1000), 0.0);
        assert_eq!(t.coef_at(5000), 0.0);
        t.final_coef = 0.5;
        assert_eq!(t.coef_at(0), 2.0);
        assert_eq!(t.coef_at(500), 1.25);
        assert_eq!(t.coef_at(1000), 0.5);
        assert_eq!(t.coef_at(u64::MAX), 0.5);
        t.final_coef = 0.0;
        t.decay_steps = 0;
        assert_eq!(t.coef_at(u64::MAX), 2.0);
        t.policy = TeacherChoice::None;
        assert_eq!(t.coef_at(0), 0.0);
        let mut cfg = TrainConfig {
            teacher: TeacherConfig {
                policy: TeacherChoice::Planner,
                coef: 0.0,
                ..TeacherConfig::default()
            },
            ..TrainConfig::default()
        };
        assert_eq!(cfg.validate().unwrap_err().field, "teacher.coef");
        cfg.teacher.coef = 1.0;
        cfg.teacher.final_coef = 0.5;
        assert_eq!(cfg.validate().unwrap_err().field, "teacher.final_coef"); // no decay
        cfg.teacher.decay_steps = 10;
        cfg.validate().unwrap();
        for bad in [2.0, -0.5, f64::NAN] {
            cfg.teacher.final_coef = bad;
            assert_eq!(
                cfg.validate().unwrap_err().field,
                "teacher.final_coef",
                "{bad}"
            );
        }
        cfg.teacher.final_coef = 0.0;
        cfg.teacher.coef = f64::NAN;
        assert_eq!(cfg.validate().unwrap_err().field, "teacher.coef");
        cfg.teacher.coef = 1.0;
        cfg.validate().unwrap();
        for bad_shift in [-1.0, f64::NAN, f64::INFINITY, MAX_SIDE_SHIFT_M * 2.0] {
            cfg.teacher.side_shift_m = bad_shift;
            assert_eq!(cfg.validate().unwrap_err().field, "teacher.side_shift_m");
        }
        cfg.teacher.side_shift_m = 70.0;
        cfg.validate().unwrap();
        cfg.teacher.policy = TeacherChoice::None;
        assert_eq!(cfg.validate().unwrap_err().field, "teacher.side_shift_m");
        cfg.teacher.side_shift_m = 0.0;
        cfg.validate().unwrap();
        // A file without [teacher] (every run saved before it) has none.
        let saved = TrainConfig::from_saved_toml("name = \"old\"").unwrap();
        assert_eq!(saved.teacher.policy, TeacherChoice::None);
    }

    /// `max_log_std`: bounded at 0 by default and saved, `inf` saved and
    /// read back as unbounded, absent from a saved configuration (one written
    /// before the field existed) read as unbounded, and refused by name out
    /// of range or below the initial log std.
    #[test]
    fn max_log_std_field() {
        let d = TrainConfig::default();
        assert_eq!(d.ppo.max_log_std, 0.0);
        assert!(d.to_toml().contains("max_log_std = 0.0"), "{}", d.to_toml());
        let mut free = d.clone();
        free.ppo.max_log_std = f64::INFINITY;
        let saved = free.to_toml();
        assert!(saved.contains("max_log_std = inf"), "{saved}");
        assert_eq!(TrainConfig::from_toml(&saved).unwrap(), free);
        free.validate().unwrap();
        let old = d.to_toml().replace("max_log_std = 0.0\n", "");
        assert!(!old.contains("max_log_std"), "{old}");
        assert_eq!(TrainConfig::from_saved_toml(&old).unwrap(), free);
        assert_eq!(TrainConfig::from_toml(&old).unwrap(), d);
        assert_eq!(TrainConfig::from_saved_toml(&d.to_toml()).unwrap(), d);
        let c = TrainConfig::from_toml("[ppo]\nmax_log_std = -0.5\ninit_log_std = -1.0\n").unwrap();
        c.validate().unwrap();
        assert_eq!(c.ppo.max_log_std, -0.5);
        for toml in [
            "max_log_std = -0.5",
            "max_log_std = 9.0",
            "max_log_std = nan",
            "max_log_std = -inf",
        ] {
            let c = TrainConfig::from_toml(&format!("[ppo]\n{toml}\n")).unwrap();
            let err = c.validate().unwrap_err();
            assert_eq!(err.field, "ppo.max_log_std", "{toml}: {err}");
        }
    }

    /// The mission and link fields: read from TOML, applied to the preset,
    /// and refused by name when out of range.
    #[test]
    fn mission_and_link_fields() {
        let c = TrainConfig::from_toml(
            "[scenario]\npreset = \"paper-mission\"\nthreat = \"sphere\"\nhover_power_w = 200.0\n\
             report_drop_probability = 0.1\nbroadcast_delay_steps = 2\n",
        )
        .unwrap();
        c.validate().unwrap();
        let s = c.scenario.scenario();
        assert_eq!(s.rules.homecoming, Homecoming::ReturnToBase);
        assert_eq!(s.rules.threat, ThreatModel::Sphere);
        assert_eq!(s.rules.battery.unwrap().hover_power_w, 200.0);
        let links = c.scenario.links();
        assert_eq!(links.reports.drop_probability, 0.1);
        assert_eq!(links.broadcasts.delay_steps, 2);
        assert_eq!(TrainConfig::default().scenario.links(), Links::PERFECT);
        assert_eq!(
            TrainConfig::default().scenario.scenario(),
            Scenario::paper()
        );
        let with_battery = TrainConfig::from_toml("[scenario]\nbattery = true\n").unwrap();
        assert_eq!(
            with_battery.scenario.scenario().rules.battery,
            Some(Battery::SMALL_QUADROTOR)
        );
        for (toml, field) in [
            (
                "report_drop_probability = 1.5",
                "scenario.report_drop_probability",
            ),
            (
                "broadcast_drop_probability = -0.1",
                "scenario.broadcast_drop_probability",
            ),
            ("report_delay_steps = 5", "scenario.report_delay_steps"),
            (
                "broadcast_delay_steps = 9",
                "scenario.broadcast_delay_steps",
            ),
            ("hover_power_w = 100.0", "scenario.hover_power_w"),
            (
                "battery = true\nbattery_capacity_j = 0.0",
                "scenario.battery_capacity_j",
            ),
        ] {
            // Refused by validation, or on reading where the field cannot
            // be set at all (a battery's, without one).
            match TrainConfig::from_toml(&format!("[scenario]\n{toml}\n")) {
                Ok(c) => assert_eq!(c.validate().unwrap_err().field, field, "{toml}"),
                Err(message) => assert!(message.contains(&format!("{field}:")), "{message}"),
            }
        }
    }

    /// The reward's weights: each 1 unless set, carried to the kernel, kept
    /// by a round trip, and a non-finite one refused by its full name.
    #[test]
    fn reward_weights() {
        let c = TrainConfig::from_toml(
            "[scenario]\npreset = \"paper-mission\"\n[scenario.reward_weights]\nuav_destroyed = 40.0\n",
        )
        .unwrap();
        c.validate().unwrap();
        let w = c.scenario.scenario().reward_weights;
        assert_eq!(
            w,
            RewardWeights {
                uav_destroyed: 40.0,
                ..RewardWeights::DEFAULT
            }
        );
        assert_eq!(TrainConfig::from_toml(&c.to_toml()).unwrap(), c);
        assert_eq!(
            TrainConfig::default().scenario.scenario().reward_weights,
            RewardWeights::DEFAULT
        );
        let c = TrainConfig::from_toml("[scenario.reward_weights]\ntime = inf\n").unwrap();
        assert_eq!(
            c.validate().unwrap_err().field,
            "scenario.reward_weights.time"
        );
        let c = TrainConfig::from_toml("[scenario.reward_weights]\nhome = -2e6\n").unwrap();
        assert_eq!(
            c.validate().unwrap_err().field,
            "scenario.reward_weights.home"
        );
        let e = TrainConfig::from_toml("[scenario.reward_weights]\nspeed = 1.0\n").unwrap_err();
        assert!(
            e.to_string().contains("scenario.reward_weights.speed"),
            "{e}"
        );
    }

    #[test]
    fn architectures_are_written_by_name_and_old_fields_explained() {
        for a in Architecture::ALL {
            let c = TrainConfig {
                architecture: a,
                ..TrainConfig::default()
            };
            let text = c.to_toml();
            assert!(text.contains(&format!("architecture = \"{}\"", a.name())));
            assert_eq!(TrainConfig::from_toml(&text).unwrap(), c);
        }
        let err = TrainConfig::from_toml("architecture = \"dglide-separate\"").unwrap_err();
        assert!(err.contains("cglide, dglide, dglide-shared"), "{err}");
        let err = TrainConfig::from_toml("algorithm = \"dglide\"").unwrap_err();
        assert!(err.contains("architecture = "), "{err}");
    }

    /// `actor_input` reads by name, defaults to the observation (so every
    /// configuration saved before it reads as what it trained), and is
    /// refused where it cannot be: on C-GLIDE's global state, and where it
    /// would make the input wider than the runtime's layers.
    #[test]
    fn the_actor_input_is_chosen_by_name_and_checked() {
        let c = TrainConfig::from_toml("actor_input = \"egocentric\"").unwrap();
        assert_eq!(c.actor_input, InputChoice::Egocentric);
        assert!(c.validate().is_ok());
        // 4/4/4 shared: 53-value views, 3T + 4M + 1 = 29 features, a 4-value id.
        assert_eq!(c.net_layout().actor_in, 53 + 29 + 4);
        assert_eq!(TrainConfig::default().actor_input, InputChoice::Observation);
        let err = TrainConfig::from_toml("actor_input = \"ego\"").unwrap_err();
        assert!(
            err.contains("actor_input") && err.contains("egocentric"),
            "{err}"
        );
        let joint = TrainConfig {
            architecture: Architecture::Joint,
            ..c.clone()
        };
        let err = joint.validate().unwrap_err();
        assert_eq!(err.field, "actor_input");
        assert!(err.problem.contains("global state"), "{}", err.problem);
        let mut wide = c.clone();
        for (field, count) in [("uavs", 28), ("mines", 28), ("targets", 28)] {
            wide.scenario
                .set(field, glide_kernel::spec::Value::Int(count))
                .unwrap();
        }
        // 28/28/28: 3T + 3M + 7N + 1 = 365 values of view (the observation
        // alone, with the id, fits: 393), 3T + 4M + 1 = 197 features, 28 of id.
        assert!(
            TrainConfig {
                actor_input: InputChoice::Observation,
                ..wide.clone()
            }
            .validate()
            .is_ok()
        );
        let err = wide.validate().unwrap_err();
        assert_eq!(err.field, "actor_input");
        assert!(err.problem.contains("590 values wide"), "{}", err.problem);
    }

    /// What checkpoints and run directories saved before `architecture`
    /// existed still read as the architecture they trained.
    #[test]
    fn saved_configurations_of_the_old_format_migrate() {
        for (old, architecture) in [
            ("algorithm = \"cglide\"", Architecture::Joint),
            ("algorithm = \"dglide\"", Architecture::PerUav),
            (
                "algorithm = \"dglide\"\nshared_actor = false",
                Architecture::PerUav,
            ),
            (
                "algorithm = \"dglide\"\nshared_actor = true",
                Architecture::Shared,
            ),
        ] {
            let text = format!("name = \"old\"\n{old}\nseed = 3\n[ppo]\nanneal_lr = false\n");
            let c = TrainConfig::from_saved_toml(&text).unwrap();
            assert_eq!(
                (c.architecture, c.seed, c.ppo.anneal_lr),
                (architecture, 3, false)
            );
            assert!(TrainConfig::from_toml(&text).is_err());
        }
        for bad in [
            "algorithm = \"cglide\"\nshared_actor = true",
            "algorithm = 3",
        ] {
            assert!(TrainConfig::from_saved_toml(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn defaults_are_valid_and_round_trip() {
        let c = TrainConfig::default();
        c.validate().unwrap();
        assert_eq!(TrainConfig::from_toml(&c.to_toml()).unwrap(), c);
        assert_eq!(c.ppo.batch_size(), 3072);
    }

    #[test]
    fn a_potential_needs_a_weight() {
        let mut c = TrainConfig::default();
        c.shaping.coef = 0.0;
        c.validate().unwrap(); // no potential: the weight is not read
        c.shaping.potential = PotentialChoice::Progress;
        for coef in [0.0, -1.0, f64::NAN, f64::INFINITY, 2.0 * MAX_SHAPING_COEF] {
            c.shaping.coef = coef;
            assert_eq!(c.validate().unwrap_err().field, "shaping.coef", "{coef}");
        }
        c.shaping.coef = MAX_SHAPING_COEF;
        c.validate().unwrap();
    }

    #[test]
    fn the_planners_options_need_the_planner() {
        let mut c = TrainConfig::default();
        c.teacher.policy = TeacherChoice::Scripted;
        c.validate().unwrap();
        assert_eq!(c.teacher.coef_at(0), c.teacher.coef);
        c.teacher.swerve_weight = 1.0;
        assert_eq!(c.validate().unwrap_err().field, "teacher.swerve_weight");
        c.teacher.swerve_weight = 0.0;
        c.teacher.side_shift_m = 10.0;
        assert_eq!(c.validate().unwrap_err().field, "teacher.side_shift_m");
        c.teacher.policy = TeacherChoice::Planner;
        c.validate().unwrap();
        let text = "[teacher]\npolicy = \"scripted\"\n";
        assert_eq!(
            TrainConfig::from_toml(text).unwrap().teacher.policy,
            TeacherChoice::Scripted
        );
    }

    #[test]
    fn errors_name_the_field() {
        let e = TrainConfig::from_toml("[ppo]\nlearning_rat = 1.0\n").unwrap_err();
        assert!(e.contains("learning_rat"), "{e}");
        let mut c = TrainConfig::default();
        c.ppo.minibatch_size = 1000;
        assert_eq!(c.validate().unwrap_err().field, "ppo.minibatch_size");
        let mut c = TrainConfig::default();
        c.scenario.set("uavs", Value::Int(0)).unwrap();
        // The TOML file's name of the field, not the kernel's.
        assert_eq!(c.validate().unwrap_err().field, "scenario.uavs");
        // A batch that once overflowed num_envs * num_steps and panicked later.
        let mut c = TrainConfig::default();
        (c.ppo.num_envs, c.ppo.num_steps, c.ppo.minibatch_size) = (4096, 1 << 52, 1);
        assert_eq!(c.validate().unwrap_err().field, "ppo.num_steps");
        let mut c = TrainConfig::default();
        (c.ppo.num_envs, c.ppo.num_steps) = (4096, 1_000_000);
        let e = c.validate().unwrap_err();
        assert!(
            e.field == "ppo.num_steps" && e.problem.contains("GiB"),
            "{e}"
        );
        let mut c = TrainConfig::default();
        c.ppo.gamma = 1.5;
        assert_eq!(c.validate().unwrap_err().field, "ppo.gamma");
        // Mixed fleets: each minimum within its kind's range, and a run that
        // mixes writes its [fleet] table (one that does not, none).
        for (min, field) in [
            ((Some(0), None, None), "fleet.min_uavs"),
            ((None, Some(5), None), "fleet.min_mines"),
            ((None, None, Some(0)), "fleet.min_targets"),
        ] {
            let mut c = TrainConfig::default();
            (c.fleet.min_uavs, c.fleet.min_mines, c.fleet.min_targets) = min;
            let e = c.validate().unwrap_err();
            assert_eq!(e.field, field, "{e}");
        }
        let mut c = TrainConfig::default();
        assert!(!c.to_toml().contains("[fleet]"));
        c.fleet.min_mines = Some(0);
        c.validate().unwrap();
        assert!(crate::rollout::EnvSpec::of(&c).fleet.is_mixed());
        let back = TrainConfig::from_toml(&c.to_toml()).unwrap();
        assert_eq!(back.fleet, c.fleet);
        let c = TrainConfig {
            name: "../x".into(),
            ..TrainConfig::default()
        };
        assert_eq!(c.validate().unwrap_err().field, "name");
        // Long names: refused before any file is named after them.
        let at_most = TrainConfig {
            name: "n".repeat(MAX_NAME_LEN),
            ..TrainConfig::default()
        };
        at_most.validate().unwrap();
        let c = TrainConfig {
            name: "n".repeat(MAX_NAME_LEN + 1),
            ..TrainConfig::default()
        };
        assert_eq!(c.validate().unwrap_err().field, "name");
    }
}

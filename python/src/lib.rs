//! `glide._glide`: the Rust side of the Python package. [`Missions`] steps
//! `num_envs` kernel missions (world, base, links, every UAV's local view)
//! in one call, with the GIL released, writing observations and rewards into
//! NumPy arrays the caller owns (no copy, no allocation per step). [`Policy`]
//! runs an exported policy file through the policy runtime, so Python
//! evaluates exactly what flies. The Gymnasium, PettingZoo and
//! Stable-Baselines3 classes are in Python (`pysrc/glide/`), over these.

use glide_kernel::comm::Links;
use glide_kernel::spec::{ScenarioSpec, SpecError, Value};
use glide_kernel::{Counts, EndReason, LinkedMission, Scenario};
use glide_policy_runtime::{ObsLayout, Policy as RtPolicy};
use numpy::{PyReadonlyArray2, PyReadwriteArray1, PyReadwriteArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyAny, PyBool, PyDict, PyFloat, PyInt};

/// The scenario and links of a constructor's keyword arguments, validated:
/// `preset` first, then every other keyword by its name in the kernel's
/// scenario specification (`glide_kernel::spec::FIELDS`, the names of a TOML
/// `[scenario]` table), `reward_weights` as a dict of terms. The error names
/// the argument: `uavs: ...`, `reward_weights.time: ...`.
fn scenario_spec(preset: &str, fields: Option<&Bound<'_, PyDict>>) -> PyResult<ScenarioSpec> {
    let spec_error = |e: SpecError| PyValueError::new_err(e.to_string());
    let mut spec = ScenarioSpec::preset(preset).map_err(spec_error)?;
    let mut given: Vec<(String, Bound<'_, PyAny>)> = Vec::new();
    if let Some(fields) = fields {
        for (k, v) in fields.iter() {
            let name: String = k.extract()?;
            if name == "reward_weights" {
                let weights = v.cast::<PyDict>().map_err(|_| {
                    PyValueError::new_err("reward_weights: a dict of term names to weights")
                })?;
                for (term, w) in weights.iter() {
                    given.push((format!("reward_weights.{}", term.extract::<String>()?), w));
                }
            } else {
                given.push((name, v));
            }
        }
    }
    // Python's values, owned, then lent to the specification as its values.
    enum Owned {
        Bool(bool),
        Int(i64),
        Real(f64),
        Text(String),
    }
    let mut owned = Vec::with_capacity(given.len());
    for (name, v) in &given {
        let wrong = || {
            let expected = glide_kernel::spec::field(name).map_or("a scenario field", |f| f.kind());
            PyValueError::new_err(format!("{name}: expected {expected}"))
        };
        // A bool before an int: Python's bool is an int.
        owned.push(if let Ok(b) = v.cast::<PyBool>() {
            Owned::Bool(b.is_true())
        } else if v.is_instance_of::<PyInt>() {
            Owned::Int(v.extract().map_err(|_| wrong())?)
        } else if v.is_instance_of::<PyFloat>() {
            Owned::Real(v.extract()?)
        } else if let Ok(t) = v.extract::<String>() {
            Owned::Text(t)
        } else {
            return Err(wrong());
        });
    }
    let values: Vec<(&str, Value<'_>)> = given
        .iter()
        .zip(&owned)
        .map(|((name, _), v)| {
            let v = match v {
                Owned::Bool(b) => Value::Bool(*b),
                Owned::Int(i) => Value::Int(*i),
                Owned::Real(r) => Value::Real(*r),
                Owned::Text(t) => Value::Text(t),
            };
            (name.as_str(), v)
        })
        .collect();
    spec.apply(&mut values.into_iter()).map_err(spec_error)?;
    spec.validate().map_err(spec_error)?;
    Ok(spec)
}

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// `num_envs` missions of one scenario. Sub-environment `i`'s `k`-th episode
/// (from 0, counted since the last `reset`) is the layout
/// `Mission::seeded(scenario, seed + i + k * episode_stride)` (wrapping),
/// where `seed` is the one given to `reset` and `episode_stride` defaults to
/// `num_envs` (every layout flown once).
///
/// With `min_uavs`, `min_mines` or `min_targets` (each left out: the
/// scenario's count), each episode draws its counts uniformly from the
/// minimum to the scenario's, from its layout seed; every observation is
/// written in the layout of the scenario's counts, each entity the episode
/// lacks as zeros (`glide_kernel::pad_local_observation`), the UAVs it lacks
/// not live, their actions ignored; `counts(env)` says the episode's.
#[pyclass(module = "glide._glide")]
pub struct Missions {
    /// The scenario; its counts are the largest fleet's.
    scenario: Scenario,
    links: Links,
    /// The fewest of each.
    fleet_min: Counts,
    /// Each sub-environment's episode's counts.
    counts: Vec<Counts>,
    /// The lengths of the largest fleet's observations: global, local.
    dims: (usize, usize),
    missions: Vec<LinkedMission>,
    seed: u64,
    episode_stride: u64,
    episodes: Vec<u64>,
    /// Next-step autoreset: the sub-environment ended in the previous call.
    ended: Vec<bool>,
}

impl Missions {
    fn layout_seed(&self, env: usize) -> u64 {
        self.seed
            .wrapping_add(env as u64)
            .wrapping_add(self.episodes[env].wrapping_mul(self.episode_stride))
    }

    fn start_episode(&mut self, env: usize) -> PyResult<()> {
        let seed = self.layout_seed(env);
        self.begin(env, seed, true).map_err(PyValueError::new_err)
    }

    fn max(&self) -> Counts {
        self.scenario.counts()
    }

    /// The counts of the episode of layout `seed`.
    fn counts_for(&self, seed: u64) -> Counts {
        /// splitmix64's finalizer.
        fn mix(mut z: u64) -> u64 {
            z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        }
        let (lo, hi) = (self.fleet_min, self.max());
        let draw = |k: u64, lo: usize, hi: usize| {
            lo + (mix(seed ^ mix(11 + k)) % (hi - lo + 1) as u64) as usize
        };
        Counts {
            uavs: draw(0, lo.uavs, hi.uavs),
            mines: draw(1, lo.mines, hi.mines),
            targets: draw(2, lo.targets, hi.targets),
        }
    }

    /// Starts `env`'s episode on layout `seed`: its mission reset (the link
    /// streams reseeded too where `reseed`), or, with mixed fleets, a mission
    /// of the episode's counts (whose links are seeded from `seed`).
    fn begin(&mut self, env: usize, seed: u64, reseed: bool) -> Result<(), String> {
        if self.fleet_min == self.max() {
            let m = &mut self.missions[env];
            return if reseed {
                m.reset_episode(seed)
            } else {
                m.reset_seeded(seed)
            }
            .map_err(|e| e.to_string());
        }
        let c = self.counts_for(seed);
        let s = self.scenario.with_counts(c.uavs, c.mines, c.targets);
        self.missions[env] =
            LinkedMission::with_link_models(s, self.links, seed).map_err(|e| e.to_string())?;
        self.counts[env] = c;
        Ok(())
    }

    /// `env`'s global observation in the largest fleet's layout.
    fn global_into(&self, env: usize, out: &mut [f32]) -> Result<(), String> {
        self.missions[env]
            .write_global_observation_padded(self.max(), out)
            .map_err(|e| e.to_string())
    }

    /// UAV `i`'s local view in `env`, in the largest fleet's layout (zeros
    /// for a UAV the episode lacks); whether it is flying.
    fn local_into(&self, env: usize, i: usize, out: &mut [f32]) -> Result<bool, String> {
        let m = &self.missions[env];
        m.write_local_observation_padded(i, self.max(), out)
            .map_err(|e| e.to_string())?;
        Ok(i < self.counts[env].uavs && m.world().uavs()[i].is_flying())
    }

    /// The actions of `env`'s own UAVs, of a row of the largest fleet's.
    fn own<'a>(&self, env: usize, row: &'a [f32]) -> &'a [f32] {
        &row[..3 * self.counts[env].uavs]
    }

    fn check_rows(&self, what: &str, rows: usize, cols: usize, want_cols: usize) -> PyResult<()> {
        let n = self.missions.len();
        if rows != n || cols != want_cols {
            return Err(PyValueError::new_err(format!(
                "{what}: shape ({rows}, {cols}), expected ({n}, {want_cols})"
            )));
        }
        Ok(())
    }
}

#[pymethods]
impl Missions {
    #[new]
    #[pyo3(signature = (
        num_envs,
        preset = "paper",
        episode_stride = None,
        min_uavs = None,
        min_mines = None,
        min_targets = None,
        **fields
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        num_envs: usize,
        preset: &str,
        episode_stride: Option<u64>,
        min_uavs: Option<usize>,
        min_mines: Option<usize>,
        min_targets: Option<usize>,
        fields: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        if !(1..=4096).contains(&num_envs) {
            return Err(PyValueError::new_err("num_envs: from 1 to 4096"));
        }
        let spec = scenario_spec(preset, fields)?;
        let s = spec.scenario;
        let max = Counts {
            uavs: s.num_uavs,
            mines: s.num_mines,
            targets: s.num_targets,
        };
        let mut fleet_min = max;
        for (name, value, lo, hi, at) in [
            ("min_uavs", min_uavs, 1, max.uavs, &mut fleet_min.uavs),
            ("min_mines", min_mines, 0, max.mines, &mut fleet_min.mines),
            (
                "min_targets",
                min_targets,
                1,
                max.targets,
                &mut fleet_min.targets,
            ),
        ] {
            if let Some(v) = value {
                if !(lo..=hi).contains(&v) {
                    return Err(PyValueError::new_err(format!(
                        "{name}: from {lo} to the scenario's count ({hi}), got {v}"
                    )));
                }
                *at = v;
            }
        }
        let missions = (0..num_envs)
            .map(|i| LinkedMission::with_link_models(s, spec.links, i as u64))
            .collect::<Result<Vec<_>, _>>()
            .map_err(value_error)?;
        let dims = (
            missions[0].world().global_obs_dim(),
            missions[0].view(0).obs_dim(),
        );
        Ok(Self {
            scenario: s,
            links: spec.links,
            fleet_min,
            counts: vec![max; num_envs],
            dims,
            missions,
            seed: 0,
            episode_stride: episode_stride.unwrap_or(num_envs as u64),
            episodes: vec![0; num_envs],
            ended: vec![false; num_envs],
        })
    }

    /// Sub-environments.
    #[getter]
    fn num_envs(&self) -> usize {
        self.missions.len()
    }
    /// UAVs per mission.
    #[getter]
    fn num_uavs(&self) -> usize {
        self.scenario.num_uavs
    }
    /// Mines per mission.
    #[getter]
    fn num_mines(&self) -> usize {
        self.scenario.num_mines
    }
    /// Targets per mission.
    #[getter]
    fn num_targets(&self) -> usize {
        self.scenario.num_targets
    }
    /// Step limit of an episode.
    #[getter]
    fn max_steps(&self) -> u32 {
        self.scenario.max_steps
    }
    /// Length of the joint (C-GLIDE) observation (of the largest fleet).
    #[getter]
    fn global_obs_dim(&self) -> usize {
        self.dims.0
    }
    /// Length of one UAV's local view (D-GLIDE; of the largest fleet).
    #[getter]
    fn local_obs_dim(&self) -> usize {
        self.dims.1
    }
    /// Whether episodes draw their counts (`min_*`).
    #[getter]
    fn mixed(&self) -> bool {
        self.fleet_min != self.max()
    }
    /// The UAVs, mines and targets of sub-environment `env`'s episode.
    fn counts(&self, env: usize) -> PyResult<(usize, usize, usize)> {
        let c = self
            .counts
            .get(env)
            .ok_or_else(|| PyValueError::new_err("env: out of range"))?;
        Ok((c.uavs, c.mines, c.targets))
    }

    /// Starts every sub-environment's episode 0 from `seed`.
    fn reset(&mut self, seed: u64) -> PyResult<()> {
        self.seed = seed;
        for env in 0..self.missions.len() {
            self.episodes[env] = 0;
            self.ended[env] = false;
            self.start_episode(env)?;
        }
        Ok(())
    }

    /// Writes every sub-environment's joint observation into `obs`
    /// (`num_envs x global_obs_dim`, float32, C-contiguous).
    fn write_global(&self, mut obs: PyReadwriteArray2<'_, f32>) -> PyResult<()> {
        let shape = obs.shape().to_vec();
        let d = self.global_obs_dim();
        self.check_rows("obs", shape[0], shape[1], d)?;
        let out = obs.as_slice_mut().map_err(value_error)?;
        for (env, o) in out.chunks_exact_mut(d).enumerate() {
            self.global_into(env, o).map_err(PyValueError::new_err)?;
        }
        Ok(())
    }

    /// One step of every sub-environment, Gymnasium's next-step autoreset:
    /// a sub-environment whose episode ended in the previous call starts its
    /// next episode instead (its action ignored, reward 0, both flags false).
    /// `actions`: `num_envs x 3N` normalized accelerations (NaN is read as
    /// 0, values beyond [-1, 1] as the bound). Writes the joint observations,
    /// the team rewards and whether each episode terminated (every target
    /// destroyed, and home where the mission says so) or was truncated (the
    /// step limit), by `EndReason::flags`. The GIL is released.
    fn step(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray2<'_, f32>,
        mut obs: PyReadwriteArray2<'_, f32>,
        mut rewards: PyReadwriteArray1<'_, f32>,
        mut terminated: PyReadwriteArray1<'_, bool>,
        mut truncated: PyReadwriteArray1<'_, bool>,
    ) -> PyResult<()> {
        let n = self.missions.len();
        let (a_dim, d) = (3 * self.scenario.num_uavs, self.global_obs_dim());
        let a_shape = actions.shape().to_vec();
        self.check_rows("actions", a_shape[0], a_shape[1], a_dim)?;
        let o_shape = obs.shape().to_vec();
        self.check_rows("obs", o_shape[0], o_shape[1], d)?;
        for (what, len) in [
            ("rewards", rewards.len()),
            ("terminated", terminated.len()),
            ("truncated", truncated.len()),
        ] {
            if len != n {
                return Err(PyValueError::new_err(format!(
                    "{what}: length {len}, expected {n}"
                )));
            }
        }
        let actions = actions.as_slice().map_err(value_error)?;
        let obs = obs.as_slice_mut().map_err(value_error)?;
        let rewards = rewards.as_slice_mut().map_err(value_error)?;
        let terminated = terminated.as_slice_mut().map_err(value_error)?;
        let truncated = truncated.as_slice_mut().map_err(value_error)?;
        let result: Result<(), String> = py.detach(|| {
            for env in 0..n {
                if self.ended[env] {
                    self.ended[env] = false;
                    self.episodes[env] += 1;
                    let seed = self.layout_seed(env);
                    self.begin(env, seed, false)?;
                    rewards[env] = 0.0;
                    terminated[env] = false;
                    truncated[env] = false;
                } else {
                    let own = self.own(env, &actions[env * a_dim..(env + 1) * a_dim]);
                    let step = self.missions[env].step(own).map_err(|e| e.to_string())?;
                    rewards[env] = step.outcome.reward;
                    (terminated[env], truncated[env]) = EndReason::flags(step.outcome.end);
                    self.ended[env] = step.outcome.end.is_some();
                }
                self.global_into(env, &mut obs[env * d..(env + 1) * d])?;
            }
            Ok(())
        });
        result.map_err(PyRuntimeError::new_err)
    }

    /// [`Missions::step`] with Stable-Baselines3's same-step autoreset: a
    /// sub-environment whose episode ends in this call writes its last
    /// observation into `final_obs` and starts its next episode at once, so
    /// `obs` holds the new episode's first observation. Rows of `final_obs`
    /// of sub-environments that did not end are left as they are.
    #[allow(clippy::too_many_arguments)]
    fn step_same_step(
        &mut self,
        py: Python<'_>,
        actions: PyReadonlyArray2<'_, f32>,
        mut obs: PyReadwriteArray2<'_, f32>,
        mut rewards: PyReadwriteArray1<'_, f32>,
        mut terminated: PyReadwriteArray1<'_, bool>,
        mut truncated: PyReadwriteArray1<'_, bool>,
        mut final_obs: PyReadwriteArray2<'_, f32>,
    ) -> PyResult<()> {
        let n = self.missions.len();
        let (a_dim, d) = (3 * self.scenario.num_uavs, self.global_obs_dim());
        let a_shape = actions.shape().to_vec();
        self.check_rows("actions", a_shape[0], a_shape[1], a_dim)?;
        let o_shape = obs.shape().to_vec();
        self.check_rows("obs", o_shape[0], o_shape[1], d)?;
        let f_shape = final_obs.shape().to_vec();
        self.check_rows("final_obs", f_shape[0], f_shape[1], d)?;
        for (what, len) in [
            ("rewards", rewards.len()),
            ("terminated", terminated.len()),
            ("truncated", truncated.len()),
        ] {
            if len != n {
                return Err(PyValueError::new_err(format!(
                    "{what}: length {len}, expected {n}"
                )));
            }
        }
        let actions = actions.as_slice().map_err(value_error)?;
        let obs = obs.as_slice_mut().map_err(value_error)?;
        let final_obs = final_obs.as_slice_mut().map_err(value_error)?;
        let rewards = rewards.as_slice_mut().map_err(value_error)?;
        let terminated = terminated.as_slice_mut().map_err(value_error)?;
        let truncated = truncated.as_slice_mut().map_err(value_error)?;
        let result: Result<(), String> = py.detach(|| {
            for env in 0..n {
                let own = self.own(env, &actions[env * a_dim..(env + 1) * a_dim]);
                let step = self.missions[env].step(own).map_err(|e| e.to_string())?;
                rewards[env] = step.outcome.reward;
                (terminated[env], truncated[env]) = EndReason::flags(step.outcome.end);
                let row = env * d..(env + 1) * d;
                if step.outcome.end.is_some() {
                    self.global_into(env, &mut final_obs[row.clone()])?;
                    self.episodes[env] += 1;
                    let seed = self.layout_seed(env);
                    self.begin(env, seed, false)?;
                }
                self.global_into(env, &mut obs[row])?;
            }
            Ok(())
        });
        result.map_err(PyRuntimeError::new_err)
    }

    /// One step of sub-environment `env` for per-UAV agents (PettingZoo):
    /// `actions` is `N x 3` (rows of destroyed UAVs are ignored). Returns
    /// (team reward, terminated, truncated). No autoreset: call
    /// `reset_env` after the end.
    fn step_env(
        &mut self,
        env: usize,
        actions: PyReadonlyArray2<'_, f32>,
    ) -> PyResult<(f32, bool, bool)> {
        let n = self.scenario.num_uavs;
        let shape = actions.shape().to_vec();
        if env >= self.missions.len() || shape != [n, 3] {
            return Err(PyValueError::new_err(format!(
                "env {env} of {}, actions of shape {shape:?}: expected an index below {} and shape ({n}, 3)",
                self.missions.len(),
                self.missions.len()
            )));
        }
        let actions = actions.as_slice().map_err(value_error)?;
        let own = self.own(env, actions);
        let step = self.missions[env].step(own).map_err(value_error)?;
        let (terminated, truncated) = EndReason::flags(step.outcome.end);
        Ok((step.outcome.reward, terminated, truncated))
    }

    /// Starts sub-environment `env`'s next episode (the layout of its
    /// episode counter, which this advances).
    fn reset_env(&mut self, env: usize) -> PyResult<()> {
        self.episodes[env] += 1;
        self.start_episode(env)
    }

    /// Writes each UAV's local view of sub-environment `env` into `obs`
    /// (`N x local_obs_dim`) and whether it is flying into `live` (`N`; a UAV
    /// the episode lacks: zeros, not flying).
    fn write_local(
        &self,
        env: usize,
        mut obs: PyReadwriteArray2<'_, f32>,
        mut live: PyReadwriteArray1<'_, bool>,
    ) -> PyResult<()> {
        if env >= self.missions.len() {
            return Err(PyValueError::new_err("env: out of range"));
        }
        let (n, d) = (self.scenario.num_uavs, self.local_obs_dim());
        let shape = obs.shape().to_vec();
        if shape != [n, d] || live.len() != n {
            return Err(PyValueError::new_err(format!(
                "obs of shape {shape:?}, live of length {}: expected ({n}, {d}) and {n}",
                live.len()
            )));
        }
        let out = obs.as_slice_mut().map_err(value_error)?;
        let live = live.as_slice_mut().map_err(value_error)?;
        for (i, (o, l)) in out.chunks_exact_mut(d).zip(live.iter_mut()).enumerate() {
            *l = self.local_into(env, i, o).map_err(PyValueError::new_err)?;
        }
        Ok(())
    }

    /// Writes sub-environment `env`'s joint observation (the global state,
    /// for a centralized critic) into `out` (`global_obs_dim`).
    fn write_state(&self, env: usize, mut out: PyReadwriteArray1<'_, f32>) -> PyResult<()> {
        if env >= self.missions.len() {
            return Err(PyValueError::new_err("env: out of range"));
        }
        let out = out.as_slice_mut().map_err(value_error)?;
        if out.len() != self.dims.0 {
            return Err(PyValueError::new_err(format!(
                "out: length {}, expected {}",
                out.len(),
                self.dims.0
            )));
        }
        self.global_into(env, out).map_err(PyValueError::new_err)
    }

    /// The layout seed of sub-environment `env`'s current episode.
    fn episode_seed(&self, env: usize) -> PyResult<u64> {
        if env >= self.missions.len() {
            return Err(PyValueError::new_err("env: out of range"));
        }
        Ok(self.layout_seed(env))
    }

    /// Sub-environment `env`'s episode so far, as `glide eval` counts it.
    fn metrics<'py>(&self, py: Python<'py>, env: usize) -> PyResult<Bound<'py, PyDict>> {
        let m = self
            .missions
            .get(env)
            .ok_or_else(|| PyValueError::new_err("env: out of range"))?;
        let e = glide_eval::EpisodeMetrics::of(m.world(), 0);
        let d = PyDict::new(py);
        d.set_item("targets_destroyed", e.targets_destroyed)?;
        d.set_item("mines_triggered", e.mines_triggered)?;
        d.set_item("mines_discovered", e.mines_discovered)?;
        d.set_item("live_uavs", e.live_uavs)?;
        d.set_item("steps", e.steps)?;
        d.set_item("task_time_s", e.task_time_s)?;
        d.set_item("return", e.episode_return)?;
        d.set_item("success", e.success)?;
        // Why the episode ended (None while it goes on), and, under mission
        // rules, whether every target fell with every survivor home.
        let end = m.world().stats().end.map(|end| match end {
            EndReason::AllTargetsDestroyed => "all_targets_destroyed",
            EndReason::MissionComplete => "mission_complete",
            EndReason::TimeLimit => "time_limit",
        });
        d.set_item("end", end)?;
        if let Some(mission) = e.mission {
            d.set_item("mission_success", mission.success)?;
            d.set_item("uavs_home", mission.uavs_home)?;
        }
        Ok(d)
    }
}

/// An exported policy file, run by the policy runtime.
#[pyclass(module = "glide._glide")]
pub struct Policy {
    // Field order: `policy` borrows `bytes` and is dropped first.
    policy: RtPolicy<'static>,
    bytes: Box<[u8]>,
}

#[pymethods]
impl Policy {
    /// Parses and validates a policy file's bytes.
    #[new]
    // The one `unsafe` of the bindings: a view of the box the policy borrows.
    #[allow(unsafe_code)]
    fn new(data: Vec<u8>) -> PyResult<Self> {
        let bytes = data.into_boxed_slice();
        // SAFETY: the slice lives on the heap, is never mutated or moved out
        // of its box, and outlives `policy` (dropped first, field order).
        let view: &'static [u8] =
            unsafe { std::slice::from_raw_parts(bytes.as_ptr(), bytes.len()) };
        let policy = RtPolicy::parse(view).map_err(value_error)?;
        Ok(Self { policy, bytes })
    }

    /// Bytes of the file.
    fn __len__(&self) -> usize {
        self.bytes.len()
    }

    /// `"joint"` (C-GLIDE), `"per-uav"` or `"shared"` (D-GLIDE).
    #[getter]
    fn architecture(&self) -> &'static str {
        match self.policy.header().architecture {
            glide_policy_runtime::Architecture::Joint => "joint",
            glide_policy_runtime::Architecture::PerUav => "per-uav",
            glide_policy_runtime::Architecture::Shared => "shared",
        }
    }

    /// `"global"` (the joint observation) or `"local"` (a UAV's local view);
    /// `"global-mission"` and `"local-mission"` with the mission block.
    #[getter]
    fn obs_layout(&self) -> &'static str {
        match self.policy.obs_layout() {
            ObsLayout::Global => "global",
            ObsLayout::LocalView => "local",
            ObsLayout::GlobalMission => "global-mission",
            ObsLayout::LocalViewMission => "local-mission",
        }
    }

    /// Observation length.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.policy.obs_dim()
    }

    /// UAVs of the scenario it was trained for.
    #[getter]
    fn num_uavs(&self) -> usize {
        self.policy.header().num_uavs
    }

    /// The deterministic actions (the clipped Gaussian means) of a batch of
    /// observations (`batch x obs_dim`) into `out` (`batch x action_dim`),
    /// by UAV `uav`'s actor (any UAV for a joint policy). A non-finite
    /// action is an error, never returned.
    fn act(
        &self,
        uav: usize,
        obs: PyReadonlyArray2<'_, f32>,
        mut out: PyReadwriteArray2<'_, f32>,
    ) -> PyResult<()> {
        let actor = self.policy.actor_for_uav(uav).map_err(value_error)?;
        let layout = self.policy.obs_layout();
        let obs = obs.as_slice().map_err(value_error)?;
        let out = out.as_slice_mut().map_err(value_error)?;
        actor.act_batch(layout, obs, out).map_err(value_error)
    }
}

/// `glide eval`'s evaluation, as its JSON: `policy` a policy file's path,
/// `"scripted"`, `"planner"` or `"random"`; layouts seeded `seed`, `seed + 1`, ...
#[pyfunction]
#[pyo3(signature = (policy, episodes = 100, seed = 1_000_000, preset = "paper", **fields))]
fn evaluate_json(
    py: Python<'_>,
    policy: &str,
    episodes: u32,
    seed: u64,
    preset: &str,
    fields: Option<&Bound<'_, PyDict>>,
) -> PyResult<String> {
    let spec = scenario_spec(preset, fields)?;
    if episodes == 0 {
        return Err(PyValueError::new_err("episodes: at least 1"));
    }
    if seed.checked_add(u64::from(episodes)).is_none() {
        return Err(PyValueError::new_err(
            "seed: the layout seeds seed..seed+episodes overflow",
        ));
    }
    let policy = policy.to_string();
    let report = py
        .detach(|| glide_eval::evaluate_named(&policy, spec.scenario, spec.links, episodes, seed))
        .map_err(value_error)?;
    Ok(report.to_json(&policy, seed))
}

/// The Rust side of the `glide` Python package.
#[pymodule]
fn _glide(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Missions>()?;
    m.add_class::<Policy>()?;
    m.add_function(wrap_pyfunction!(evaluate_json, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    // The scenario's keyword arguments: (name, what it takes, unit, doc).
    let fields: Vec<(&str, &str, &str, &str)> = glide_kernel::spec::FIELDS
        .iter()
        .map(|f| (f.name, f.kind(), f.unit, f.doc))
        .collect();
    m.add("SCENARIO_FIELDS", fields)?;
    m.add("SCENARIO_PRESETS", glide_kernel::spec::PRESETS.to_vec())?;
    // The most bytes a valid policy file can have: glide.Policy reads no more.
    m.add("MAX_POLICY_FILE_LEN", glide_policy_runtime::MAX_FILE_LEN)?;
    Ok(())
}

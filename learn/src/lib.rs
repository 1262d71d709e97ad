//! # glide-learn
//!
//! GLIDE's learning core: the run configuration ([`config`], with the
//! scenario's [`scenario`] table), PPO ([`train`]: one rollout, then the
//! advantages, then the epochs of minibatches; [`ppo`]'s formulas) on the
//! fused CPU engine or burn ([`engine`]) for a [`model`] (the parameter
//! layout in [`nets`]),
//! rollouts through the policy runtime ([`rollout`]: the policy that
//! collects the data is the exported one), the planner as a teacher
//! (`teacher.rs`), potential-based shaping (`shaping.rs`), checkpoints and the
//! run directory ([`checkpoint`], [`run`]), and export ([`export`]). The
//! command line and the tools around it are `glide-tools`.

// Evaluation lives in glide-eval (no training framework), re-exported under
// the paths the learning core has always used.
pub use glide_eval as eval;
pub use glide_eval::{control, metrics};

pub mod checkpoint;
pub mod config;
pub mod engine;
pub mod error;
pub mod export;
pub mod model;
pub mod nets;
pub mod onnx;
mod pause;
pub mod ppo;
mod protobuf;
pub mod rng;
pub mod rollout;
pub mod run;
pub mod scenario;
mod shaping;
mod teacher;
mod tensorboard;
pub mod train;

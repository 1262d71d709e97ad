//! # glide-eval
//!
//! Evaluation, without the trainer: the controllers that fly a mission
//! (random play, the scripted pilot, a policy file through the pilot), seeded
//! evaluation episodes and the paper's metrics with their 95% confidence
//! intervals, and the one vocabulary of the metric names. `glide eval`, the
//! trainer's evaluations and the Python package all use it; it never pulls
//! in a training framework.

pub mod control;
mod episode;
pub mod metrics;
pub mod planner;
mod report;

pub use episode::*;
pub use report::*;

//! # glide
//!
//! Facade over the GLIDE crates: [`kernel`] (the deterministic UAV simulator)
//! and [`runtime`] (allocation-free inference of exported actors). The trainer
//! and the `glide` command line live in `glide-trainer`.
pub use glide_kernel as kernel;
pub use glide_policy_runtime as runtime;

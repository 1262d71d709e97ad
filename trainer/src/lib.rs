//! # glide-trainer
//!
//! The std side of GLIDE: episode runners and evaluation, and the `glide`
//! command line. (PPO training on burn arrives with the trainer issue.)

pub mod control;
pub mod eval;

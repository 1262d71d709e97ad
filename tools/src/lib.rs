//! # glide-tools
//!
//! The tools around GLIDE's learning core (`glide-learn`) and the `glide`
//! command line: the main job ([`job`]), one episode told step by step
//! ([`simulate`]), sweeps with their local, Ray and Slurm executors
//! ([`sweep`]), the paper's figures and learning curves ([`figures`],
//! [`plot`]), an episode drawn or replayed ([`watch`]), the training
//! benchmark ([`bench`]), the scenario flags ([`flags`]) and the files a user
//! names ([`output`]).

pub mod bench;
pub mod figures;
pub mod flags;
pub mod job;
pub mod output;
pub mod plot;
pub mod simulate;
pub mod swarm;
pub mod sweep;
pub mod watch;

//! # glide
//!
//! Facade over the GLIDE crates: [`kernel`] (the deterministic UAV simulator),
//! [`runtime`] (allocation-free inference of exported actors) and [`pilot`]
//! (a mission's UAVs flown by a policy). Training lives in `glide-learn`, the
//! `glide` command line and the tools around it in `glide-tools`.
//!
//! ```
//! use glide::kernel::{Scenario, World};
//!
//! // Validated scenario, seeded layout, the default capacities (32 of each;
//! // `World<4, 4, 4>` holds no more than the paper's fleet).
//! let mut world: World = World::seeded(Scenario::paper(), 42)?;
//! let mut obs = vec![0.0f32; world.global_obs_dim()];
//! let actions = vec![0.0f32; world.action_dim()]; // 3 normalized accelerations per UAV
//! while !world.is_done() {
//!     let out = world.step(&actions)?; // reward, 7 terms, events, end reason
//!     world.write_global_observation(&mut obs)?;
//!     assert!(out.reward.is_finite());
//! }
//! assert_eq!(world.stats().steps, 300);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! D-GLIDE steps a [`kernel::Mission`], a world and its communication together:
//!
//! ```
//! use glide::kernel::{Mission, Scenario};
//!
//! let mut mission: Mission = Mission::seeded(Scenario::paper(), 42)?; // world + base, links, local views
//! let mut view = vec![0.0f32; mission.view(0).obs_dim()];
//! let actions = vec![0.0f32; mission.world().action_dim()];
//! while !mission.is_done() {
//!     let step = mission.step(&actions)?; // world step, then reports and broadcasts
//!     mission.write_local_observation(0, &mut view)?; // UAV 0's local view
//!     assert!(step.outcome.reward.is_finite());
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
pub use glide_kernel as kernel;
pub use glide_pilot as pilot;
pub use glide_policy_runtime as runtime;

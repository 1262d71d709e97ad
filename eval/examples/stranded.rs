//! Over the failing link (reports and broadcasts each dropped with
//! probability 0.3 and delayed 2 steps), where do the UAVs that neither come
//! home nor die end the episode, and what do their views know? A UAV still
//! flying at the step limit whose view misses a fallen target never learned
//! it: docs/communication.md, "Reports".
//!
//! `cargo run --release -p glide-eval --example stranded -- POLICY|planner [EPISODES]`

use glide_eval::control::{Controller, PlannerController, PolicyController};
use glide_kernel::comm::{LinkModel, Links};
use glide_kernel::{LinkedMission, Scenario, UavStatus};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let which = args
        .get(1)
        .ok_or("usage: stranded POLICY|planner [EPISODES]")?;
    let episodes: u64 = args.get(2).map_or(Ok(100), |s| s.parse())?;
    let s = Scenario::paper_mission();
    let lossy = LinkModel {
        drop_probability: 0.3,
        delay_steps: 2,
    };
    let links = Links {
        reports: lossy,
        broadcasts: lossy,
    };
    let bytes;
    let mut c: Box<dyn Controller> = if which == "planner" {
        Box::new(PlannerController::default())
    } else {
        bytes = glide_eval::read_policy_file(std::path::Path::new(which))?;
        Box::new(PolicyController::new(glide_policy_runtime::Policy::parse(
            &bytes,
        )?))
    };
    let (mut flying, mut unaware, mut depleted) = (0u32, 0u32, 0u32);
    for seed in 1_000_000..1_000_000 + episodes {
        let mut m = LinkedMission::with_link_models(s, links, seed)?;
        c.reset(m.world(), seed);
        let mut a = vec![0.0f32; m.world().action_dim()];
        while !m.is_done() {
            c.act(&m, &mut a)?;
            m.step(&a)?;
        }
        let down = m
            .world()
            .targets()
            .iter()
            .filter(|t| !t.is_operational())
            .count();
        depleted += m.world().stats().uavs_depleted;
        for (i, u) in m.world().uavs().iter().enumerate() {
            if u.status == UavStatus::Operational {
                flying += 1;
                unaware += u32::from(m.view(i).targets_destroyed().len() < down);
            }
        }
    }
    println!(
        "{episodes} episodes over the failing link: {flying} UAVs still flying at the end, {unaware} of them \
         unaware of a fallen target; {depleted} out of energy"
    );
    Ok(())
}

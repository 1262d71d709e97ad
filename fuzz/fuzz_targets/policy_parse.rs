//! Any bytes: parsing never panics, and whatever parses runs.
#![no_main]

use glide::runtime::Policy;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(policy) = Policy::parse(data) {
        for uav in 0..4 {
            if let Ok(actor) = policy.actor_for_uav(uav) {
                let obs = vec![0.5f32; actor.obs_dim()];
                let mut out = vec![0.0f32; actor.action_dim()];
                let _ = actor.act(policy.obs_layout(), &obs, &mut out);
            }
        }
    }
});

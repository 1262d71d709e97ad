//! The policies in docs/results still load and fit the scenario they were
//! trained on: a format change must come with regenerated results.

use std::path::Path;

use glide_kernel::World;
use glide_policy_runtime::Policy;
use glide_trainer::config::TrainConfig;
use glide_trainer::control::PolicyController;

#[test]
fn published_policies_load_and_fit_their_scenario() {
    let results = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/results");
    for run in ["cglide-5m", "dglide-5m"] {
        let dir = results.join(run);
        let cfg =
            TrainConfig::from_toml(&std::fs::read_to_string(dir.join("config.toml")).unwrap())
                .unwrap();
        let bytes = std::fs::read(dir.join("policy.glpf")).unwrap();
        let policy = Policy::parse(&bytes).unwrap_or_else(|e| panic!("{run}: {e}"));
        let world = World::seeded(cfg.scenario.scenario(), 1).unwrap();
        PolicyController::new(policy).check(&world).unwrap();
    }
    for uav in 0..4 {
        let bytes = std::fs::read(results.join(format!("dglide-5m/policy-uav{uav}.glpf"))).unwrap();
        let policy = Policy::parse(&bytes).unwrap();
        assert_eq!(policy.num_actors(), 1);
        assert!(policy.actor_for_uav(uav).is_ok());
    }
}

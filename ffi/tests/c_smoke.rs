//! The C ABI from a C program: `tests/c/smoke.c`, compiled with the host's C
//! compiler against the committed header and the host staticlib, must run
//! and exit 0 (its checks: the self-test, bad pointers, lengths and bytes as
//! statuses, a finite action in [-1, 1]). The header it includes must be the
//! one cbindgen generates from the code (checked by `scripts/test.sh`). And
//! `tests/c/set_fleets.c`: a set policy on fleets of several sizes, with the
//! host's bits.

use std::path::{Path, PathBuf};
use std::process::Command;

#[test]
fn a_c_program_flies_a_uav_through_the_header() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("glide-c-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let exe = compile(root, "smoke", &dir);

    let policy = dir.join("policy.glpf");
    std::fs::write(&policy, per_uav_policy()).unwrap();
    let out = Command::new(&exe).arg(&policy).output().unwrap();
    assert!(
        out.status.success(),
        "smoke.c failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `tests/c/set_fleets.c` flies the published set policy (docs/mission.md:
/// one parameter set for any fleet) through the C ABI on 2/2/2, 4/4/4, 7/5/6
/// and 16/16/16 of the paper mission; each action's bits must be the host's
/// (`OnboardUav`, the same code the C ABI calls).
#[test]
fn a_c_program_flies_a_set_policy_on_fleets_of_any_size() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("glide-c-set-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let exe = compile(root, "set_fleets", &dir);
    let file = root.join("../docs/results/teacher/dglide-teacher-std0.5-set-3m-s1/policy.glpf");
    let out = Command::new(&exe).arg(&file).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "set_fleets.c failed:\n{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&file).unwrap();
    let policy = glide_policy_runtime::Policy::parse(&bytes).unwrap();
    let mut want = String::new();
    for (u, m, t) in [(2, 2, 2), (4, 4, 4), (7, 5, 6), (16, 16, 16)] {
        let s = glide_kernel::Scenario::paper_mission().with_counts(u, m, t);
        let targets: Vec<[f32; 2]> = (0..t)
            .map(|k| [-400.0 + 50.0 * k as f32, 300.0 - 37.5 * k as f32])
            .collect();
        let uav = <glide_pilot::OnboardUav>::new(&policy, &s, &targets, 1).unwrap();
        let mut a = [0.0f32; 3];
        uav.act(&mut a).unwrap();
        want += &format!(
            "fleet {u}/{m}/{t} action {:08x} {:08x} {:08x}\n",
            a[0].to_bits(),
            a[1].to_bits(),
            a[2].to_bits()
        );
    }
    assert_eq!(stdout, want);
    print!("{stdout}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// `tests/c/<name>.c` compiled against the header and the host staticlib.
fn compile(root: &Path, name: &str, dir: &Path) -> PathBuf {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(&cargo)
        .args(["build", "--release", "--quiet", "-p", "glide-ffi"])
        .status()
        .expect("cargo runs");
    assert!(status.success(), "the staticlib build failed");
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("../target"));
    let lib = target.join("release/libglide_ffi.a");
    assert!(lib.is_file(), "no {}", lib.display());
    let exe = dir.join(name);
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let out = Command::new(&cc)
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-I"])
        .arg(root.join("include"))
        .arg(root.join(format!("tests/c/{name}.c")))
        .arg(&lib)
        .args(["-lpthread", "-ldl", "-lm", "-o"])
        .arg(&exe)
        .output()
        .unwrap_or_else(|e| panic!("`{cc}` is needed for the C test: {e}"));
    assert!(
        out.status.success(),
        "compiling {name}.c failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}

/// A per-UAV policy for the paper's 4/4/4 scenario, every weight 0.01.
fn per_uav_policy() -> Vec<u8> {
    use glide_policy_runtime::{
        Activation, ActorSpec, Architecture, LayerSpec, ObsLayout, PolicySpec,
    };
    let dim = glide_kernel::comm::local_obs_dim(4, 4, 4);
    let (w1, b1, w2, b2) = (
        vec![0.01f32; dim * 8],
        [0.0f32; 8],
        [0.01f32; 24],
        [0.0f32; 3],
    );
    let layers = [
        LayerSpec {
            weight: &w1,
            bias: &b1,
        },
        LayerSpec {
            weight: &w2,
            bias: &b2,
        },
    ];
    let actors: Vec<ActorSpec> = (0..4)
        .map(|i| ActorSpec {
            uav: i,
            layers: &layers,
        })
        .collect();
    let spec = PolicySpec {
        input: glide_policy_runtime::ActorInput::Observation,
        precision: glide_policy_runtime::Precision::F32,
        architecture: Architecture::PerUav,
        activation: Activation::Relu,
        obs_layout: ObsLayout::LocalView,
        obs_dim: dim,
        num_uavs: 4,
        num_targets: 4,
        num_mines: 4,
        hidden: &[8],
        action_scale: 50.0,
        normalization: None,
        actors: &actors,
    };
    let mut bytes = vec![0u8; spec.encoded_len().unwrap()];
    let n = spec.encode(&mut bytes).unwrap();
    bytes.truncate(n);
    bytes
}

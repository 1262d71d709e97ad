//! Flies UAV 1 of a policy file in the C firmware of `ffi/firmware/` on an
//! emulated Cortex-M4F (`qemu-system-arm`, MPS2 AN386), through the C ABI,
//! while the host flies the world, the base and the other UAVs and exchanges
//! the wire bytes with it; then checks the flight against the same episode
//! flown on the host alone, bit for bit (docs/tutorial.md).
//!
//! ```sh
//! cargo run --release -p glide-ffi --example fly_firmware -- runs/tutorial/policy.glpf [SEED]
//! ```
//!
//! The policy must fly the paper's 4/4/4 scenario (D-GLIDE, any of its
//! architectures with local views); SEED is the layout (default 1,000,000,
//! the first evaluation layout). Needs `arm-none-eabi-gcc` and
//! `qemu-system-arm` (Debian: `gcc-arm-none-eabi libnewlib-arm-none-eabi
//! qemu-system-arm`; `scripts/test.sh` installs them).

#[path = "../tests/common/mod.rs"]
mod common;

use std::path::PathBuf;
use std::process::{Command, ExitCode, Stdio};

use common::{FIRMWARE_POLICY_CAPACITY, FLIGHT_UAV, build_firmware, fly};
use glide_kernel::Scenario;
use glide_pilot::Pilot;
use glide_policy_runtime::{MAX_FILE_LEN, Policy};

fn main() -> ExitCode {
    match flight() {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("fly_firmware: {e}");
            ExitCode::from(2)
        }
    }
}

fn flight() -> Result<bool, String> {
    let mut args = std::env::args().skip(1);
    let usage = "usage: cargo run --release -p glide-ffi --example fly_firmware -- POLICY [SEED]";
    let path = PathBuf::from(args.next().ok_or(usage)?);
    let seed: u64 = match args.next() {
        Some(s) => s
            .parse()
            .map_err(|_| format!("SEED {s:?} is not a number; {usage}"))?,
        None => 1_000_000,
    };
    for (tool, debian) in [
        (
            "arm-none-eabi-gcc",
            "gcc-arm-none-eabi libnewlib-arm-none-eabi",
        ),
        ("qemu-system-arm", "qemu-system-arm"),
    ] {
        let found = Command::new(tool)
            .arg("--version")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        if !found {
            return Err(format!(
                "`{tool}` is not installed (Debian: apt-get install {debian})"
            ));
        }
    }
    let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    if bytes.len() > MAX_FILE_LEN.min(FIRMWARE_POLICY_CAPACITY) {
        return Err(format!(
            "{}: {} bytes, more than the firmware's {FIRMWARE_POLICY_CAPACITY}-byte policy buffer",
            path.display(),
            bytes.len()
        ));
    }
    let policy = Policy::parse(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    let s = Scenario::paper();
    Pilot::new(&policy, &s).map_err(|e| {
        format!(
            "{}: does not fly the paper's 4/4/4 scenario: {e}",
            path.display()
        )
    })?;
    if !policy.architecture().is_decentralized() {
        return Err(format!(
            "{}: a C-GLIDE policy; a UAV on board flies a D-GLIDE actor on its local view",
            path.display()
        ));
    }
    println!("building the firmware (ffi/firmware/ with the thumbv7em-none-eabihf libglide_ffi.a)");
    let elf = build_firmware();
    println!(
        "flying layout {seed}: UAV {FLIGHT_UAV} in the Cortex-M4F firmware under QEMU, the others on the host"
    );
    let f = fly(&elf, &s, &bytes, seed);
    let _ = std::fs::remove_file(&elf);
    let same = f.loop_actions == f.host_actions && f.loop_hash == f.host_hash;
    println!(
        "{} steps; end {:?}: {} of {} targets destroyed, {} mines triggered, {} UAVs live",
        f.host_actions.len(),
        f.end,
        f.targets_destroyed,
        s.num_targets,
        f.mines_triggered,
        f.uavs_live
    );
    println!(
        "the firmware's {} actions and the trajectory {:016x} {} the host's own flight; one UAV's storage {} bytes, peak stack {} bytes",
        f.loop_actions.len(),
        f.loop_hash,
        if same { "equal" } else { "DIFFER from" },
        f.storage,
        f.init_stack.max(f.stack)
    );
    Ok(same)
}

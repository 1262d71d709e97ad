//! `arm_dsp` where the target has the Armv7E-M DSP extension (SMLAD,
//! SXTB16): every `thumbv7em` target (Cortex-M4, M7). Others (Cortex-M3's
//! `thumbv7m`, the host) get the portable integer kernel, with the same bits.
fn main() {
    println!("cargo::rustc-check-cfg=cfg(arm_dsp)");
    println!("cargo::rerun-if-env-changed=TARGET");
    if std::env::var("TARGET").is_ok_and(|t| t.starts_with("thumbv7em")) {
        println!("cargo::rustc-cfg=arm_dsp");
    }
}

//! Instruction sets the forward pass can run on.
//!
//! The kernels are written once, as plain Rust with a fixed summation order;
//! with the `std` feature they are also compiled for AVX2 and AVX-512 on
//! x86_64 and for NEON on aarch64 (with wider blocks of outputs: 32 vector
//! registers), and chosen at run time. Vector width changes how many outputs are
//! computed at once, never the sequence of rounded operations of any output
//! (there is no fused multiply-add), so every instruction set gives the same
//! bits as [`Isa::Portable`], which is what runs on a microcontroller.
//!
//! This module holds the crate's only `unsafe`: calling a function compiled
//! for an instruction set after checking that the CPU has it, and (on
//! Armv7E-M) the DSP instructions of the integer sums as inline assembly.
#![allow(unsafe_code)]

/// The passes an instruction set runs, generic in their block sizes (the
/// number of outputs accumulated at once): the actor implements them, and
/// this module only picks the sizes and the instruction set, so that it
/// depends on no other module of the crate.
pub(crate) trait Passes {
    /// One forward pass, `BLOCK` f32 outputs (`INT8_BLOCK` int8) at once.
    fn forward<const BLOCK: usize, const INT8_BLOCK: usize>(&self, obs: &[f32], out: &mut [f32]);
    /// Forward passes of a batch, `BLOCK` outputs at once, tiles of `TILE_BLOCK`.
    fn forward_batch<const BLOCK: usize, const TILE_BLOCK: usize>(
        &self,
        obs: &[f32],
        out: &mut [f32],
    );
}

/// An instruction set for the forward pass.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// The baseline of the target (SSE2 on x86_64, scalar FPU on Cortex-M4F).
    Portable,
    /// x86_64 AVX2 (256-bit vectors).
    Avx2,
    /// x86_64 AVX-512F (512-bit vectors).
    Avx512,
    /// aarch64 Advanced SIMD (NEON: 128-bit vectors, 32 registers).
    Neon,
}

impl Isa {
    /// Every instruction set the runtime has kernels for (whether or not
    /// this CPU or target has them).
    pub const ALL: [Self; 4] = [Self::Portable, Self::Avx2, Self::Avx512, Self::Neon];

    /// The instruction set the passes run on: with the `std` feature, the one
    /// the `GLIDE_ISA` environment variable names (`portable`, `avx2`,
    /// `avx512`, `neon`) where this CPU has it, to measure a narrower one
    /// (every one gives the same bits; the glide CLI refuses another value by
    /// name, through the trainer's `glide_gemm::Isa::from_env`), else the
    /// widest this CPU offers, saying so once on stderr where `GLIDE_ISA` is
    /// set but not usable. Read once per process.
    pub fn detect() -> Self {
        #[cfg(feature = "std")]
        {
            static CHOSEN: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
            *CHOSEN.get_or_init(|| {
                let widest = Self::widest();
                let name = std::env::var("GLIDE_ISA").unwrap_or_default();
                if name.is_empty() {
                    return widest;
                }
                match Self::ALL.into_iter().find(|i| i.name() == name) {
                    Some(isa) if isa.available() => isa,
                    // Said once, not silently replaced (the glide CLI refuses it).
                    found => {
                        let why = if found.is_some() {
                            "this CPU does not have it"
                        } else {
                            "not portable, avx2, avx512 or neon"
                        };
                        std::eprintln!(
                            "glide-policy-runtime: GLIDE_ISA={name:?} ignored ({why}); using {}",
                            widest.name()
                        );
                        widest
                    }
                }
            })
        }
        #[cfg(not(feature = "std"))]
        Self::widest()
    }

    /// Its name in `GLIDE_ISA`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Portable => "portable",
            Self::Avx2 => "avx2",
            Self::Avx512 => "avx512",
            Self::Neon => "neon",
        }
    }

    /// The widest instruction set this CPU offers (cached by std after the first call).
    pub fn widest() -> Self {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        {
            if std::is_x86_feature_detected!("avx512f") {
                return Self::Avx512;
            }
            if std::is_x86_feature_detected!("avx2") {
                return Self::Avx2;
            }
        }
        #[cfg(all(feature = "std", target_arch = "aarch64"))]
        if std::arch::is_aarch64_feature_detected!("neon") {
            return Self::Neon;
        }
        Self::Portable
    }

    /// Whether this CPU can run `self`.
    pub fn available(self) -> bool {
        match self {
            Self::Portable => true,
            #[cfg(all(feature = "std", target_arch = "x86_64"))]
            Self::Avx2 => std::is_x86_feature_detected!("avx2"),
            #[cfg(all(feature = "std", target_arch = "x86_64"))]
            Self::Avx512 => std::is_x86_feature_detected!("avx512f"),
            #[cfg(all(feature = "std", target_arch = "aarch64"))]
            Self::Neon => std::arch::is_aarch64_feature_detected!("neon"),
            #[allow(unreachable_patterns)]
            _ => false,
        }
    }
}

/// One forward pass of `actor` on `isa` (inputs and `isa` already checked:
/// callers check [`Isa::available`]).
#[inline(always)]
pub(crate) fn forward<P: Passes>(isa: Isa, actor: &P, obs: &[f32], out: &mut [f32]) {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    {
        if isa == Isa::Avx512 && isa.available() {
            // SAFETY: the CPU supports AVX-512F, checked just above.
            return unsafe { x86::forward_avx512(actor, obs, out) };
        }
        if isa == Isa::Avx2 && isa.available() {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { x86::forward_avx2(actor, obs, out) };
        }
    }
    #[cfg(all(feature = "std", target_arch = "aarch64"))]
    if isa == Isa::Neon && isa.available() {
        // SAFETY: the CPU supports NEON, checked just above.
        return unsafe { neon::forward(actor, obs, out) };
    }
    let _ = isa;
    actor.forward::<PORTABLE_BLOCK, PORTABLE_INT8_BLOCK>(obs, out);
}

/// Outputs the portable pass accumulates at once: on 32-bit ARM (the
/// Cortex-M4F's 32 single-precision registers) 16 accumulators, an input and a
/// weight fit without spilling; elsewhere 32. Bits do not depend on it.
#[cfg(target_arch = "arm")]
const PORTABLE_BLOCK: usize = 16;
#[cfg(not(target_arch = "arm"))]
const PORTABLE_BLOCK: usize = 32;
/// The same for int8 layers, whose weights need a register each to be
/// converted: 12 accumulators on 32-bit ARM (5.15 instructions per
/// multiply-add on the Cortex-M4F, against 6.65 with 16, which spill).
#[cfg(target_arch = "arm")]
const PORTABLE_INT8_BLOCK: usize = 12;
#[cfg(not(target_arch = "arm"))]
const PORTABLE_INT8_BLOCK: usize = 32;

/// Forward passes of a batch on `isa` (inputs and `isa` already checked).
#[inline(always)]
pub(crate) fn forward_batch<P: Passes>(isa: Isa, actor: &P, obs: &[f32], out: &mut [f32]) {
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    {
        if isa == Isa::Avx512 && isa.available() {
            // SAFETY: the CPU supports AVX-512F, checked just above.
            return unsafe { x86::forward_batch_avx512(actor, obs, out) };
        }
        if isa == Isa::Avx2 && isa.available() {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { x86::forward_batch_avx2(actor, obs, out) };
        }
    }
    #[cfg(all(feature = "std", target_arch = "aarch64"))]
    if isa == Isa::Neon && isa.available() {
        // SAFETY: the CPU supports NEON, checked just above.
        return unsafe { neon::forward_batch(actor, obs, out) };
    }
    let _ = isa;
    actor.forward_batch::<32, 8>(obs, out);
}

/// The same kernels, compiled with wider vectors: the `#[inline(always)]`
/// bodies are inlined here and vectorized for the enabled instruction set.
#[cfg(all(feature = "std", target_arch = "x86_64"))]
mod x86 {
    use super::Passes;

    // Block sizes: 8 vector accumulators for one input, 4 x 2 for a tile.

    #[target_feature(enable = "avx512f")]
    pub(super) fn forward_avx512<P: Passes>(a: &P, obs: &[f32], out: &mut [f32]) {
        a.forward::<128, 128>(obs, out)
    }

    #[target_feature(enable = "avx512f")]
    pub(super) fn forward_batch_avx512<P: Passes>(a: &P, obs: &[f32], out: &mut [f32]) {
        a.forward_batch::<128, 32>(obs, out)
    }

    #[target_feature(enable = "avx2")]
    pub(super) fn forward_avx2<P: Passes>(a: &P, obs: &[f32], out: &mut [f32]) {
        a.forward::<64, 64>(obs, out)
    }

    #[target_feature(enable = "avx2")]
    pub(super) fn forward_batch_avx2<P: Passes>(a: &P, obs: &[f32], out: &mut [f32]) {
        a.forward_batch::<64, 16>(obs, out)
    }
}

/// The same kernels for aarch64's NEON: 32 registers of 4 lanes, so 16
/// accumulator vectors for one input, 4 x 4 for a tile (block sizes chosen
/// from the register count, not measured on an ARM CPU).
#[cfg(all(feature = "std", target_arch = "aarch64"))]
mod neon {
    use super::Passes;

    #[target_feature(enable = "neon")]
    pub(super) fn forward<P: Passes>(a: &P, obs: &[f32], out: &mut [f32]) {
        a.forward::<64, 64>(obs, out)
    }

    #[target_feature(enable = "neon")]
    pub(super) fn forward_batch<P: Passes>(a: &P, obs: &[f32], out: &mut [f32]) {
        a.forward_batch::<64, 16>(obs, out)
    }
}

/// The Armv7E-M DSP instructions of the int8 layers with int16 activations
/// ([`crate::Precision::Int8Act16`]) as inline assembly (stable Rust has no
/// intrinsics for them): SMLAD and SXTB16 alone, on registers only, and
/// [`rows2`], a loop of them over two weight rows that reads memory and sets
/// the condition flags.
#[cfg(arm_dsp)]
pub(crate) mod dsp {
    use core::arch::asm;

    /// `acc + x.lo * w.lo + x.hi * w.hi`, the halves signed 16-bit (SMLAD;
    /// the operands here never overflow it: `docs/policy-format.md`).
    #[inline(always)]
    pub(crate) fn smlad(x: u32, w: u32, acc: i32) -> i32 {
        let out: i32;
        // SAFETY: an arithmetic instruction of the target, registers only.
        unsafe {
            asm!("smlad {o}, {x}, {w}, {a}", o = lateout(reg) out, x = in(reg) x,
                 w = in(reg) w, a = in(reg) acc, options(pure, nomem, nostack));
        }
        out
    }

    /// `(a0, a1)` plus the sums of rows `r0` and `r1` of int8 weights against
    /// the quantized input `x` (two words per four inputs, as
    /// `mlp::quantize_act16` lays them out), eight inputs per iteration:
    /// per row and four inputs one LDR, two SXTB16 and two SMLAD, the input
    /// words loaded once (LDRD) for both rows; 24 instructions per 16
    /// multiply-adds. Takes the first `8 * (x.len() / 4)` inputs; the caller
    /// adds the rest.
    #[inline(always)]
    pub(crate) fn rows2(x: &[u32], r0: &[u8], r1: &[u8], (a0, a1): (i32, i32)) -> (i32, i32) {
        let n = x.len() / 4;
        // The loads below stay inside these slices.
        assert!(r0.len() >= 8 * n && r1.len() >= 8 * n);
        if n == 0 {
            return (a0, a1);
        }
        let (mut a0, mut a1) = (a0, a1);
        // SAFETY: reads 16 n bytes from `x` (4-byte aligned, as LDRD needs)
        // and 8 n bytes from each row, all in bounds (asserted above); writes
        // only registers.
        unsafe {
            let end = x.as_ptr().add(4 * n);
            // Four inputs into both rows: the loop body twice over.
            macro_rules! four_inputs {
                () => {
                    concat!(
                        "ldrd {x0}, {x1}, [{xp}], #8\n",
                        "ldr {w}, [{p0}], #4\n",
                        "sxtb16 {t}, {w}\n",
                        "smlad {a0}, {x0}, {t}, {a0}\n",
                        "sxtb16 {t}, {w}, ror #8\n",
                        "smlad {a0}, {x1}, {t}, {a0}\n",
                        "ldr {w}, [{p1}], #4\n",
                        "sxtb16 {t}, {w}\n",
                        "smlad {a1}, {x0}, {t}, {a1}\n",
                        "sxtb16 {t}, {w}, ror #8\n",
                        "smlad {a1}, {x1}, {t}, {a1}\n",
                    )
                };
            }
            asm!(
                "2:",
                four_inputs!(),
                four_inputs!(),
                "cmp {xp}, {end}",
                "bne 2b",
                xp = inout(reg) x.as_ptr() => _,
                p0 = inout(reg) r0.as_ptr() => _,
                p1 = inout(reg) r1.as_ptr() => _,
                a0 = inout(reg) a0,
                a1 = inout(reg) a1,
                end = in(reg) end,
                x0 = out(reg) _,
                x1 = out(reg) _,
                w = out(reg) _,
                t = out(reg) _,
                options(readonly, nostack),
            );
        }
        (a0, a1)
    }

    /// Bytes 0 and 2 of `w`, sign-extended to the two halves (SXTB16).
    #[inline(always)]
    pub(crate) fn sxtb16(w: u32) -> u32 {
        let out: u32;
        // SAFETY: as above.
        unsafe {
            asm!("sxtb16 {o}, {w}", o = lateout(reg) out, w = in(reg) w,
                 options(pure, nomem, nostack, preserves_flags));
        }
        out
    }

    /// Bytes 1 and 3 of `w`, sign-extended to the two halves (SXTB16, ROR #8).
    #[inline(always)]
    pub(crate) fn sxtb16_ror8(w: u32) -> u32 {
        let out: u32;
        // SAFETY: as above.
        unsafe {
            asm!("sxtb16 {o}, {w}, ror #8", o = lateout(reg) out, w = in(reg) w,
                 options(pure, nomem, nostack, preserves_flags));
        }
        out
    }
}

//! Firmware for QEMU's mps2-an386 (Cortex-M4F): runs a whole D-GLIDE episode
//! with every UAV acting through its own exported actor on its own local view,
//! prints the trajectory hash and the action bits of chosen steps over
//! semihosting, then its footprint: sections, peak stack (measured by
//! painting) and instructions per inference (SysTick under `-icount`).
#![no_std]
#![no_main]

mod episode;

use core::fmt::{self, Write};

use cortex_m::peripheral::{SYST, syst::SystClkSource};
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hio};
use glide_policy_runtime::{ObsLayout, Policy};
use panic_semihosting as _;

/// A 4-byte-aligned holder, so that the runtime reads the weights as `f32`s
/// (one load instruction each) instead of assembling them from bytes.
#[repr(C, align(4))]
struct Aligned<B: ?Sized>(B);

static POLICY_ALIGNED: &Aligned<[u8]> = &Aligned(*include_bytes!(env!("GLIDE_ONBOARD_POLICY")));

/// The policy file, chosen at build time by `GLIDE_ONBOARD_POLICY`.
static POLICY: &[u8] = &POLICY_ALIGNED.0;

/// The mission policy (the paper mission's local views, with the mission block).
static MISSION_POLICY_ALIGNED: &Aligned<[u8]> =
    &Aligned(*include_bytes!(env!("GLIDE_ONBOARD_MISSION_POLICY")));

static MISSION_POLICY: &[u8] = &MISSION_POLICY_ALIGNED.0;

const PAINT: u32 = 0xC0DE_CAFE;

/// The mission, built in place in `.bss` (`MissionSlot::init`), not on the stack.
static mut SLOT: episode::Slot = episode::Slot::new();

/// The set policy's 16-UAV mission, likewise.
static mut SLOT16: episode::Slot16 = episode::Slot16::new();

unsafe extern "C" {
    static __stext: u8;
    static __etext: u8;
    static __srodata: u8;
    static __erodata: u8;
    static __sdata: u8;
    static __edata: u8;
    static __sbss: u8;
    static __ebss: u8;
    static __sheap: u8;
    static _stack_start: u8;
}

fn addr(p: *const u8) -> usize {
    p as usize
}

struct Semihosting(hio::HostStream);

impl Write for Semihosting {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        self.0.write_all(s.as_bytes()).map_err(|_| fmt::Error)
    }
}

/// Fills the free stack below the current stack pointer with a pattern.
fn paint_stack() -> (usize, usize) {
    let bottom = addr(&raw const __sheap).next_multiple_of(4);
    let top = cortex_m::register::msp::read() as usize - 256;
    let mut p = bottom;
    while p < top {
        // SAFETY: [bottom, top) lies between the end of .bss and the live
        // stack; nothing else uses it.
        unsafe { core::ptr::write_volatile(p as *mut u32, PAINT) };
        p += 4;
    }
    (bottom, top)
}

/// The deepest the stack reached: the lowest word no longer painted.
fn peak_stack(bottom: usize, top: usize) -> usize {
    let mut p = bottom;
    // SAFETY: same region as `paint_stack`, read only.
    while p < top && unsafe { core::ptr::read_volatile(p as *const u32) } == PAINT {
        p += 4;
    }
    addr(&raw const _stack_start) - p
}

/// SysTick ticks spent in `f` (the counter counts down from 2^24 - 1).
fn ticks(syst: &mut SYST, f: impl FnOnce()) -> u32 {
    syst.clear_current();
    let start = SYST::get_current();
    f();
    let end = SYST::get_current();
    start.wrapping_sub(end) & 0x00FF_FFFF
}

/// `iterations` passes of a two-instruction loop (`subs`, `bne`).
fn spin(iterations: u32) {
    // SAFETY: touches only the scratch register it is given.
    unsafe {
        core::arch::asm!("1:", "subs {0}, {0}, #1", "bne 1b", inout(reg) iterations => _);
    }
}

fn report(out: &mut Semihosting) -> fmt::Result {
    // SAFETY: the one reference to SLOT, taken once, on the only thread.
    let slot = unsafe { &mut *core::ptr::addr_of_mut!(SLOT) };
    let (bottom, top) = paint_stack();
    let policy = match Policy::parse(POLICY) {
        Ok(p) => p,
        Err(e) => return writeln!(out, "error {e}"),
    };
    episode::run(&policy, slot, out)?;
    let stack = peak_stack(bottom, top);

    let mut cp = cortex_m::Peripherals::take().ok_or(fmt::Error)?;
    cp.SYST.set_clock_source(SystClkSource::Core);
    cp.SYST.set_reload(0x00FF_FFFF);
    cp.SYST.enable_counter();
    // Calibrate: instructions per SysTick tick under -icount.
    const SPIN: u32 = 1_000_000;
    let spin_ticks = ticks(&mut cp.SYST, || spin(SPIN)).max(1);
    let actor = match policy.actor_for_uav(0) {
        Ok(a) => a,
        Err(e) => return writeln!(out, "error {e}"),
    };
    let obs = [0.25f32; 64];
    let mut action = [0.0f32; 3];
    let dim = actor.obs_dim();
    let mut result = Ok(());
    let infer_ticks = ticks(&mut cp.SYST, || {
        result = actor.act(ObsLayout::LocalView, &obs[..dim], &mut action);
    });
    if let Err(e) = result {
        return writeln!(out, "error timed inference: {e}");
    }
    // Stack of one inference alone: paint, infer, measure.
    let (bottom, top) = paint_stack();
    let _ = actor.act(ObsLayout::LocalView, &obs[..dim], &mut action); // the same call as timed
    let inference_stack = peak_stack(bottom, top) - (addr(&raw const _stack_start) - top);
    let instructions = infer_ticks as u64 * 2 * SPIN as u64 / spin_ticks as u64;
    // The count over 1,000 pseudo-random observations in [-1.5, 1.5): ReLU
    // and the clip run as selects, so it should not depend on the input.
    let (mut lo, mut hi) = (u32::MAX, 0u32);
    let mut state = 0x2545_f491_u32;
    let mut x = [0.0f32; 64];
    for _ in 0..1000 {
        for v in x.iter_mut() {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            *v = (state >> 8) as f32 / 16_777_216.0 * 3.0 - 1.5;
        }
        let t = ticks(&mut cp.SYST, || {
            let _ = actor.act(ObsLayout::LocalView, &x[..dim], &mut action);
        });
        (lo, hi) = (lo.min(t), hi.max(t));
    }
    let per_tick = |t: u32| t as u64 * 2 * SPIN as u64 / spin_ticks as u64;

    let span = |a: *const u8, b: *const u8| addr(b) - addr(a);
    writeln!(
        out,
        "footprint text {} rodata {} data {} bss {} policy {} peak_stack {}",
        span(&raw const __stext, &raw const __etext),
        span(&raw const __srodata, &raw const __erodata),
        span(&raw const __sdata, &raw const __edata),
        span(&raw const __sbss, &raw const __ebss),
        POLICY.len(),
        stack,
    )?;
    writeln!(
        out,
        "footprint sizes world {} mission {} local_view {} slot {} default_mission {} (bytes; capacities 4/4/4, the default 32/32/32)",
        core::mem::size_of::<glide_kernel::World<4, 4, 4>>(),
        core::mem::size_of::<
            glide_kernel::Mission<
                glide_kernel::comm::PerfectLink,
                glide_kernel::comm::PerfectLink,
                4,
                4,
                4,
            >,
        >(),
        core::mem::size_of::<glide_kernel::comm::LocalView<4, 4, 4>>(),
        core::mem::size_of::<episode::Slot>(),
        core::mem::size_of::<glide_kernel::Mission>(),
    )?;
    writeln!(
        out,
        "inference over 1000 random observations: instructions min {} max {}",
        per_tick(lo),
        per_tick(hi)
    )?;
    writeln!(
        out,
        "inference multiply_adds {} instructions {} ticks {} stack {} (calibration: {} instructions in {} ticks)",
        actor.multiply_adds(),
        instructions,
        infer_ticks,
        inference_stack,
        2 * SPIN,
        spin_ticks
    )?;
    // After every measurement, so that they are the first episode's alone.
    match Policy::parse(MISSION_POLICY) {
        Ok(p) => episode::run_missions(&p, slot, out)?,
        Err(e) => writeln!(out, "error mission policy: {e}")?,
    }
    fleet16(&policy, &mut cp.SYST, spin_ticks, out)
}

/// A set policy on 16 UAVs, 16 mines and 16 targets: the episode, then its
/// instructions per inference over 1,000 pseudo-random observations of that
/// fleet (the entities present vary with them) and the stack of the
/// episode; nothing for another policy.
fn fleet16(
    policy: &Policy<'_>,
    syst: &mut SYST,
    spin_ticks: u32,
    out: &mut Semihosting,
) -> fmt::Result {
    if !policy.header().is_set() {
        return Ok(());
    }
    // SAFETY: the one reference to SLOT16, taken once, on the only thread.
    let slot = unsafe { &mut *core::ptr::addr_of_mut!(SLOT16) };
    let (bottom, top) = paint_stack();
    episode::run_fleet16(policy, slot, out)?;
    let stack = peak_stack(bottom, top);
    let s = episode::scenario16();
    let bound = policy.for_scenario(&glide_pilot::scenario_shape(&s));
    let actor = match bound.and_then(|p| p.actor_for_uav(0)) {
        Ok(a) => a,
        Err(e) => return writeln!(out, "error fleet16 actor: {e}"),
    };
    let dim = actor.obs_dim();
    let mut x = [0.0f32; 512];
    let mut action = [0.0f32; 3];
    let (mut lo, mut hi) = (u32::MAX, 0u32);
    let mut state = 0x2545_f491_u32;
    for _ in 0..1000 {
        for v in x[..dim].iter_mut() {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            *v = (state >> 8) as f32 / 16_777_216.0 * 3.0 - 1.5;
        }
        let t = ticks(syst, || {
            let _ = actor.act(ObsLayout::LocalView, &x[..dim], &mut action);
        });
        (lo, hi) = (lo.min(t), hi.max(t));
    }
    let per_tick = |t: u32| t as u64 * 2_000_000 / spin_ticks as u64;
    writeln!(
        out,
        "inference16 multiply_adds {} min {} max {} peak_stack {} slot {} (16/16/16; instructions over 1000 random observations)",
        actor.multiply_adds(),
        per_tick(lo),
        per_tick(hi),
        stack,
        core::mem::size_of::<episode::Slot16>(),
    )
}

#[entry]
fn main() -> ! {
    let ok = match hio::hstdout() {
        Ok(stream) => report(&mut Semihosting(stream)).is_ok(),
        Err(()) => false,
    };
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::wfi();
    }
}

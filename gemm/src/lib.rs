//! Dense f32 matrix products with one fixed sequence of rounded operations
//! per output, whatever the instruction set or the thread count.
//!
//! Every output `C[i][j]` starts at +0 and takes `fma(A[i][k], B[k][j], acc)`
//! for k = 0, 1, ... in turn (one rounding each), then the epilogue (bias,
//! ReLU, gate) in plain f32. The AVX-512 and AVX2 kernels vectorize across
//! outputs only, never across k, as does the NEON kernel on aarch64
//! (`vfmaq_n_f32`, one rounding per term), and the portable kernel uses
//! `f32::mul_add`, which is the same correctly rounded fused operation, so all
//! four give the same bits. Work is split between threads by blocks of
//! output rows, never inside a sum, so the thread count changes only who
//! computes a block.
//!
//! Layout: a tile is `MR` rows of A by `NR` columns of B. B is packed into
//! zero-padded panels `[k][NR]` (a panel's `KC` terms stay in L1 while the
//! work item's A panels stream past); A is read where it lies, row-major or
//! transposed, except a last panel of fewer than `MR` rows, packed k-major
//! (`[k][MR]`, zero-padded). On AVX2 and AVX-512 a full tile's sums go from registers
//! straight to C with the epilogue applied there; edge tiles, and every tile
//! of the portable and NEON kernels, pass through a stack buffer. Sums
//! longer than `KC` terms park in C between blocks, the epilogue applied after
//! the last (parking an f32 and reloading it changes no bit). Buffers are
//! reused, never freed between products.
//!
//! This crate's only `unsafe` is here: SIMD loads and stores
//! within bounds checked by the callers of the kernels, and calling the
//! kernels compiled for an instruction set after checking that the CPU has it.
#![allow(unsafe_code)]

pub mod profile;

use rayon::prelude::*;

/// Rows of a tile.
pub const MR: usize = 12;
/// Columns of a tile.
pub const NR: usize = 32;
/// Terms of a long sum taken at once (see `Item::run`).
const KC: usize = 256;
/// Output rows per parallel work item: enough work to amortize a task,
/// small enough that a 768-row minibatch splits into 16 items.
const ROW_BLOCK: usize = 4 * MR;

/// An instruction set for the kernels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// `f32::mul_add` loops: any CPU (slow where FMA is emulated).
    Portable,
    /// x86_64 AVX2 with FMA (256-bit vectors).
    Avx2,
    /// x86_64 AVX-512F (512-bit vectors).
    Avx512,
    /// aarch64 Advanced SIMD (NEON, 128-bit vectors; every aarch64 CPU has it).
    Neon,
}

impl Isa {
    /// Every instruction set with kernels here (whether or not this CPU has
    /// them).
    pub const ALL: [Self; 4] = [Self::Portable, Self::Avx2, Self::Avx512, Self::Neon];

    /// The instruction set the products run on: the one the `GLIDE_ISA`
    /// environment variable names ([`Isa::from_env`]) where it is valid, else
    /// the widest this CPU offers (saying so on stderr where `GLIDE_ISA` is
    /// set but invalid). Read once per process.
    pub fn detect() -> Self {
        static CHOSEN: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
        *CHOSEN.get_or_init(|| match Self::from_env() {
            Ok(Some(isa)) => isa,
            Ok(None) => Self::widest(),
            // Refused by name where a program checks `from_env` first (the
            // glide CLI does); said once here for every other caller.
            Err(e) => {
                let widest = Self::widest();
                eprintln!("glide-gemm: {e}; using {} instead", widest.name());
                widest
            }
        })
    }

    /// The widest instruction set this CPU offers.
    pub fn widest() -> Self {
        [Self::Avx512, Self::Avx2, Self::Neon]
            .into_iter()
            .find(|i| i.available())
            .unwrap_or(Self::Portable)
    }

    /// The instruction set `GLIDE_ISA` names (`portable`, `avx2`, `avx512`
    /// or `neon`), to measure a narrower one than the CPU's widest (every
    /// one gives the same bits): none where it is unset or empty; an error
    /// for another name or one this CPU lacks.
    pub fn from_env() -> Result<Option<Self>, IsaChoiceError> {
        let Some(name) = std::env::var_os("GLIDE_ISA").filter(|v| !v.is_empty()) else {
            return Ok(None);
        };
        let name = name.to_string_lossy();
        let isa = Self::ALL
            .into_iter()
            .find(|i| i.name() == name)
            .ok_or_else(|| IsaChoiceError::Unknown(name.into_owned()))?;
        isa.check().map(Some).map_err(IsaChoiceError::Unavailable)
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

    /// Whether this CPU can run `self`.
    pub fn available(self) -> bool {
        match self {
            Self::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Self::Avx2 => is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"),
            #[cfg(target_arch = "x86_64")]
            Self::Avx512 => is_x86_feature_detected!("avx512f"),
            #[cfg(target_arch = "aarch64")]
            Self::Neon => std::arch::is_aarch64_feature_detected!("neon"),
            #[allow(unreachable_patterns)]
            _ => false,
        }
    }

    /// `Ok(self)` where this CPU can run it, else an error naming it.
    pub fn check(self) -> Result<Self, UnavailableIsa> {
        if self.available() {
            Ok(self)
        } else {
            Err(UnavailableIsa(self))
        }
    }
}

/// Why `GLIDE_ISA` names no instruction set to use.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum IsaChoiceError {
    /// Not one of `portable`, `avx2`, `avx512`, `neon`.
    Unknown(String),
    /// One this CPU does not have.
    Unavailable(UnavailableIsa),
}

impl std::fmt::Display for IsaChoiceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Unknown(name) => write!(
                f,
                "GLIDE_ISA={name:?} is not an instruction set (portable, avx2, avx512 or neon)"
            ),
            Self::Unavailable(e) => write!(f, "GLIDE_ISA: {e}"),
        }
    }
}

impl std::error::Error for IsaChoiceError {}

/// An instruction set asked for that this CPU does not have: refused, never
/// replaced by a narrower one under its name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UnavailableIsa(pub Isa);

impl std::fmt::Display for UnavailableIsa {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "this CPU does not have the {:?} instruction set", self.0)
    }
}

impl std::error::Error for UnavailableIsa {}

/// A read-only strided matrix: element (r, c) is `data[r * rs + c * cs]`.
#[derive(Clone, Copy, Debug)]
pub struct MatRef<'a> {
    data: &'a [f32],
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    rs: usize,
    cs: usize,
}

impl<'a> MatRef<'a> {
    /// A row-major `rows x cols` matrix; `data` holds at least `rows * cols` values.
    pub fn new(data: &'a [f32], rows: usize, cols: usize) -> Self {
        assert!(data.len() >= rows * cols, "matrix data too short");
        Self {
            data,
            rows,
            cols,
            rs: cols,
            cs: 1,
        }
    }

    /// The transpose (no copy).
    pub fn t(self) -> Self {
        Self {
            rows: self.cols,
            cols: self.rows,
            rs: self.cs,
            cs: self.rs,
            ..self
        }
    }

    #[inline(always)]
    fn at(&self, r: usize, c: usize) -> f32 {
        self.data[r * self.rs + c * self.cs]
    }
}

/// What happens to a tile's sums on their way to `C`.
#[derive(Clone, Copy, Debug)]
pub enum Epilogue<'a> {
    /// `C = acc`.
    Store,
    /// `C = acc + bias[j]`, then `max(., 0)` if `relu` (as `x > 0 ? x : 0`).
    Bias {
        /// One value per column.
        bias: &'a [f32],
        /// Apply ReLU.
        relu: bool,
    },
    /// `C = gate[i][j] > 0 ? acc : 0`: backpropagation through a ReLU whose
    /// output was `gate` (row-major, the shape of `C`).
    ReluGate {
        /// The forward pass's activations.
        gate: &'a [f32],
    },
}

/// One product `C = epilogue(A B)`, `C` row-major `A.rows x B.cols`.
pub struct Gemm<'a> {
    /// Left operand.
    pub a: MatRef<'a>,
    /// Right operand.
    pub b: MatRef<'a>,
    /// Output, at least `A.rows * B.cols` values.
    pub c: &'a mut [f32],
    /// Bias, activation or gate.
    pub epilogue: Epilogue<'a>,
}

/// Packs columns `q * NR..` of `b` into one panel `[k][NR]`, zero-padded;
/// writes every value of `dst` (`k * NR`).
fn pack_b_panel(b: &MatRef<'_>, q: usize, dst: &mut [f32]) {
    let k = b.rows;
    let live = NR.min(b.cols - q * NR);
    if b.rs == 1 {
        // Transposed row-major data: walk each source row once.
        if live < NR {
            dst.fill(0.0);
        }
        for j in 0..live {
            let at = (q * NR + j) * b.cs;
            for (kk, &x) in b.data[at..at + k].iter().enumerate() {
                dst[kk * NR + j] = x;
            }
        }
    } else {
        for (kk, d) in dst.chunks_exact_mut(NR).enumerate() {
            let at = kk * b.rs + q * NR * b.cs;
            if b.cs == 1 && live == NR {
                // A constant length: inline moves, not a memcpy call per row.
                d.copy_from_slice(&b.data[at..at + NR]);
            } else if b.cs == 1 {
                d[..live].copy_from_slice(&b.data[at..at + live]);
            } else {
                for (j, x) in d[..live].iter_mut().enumerate() {
                    *x = b.data[at + j * b.cs];
                }
            }
            d[live..].fill(0.0);
        }
    }
}

/// The part of `buf` (grown if needed) that holds `len` values from a
/// 64-byte boundary: whole cache lines for the kernels' loads.
fn aligned(buf: &mut Vec<f32>, len: usize) -> &mut [f32] {
    if buf.len() < len + LANES {
        buf.resize(len + LANES, 0.0);
    }
    let off = align_offset(buf);
    &mut buf[off..off + len]
}

const LANES: usize = 64 / std::mem::size_of::<f32>();

/// Values to skip from `buf`'s start to a 64-byte boundary.
fn align_offset(buf: &[f32]) -> usize {
    let misalign = (buf.as_ptr() as usize % 64) / std::mem::size_of::<f32>();
    (LANES - misalign) % LANES
}

/// Packs rows `r0..r0 + rows` (fewer than `MR`) and terms `k0..k0 + kn` of
/// `a` into one k-major panel `[kn][MR]`, zero-padded: a last panel, which
/// the kernels (always `MR` rows) cannot read in place.
#[inline(always)]
fn pack_a(a: &MatRef<'_>, r0: usize, rows: usize, k0: usize, kn: usize, out: &mut [f32]) {
    debug_assert!(out.len() == kn * MR && rows < MR);
    out.fill(0.0);
    if a.rs == 1 {
        // Transposed row-major data: the panel's rows lie side by side.
        for (p, d) in out.chunks_exact_mut(MR).enumerate() {
            let at = (k0 + p) * a.cs + r0;
            d[..rows].copy_from_slice(&a.data[at..at + rows]);
        }
    } else if a.cs == 1 {
        // Row-major data: gather one term of every row per panel column.
        let rows_data: [&[f32]; MR] = core::array::from_fn(|i| {
            let r = r0 + i.min(rows.max(1) - 1);
            &a.data[r * a.rs + k0..r * a.rs + k0 + kn]
        });
        for (p, d) in out.chunks_exact_mut(MR).enumerate() {
            for (x, row) in d.iter_mut().zip(&rows_data).take(rows) {
                *x = row[p];
            }
        }
    } else {
        for i in 0..rows {
            for (p, d) in out.chunks_exact_mut(MR).enumerate() {
                d[i] = a.at(r0 + i, k0 + p);
            }
        }
    }
}

/// Where a tile's A values are: row `i`, term `p` at `data[i * rs + p * ks]`:
/// A's own strides for a whole panel read in place, `rs = 1, ks = MR` for a
/// packed edge panel.
#[derive(Clone, Copy)]
struct APanel<'a> {
    data: &'a [f32],
    rs: usize,
    ks: usize,
}

impl APanel<'_> {
    fn packed(data: &[f32]) -> APanel<'_> {
        APanel {
            data,
            rs: 1,
            ks: MR,
        }
    }
}

/// Sums of one `MR x NR` tile: `acc[i][j] += a[i][p] * b[p][j]` for p in
/// order, one fused multiply-add per term, for the columns `j < cols` (the
/// kernels round `cols` up to 16 or `NR`); `b`: rows of `NR` values, `ldb` apart.
/// With `zero`, the sums start from +0 instead of `acc` (the SIMD kernels
/// then never load `acc`: a load of values just written by a `memset` stalls
/// on store forwarding, measured at 6% of an update).
#[inline(always)]
fn tile_portable(
    k: usize,
    a: APanel<'_>,
    b: &[f32],
    ldb: usize,
    acc: &mut [f32; MR * NR],
    cols: usize,
    zero: bool,
) {
    if zero {
        acc.fill(0.0);
    }
    for p in 0..k {
        let bp = &b[p * ldb..p * ldb + cols];
        for i in 0..MR {
            let ai = a.data[i * a.rs + p * a.ks];
            for (c, &bj) in acc[i * NR..i * NR + cols].iter_mut().zip(bp) {
                *c = ai.mul_add(bj, *c);
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{MR, NR};
    use core::arch::x86_64::*;

    /// Where a SIMD tile's sums start and where they go, with the epilogue
    /// applied on the way out (in registers: no round trip through a stack
    /// buffer, which cost 10% of a product).
    #[derive(Clone, Copy)]
    pub(super) struct TileIo {
        /// Partial sums to continue, row `i` at `src + i * ld`; else +0.
        pub src: Option<(*const f32, usize)>,
        /// Row `i` of the results at `dst + i * ld`.
        pub dst: (*mut f32, usize),
        /// What happens to the sums on the way out.
        pub epilogue: SimdEpilogue,
    }

    /// [`super::Epilogue`] as pointers for one tile.
    #[derive(Clone, Copy)]
    pub(super) enum SimdEpilogue {
        /// The sums as they are.
        Store,
        /// `sums + bias[j]`, then `max(., +0)` if `relu`: the same bits as
        /// `v > 0 ? v : 0` (`vmaxps` returns its second operand for NaN and
        /// for equal zeros).
        Bias { bias: *const f32, relu: bool },
        /// `gate[i][j] > 0 ? sums : 0`, row `i` of the gate at `gate + i * ld`.
        Gate { gate: *const f32, ld: usize },
    }

    impl TileIo {
        /// A tile in the `MR x NR` stack buffer `acc`, stored as it is.
        pub(super) fn buffer(acc: &mut [f32; MR * NR], zero: bool) -> Self {
            let p = acc.as_mut_ptr();
            Self {
                src: (!zero).then_some((p as *const f32, NR)),
                dst: (p, NR),
                epilogue: SimdEpilogue::Store,
            }
        }
    }

    /// [`super::tile_portable`] with `NV` zmm vectors per row (1 or 2): up to
    /// 24 accumulators. Inlined into wrappers that fix the strides, so a
    /// packed panel's broadcasts are constant offsets.
    ///
    /// # Safety
    /// The CPU has AVX-512F; `a` holds rows `0..MR` and terms `0..k` at
    /// `i * rs + p * ks`; `b` holds rows `0..k` of `16 * NV` values, `ldb`
    /// apart; every row `i < MR` of `io`'s pointers holds `16 * NV` values
    /// (the bias: `16 * NV`).
    #[inline(always)]
    unsafe fn body_avx512<const NV: usize>(
        k: usize,
        a: &[f32],
        (rs, ks): (usize, usize),
        b: &[f32],
        ldb: usize,
        io: TileIo,
    ) {
        let (ap, bp) = (a.as_ptr(), b.as_ptr());
        // SAFETY: the CPU has AVX-512F (the contract); registers only.
        let mut c = [[unsafe { _mm512_setzero_ps() }; NV]; MR];
        if let Some((src, ld)) = io.src {
            for (i, ci) in c.iter_mut().enumerate() {
                for (v, cv) in ci.iter_mut().enumerate() {
                    // SAFETY: row `i < MR` of `src` holds `16 * NV` values
                    // (the contract) and `v < NV`: 16 values in bounds.
                    *cv = unsafe { _mm512_loadu_ps(src.add(i * ld + 16 * v)) };
                }
            }
        }
        for p in 0..k {
            // SAFETY: `p < k`: row `p` of `b` (`16 * NV` values from
            // `p * ldb`) and term `p` of `a`'s rows `i < MR` (at
            // `p * ks + i * rs`) lie in the slices (the contract).
            unsafe {
                let brow = bp.add(p * ldb);
                let mut bv = [_mm512_setzero_ps(); NV];
                for (v, x) in bv.iter_mut().enumerate() {
                    *x = _mm512_loadu_ps(brow.add(16 * v));
                }
                let arow = ap.add(p * ks);
                for (i, ci) in c.iter_mut().enumerate() {
                    let ai = _mm512_set1_ps(*arow.add(i * rs));
                    for (cv, x) in ci.iter_mut().zip(&bv) {
                        *cv = _mm512_fmadd_ps(ai, *x, *cv);
                    }
                }
            }
        }
        // One loop per epilogue (not a match per value): small bodies are
        // unrolled, so the sums stay in registers through the k loop.
        let (dst, ld) = io.dst;
        // SAFETY: AVX-512F (the contract); registers only.
        let zero = unsafe { _mm512_setzero_ps() };
        // SAFETY: called below with `i < MR` and `v < NV` only; row `i` of
        // `dst` holds `16 * NV` values, `ld` apart (the contract).
        let out = |i: usize, v: usize, y: __m512| unsafe {
            _mm512_storeu_ps(dst.add(i * ld + 16 * v), y)
        };
        match io.epilogue {
            SimdEpilogue::Store => {
                for (i, ci) in c.iter().enumerate() {
                    for (v, &x) in ci.iter().enumerate() {
                        out(i, v, x);
                    }
                }
            }
            SimdEpilogue::Bias { bias, relu } => {
                let bias: [__m512; NV] =
                    // SAFETY: `v < NV`; the bias holds `16 * NV` values (the contract).
                    core::array::from_fn(|v| unsafe { _mm512_loadu_ps(bias.add(16 * v)) });
                for (i, ci) in c.iter().enumerate() {
                    for (v, &x) in ci.iter().enumerate() {
                        // SAFETY: AVX-512F (the contract); registers only.
                        let t = unsafe { _mm512_add_ps(x, bias[v]) };
                        out(
                            i,
                            v,
                            if relu {
                                // SAFETY: AVX-512F (the contract); registers only.
                                unsafe { _mm512_max_ps(t, zero) }
                            } else {
                                t
                            },
                        );
                    }
                }
            }
            SimdEpilogue::Gate { gate, ld: lg } => {
                for (i, ci) in c.iter().enumerate() {
                    for (v, &x) in ci.iter().enumerate() {
                        // SAFETY: row `i < MR` of the gate holds `16 * NV`
                        // values, `lg` apart (the contract), and `v < NV`.
                        unsafe {
                            let g = _mm512_loadu_ps(gate.add(i * lg + 16 * v));
                            let live = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(g, zero);
                            out(i, v, _mm512_maskz_mov_ps(live, x));
                        }
                    }
                }
            }
        }
    }

    /// One tile through `io`: all `NR` columns (`wide`) or the first 16 (a
    /// narrow output layer). A packed panel's strides `(1, MR)` are made
    /// constants, so its broadcasts are constant offsets.
    ///
    /// # Safety
    /// As [`body_avx512`] with `NV = 2` (`wide`) or `NV = 1`.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn tile_avx512(
        k: usize,
        a: &[f32],
        strides: (usize, usize),
        (b, ldb): (&[f32], usize),
        io: TileIo,
        wide: bool,
    ) {
        let packed = strides == (1, MR);
        // SAFETY: this function's contract is `body_avx512`'s, with `NV = 2`
        // where `wide` and 1 otherwise, as each arm calls it.
        unsafe {
            match (packed, wide) {
                (true, true) => body_avx512::<2>(k, a, (1, MR), b, ldb, io),
                (true, false) => body_avx512::<1>(k, a, (1, MR), b, ldb, io),
                (false, true) => body_avx512::<2>(k, a, strides, b, ldb, io),
                (false, false) => body_avx512::<1>(k, a, strides, b, ldb, io),
            }
        }
    }

    /// [`super::tile_portable`] on AVX2 as 6 x 16 sub-tiles of 12 ymm
    /// accumulators, the first `halves` 16 columns (1 or 2) of the tile,
    /// each sub-tile starting from `io.src` and leaving through the epilogue
    /// in registers, to `io.dst` (C itself, or the stack buffer).
    ///
    /// # Safety
    /// The CPU has AVX2 and FMA; bounds as [`body_avx512`] with `NV = halves`.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn tile_avx2(
        k: usize,
        a: &[f32],
        (rs, ks): (usize, usize),
        (b, ldb): (&[f32], usize),
        io: TileIo,
        halves: usize,
    ) {
        const H: usize = MR / 2;
        let (ap, bp) = (a.as_ptr(), b.as_ptr());
        let (dst, ld) = io.dst;
        let zero = _mm256_setzero_ps();
        for ih in 0..2 {
            for jh in 0..halves.min(NR / 16) {
                let mut c = [[zero; 2]; H];
                if let Some((src, lds)) = io.src {
                    for (i, ci) in c.iter_mut().enumerate() {
                        // SAFETY: row `ih * H + i < MR` of `src` holds
                        // `16 * halves` values (the contract); columns
                        // `jh * 16 .. + 16 <= 16 * halves`.
                        unsafe {
                            let o = src.add((ih * H + i) * lds + jh * 16);
                            ci[0] = _mm256_loadu_ps(o);
                            ci[1] = _mm256_loadu_ps(o.add(8));
                        }
                    }
                }
                for p in 0..k {
                    // SAFETY: `p < k`: 16 values of row `p` of `b` from
                    // column `jh * 16`, and term `p` of `a`'s rows
                    // `ih * H + i < MR`, lie in the slices (the contract).
                    unsafe {
                        let brow = bp.add(p * ldb + jh * 16);
                        let b0 = _mm256_loadu_ps(brow);
                        let b1 = _mm256_loadu_ps(brow.add(8));
                        let arow = ap.add(p * ks + ih * H * rs);
                        for (i, ci) in c.iter_mut().enumerate() {
                            let ai = _mm256_set1_ps(*arow.add(i * rs));
                            ci[0] = _mm256_fmadd_ps(ai, b0, ci[0]);
                            ci[1] = _mm256_fmadd_ps(ai, b1, ci[1]);
                        }
                    }
                }
                // SAFETY: called below with `i < H` and `v < 2` only: row
                // `ih * H + i < MR` of `dst` holds `16 * halves` values (the
                // contract).
                let out = |i: usize, v: usize, y: __m256| unsafe {
                    _mm256_storeu_ps(dst.add((ih * H + i) * ld + jh * 16 + 8 * v), y)
                };
                // One loop per epilogue, as in `body_avx512`.
                match io.epilogue {
                    SimdEpilogue::Store => {
                        for (i, ci) in c.iter().enumerate() {
                            for (v, &x) in ci.iter().enumerate() {
                                out(i, v, x);
                            }
                        }
                    }
                    SimdEpilogue::Bias { bias, relu } => {
                        // SAFETY: the bias holds `16 * halves` values (the contract).
                        let bias: [__m256; 2] = core::array::from_fn(|v| unsafe {
                            _mm256_loadu_ps(bias.add(jh * 16 + 8 * v))
                        });
                        for (i, ci) in c.iter().enumerate() {
                            for (v, &x) in ci.iter().enumerate() {
                                let t = _mm256_add_ps(x, bias[v]);
                                // `vmaxps` returns its second operand for NaN
                                // and equal zeros: `t > 0 ? t : +0`.
                                out(i, v, if relu { _mm256_max_ps(t, zero) } else { t });
                            }
                        }
                    }
                    SimdEpilogue::Gate { gate, ld: lg } => {
                        for (i, ci) in c.iter().enumerate() {
                            for (v, &x) in ci.iter().enumerate() {
                                // SAFETY: row `ih * H + i < MR` of the gate
                                // holds `16 * halves` values, `lg` apart (the
                                // contract).
                                let g = unsafe {
                                    _mm256_loadu_ps(gate.add((ih * H + i) * lg + jh * 16 + 8 * v))
                                };
                                // All ones where `g > 0` (false for NaN): `x`, else +0.
                                let live = _mm256_cmp_ps::<_CMP_GT_OQ>(g, zero);
                                out(i, v, _mm256_and_ps(live, x));
                            }
                        }
                    }
                }
            }
        }
    }
}

/// The aarch64 kernel.
#[cfg(target_arch = "aarch64")]
mod neon {
    use super::{MR, NR};
    use core::arch::aarch64::*;

    /// [`super::tile_portable`] as `MR x 8` sub-tiles of 24 q-register
    /// accumulators (of NEON's 32), as many column eighths of the tile as
    /// `cols` needs; a packed panel's strides `(1, MR)` are made constants.
    ///
    /// # Safety
    /// The CPU has NEON; `a` holds rows `0..MR` and terms `0..k` at
    /// `i * rs + p * ks`; `b` holds rows `0..k` of `NR` values, `ldb` apart.
    #[target_feature(enable = "neon")]
    pub(super) unsafe fn tile_neon(
        k: usize,
        a: &[f32],
        strides: (usize, usize),
        (b, ldb): (&[f32], usize),
        acc: &mut [f32; MR * NR],
        cols: usize,
        zero: bool,
    ) {
        // SAFETY: this function's contract is `body`'s.
        unsafe {
            if strides == (1, MR) {
                body(k, a, (1, MR), (b, ldb), acc, cols, zero)
            } else {
                body(k, a, strides, (b, ldb), acc, cols, zero)
            }
        }
    }

    /// # Safety
    /// As [`tile_neon`].
    #[inline(always)]
    unsafe fn body(
        k: usize,
        a: &[f32],
        (rs, ks): (usize, usize),
        (b, ldb): (&[f32], usize),
        acc: &mut [f32; MR * NR],
        cols: usize,
        zero: bool,
    ) {
        let (ap, bp, out) = (a.as_ptr(), b.as_ptr(), acc.as_mut_ptr());
        for jq in 0..cols.div_ceil(8) {
            // SAFETY: the CPU has NEON (the contract); registers only.
            let mut c = [[unsafe { vdupq_n_f32(0.0) }; 2]; MR];
            for (i, ci) in c.iter_mut().enumerate().filter(|_| !zero) {
                // SAFETY: `acc` holds `MR * NR` values; row `i < MR`,
                // columns `jq * 8 .. + 8 <= NR`.
                unsafe {
                    let o = out.add(i * NR + jq * 8);
                    ci[0] = vld1q_f32(o);
                    ci[1] = vld1q_f32(o.add(4));
                }
            }
            for p in 0..k {
                // SAFETY: `p < k`: 8 values of row `p` of `b` from column
                // `jq * 8 < NR`, and term `p` of `a`'s rows `i < MR`, lie in
                // the slices (the contract).
                unsafe {
                    let brow = bp.add(p * ldb + jq * 8);
                    let b0 = vld1q_f32(brow);
                    let b1 = vld1q_f32(brow.add(4));
                    let arow = ap.add(p * ks);
                    for (i, ci) in c.iter_mut().enumerate() {
                        let ai = *arow.add(i * rs);
                        // ci + b * ai, one rounding: `ai.mul_add(b, ci)`.
                        ci[0] = vfmaq_n_f32(ci[0], b0, ai);
                        ci[1] = vfmaq_n_f32(ci[1], b1, ai);
                    }
                }
            }
            for (i, ci) in c.iter().enumerate() {
                // SAFETY: as the loads from `acc` above.
                unsafe {
                    let o = out.add(i * NR + jq * 8);
                    vst1q_f32(o, ci[0]);
                    vst1q_f32(o.add(4), ci[1]);
                }
            }
        }
    }
}

#[inline(always)]
fn tile(
    isa: Isa,
    k: usize,
    a: APanel<'_>,
    (b, ldb): (&[f32], usize),
    acc: &mut [f32; MR * NR],
    cols: usize,
    zero: bool,
) {
    assert!(cols <= NR && (k == 0 || a.data.len() > (MR - 1) * a.rs + (k - 1) * a.ks));
    assert!(k == 0 || b.len() >= (k - 1) * ldb + NR);
    #[cfg(target_arch = "x86_64")]
    {
        let strides = (a.rs, a.ks);
        match isa {
            Isa::Avx512 => {
                let io = x86::TileIo::buffer(acc, zero);
                // SAFETY: `run` checked `isa.available()`; the bounds are
                // asserted above, and `acc` holds a whole tile.
                return unsafe { x86::tile_avx512(k, a.data, strides, (b, ldb), io, cols > 16) };
            }
            Isa::Avx2 => {
                let io = x86::TileIo::buffer(acc, zero);
                // SAFETY: as for AVX-512 (AVX2 and FMA checked by `run`).
                return unsafe {
                    x86::tile_avx2(k, a.data, strides, (b, ldb), io, cols.div_ceil(16))
                };
            }
            Isa::Portable | Isa::Neon => {}
        }
    }
    #[cfg(target_arch = "aarch64")]
    if isa == Isa::Neon {
        // SAFETY: `run` checked `isa.available()`; bounds asserted above.
        return unsafe { neon::tile_neon(k, a.data, (a.rs, a.ks), (b, ldb), acc, cols, zero) };
    }
    let _ = isa;
    tile_portable(k, a, b, ldb, acc, cols, zero);
}

/// One work item: output rows `r0..r0 + rows` of one product.
struct Item<'s, 'a> {
    a: MatRef<'a>,
    /// B's packed panels.
    b: &'s [f32],
    k: usize,
    n: usize,
    r0: usize,
    rows: usize,
    c: &'s mut [f32],
    epilogue: Epilogue<'a>,
}

impl Item<'_, '_> {
    /// Runs the item; its packing, zeroing and epilogue loops are compiled
    /// for `isa` too (they change no bit: element-wise f32 operations).
    fn run(self, isa: Isa, packed: &mut Vec<f32>) {
        #[cfg(target_arch = "x86_64")]
        match isa {
            // SAFETY: `run` (the module's) checked `isa.available()`.
            Isa::Avx512 => return unsafe { self.run_avx512(packed) },
            // SAFETY: as above.
            Isa::Avx2 => return unsafe { self.run_avx2(packed) },
            Isa::Portable | Isa::Neon => {}
        }
        #[cfg(target_arch = "aarch64")]
        if isa == Isa::Neon {
            // SAFETY: `run` (the module's) checked `isa.available()`.
            return unsafe { self.run_neon(packed) };
        }
        self.run_on(Isa::Portable, packed)
    }

    #[cfg(target_arch = "aarch64")]
    #[target_feature(enable = "neon")]
    unsafe fn run_neon(self, packed: &mut Vec<f32>) {
        self.run_on(Isa::Neon, packed)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn run_avx512(self, packed: &mut Vec<f32>) {
        self.run_on(Isa::Avx512, packed)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn run_avx2(self, packed: &mut Vec<f32>) {
        self.run_on(Isa::Avx2, packed)
    }

    #[inline(always)]
    fn run_on(self, isa: Isa, packed: &mut Vec<f32>) {
        let (k, n, a) = (self.k, self.n, self.a);
        let mut acc = [0.0f32; MR * NR];
        // Long sums (a weight gradient's k is the minibatch) run in blocks of
        // KC terms (see the module's doc).
        let blocks = k.div_ceil(KC).max(1);
        let panels = self.rows.div_ceil(MR);
        for kb in 0..blocks {
            let (k0, kn) = (kb * KC, KC.min(k - kb * KC));
            // Partial sums are parked in C as they are; the epilogue comes last.
            let epilogue = if kb + 1 == blocks {
                self.epilogue
            } else {
                Epilogue::Store
            };
            // Whole panels of A are read in place: packing them cost more
            // than the strided broadcasts (measured: 10-20% of a forward,
            // input-gradient or weight-gradient product on AVX-512). Only a
            // last panel of fewer than `MR` rows is packed, zero-padded, so
            // that the kernels' `MR` rows stay in bounds.
            let whole = self.rows / MR;
            if whole < panels {
                packed.resize(kn * MR, 0.0);
                let rows = self.rows - whole * MR;
                pack_a(
                    &a,
                    self.r0 + whole * MR,
                    rows,
                    k0,
                    kn,
                    &mut packed[..kn * MR],
                );
            }
            // B panel outer (it stays in L1 across the item's A panels),
            // A panels (read where they lie, through A's strides) inner.
            for q in 0..n.div_ceil(NR) {
                let cols = NR.min(n - q * NR);
                let (bq, ldb) = (&self.b[q * k * NR + k0 * NR..(q + 1) * k * NR], NR);
                for p in 0..panels {
                    let rows = MR.min(self.rows - p * MR);
                    let first = self.r0 + p * MR;
                    let panel = if p < whole {
                        APanel {
                            data: &a.data[first * a.rs + k0 * a.cs..],
                            rs: a.rs,
                            ks: a.cs,
                        }
                    } else {
                        APanel::packed(&packed[..kn * MR])
                    };
                    if rows == MR && cols == NR {
                        let at = p * MR * n + q * NR;
                        let tile = DirectTile {
                            c: &mut self.c[at..],
                            ldc: n,
                            gate_at: (self.r0 + p * MR) * n + q * NR,
                            col: q * NR,
                            resume: kb > 0,
                        };
                        if tile.run(isa, kn, panel, (bq, ldb), epilogue) {
                            continue;
                        }
                    }
                    if kb > 0 {
                        for i in 0..rows {
                            let at = (p * MR + i) * n + q * NR;
                            acc[i * NR..i * NR + cols].copy_from_slice(&self.c[at..at + cols]);
                        }
                    }
                    tile(isa, kn, panel, (bq, ldb), &mut acc, cols, kb == 0);
                    for i in 0..rows {
                        let r = p * MR + i; // row within the item
                        let at = r * n + q * NR;
                        epilogue.apply(
                            &acc[i * NR..i * NR + cols],
                            &mut self.c[at..at + cols],
                            (self.r0 + r) * n + q * NR,
                            q * NR,
                        );
                    }
                }
            }
        }
    }
}

/// A full `MR x NR` tile of C: `c` from its first value, rows `ldc` apart.
#[cfg_attr(
    not(target_arch = "x86_64"),
    expect(dead_code, reason = "only the x86 kernels write C directly")
)]
struct DirectTile<'c> {
    c: &'c mut [f32],
    ldc: usize,
    /// Index of the tile's first value in the whole of C (where a gate is read).
    gate_at: usize,
    /// The tile's first column (where a bias is read).
    col: usize,
    /// Continue the partial sums parked in the tile.
    resume: bool,
}

impl DirectTile<'_> {
    /// Runs the tile with the SIMD kernel that writes C itself, the
    /// epilogue applied in registers; false (nothing done) where `isa` has no
    /// such kernel.
    #[inline(always)]
    fn run(
        self,
        isa: Isa,
        k: usize,
        a: APanel<'_>,
        b: (&[f32], usize),
        epilogue: Epilogue<'_>,
    ) -> bool {
        #[cfg(target_arch = "x86_64")]
        if isa == Isa::Avx512 || isa == Isa::Avx2 {
            use x86::{SimdEpilogue, TileIo};
            let (ld, span) = (self.ldc, (MR - 1) * self.ldc + NR);
            assert!(self.c.len() >= span);
            assert!(k == 0 || a.data.len() > (MR - 1) * a.rs + (k - 1) * a.ks);
            assert!(k == 0 || b.0.len() >= (k - 1) * b.1 + NR);
            let epilogue = match epilogue {
                Epilogue::Store => SimdEpilogue::Store,
                Epilogue::Bias { bias, relu } => SimdEpilogue::Bias {
                    bias: bias[self.col..self.col + NR].as_ptr(),
                    relu,
                },
                Epilogue::ReluGate { gate } => SimdEpilogue::Gate {
                    gate: gate[self.gate_at..self.gate_at + span].as_ptr(),
                    ld,
                },
            };
            let dst = self.c.as_mut_ptr();
            let io = TileIo {
                src: self.resume.then_some((dst as *const f32, ld)),
                dst: (dst, ld),
                epilogue,
            };
            // SAFETY: `run` (the module's) checked `isa.available()`; every
            // pointer's `MR` rows are in bounds by the asserts above.
            unsafe {
                if isa == Isa::Avx512 {
                    x86::tile_avx512(k, a.data, (a.rs, a.ks), b, io, true)
                } else {
                    x86::tile_avx2(k, a.data, (a.rs, a.ks), b, io, NR / 16)
                }
            };
            return true;
        }
        let _ = (isa, k, a, b, epilogue, self);
        false
    }
}

impl Epilogue<'_> {
    /// Writes one tile row's sums to `out`: output element `at` of C, column `col`.
    #[inline(always)]
    fn apply(&self, sums: &[f32], out: &mut [f32], at: usize, col: usize) {
        match *self {
            Epilogue::Store => out.copy_from_slice(sums),
            Epilogue::Bias { bias, relu } => {
                let bias = &bias[col..col + out.len()];
                for ((o, &s), &bj) in out.iter_mut().zip(sums).zip(bias) {
                    let v = s + bj;
                    // `v > 0 ? v : 0` (NaN and -0 to +0), as the runtime's ReLU.
                    *o = if !relu || v > 0.0 { v } else { 0.0 };
                }
            }
            Epilogue::ReluGate { gate } => {
                let g = &gate[at..at + out.len()];
                for ((o, &s), &gj) in out.iter_mut().zip(sums).zip(g) {
                    *o = if gj > 0.0 { s } else { 0.0 };
                }
            }
        }
    }
}

thread_local! {
    /// Each worker's packed A panel.
    static PACKED_A: std::cell::RefCell<Vec<f32>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Packed-B buffers, kept between calls so that packing never faults in fresh pages.
static PACKED_B: std::sync::Mutex<Vec<Vec<f32>>> = std::sync::Mutex::new(Vec::new());

/// Runs independent products in one parallel region (the current rayon
/// pool), as blocks of output rows. Same bits for every `isa` and thread
/// count. Timed by [`profile`] when it is on.
///
/// # Panics
/// Where this CPU lacks `isa`: callers choose it with [`Isa::detect`] or
/// [`Isa::check`] (as the trainer's `Fused::with_isa` does).
pub fn run(isa: Isa, products: Vec<Gemm<'_>>) {
    let timed = profile::enabled().then(|| {
        let shapes = products.iter().map(|g| g.shape()).collect::<Vec<_>>();
        (shapes, std::time::Instant::now())
    });
    run_products(isa, products);
    if let Some((shapes, start)) = timed {
        profile::record(shapes, start.elapsed().as_secs_f64());
    }
}

impl Gemm<'_> {
    fn shape(&self) -> profile::Shape {
        profile::Shape {
            m: self.a.rows,
            k: self.a.cols,
            n: self.b.cols,
            epilogue: match self.epilogue {
                Epilogue::Store => "store",
                Epilogue::Bias { .. } => "bias",
                Epilogue::ReluGate { .. } => "gate",
            },
        }
    }
}

/// [`run`], untimed.
///
/// Longer than most functions on purpose: packing, splitting into items and
/// the one parallel region are the scheduling of every product, and reading
/// them in one place is what shows that threads split by output rows only.
fn run_products(isa: Isa, products: Vec<Gemm<'_>>) {
    assert!(isa.available(), "gemm: {}", UnavailableIsa(isa));
    let spare = || {
        PACKED_B
            .lock()
            .map_or_else(|_| Vec::new(), |mut v| v.pop().unwrap_or_default())
    };
    let mut bufs: Vec<Vec<f32>> = products.iter().map(|_| spare()).collect();
    let mut products = products;

    // Pack every B, panel by panel, in parallel.
    let mut panels = Vec::new();
    for (g, buf) in products.iter().zip(bufs.iter_mut()) {
        assert_eq!(g.a.cols, g.b.rows, "inner dimensions differ");
        let (m, n, k) = (g.a.rows, g.b.cols, g.b.rows);
        assert!(g.c.len() >= m * n, "output too short");
        match g.epilogue {
            Epilogue::Bias { bias, .. } => assert!(bias.len() >= n, "bias too short"),
            Epilogue::ReluGate { gate } => assert!(gate.len() >= m * n, "gate too short"),
            Epilogue::Store => {}
        }
        if k * n == 0 {
            continue;
        }
        let dst = aligned(buf, n.div_ceil(NR) * k * NR);
        panels.extend(dst.chunks_mut(k * NR).enumerate().map(|(q, d)| (g.b, q, d)));
    }
    panels
        .into_par_iter()
        .for_each(|(b, q, dst)| pack_b_panel(&b, q, dst));
    // Split every output into row blocks (disjoint mutable slices).
    let mut items = Vec::new();
    for (g, buf) in products.iter_mut().zip(&bufs) {
        let (m, n, k) = (g.a.rows, g.b.cols, g.a.cols);
        if m * n == 0 {
            continue;
        }
        let off = align_offset(buf);
        let b = &buf[off..off + n.div_ceil(NR) * k * NR];
        for (blk, c) in g.c[..m * n].chunks_mut(ROW_BLOCK * n).enumerate() {
            items.push(Item {
                a: g.a,
                b,
                k,
                n,
                r0: blk * ROW_BLOCK,
                rows: c.len() / n,
                c,
                epilogue: g.epilogue,
            });
        }
    }
    items.into_par_iter().for_each(|item| {
        PACKED_A.with(|a| item.run(isa, &mut a.borrow_mut()));
    });
    if let Ok(mut spare) = PACKED_B.lock() {
        spare.extend(bufs);
    }
}

/// Runs `f` compiled for AVX-512 where the CPU has it (the closure is
/// inlined into a function with the feature enabled), else as it is: for
/// element-wise loops, whose bits the vector width does not change.
#[inline(always)]
pub fn widest<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if Isa::Avx512.available() {
        #[target_feature(enable = "avx512f")]
        unsafe fn avx512<R>(f: impl FnOnce() -> R) -> R {
            f()
        }
        // SAFETY: the CPU has AVX-512F.
        return unsafe { avx512(f) };
    }
    f()
}

/// `out[j] = sum_i m[i][j]` for a row-major `rows x cols` matrix, rows added
/// in order from +0: blocks of columns in parallel (the current rayon pool),
/// each vectorized across its columns, so neither changes a bit.
pub fn column_sums(m: &[f32], rows: usize, cols: usize, out: &mut [f32]) {
    const BLOCK: usize = 64;
    out[..cols]
        .par_chunks_mut(BLOCK)
        .enumerate()
        .for_each(|(b, out)| widest(|| column_block_sums(m, rows, cols, b * BLOCK, out)));
}

/// [`column_sums`] of columns `c0..c0 + out.len()`.
#[inline(always)]
fn column_block_sums(m: &[f32], rows: usize, cols: usize, c0: usize, out: &mut [f32]) {
    out.fill(0.0);
    for r in 0..rows {
        let row = &m[r * cols + c0..r * cols + c0 + out.len()];
        for (o, &x) in out.iter_mut().zip(row) {
            *o += x;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The instruction sets this CPU has, asked of the CPU rather than of
    /// [`Isa::available`]; the others are named as not compared.
    fn on_this_cpu(test: &str) -> Vec<Isa> {
        let has = |isa: Isa| match isa {
            Isa::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => is_x86_feature_detected!("avx512f"),
            #[cfg(target_arch = "aarch64")]
            Isa::Neon => std::arch::is_aarch64_feature_detected!("neon"),
            #[allow(unreachable_patterns)]
            _ => false,
        };
        let (ran, absent): (Vec<Isa>, Vec<Isa>) = Isa::ALL.into_iter().partition(|&i| has(i));
        for &isa in &absent {
            assert_eq!(isa.check(), Err(UnavailableIsa(isa)), "{isa:?} not refused");
        }
        println!("{test}: compared {ran:?}; not on this CPU, not compared: {absent:?}");
        ran
    }

    #[test]
    fn a_product_on_an_absent_instruction_set_panics_rather_than_runs_another() {
        let Some(&absent) = Isa::ALL.iter().find(|i| !i.available()) else {
            println!("this CPU has every instruction set: nothing to refuse");
            return;
        };
        let mut c = [0.0f32; 1];
        let refused = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            run(
                absent,
                vec![Gemm {
                    a: MatRef::new(&[1.0], 1, 1),
                    b: MatRef::new(&[1.0], 1, 1),
                    c: &mut c,
                    epilogue: Epilogue::Store,
                }],
            )
        }));
        assert!(refused.is_err(), "{absent:?} ran on a CPU without it");
        assert_eq!(c, [0.0], "nothing was computed");
    }

    /// SplitMix64's finalizer.
    fn mix(mut z: u64) -> u64 {
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    fn pseudo(n: usize, seed: u64) -> Vec<f32> {
        (0..n)
            .map(|i| {
                let z = mix(seed ^ (i as u64).wrapping_mul(0x9e37_79b9));
                (z >> 40) as f32 / 8_388_608.0 - 1.0
            })
            .collect()
    }

    /// The definition, in f64 for the tolerance and in f32 FMA order for the bits.
    fn naive(a: &MatRef<'_>, b: &MatRef<'_>) -> Vec<f32> {
        let mut c = vec![0.0f32; a.rows * b.cols];
        for i in 0..a.rows {
            for j in 0..b.cols {
                let mut acc = 0.0f32;
                for k in 0..a.cols {
                    acc = a.at(i, k).mul_add(b.at(k, j), acc);
                }
                c[i * b.cols + j] = acc;
            }
        }
        c
    }

    #[test]
    fn every_isa_and_shape_gives_the_fma_sequence_bits() {
        let shapes = [
            (1, 1, 1),
            (13, 7, 33),
            (50, 64, 3),
            (97, 5, 70),
            (48, 40, 64),
            // Longer than KC: partial sums parked in C and reloaded.
            (29, 600, 70),
            (13, 2 * KC + 1, 3),
            // Whole tiles only: every A panel read in place, C written
            // directly (and, beyond KC, resumed from C).
            (48, 40, 32),
            (48, 300, 32),
            // Panels read in place and a packed edge panel, several column
            // panels, beyond KC.
            (61, 300, 100),
        ];
        for isa in on_this_cpu("products") {
            for &(m, k, n) in &shapes {
                for trans in [false, true] {
                    let ad = pseudo(m * k, 1);
                    let bd = pseudo(k * n, 2);
                    let a = if trans {
                        MatRef::new(&ad, k, m).t()
                    } else {
                        MatRef::new(&ad, m, k)
                    };
                    let b = MatRef::new(&bd, k, n);
                    let want = naive(&a, &b);
                    let mut c = vec![f32::NAN; m * n];
                    run(
                        isa,
                        vec![Gemm {
                            a,
                            b,
                            c: &mut c,
                            epilogue: Epilogue::Store,
                        }],
                    );
                    let same = c.iter().zip(&want).all(|(x, y)| x.to_bits() == y.to_bits());
                    assert!(same, "{isa:?} {m}x{k}x{n} trans={trans}");
                }
            }
        }
    }

    /// Bias, ReLU and gate give the scalar definitions' bits on every
    /// kernel: full tiles (the epilogue in registers, after parked partial
    /// sums when k > KC) and edge tiles; NaN sums, zero and NaN gates included.
    #[test]
    fn epilogues() {
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for isa in on_this_cpu("epilogues") {
            for &(m, k, n) in &[(5, 3, 4), (50, 300, 70), (24, 40, 64), (48, 300, 32)] {
                let mut ad = pseudo(m * k, 3);
                ad[0] = f32::NAN; // row 0's sums are NaN
                let bd = pseudo(k * n, 4);
                let bias = pseudo(n, 5);
                let mut gate = pseudo(m * n, 6);
                gate[1] = 0.0;
                gate[2] = -0.0;
                gate[3] = f32::NAN;
                let (a, b) = (MatRef::new(&ad, m, k), MatRef::new(&bd, k, n));
                let plain = naive(&a, &b);
                for relu in [true, false] {
                    let mut c1 = vec![f32::NAN; m * n];
                    let mut c2 = vec![f32::NAN; m * n];
                    run(
                        isa,
                        vec![
                            Gemm {
                                a,
                                b,
                                c: &mut c1,
                                epilogue: Epilogue::Bias { bias: &bias, relu },
                            },
                            Gemm {
                                a,
                                b,
                                c: &mut c2,
                                epilogue: Epilogue::ReluGate { gate: &gate },
                            },
                        ],
                    );
                    let want1: Vec<f32> = (0..m * n)
                        .map(|i| {
                            let v = plain[i] + bias[i % n];
                            if !relu || v > 0.0 { v } else { 0.0 }
                        })
                        .collect();
                    let want2: Vec<f32> = (0..m * n)
                        .map(|i| if gate[i] > 0.0 { plain[i] } else { 0.0 })
                        .collect();
                    let case = format!("{isa:?} {m}x{k}x{n} relu={relu}");
                    assert_eq!(bits(&c1), bits(&want1), "bias: {case}");
                    assert_eq!(bits(&c2), bits(&want2), "gate: {case}");
                }
            }
        }
        for (m, n) in [(5, 4), (777, 200)] {
            let plain = pseudo(m * n, 7);
            let mut sums = vec![f32::NAN; n];
            column_sums(&plain, m, n, &mut sums);
            for (j, s) in sums.iter().enumerate() {
                let want: f32 = (0..m).fold(0.0, |acc, i| acc + plain[i * n + j]);
                assert_eq!(s.to_bits(), want.to_bits(), "{m}x{n} column {j}");
            }
        }
    }

    #[test]
    fn thread_count_does_not_change_bits() {
        let (m, k, n) = (200, 70, 96);
        let ad = pseudo(m * k, 7);
        let bd = pseudo(k * n, 8);
        let product = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut c = vec![0.0f32; m * n];
            pool.install(|| {
                run(
                    Isa::detect(),
                    vec![Gemm {
                        a: MatRef::new(&ad, m, k),
                        b: MatRef::new(&bd, k, n),
                        c: &mut c,
                        epilogue: Epilogue::Store,
                    }],
                )
            });
            c
        };
        let one = product(1);
        for t in [2, 3, 5] {
            assert!(
                one.iter()
                    .zip(product(t))
                    .all(|(a, b)| a.to_bits() == b.to_bits())
            );
        }
    }
}

//! The packet kernel's SIMD paths and their run-time choice: the one module
//! of the workspace that may use `unsafe` (x86-64 intrinsics).
//!
//! [`Simd`] names a path; [`Simd::active`] is the process's, chosen once:
//! the widest this CPU has (AVX-512 with its `dq`, `bw`, `vl` and `vbmi` parts,
//! else AVX2, else the portable scalar form), or the one named by the
//! environment variable `OCTANT_SIMD` (`scalar`, `avx2`, `avx512`) where
//! the CPU has it. Every path runs the same kernel (`packet.rs`, generic
//! over [`Wide`]) and gives the same bits: the vector operations are exact
//! integer operations on the values the portable form computes.
//!
//! Why `core::arch` and not a SIMD crate: the kernel needs 64-bit lanes
//! with a signed 32x32 -> 64 product, 64-bit arithmetic shifts, byte
//! gathers (AVX2) or byte permutes (AVX-512 VBMI), a byte pack and a
//! prefetch, which map one to one onto intrinsics; each backend is one
//! `impl Wide` of a few dozen one-line methods, every intrinsic call behind
//! its path's CPU check.
//!
//! Soundness rests on one rule, local to this module: a value of [`Avx2`]
//! or [`Avx512`] exists only inside the `#[target_feature]` function of its
//! path, which is called only after `is_x86_feature_detected!` has found
//! that path's features ([`Simd::available`]). Their methods are
//! `#[inline(always)]`, so they compile into that function with its
//! features.

use std::sync::OnceLock;

use octree_core::Tree;

use super::packet::{Lanes, Portable, Wide, packets as kernel};
use crate::ray::{IndexRay, RayError};
use crate::{Hit, Stats};

/// A path of the packet kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Simd {
    /// One lane after another, on any CPU.
    Scalar,
    /// Eight lanes in two 256-bit registers (x86-64 AVX2).
    Avx2,
    /// Sixteen lanes in two 512-bit registers (x86-64 AVX-512 F, DQ, BW, VL
    /// and VBMI, whose byte permute replaces the projection tables'
    /// gathers).
    Avx512,
}

impl Simd {
    /// Every path, narrowest first.
    pub const ALL: [Simd; 3] = [Simd::Scalar, Simd::Avx2, Simd::Avx512];

    /// The rays one packet of the path takes: 16 for AVX-512 (two
    /// registers of eight, measured faster than one: `docs/BENCHMARKS.md`),
    /// 8 for the others.
    pub fn lanes(self) -> usize {
        match self {
            Simd::Avx512 => 16,
            Simd::Scalar | Simd::Avx2 => 8,
        }
    }

    /// The name `OCTANT_SIMD` and the statistics use.
    pub fn name(self) -> &'static str {
        match self {
            Simd::Scalar => "scalar",
            Simd::Avx2 => "avx2",
            Simd::Avx512 => "avx512",
        }
    }

    /// The path named `s` (`scalar`, `avx2`, `avx512`).
    pub fn parse(s: &str) -> Option<Simd> {
        Simd::ALL.into_iter().find(|p| p.name() == s)
    }

    /// Whether this CPU runs the path.
    pub fn available(self) -> bool {
        match self {
            Simd::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            Simd::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Simd::Avx512 => {
                std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512vbmi")
                    && std::arch::is_x86_feature_detected!("avx512dq")
                    && std::arch::is_x86_feature_detected!("avx512bw")
                    && std::arch::is_x86_feature_detected!("avx512vl")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The widest path this CPU runs.
    pub fn detected() -> Simd {
        Simd::ALL
            .into_iter()
            .rev()
            .find(|p| p.available())
            .unwrap_or(Simd::Scalar)
    }

    /// The process's path, chosen on first use: `OCTANT_SIMD` when it names
    /// a path this CPU runs, else [`Simd::detected`]. See
    /// [`Simd::choice`] for what a bad `OCTANT_SIMD` becomes.
    pub fn active() -> Simd {
        static ACTIVE: OnceLock<Simd> = OnceLock::new();
        *ACTIVE.get_or_init(|| Simd::choice(std::env::var("OCTANT_SIMD").ok().as_deref()).0)
    }

    /// The path for a value of `OCTANT_SIMD` (`None`: unset), and why when
    /// the value is not taken: an unknown name or a path this CPU lacks
    /// gives [`Simd::detected`] and the reason, for callers to print.
    pub fn choice(var: Option<&str>) -> (Simd, Option<String>) {
        let Some(v) = var.map(str::trim).filter(|v| !v.is_empty()) else {
            return (Simd::detected(), None);
        };
        match Simd::parse(v) {
            Some(p) if p.available() => (p, None),
            Some(p) => (
                Simd::detected(),
                Some(format!(
                    "OCTANT_SIMD={v}: this CPU lacks {}; using {}",
                    p.name(),
                    Simd::detected().name()
                )),
            ),
            None => (
                Simd::detected(),
                Some(format!(
                    "OCTANT_SIMD={v}: not a path (scalar, avx2, avx512); using {}",
                    Simd::detected().name()
                )),
            ),
        }
    }
}

/// [`crate::fan::fan`] on path `simd`: the portable lanes, compiled with the
/// path's instructions.
pub(crate) fn fan_on(
    simd: Simd,
    eye: [f64; 3],
    scale: f64,
    dirs: &[[f64; 3]],
    units: &mut [[f64; 3]],
    rays: &mut [Result<IndexRay, RayError>],
) {
    assert!(simd.available(), "this CPU lacks the {} path", simd.name());
    match simd {
        Simd::Scalar => crate::fan::fan_portable(eye, scale, dirs, units, rays),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the CPU has AVX2 (checked above).
        Simd::Avx2 => unsafe { x86::fan_avx2(eye, scale, dirs, units, rays) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the CPU has AVX-512 F, DQ, BW, VL and VBMI (checked above).
        Simd::Avx512 => unsafe { x86::fan_avx512(eye, scale, dirs, units, rays) },
        #[cfg(not(target_arch = "x86_64"))]
        _ => unreachable!("only x86-64 has SIMD paths"),
    }
}

/// The kernel on path `simd`.
///
/// # Panics
/// If this CPU lacks `simd`, or `hits` or `stats` differ from `rays` in
/// length.
pub(super) fn packets<L: Lanes>(
    simd: Simd,
    tree: &Tree,
    rays: &[IndexRay],
    lanes: &mut L,
    hits: &mut [Option<Hit>],
    stats: &mut [Stats],
) {
    assert!(simd.available(), "this CPU lacks the {} path", simd.name());
    match simd {
        Simd::Scalar => kernel::<Portable, L>(tree, rays, lanes, hits, stats),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the CPU has AVX2 (checked above); `x86::avx2` needs no more.
        Simd::Avx2 => unsafe { x86::avx2(tree, rays, lanes, hits, stats) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the CPU has AVX-512 F, DQ, BW, VL and VBMI (checked above).
        Simd::Avx512 => unsafe { x86::avx512(tree, rays, lanes, hits, stats) },
        #[cfg(not(target_arch = "x86_64"))]
        _ => unreachable!("only x86-64 has SIMD paths"),
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    use octree_core::{Node, Tree};

    use super::super::packet::{Bytes, Mask, PACKET_LANES, rank};
    use super::super::setup::{Setup, TAB_LEN, TRI_MASK};
    use super::{Lanes, Wide, kernel};
    use crate::ray::{IndexRay, RayError};
    use crate::{Hit, Stats};

    /// The fan of pixel rays with AVX2.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn fan_avx2(
        eye: [f64; 3],
        scale: f64,
        dirs: &[[f64; 3]],
        units: &mut [[f64; 3]],
        rays: &mut [Result<IndexRay, RayError>],
    ) {
        crate::fan::fan_portable(eye, scale, dirs, units, rays);
    }

    /// The fan of pixel rays with AVX-512.
    ///
    /// # Safety
    /// The CPU must have AVX-512 F, DQ, BW, VL and VBMI.
    #[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512vl,avx512vbmi")]
    pub(super) unsafe fn fan_avx512(
        eye: [f64; 3],
        scale: f64,
        dirs: &[[f64; 3]],
        units: &mut [[f64; 3]],
        rays: &mut [Result<IndexRay, RayError>],
    ) {
        crate::fan::fan_portable(eye, scale, dirs, units, rays);
    }

    /// The kernel with AVX2.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn avx2<L: Lanes>(
        tree: &Tree,
        rays: &[IndexRay],
        lanes: &mut L,
        hits: &mut [Option<Hit>],
        stats: &mut [Stats],
    ) {
        kernel::<Avx2, L>(tree, rays, lanes, hits, stats);
    }

    /// The kernel with AVX-512.
    ///
    /// # Safety
    /// The CPU must have AVX-512 F, DQ, BW, VL and VBMI.
    #[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512vl,avx512vbmi")]
    pub(super) unsafe fn avx512<L: Lanes>(
        tree: &Tree,
        rays: &[IndexRay],
        lanes: &mut L,
        hits: &mut [Option<Hit>],
        stats: &mut [Stats],
    ) {
        kernel::<Avx512, L>(tree, rays, lanes, hits, stats);
    }

    /// Prefetch the two cache lines that hold `nodes[k..k + 8]` (eight
    /// 12-byte records span at most two lines), clamped to the slice.
    #[inline(always)]
    fn prefetch_children(nodes: &[Node], k: usize) {
        let k = k.min(nodes.len().saturating_sub(1));
        let p = nodes[k..].as_ptr().cast::<i8>();
        // SAFETY: a prefetch is a hint and never faults; the addresses are
        // inside `nodes` or at most 64 bytes past its record `k` (computed
        // with wrapping arithmetic, never dereferenced). SSE is part of
        // x86-64's baseline.
        unsafe {
            _mm_prefetch::<_MM_HINT_T0>(p);
            _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(64));
        }
    }

    /// Eight lanes as two AVX2 registers (lanes 0-3, 4-7). Exists only inside
    /// [`avx2`] (the module doc's rule).
    #[derive(Clone, Copy)]
    pub(super) struct Avx2(__m256i, __m256i);

    /// `f` on both halves. Every method below is an AVX2 instruction or
    /// two on values that exist only inside [`avx2`], which runs only where
    /// the CPU has AVX2.
    macro_rules! halves {
        ($a:expr, $b:expr, |$x:ident, $y:ident| $e:expr) => {{
            // SAFETY: an `Avx2` exists only on a CPU with AVX2 (module doc).
            unsafe {
                let ($x, $y) = ($a.0, $b.0);
                let lo = $e;
                let ($x, $y) = ($a.1, $b.1);
                Avx2(lo, $e)
            }
        }};
        ($a:expr, |$x:ident| $e:expr) => {{
            // SAFETY: as above.
            unsafe {
                let $x = $a.0;
                let lo = $e;
                let $x = $a.1;
                Avx2(lo, $e)
            }
        }};
    }

    impl Wide for Avx2 {
        const LANES: usize = 8;
        #[inline(always)]
        fn splat(x: i64) -> Self {
            // SAFETY: called only inside `avx2` (module doc).
            let v = unsafe { _mm256_set1_epi64x(x) };
            Avx2(v, v)
        }
        #[inline(always)]
        fn from_lanes(x: &[i64; PACKET_LANES]) -> Self {
            // SAFETY: `x` holds eight i64, read as two unaligned 256-bit
            // loads inside its bounds; AVX2 as above.
            unsafe {
                Avx2(
                    _mm256_loadu_si256(x.as_ptr().cast()),
                    _mm256_loadu_si256(x.as_ptr().add(4).cast()),
                )
            }
        }
        #[inline(always)]
        fn lanes(self) -> [i64; PACKET_LANES] {
            let mut r = [0i64; PACKET_LANES];
            // SAFETY: two unaligned 256-bit stores inside `r`; AVX2 as above.
            unsafe {
                _mm256_storeu_si256(r.as_mut_ptr().cast(), self.0);
                _mm256_storeu_si256(r.as_mut_ptr().add(4).cast(), self.1);
            }
            r
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            halves!(self, o, |x, y| _mm256_add_epi64(x, y))
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            halves!(self, o, |x, y| _mm256_sub_epi64(x, y))
        }
        #[inline(always)]
        fn shl1(self) -> Self {
            halves!(self, |x| _mm256_slli_epi64::<1>(x))
        }
        #[inline(always)]
        fn shl28(self) -> Self {
            halves!(self, |x| _mm256_slli_epi64::<28>(x))
        }
        #[inline(always)]
        fn sra28(self) -> Self {
            // AVX2 has no 64-bit arithmetic shift: shifted up by 2^40 the
            // lane is non-negative for |x| < 2^40, and a logical shift then
            // gives floor(x / 2^28) + 2^12.
            halves!(self, |x| _mm256_sub_epi64(
                _mm256_srli_epi64::<28>(_mm256_add_epi64(x, _mm256_set1_epi64x(1 << 40))),
                _mm256_set1_epi64x(1 << 12)
            ))
        }
        #[inline(always)]
        fn mul32(self, o: Self) -> Self {
            halves!(self, o, |x, y| _mm256_mul_epi32(x, y))
        }
        #[inline(always)]
        fn and(self, o: Self) -> Self {
            halves!(self, o, |x, y| _mm256_and_si256(x, y))
        }
        #[inline(always)]
        fn or(self, o: Self) -> Self {
            halves!(self, o, |x, y| _mm256_or_si256(x, y))
        }
        #[inline(always)]
        fn neg_fill(self) -> Self {
            halves!(self, |x| _mm256_cmpgt_epi64(_mm256_setzero_si256(), x))
        }
        #[inline(always)]
        fn zero_fill(self) -> Self {
            halves!(self, |x| _mm256_cmpeq_epi64(x, _mm256_setzero_si256()))
        }
        #[inline(always)]
        fn gather(self, table: &[u8; TAB_LEN]) -> Self {
            let p = table.as_ptr().cast::<i64>();
            // SAFETY: each lane's index is masked to at most TRI_MASK, and
            // the eight bytes read from there lie inside the table
            // (TAB_LEN = TRI_MASK + 8); unaligned element reads are allowed
            // in a gather. AVX2 as above.
            halves!(self, |x| _mm256_and_si256(
                _mm256_i64gather_epi64::<1>(p, _mm256_and_si256(x, _mm256_set1_epi64x(TRI_MASK))),
                _mm256_set1_epi64x(0xff)
            ))
        }
        #[inline(always)]
        fn low_bytes(self) -> Bytes {
            // SAFETY: AVX2 as above. Byte 0 of each 64-bit lane to bytes 0
            // and 1 of its 128-bit half, read back as 16-bit words.
            unsafe {
                let ctl = _mm256_setr_epi8(
                    0, 8, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, 0, 8, -1, -1, -1, -1, -1, -1, -1, -1,
                    -1, -1, -1, -1, -1, -1,
                );
                let half = |x: __m256i| {
                    let s = _mm256_shuffle_epi8(x, ctl);
                    (_mm256_extract_epi16::<0>(s) as u16 as u64) | (_mm256_extract_epi16::<8>(s) as u16 as u64) << 16
                };
                (half(self.0) | half(self.1) << 32) as Bytes
            }
        }
        #[inline(always)]
        fn count(self, lanes: Mask) -> Self {
            // SAFETY: AVX2 as above. The lanes' bits as all-ones lanes,
            // subtracted (x - (-1) = x + 1).
            unsafe {
                let m = _mm256_set1_epi64x(lanes as i64);
                let lo = _mm256_setr_epi64x(1, 2, 4, 8);
                let hi = _mm256_setr_epi64x(16, 32, 64, 128);
                Avx2(
                    _mm256_sub_epi64(self.0, _mm256_cmpeq_epi64(_mm256_and_si256(m, lo), lo)),
                    _mm256_sub_epi64(self.1, _mm256_cmpeq_epi64(_mm256_and_si256(m, hi), hi)),
                )
            }
        }
        #[inline(always)]
        fn prefetch(nodes: &[Node], k: usize) {
            prefetch_children(nodes, k);
        }
    }

    /// Sixteen lanes in two AVX-512 registers (lanes 0-7, 8-15). Exists
    /// only inside [`avx512`] (the module doc's rule).
    #[derive(Clone, Copy)]
    pub(super) struct Avx512(__m512i, __m512i);

    /// `f` on both registers, on values that exist only inside [`avx512`],
    /// which runs only where the CPU has AVX-512 F, DQ, BW, VL and VBMI.
    macro_rules! z {
        ($a:expr, $b:expr, |$x:ident, $y:ident| $e:expr) => {{
            // SAFETY: an `Avx512` exists only on a CPU with AVX-512 F, DQ,
            // BW, VL and VBMI (module doc).
            unsafe {
                let ($x, $y) = ($a.0, $b.0);
                let lo = $e;
                let ($x, $y) = ($a.1, $b.1);
                Avx512(lo, $e)
            }
        }};
        ($a:expr, |$x:ident| $e:expr) => {{
            // SAFETY: as above.
            unsafe {
                let $x = $a.0;
                let lo = $e;
                let $x = $a.1;
                Avx512(lo, $e)
            }
        }};
    }

    impl Wide for Avx512 {
        const LANES: usize = 16;
        #[inline(always)]
        fn splat(x: i64) -> Self {
            // SAFETY: called only inside `avx512` (module doc).
            let v = unsafe { _mm512_set1_epi64(x) };
            Avx512(v, v)
        }
        #[inline(always)]
        fn from_lanes(x: &[i64; PACKET_LANES]) -> Self {
            // SAFETY: two unaligned 512-bit loads of the sixteen i64 of `x`;
            // AVX-512 as in `z!`.
            unsafe {
                Avx512(
                    _mm512_loadu_si512(x.as_ptr().cast()),
                    _mm512_loadu_si512(x.as_ptr().add(8).cast()),
                )
            }
        }
        #[inline(always)]
        fn lanes(self) -> [i64; PACKET_LANES] {
            let mut r = [0i64; PACKET_LANES];
            // SAFETY: two unaligned 512-bit stores of eight i64 each into
            // `r`; AVX-512 as in `z!`.
            unsafe {
                _mm512_storeu_si512(r.as_mut_ptr().cast(), self.0);
                _mm512_storeu_si512(r.as_mut_ptr().add(8).cast(), self.1);
            }
            r
        }
        #[inline(always)]
        fn add(self, o: Self) -> Self {
            z!(self, o, |x, y| _mm512_add_epi64(x, y))
        }
        #[inline(always)]
        fn sub(self, o: Self) -> Self {
            z!(self, o, |x, y| _mm512_sub_epi64(x, y))
        }
        #[inline(always)]
        fn shl1(self) -> Self {
            z!(self, |x| _mm512_slli_epi64::<1>(x))
        }
        #[inline(always)]
        fn shl28(self) -> Self {
            z!(self, |x| _mm512_slli_epi64::<28>(x))
        }
        #[inline(always)]
        fn sra28(self) -> Self {
            z!(self, |x| _mm512_srai_epi64::<28>(x))
        }
        #[inline(always)]
        fn mul32(self, o: Self) -> Self {
            z!(self, o, |x, y| _mm512_mul_epi32(x, y))
        }
        #[inline(always)]
        fn and(self, o: Self) -> Self {
            z!(self, o, |x, y| _mm512_and_si512(x, y))
        }
        #[inline(always)]
        fn or(self, o: Self) -> Self {
            z!(self, o, |x, y| _mm512_or_si512(x, y))
        }
        #[inline(always)]
        fn neg_fill(self) -> Self {
            z!(self, |x| _mm512_srai_epi64::<63>(x))
        }
        #[inline(always)]
        fn zero_fill(self) -> Self {
            z!(self, |x| _mm512_movm_epi64(_mm512_cmpeq_epi64_mask(
                x,
                _mm512_setzero_si512()
            )))
        }
        #[inline(always)]
        fn gather(self, table: &[u8; TAB_LEN]) -> Self {
            let p = table.as_ptr().cast::<i64>();
            // (SAFETY: each lane's index is masked to at most TRI_MASK and
            // the eight bytes read from there lie inside the table,
            // TAB_LEN = TRI_MASK + 8; unaligned element reads are allowed
            // in a gather.)
            z!(self, |x| _mm512_and_si512(
                _mm512_i64gather_epi64::<1>(_mm512_and_si512(x, _mm512_set1_epi64(TRI_MASK)), p),
                _mm512_set1_epi64(0xff)
            ))
        }
        #[inline(always)]
        fn low_bytes(self) -> Bytes {
            // SAFETY: AVX-512 as in `z!`; the truncating pack of each
            // register's eight lanes' low bytes into 64 bits.
            unsafe {
                let lo = _mm_cvtsi128_si64(_mm512_cvtepi64_epi8(self.0)) as u64;
                let hi = _mm_cvtsi128_si64(_mm512_cvtepi64_epi8(self.1)) as u64;
                lo as Bytes | (hi as Bytes) << 64
            }
        }
        #[inline(always)]
        fn count(self, lanes: Mask) -> Self {
            // SAFETY: AVX-512 as in `z!`; a masked add per register.
            unsafe {
                let one = _mm512_set1_epi64(1);
                Avx512(
                    _mm512_mask_add_epi64(self.0, lanes as u8, self.0, one),
                    _mm512_mask_add_epi64(self.1, (lanes >> 8) as u8, self.1, one),
                )
            }
        }
        #[inline(always)]
        fn prefetch(nodes: &[Node], k: usize) {
            prefetch_children(nodes, k);
        }
        #[inline(always)]
        fn candidates(setup: &Setup, u: [Self; 3], v: [Self; 3]) -> Self {
            // The split tables (`Setup::split_u`) by byte permutes: each
            // lane's index 7 cat(x) + cat(y) (0..=48) in its low byte, its
            // other bytes 0, so the lane's low byte is the table's entry
            // (the other bytes, table[0], are dropped by `low_bytes`).
            // Inner functions, not closures, so that they are inlined.
            #[inline(always)]
            fn cat(rank: __m512i) -> __m512i {
                // SAFETY: AVX-512 as in `z!`. A rank + 1, clamped to the
                // categories 0..=6.
                unsafe {
                    _mm512_min_epi64(
                        _mm512_max_epi64(_mm512_add_epi64(rank, _mm512_set1_epi64(1)), _mm512_setzero_si512()),
                        _mm512_set1_epi64(6),
                    )
                }
            }
            #[inline(always)]
            fn look(t: &[u8; 64], x: __m512i, y: __m512i) -> __m512i {
                // SAFETY: AVX-512 as in `z!`; the load reads the 64 bytes
                // of `t`. The index 7 x + y.
                unsafe {
                    let i = _mm512_add_epi64(_mm512_sub_epi64(_mm512_slli_epi64::<3>(x), x), y);
                    _mm512_permutexvar_epi8(i, _mm512_loadu_si512(t.as_ptr().cast()))
                }
            }
            #[inline(always)]
            fn half(x: [__m512i; 3], t: &[[u8; 64]; 2]) -> __m512i {
                let (c0, cm, c1) = (cat(x[0]), cat(x[1]), cat(x[2]));
                // SAFETY: AVX-512 as in `z!`.
                unsafe { _mm512_or_si512(look(&t[0], c0, cm), look(&t[1], cm, c1)) }
            }
            #[inline(always)]
            fn both(u: [__m512i; 3], v: [__m512i; 3], setup: &Setup) -> __m512i {
                // SAFETY: AVX-512 as in `z!`.
                unsafe { _mm512_and_si512(half(u, &setup.split_u), half(v, &setup.split_v)) }
            }
            // `setup::rank` of every point, both registers at once (called
            // one by one: `array::map` is not inlined, and a call out of this
            // path's entry loses its instructions).
            let (ru, rv) = (
                [rank(u[0]), rank(u[1]), rank(u[2])],
                [rank(v[0]), rank(v[1]), rank(v[2])],
            );
            Avx512(
                both([ru[0].0, ru[1].0, ru[2].0], [rv[0].0, rv[1].0, rv[2].0], setup),
                both([ru[0].1, ru[1].1, ru[2].1], [rv[0].1, rv[1].1, rv[2].1], setup),
            )
        }
    }
}

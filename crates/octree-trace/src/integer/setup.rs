//! Per-ray set-up: the 24 [`Setup`]s (3 main axes x 8 mirrorings), each
//! with its candidate-byte and child-order tables derived at compile time
//! from `octree_tables`, and the ray's points in the root's or any box's
//! local frame ([`Setup::root_seg`], [`Setup::seg_for`]).

use octree_core::{CellBox, ROOT_EDGE};
use octree_tables::{CHILD_ORDER, PROJECTION_CANDIDATES};

use super::seg::{ClipSeg, Seg};
use super::{E, E_LOG2, NO_CLIP};
use crate::ray::{IndexRay, other_axes};

/// Per-ray constants: axes, mirroring and candidate-byte tables. There are
/// 24 of them (3 main axes x 8 mirrorings), made at compile time.
#[derive(Clone, Copy)]
pub(super) struct Setup {
    /// Its index in the table of set-ups: `main * 8 + (mu | mv << 1 | mw << 2)`.
    pub(super) id: u8,
    /// Original axis of local `u`, `v`, `w`.
    pub(super) axes: [usize; 3],
    /// Whether local `u`, `v`, `w` are mirrored.
    pub(super) mirror: [bool; 3],
    /// The mirroring as a child-index mask (the table's sign octant).
    pub(super) octant: u8,
    /// Original child index -> local halves `hu | hv << 1 | hw << 2`.
    pub(super) halves: [u8; 8],
    /// The `uw` projection: [`tri`] of `(U0, UM, U1)` -> the candidate
    /// children, i.e. `octree_tables::projection_candidates` for this
    /// setup's `(mu, mw)` at the triple's categories, each quarter turned
    /// into its two children (derived from the table at compile time).
    /// Padded to [`TAB_LEN`] with zeros, so that the packet kernel's gathers
    /// (a masked index, eight bytes read) stay inside it for any lane.
    pub(super) tab_u: [u8; TAB_LEN],
    /// The same for the `vw` projection (`mv`, `mw`).
    pub(super) tab_v: [u8; TAB_LEN],
    /// [`Setup::tab_u`] split by `w` half, for the packet kernel's byte
    /// permutes: `[0][7 cat(U0) + cat(UM)]` the candidates in the lower
    /// half, `[1][7 cat(UM) + cat(U1)]` in the upper (categories as
    /// [`octree_tables::category`]). A segment's lower half runs from `U0` to
    /// `UM` and its upper from `UM` to `U1`, so for every triple a segment
    /// has, `tab_u` is the OR of the two (tested on every rank triple).
    pub(super) split_u: [[u8; 64]; 2],
    /// The same for [`Setup::tab_v`].
    pub(super) split_v: [[u8; 64]; 2],
    /// State byte -> its children in ray order, one byte each from the low
    /// end: `0x80 | halves[c] << 3 | c` (0 ends the list). The child order
    /// table's row for this setup's octant with the halves attached,
    /// derived from `octree_tables::CHILD_ORDER` at compile time.
    pub(super) order: [u32; 256],
    /// `uv` quarter mask (bit `hv * 2 + hu`) -> the children in those quarters.
    pub(super) uv_children: [u8; 16],
    /// Local halves -> original child index (the inverse of `halves`).
    pub(super) child_of: [u8; 8],
    /// A set of children (original bits) -> the same set in local-halves
    /// bits: ascending bits are an order every ray of this setup crosses
    /// children in (the packet walk's order for a union of chains).
    pub(super) to_local: [u8; 256],
    /// Child `c` -> the children (original bits) whose local halves exceed
    /// `c`'s: on any ray of this setup, the crossed children after `c`.
    pub(super) later: [u8; 8],
    /// 1 when the upper-left corner test of a `uv` quarter admits equality
    /// (`u`'s lower bound and `v`'s upper bound both closed: `!mu && mv`).
    pub(super) closed_ul: i64,
    /// 1 when the lower-right corner test admits equality (`mu && !mv`).
    pub(super) closed_lr: i64,
}

/// Every [`Setup`], indexed by `main * 8 + (mu | mv << 1 | mw << 2)`.
static SETUPS: [Setup; 24] = {
    let mut out = [Setup::make(0, [false; 3]); 24];
    let mut i = 0;
    while i < 24 {
        let m = i / 8;
        let bits = i % 8;
        out[i] = Setup::make(m, [bits & 1 != 0, bits & 2 != 0, bits & 4 != 0]);
        i += 1;
    }
    out
};

/// Popcount of a byte, by table: the build targets baseline x86-64, where
/// `count_ones` is a dozen instructions.
pub(super) static POPCOUNT: [u8; 256] = {
    let mut t = [0u8; 256];
    let mut i = 0;
    while i < 256 {
        t[i] = (i as u8).count_ones() as u8;
        i += 1;
    }
    t
};

/// The *rank* of a doubled local coordinate: `floor(x / E) + ceil(x / E)`,
/// two shifts. It counts the planes of the lattice `E Z` at or below `x`
/// plus those below it, so it tells apart every gap and every plane, and
/// the [`octree_tables::category`] against `{0, E, 2E}` is
/// `clamp(rank + 1, 0, 6)` (tested against `category`).
#[inline(always)]
pub(super) fn rank(x: i64) -> i64 {
    (x >> E_LOG2) + ((x + (E - 1)) >> E_LOG2)
}

/// The lowest rank `state_fast` meets: points lie within `[-6E, 8E]`.
pub(super) const RANK_MIN: i64 = -12;
/// Entries of a projection table: the lowest rank of a triple (29 values)
/// times the rank steps `UM - U0` and `U1 - UM` (0..=6 each, as
/// `U1 - U0 <= 6E`).
pub(super) const TRI: usize = 29 * 49;
/// [`tri`] indices kept by the packet kernel's mask (a power of two above
/// [`TRI`]): an index of a lane that crosses the box is below `TRI` and
/// unchanged by the mask; any other lane's stays inside the table.
pub(super) const TRI_MASK: i64 = 2047;
/// Length of the padded projection tables: every masked index plus the
/// seven bytes an eight-byte gather reads past it.
pub(super) const TAB_LEN: usize = TRI_MASK as usize + 8;
const _: () = assert!(TRI <= TRI_MASK as usize + 1);

/// Index of the triple `(x0, xm, x1)` (`x0 <= xm <= x1` in `[-6E, 8E]`,
/// `x1 - x0 <= 6E`) in [`Setup::tab_u`]: `49 (r0 - RANK_MIN) + 7 (rm - r0) +
/// (r1 - rm)`. No clamping: the table holds the clamp.
#[inline(always)]
pub(super) fn tri(x0: i64, xm: i64, x1: i64) -> usize {
    let (r0, rm, r1) = (rank(x0), rank(xm), rank(x1));
    (42 * r0 + 6 * rm + r1 - 49 * RANK_MIN) as usize
}

/// The category of a rank: `clamp(rank + 1, 0, 6)`.
const fn rank_category(r: i64) -> usize {
    let c = r + 1;
    if c < 0 {
        0
    } else if c > 6 {
        6
    } else {
        c as usize
    }
}

/// The categories of [`tri`]'s index `i`.
pub(super) const fn tri_categories(i: usize) -> (usize, usize, usize) {
    let r0 = (i / 49) as i64 + RANK_MIN;
    let rm = r0 + (i / 7 % 7) as i64;
    let r1 = rm + (i % 7) as i64;
    (rank_category(r0), rank_category(rm), rank_category(r1))
}

impl Setup {
    /// The setup of a ray: its main axis, and its mirroring taken from the
    /// fixed-point points themselves, so that it can never disagree with
    /// them (a zero slope is not mirrored).
    #[inline]
    pub(super) fn new(ray: &IndexRay) -> &'static Setup {
        let (lower, upper) = ray.planes();
        let positive = ray.positive();
        let slope_neg = |k: usize| {
            let d = upper[k] - lower[k];
            if positive { d < 0 } else { d > 0 }
        };
        let bits = slope_neg(0) as usize | (slope_neg(1) as usize) << 1 | (!positive as usize) << 2;
        &SETUPS[ray.main() * 8 + bits]
    }

    /// The set-up with [`Setup::id`] `id` (below 24).
    pub(super) fn by_id(id: usize) -> &'static Setup {
        &SETUPS[id]
    }

    const fn make(m: usize, mirror: [bool; 3]) -> Setup {
        let [u, v] = other_axes(m);
        let axes = [u, v, m];
        let mut octant = 0u8;
        let mut k = 0;
        while k < 3 {
            if mirror[k] {
                octant |= 1 << (2 - axes[k]);
            }
            k += 1;
        }
        let mut halves = [0u8; 8];
        let mut cand_uw = [0u8; 16];
        let mut cand_vw = [0u8; 16];
        let mut quarter_uv = [0u8; 4];
        let mut c = 0;
        while c < 8 {
            let mut h = 0u8;
            let mut k = 0;
            while k < 3 {
                let bit = ((c as u8 >> (2 - axes[k])) & 1) ^ mirror[k] as u8;
                h |= bit << k;
                k += 1;
            }
            halves[c] = h;
            let (hu, hv, hw) = (h & 1, (h >> 1) & 1, (h >> 2) & 1);
            let q_uw = 1u8 << (hw * 2 + hu);
            let q_vw = 1u8 << (hw * 2 + hv);
            let mut q = 0;
            while q < 16 {
                if q as u8 & q_uw != 0 {
                    cand_uw[q] |= 1 << c;
                }
                if q as u8 & q_vw != 0 {
                    cand_vw[q] |= 1 << c;
                }
                q += 1;
            }
            quarter_uv[(hv * 2 + hu) as usize] |= 1 << c;
            c += 1;
        }
        let (mu, mv, mw) = (mirror[0] as usize, mirror[1] as usize, mirror[2] as usize);
        let mut tab_u = [0u8; TAB_LEN];
        let mut tab_v = [0u8; TAB_LEN];
        let mut i = 0;
        while i < TRI {
            let (c0, cm, c1) = tri_categories(i);
            tab_u[i] = cand_uw[PROJECTION_CANDIDATES[mu][mw][c0][cm][c1] as usize];
            tab_v[i] = cand_vw[PROJECTION_CANDIDATES[mv][mw][c0][cm][c1] as usize];
            i += 1;
        }
        // The split tables: per half, the OR over the other end's
        // categories of that half's quarters (triples no segment has are 0
        // in the table, so the OR is the half's answer).
        let mut split_u = [[0u8; 64]; 2];
        let mut split_v = [[0u8; 64]; 2];
        let mut c0 = 0;
        while c0 < 7 {
            let mut cm = 0;
            while cm < 7 {
                let mut c1 = 0;
                while c1 < 7 {
                    let pu = PROJECTION_CANDIDATES[mu][mw][c0][cm][c1];
                    let pv = PROJECTION_CANDIDATES[mv][mw][c0][cm][c1];
                    split_u[0][7 * c0 + cm] |= cand_uw[(pu & 0b0011) as usize];
                    split_u[1][7 * cm + c1] |= cand_uw[(pu & 0b1100) as usize];
                    split_v[0][7 * c0 + cm] |= cand_vw[(pv & 0b0011) as usize];
                    split_v[1][7 * cm + c1] |= cand_vw[(pv & 0b1100) as usize];
                    c1 += 1;
                }
                cm += 1;
            }
            c0 += 1;
        }
        let mut order = [0u32; 256];
        let mut st = 0;
        while st < 256 {
            let ord = &CHILD_ORDER[st][octant as usize];
            let mut k = 0;
            while k < ord.len as usize {
                let c = ord.order[k];
                order[st] |= (0x80 | (halves[c as usize] as u32) << 3 | c as u32) << (8 * k);
                k += 1;
            }
            st += 1;
        }
        let mut uv_children = [0u8; 16];
        let mut q = 0;
        while q < 16 {
            let mut k = 0;
            while k < 4 {
                if q & (1 << k) != 0 {
                    uv_children[q] |= quarter_uv[k];
                }
                k += 1;
            }
            q += 1;
        }
        let mut child_of = [0u8; 8];
        let mut c = 0;
        while c < 8 {
            child_of[halves[c] as usize] = c as u8;
            c += 1;
        }
        let mut to_local = [0u8; 256];
        let mut set = 0;
        while set < 256 {
            let mut c = 0;
            while c < 8 {
                if set & (1 << c) != 0 {
                    to_local[set] |= 1 << halves[c];
                }
                c += 1;
            }
            set += 1;
        }
        let mut later = [0u8; 8];
        let mut c = 0;
        while c < 8 {
            let mut d = 0;
            while d < 8 {
                if halves[d] > halves[c] {
                    later[c] |= 1 << d;
                }
                d += 1;
            }
            c += 1;
        }
        Setup {
            id: (m * 8 + (mirror[0] as usize | (mirror[1] as usize) << 1 | (mirror[2] as usize) << 2)) as u8,
            axes,
            mirror,
            octant,
            halves,
            tab_u,
            tab_v,
            split_u,
            split_v,
            order,
            uv_children,
            child_of,
            to_local,
            later,
            closed_ul: (!mirror[0] && mirror[1]) as i64,
            closed_lr: (mirror[0] && !mirror[1]) as i64,
        }
    }

    /// The ray in the root's local frame.
    pub(super) fn root_seg(&self, ray: &IndexRay) -> ClipSeg {
        let (lower, upper) = ray.planes();
        // With the main axis mirrored the ray meets local w = 0 at the
        // original upper plane.
        let (near, far) = if self.mirror[2] { (upper, lower) } else { (lower, upper) };
        let flip = |k: usize, x: i64| if self.mirror[k] { E - x } else { x };
        let a = [flip(0, near[0]), flip(1, near[1])];
        let b = [flip(0, far[0]), flip(1, far[1])];
        let wo = match ray.start() {
            None => NO_CLIP,
            Some(s) => {
                let w = if self.mirror[2] { E - s } else { s };
                if w <= 0 { NO_CLIP } else { w }
            }
        };
        ClipSeg { seg: Seg { a, b }, wo }
    }

    /// The ray in the local frame of `cell`, computed directly from the root
    /// frame; `None` when the ray cannot cross `cell`.
    pub(super) fn seg_for(&self, ray: &IndexRay, cell: CellBox) -> Option<ClipSeg> {
        let root = self.root_seg(ray);
        let d = cell.depth() as u32;
        let edge = cell.edge() as i64;
        let shift = cell.edge().trailing_zeros();
        let o = cell.origin();
        // The cell's lowest corner in the mirrored frame, in units of its
        // edge (`lo` is a non-negative multiple of the edge, a power of
        // two: a shift, not the 64-bit division it was, whose latency the
        // exact schedule paid three times a pixel).
        let k = |axis_k: usize| -> i64 {
            let orig = o[self.axes[axis_k]] as i64;
            let lo = if self.mirror[axis_k] {
                ROOT_EDGE as i64 - orig - edge
            } else {
                orig
            };
            lo >> shift
        };
        let (ku, kv, kw) = (k(0), k(1), k(2));
        // i64 suffices: `IndexRay` keeps the root points within
        // [-2^28, 2^29] ticks and its start within 6 * 2^28, cells' corners
        // are below 2^28 ticks and `2^d`, `kw` below 2^14, so every product
        // and sum below stays under 2^46.
        let scale = 1i64 << d;
        let (ra, rb) = (root.seg.a, root.seg.b);
        let local = |a: i64, b: i64, kx: i64| -> i64 {
            // Root-frame line at the cell's lower main plane, shifted to the
            // cell and scaled by 2^d: (a - kx*E/2^d) * 2^d + (b - a) * kw.
            (a - kx * (E >> d)) * scale + (b - a) * kw
        };
        let au = local(ra[0], rb[0], ku);
        let av = local(ra[1], rb[1], kv);
        let du = rb[0] - ra[0];
        let dv = rb[1] - ra[1];
        let bu = au + du;
        let bv = av + dv;
        // A crossed cell [0, E] sees its points within [-sE, (s + 1)E] for a
        // slope s <= 3 (what `IndexRay` admits); anything farther cannot
        // cross. The bound is also what keeps `state_fast`'s products in
        // `i64`.
        if [au, av, bu, bv].iter().any(|x| !(-3 * E..=4 * E).contains(x)) {
            return None;
        }
        let wo = if root.wo == NO_CLIP {
            NO_CLIP
        } else {
            let w = (root.wo - kw * (E >> d)) * scale;
            if w <= 0 {
                NO_CLIP
            } else if w > 2 * E {
                return None;
            } else {
                w
            }
        };
        Some(ClipSeg {
            seg: Seg {
                a: [au, av],
                b: [bu, bv],
            },
            wo,
        })
    }
}

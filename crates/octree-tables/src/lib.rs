//! # octree-tables
//!
//! Lookup tables generated at build time for the integer traversal: the
//! child-order table (256 state bytes x 8 sign octants) and the candidate-byte
//! tables of the state-byte computation.
//!
//! What this crate must never do: hold anything but generated tables and thin
//! accessors; depend on any other crate.
//!
//! # Where the tables come from
//! `codegen/mod.rs` holds one pure function, `generate`, that derives every
//! entry (std only, deterministic). `build.rs` runs it and writes
//! `$OUT_DIR/tables.rs`, which this file includes; `cargo xtask regen-tables`
//! runs the same file and writes the committed, readable copy
//! `snapshot/tables.rs`, so a change of any entry shows in review. The test
//! `snapshot_is_fresh` fails when the two differ, and
//! `cargo xtask regen-tables --check` does the same for CI. After changing the
//! generator, run `cargo xtask regen-tables` and commit the snapshot. The
//! tests in `tests/tables.rs` re-derive every entry by brute-force geometry.
//!
//! # Conventions
//! Child index = `x<<2 | y<<1 | z` (axis 0 = X is the high bit). A *state
//! byte* has bit `c` set when the ray crosses child `c` of a box. The *sign
//! octant* `o` is shaped like a child index: bit `2 - axis` is set when the
//! ray's direction is negative on that axis (a zero component is not
//! negative). `c ^ o` is child `c` seen in the mirrored frame, in which the
//! ray runs towards `+` on every axis.
//!
//! Cells are half-open `[lo, hi)` in the original frame. Mirroring an axis
//! maps such a cell to `(lo', hi']`, so in a mirrored frame a *mirrored* axis
//! (one whose original direction was negative) has cells open below and
//! closed above, and a non-mirrored axis keeps `[lo, hi)`.
//!
//! # Table 1: child order ([`CHILD_ORDER`], [`child_order`])
//! Along the ray, the mirrored child index `c ^ o` can only gain bits, so
//! the crossed children of a box always form a *chain*: `{c ^ o}` is totally
//! ordered by bit-subset inclusion. A chain has at most 4 members (one per
//! popcount 0..=3), and the ray visits them by increasing `popcount(c ^ o)`.
//! Entry `CHILD_ORDER[state][o]` is a [`ChildOrder`]:
//!
//! | field   | chain `state`                                | any other `state`                                      |
//! |---------|----------------------------------------------|--------------------------------------------------------|
//! | `len`   | number of children (0..=4)                   | `min(4, number of children)`                           |
//! | `order` | the children by `popcount(c ^ o)`, ray order | the first `len` children by `(popcount(c ^ o), c ^ o)` |
//! | `chain` | `true`                                       | `false`                                                |
//!
//! Unused slots of `order` are 0; state 0 is the empty chain (`len = 0`).
//! An exact state-byte computation never produces a non-chain: such an entry
//! means an arithmetic error, and its order is only a safe, deterministic
//! fallback (callers `debug_assert!(entry.chain)`). Not every chain occurs
//! either, though each has its entry: no line produces `{o}` or `{7 ^ o}`
//! alone (a line that enters the box in child `o`, or leaves it from
//! `7 ^ o`, crosses a second child), nor a chain with a step that flips a
//! mirrored and a non-mirrored axis at once (where both cross their middle
//! planes, the point belongs to a third child by the half-open rule). The
//! tests check that lines produce exactly the other chains.
//!
//! Example: with all directions positive (`o = 0`) state `0b0101_0011`
//! (children 0, 1, 4, 6) gives order `0, 1, 4, 6`; with all negative
//! (`o = 7`) it gives `6, 4, 1, 0`.
//!
//! # Table 2: projection candidates ([`PROJECTION_CANDIDATES`], [`projection_candidates`])
//! Used for the two projections of a box that contain the ray's main axis.
//! The setting is a 2D segment in the `(u, w)` plane, `w` the main axis, in a
//! box-local frame mirrored so that the direction is non-negative on both
//! axes, with the box at `[0, 2E]` on both axes and middle plane `E > 0`
//! (doubled coordinates, so that the midpoint below is an integer). The
//! segment runs from `(U0, w = 0)` to `(U1, w = 2E)`, `U0 <= U1`, and crosses
//! `w = E` at `UM = (U0 + U1) / 2`.
//!
//! Halves: the lower `u` half is `[0, E)` and the upper one `[E, 2E)`, or
//! `(0, E]` and `(E, 2E]` when `u` is mirrored (`mu`); likewise for `w`
//! (`mw`). The segment's own `w` range is `[0, 2E)`, or `(0, 2E]` when `w` is
//! mirrored: the far-plane point is excluded (the near one when mirrored),
//! as the cells' rule says.
//!
//! Each of `U0`, `UM`, `U1` is summarised by its *category* against the
//! planes `{0, E, 2E}` ([`category`]):
//!
//! | category | 0       | 1       | 2           | 3       | 4            | 5        | 6        |
//! |----------|---------|---------|-------------|---------|--------------|----------|----------|
//! | `v`      | `v < 0` | `v = 0` | `0 < v < E` | `v = E` | `E < v < 2E` | `v = 2E` | `v > 2E` |
//!
//! Entry `PROJECTION_CANDIDATES[mu][mw][cat(U0)][cat(UM)][cat(U1)]` is a
//! 4-bit *quarter mask*: bit `hw * 2 + hu` ([`quarter_bit`]) is set iff the
//! segment has a point in quarter (u half `hu`, w half `hw`). In the lower
//! `w` half `u` runs over `[U0, UM)` (`(U0, UM]` when `w` is mirrored, `{U0}`
//! when `U0 == UM`), in the upper half over `[UM, U1)` likewise, and a
//! quarter is met when that range meets the `u` half. The answer depends on
//! the categories only: an odd category is one value, and a range whose ends
//! share an even category lies inside one open gap between planes, which is
//! inside or outside each half as a whole. Triples that no segment has (for
//! example `cat(U0) > cat(UM)`, or `U0`, `UM` both in `(0, E)` with
//! `U1 >= 2E`) are 0; a reachable triple can be 0 too (the segment misses
//! the box).
//!
//! Turning quarter masks into candidate bytes (each quarter is the shadow of
//! two children) depends on which original axes `u` and `w` are, and is the
//! traversal's job.
#![forbid(unsafe_code)]

/// The crossed children of one box in visiting order; one entry of
/// [`CHILD_ORDER`].
///
/// Invariant (checked by the tests for every entry): `len <= 4`,
/// `order[len..]` is all 0, and every listed child is in the state byte. When
/// `chain` is true, `order[..len]` is exactly the state byte's children in
/// ray order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChildOrder {
    /// Number of valid entries at the front of `order` (0..=4).
    pub len: u8,
    /// Child indices `x<<2 | y<<1 | z`, nearest first; slots from `len` on are 0.
    pub order: [u8; 4],
    /// Whether the state byte is a chain for the octant, i.e. one that a
    /// line can produce; `false` means the state byte came from an
    /// arithmetic error and `order` is only a fallback.
    pub chain: bool,
}

impl ChildOrder {
    /// The valid children, nearest first: `&order[..len]`. O(1).
    #[inline]
    pub fn children(&self) -> &[u8] {
        &self.order[..self.len as usize]
    }
}

include!(concat!(env!("OUT_DIR"), "/tables.rs"));

/// The visiting order of the children in `state` for a ray with sign octant
/// `octant` (bit `2 - axis` set when the direction is negative on `axis`).
/// O(1), one load.
///
/// # Panics
/// If `octant > 7`.
#[inline]
pub fn child_order(state: u8, octant: u8) -> &'static ChildOrder {
    &CHILD_ORDER[state as usize][octant as usize]
}

/// The category (0..=6) of `v` against the planes `{0, e, 2e}`: 0 `v < 0`,
/// 1 `v == 0`, 2 `0 < v < e`, 3 `v == e`, 4 `e < v < 2e`, 5 `v == 2e`,
/// 6 `v > 2e`. `e` is the middle plane of the doubled box `[0, 2e]`.
///
/// O(1): at most four comparisons and one subtraction. Exact for every
/// `i64` `v` and `e > 0`: nothing overflows, as `2e` is never formed.
#[inline]
pub fn category(v: i64, e: i64) -> u8 {
    debug_assert!(e > 0, "the middle plane lies above 0");
    use std::cmp::Ordering;
    if v < e {
        match v.cmp(&0) {
            Ordering::Less => 0,
            Ordering::Equal => 1,
            Ordering::Greater => 2,
        }
    } else if v == e {
        3
    } else {
        // v > e > 0, so v - e cannot overflow.
        match (v - e).cmp(&e) {
            Ordering::Less => 4,
            Ordering::Equal => 5,
            Ordering::Greater => 6,
        }
    }
}

/// The quarter mask of a projection segment (see the crate docs): bit
/// `hw * 2 + hu` set iff the segment meets quarter (`u` half `hu`, `w` half
/// `hw`). `mu`, `mw`: whether `u` and `w` are mirrored; `c0`, `cm`, `c1`: the
/// [`category`] of `U0`, `UM` and `U1`. O(1), one load.
///
/// # Panics
/// If a category is above 6.
#[inline]
pub fn projection_candidates(mu: bool, mw: bool, c0: u8, cm: u8, c1: u8) -> u8 {
    PROJECTION_CANDIDATES[mu as usize][mw as usize][c0 as usize][cm as usize][c1 as usize]
}

/// The bit of quarter (`u` half `upper_u`, `w` half `upper_w`) in a quarter
/// mask: `1 << (hw * 2 + hu)`.
#[inline]
pub const fn quarter_bit(upper_u: bool, upper_w: bool) -> u8 {
    1 << ((upper_w as u8) << 1 | upper_u as u8)
}

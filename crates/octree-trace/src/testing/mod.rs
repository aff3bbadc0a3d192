//! Test support shared by the traversal tests (feature `reference`): tree
//! and ray generators, the hard rays of `docs/HARD-CASES.md`, the 48 cube
//! symmetries, and one comparison helper against [`crate::reference`].
//!
//! Everything here is deterministic: randomness comes from [`SplitMix64`]
//! seeded by the caller, so a failing case is reproduced from its seed.
//!
//! Not here: assertions about any particular traversal (the tests in
//! `tests/` make those), or anything used by the traversals themselves.
//!
//! One module per kind of helper: `trees`, `rays`, `symmetry`, `compare`,
//! `packets` (a ray traced as a lane of a packet);
//! every name is re-exported here, so `octree_trace::testing::random_tree`
//! is the path tests use.

mod compare;
mod grid;
mod packets;
mod rays;
mod symmetry;
mod trees;

pub use compare::*;
pub use grid::*;
pub use packets::*;
pub use rays::*;
pub use symmetry::*;
pub use trees::*;

use octree_core::{ROOT_EDGE, Tree};

use crate::{Hit, IndexRay, Stats};

/// The signature every traversal under test has (`integer::trace`,
/// `float::trace`).
pub type TraceFn = fn(&Tree, &IndexRay, &mut Stats) -> Option<Hit>;

/// Root edge in integer units, as `i64`.
const N: i64 = ROOT_EDGE as i64;

// ---------------------------------------------------------------------------
// Random numbers.

/// The splitmix64 generator (Steele, Lea & Flood 2014): tiny, fast, and good
/// enough for test inputs.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from a seed.
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// Uniform in `lo..=hi`.
    ///
    /// # Panics
    /// If `lo > hi`.
    pub fn range(&mut self, lo: i64, hi: i64) -> i64 {
        assert!(lo <= hi, "empty range {lo}..={hi}");
        let span = (hi - lo) as u64 + 1;
        lo + (self.next_u64() % span) as i64
    }

    /// `true` with probability `p`.
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }

    /// One element of a non-empty slice.
    pub fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.range(0, items.len() as i64 - 1) as usize]
    }
}

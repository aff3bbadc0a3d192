//! Comparing a traversal with the reference: mismatches that report
//! themselves readably, a tolerance on `t`, ray descriptions and tallies.
use std::fmt;

use octree_core::Tree;

use super::*;
use crate::{Hit, IndexRay, ONE, Stats, reference};

/// What differs between a traversal's answer and the reference's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MismatchKind {
    /// A different leaf (or a hit where the other misses).
    Leaf,
    /// The same leaf, but `t` differs by more than the tolerance.
    Distance,
}

/// A traversal's answer that differs from the expected one, with everything
/// needed to reproduce it; `Display` gives a readable report and a
/// `from_planes` call that rebuilds the ray's geometry.
#[derive(Clone, Copy, Debug)]
pub struct Mismatch {
    /// What differs.
    pub kind: MismatchKind,
    /// The ray.
    pub ray: IndexRay,
    /// The expected (reference) answer.
    pub expected: Option<Hit>,
    /// The traversal's answer.
    pub got: Option<Hit>,
}

/// `t` tolerance: relative, and absolute in integer units along the ray.
const T_REL: f64 = 1e-6;
const T_ABS_UNITS: f64 = 1e-3;

/// Whether two hit parameters agree: within `1e-6` relative, or `1e-3`
/// integer units of distance along `ray`.
pub fn t_close(ray: &IndexRay, a: f64, b: f64) -> bool {
    if a == b {
        return true;
    }
    let diff = (a - b).abs();
    let speed = ray.dir().iter().map(|c| c * c).sum::<f64>().sqrt();
    diff <= T_REL * a.abs().max(b.abs()) || diff * speed <= T_ABS_UNITS
}

/// Compare a traversal's answer with the expected one: same leaf index,
/// kind and cell, `t` within [`t_close`].
///
/// # Errors
/// The [`Mismatch`] when they differ.
pub fn compare(ray: &IndexRay, expected: Option<Hit>, got: Option<Hit>) -> Result<(), Box<Mismatch>> {
    let kind = match (expected, got) {
        (None, None) => return Ok(()),
        (Some(e), Some(g)) if (e.leaf, e.kind, e.cell) == (g.leaf, g.kind, g.cell) => {
            if t_close(ray, e.t, g.t) {
                return Ok(());
            }
            MismatchKind::Distance
        }
        _ => MismatchKind::Leaf,
    };
    Err(Box::new(Mismatch {
        kind,
        ray: *ray,
        expected,
        got,
    }))
}

/// Trace `ray` with `trace` and compare with [`reference::trace`].
///
/// # Errors
/// The [`Mismatch`] when they differ.
pub fn check(trace: TraceFn, tree: &Tree, ray: &IndexRay) -> Result<(), Box<Mismatch>> {
    let got = trace(tree, ray, &mut Stats::default());
    compare(ray, reference::trace(tree, ray), got)
}

fn describe(hit: &Option<Hit>) -> String {
    match hit {
        None => "miss".into(),
        Some(h) => format!(
            "leaf {} {} depth {} cell {:?} (origin {:?}, edge {}) t = {}",
            h.leaf,
            h.kind.name(),
            h.cell.depth(),
            h.cell.cell(),
            h.cell.origin(),
            h.cell.edge(),
            h.t
        ),
    }
}

/// A ray in words: main axis, direction, plane points (ticks and units),
/// start, origin and direction, and the call that rebuilds its geometry.
pub fn describe_ray(ray: &IndexRay) -> String {
    let axis = ["x", "y", "z"];
    let (lower, upper) = ray.planes();
    let u = |p: [i64; 2]| [p[0] as f64 / ONE as f64, p[1] as f64 / ONE as f64];
    format!(
        "main {}{} octant {:03b} lower {:?} upper {:?} ticks (units {:?} -> {:?}), start {:?}, misses {}, \
         origin {:?} dir {:?}\n    rebuild: IndexRay::from_planes({}, {:?}, {:?}, {}, {:?}) (same points), \
         or IndexRay::from_float({:?}, {:?}) (the same ray if it was made so)",
        if ray.positive() { "+" } else { "-" },
        axis[ray.main()],
        ray.octant(),
        lower,
        upper,
        u(lower),
        u(upper),
        ray.start(),
        ray.misses(),
        ray.origin(),
        ray.dir(),
        ray.main(),
        lower,
        upper,
        ray.positive(),
        ray.start(),
        ray.origin(),
        ray.dir(),
    )
}

impl fmt::Display for Mismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let what = match self.kind {
            MismatchKind::Leaf => "wrong leaf",
            MismatchKind::Distance => "wrong t",
        };
        write!(
            f,
            "{what}\n  ray: {}\n  expected: {}\n  got:      {}",
            describe_ray(&self.ray),
            describe(&self.expected),
            describe(&self.got)
        )
    }
}

/// How many first mismatches a [`Tally`] keeps for its report.
const KEEP: usize = 5;

/// Counts of rays and mismatches over one suite, with the first few
/// mismatches kept (each with a context line such as the tree) for the
/// report.
#[derive(Clone, Debug, Default)]
pub struct Tally {
    /// The suite's name.
    pub name: String,
    /// Rays compared.
    pub rays: u64,
    /// Rays where the expected answer is a hit (counted by [`Tally::run`]).
    pub hits: u64,
    /// Rays with a different leaf.
    pub wrong_leaf: u64,
    /// Rays with the right leaf but a different `t`.
    pub wrong_t: u64,
    /// The traversal's counters, summed.
    pub stats: Stats,
    /// The first few mismatches, rendered.
    pub first: Vec<String>,
}

impl Tally {
    /// An empty tally.
    pub fn new(name: impl Into<String>) -> Tally {
        Tally {
            name: name.into(),
            ..Default::default()
        }
    }

    /// Trace `ray` in `tree` with `trace`, compare with `expected` (usually
    /// `reference::trace(tree, ray)`) and count; `context` names the case in
    /// the report (called only on a mismatch that is kept).
    pub fn run(
        &mut self,
        trace: TraceFn,
        tree: &Tree,
        ray: &IndexRay,
        expected: Option<Hit>,
        context: impl FnOnce() -> String,
    ) {
        let got = trace(tree, ray, &mut self.stats);
        if expected.is_some() {
            self.hits += 1;
        }
        self.record(compare(ray, expected, got), context);
    }

    /// Count one comparison.
    pub fn record(&mut self, res: Result<(), Box<Mismatch>>, context: impl FnOnce() -> String) {
        self.rays += 1;
        let err = match res {
            Ok(()) => return,
            Err(e) => e,
        };
        match err.kind {
            MismatchKind::Leaf => self.wrong_leaf += 1,
            MismatchKind::Distance => self.wrong_t += 1,
        }
        if self.first.len() < KEEP {
            self.first.push(format!("{}\n  case: {}", err, context()));
        }
    }

    /// Add another tally's counts (the kept mismatches fill up to the limit).
    pub fn merge(&mut self, other: Tally) {
        self.rays += other.rays;
        self.hits += other.hits;
        self.wrong_leaf += other.wrong_leaf;
        self.wrong_t += other.wrong_t;
        self.stats.nodes_visited += other.stats.nodes_visited;
        self.stats.leaves_tested += other.stats.leaves_tested;
        for m in other.first {
            if self.first.len() < KEEP {
                self.first.push(m);
            }
        }
    }

    /// Mismatches of either kind.
    pub fn mismatches(&self) -> u64 {
        self.wrong_leaf + self.wrong_t
    }

    /// One line: rays, mismatches by kind, agreement, and nodes per ray when
    /// the traversal's counters were collected.
    pub fn summary(&self) -> String {
        let agree = if self.rays == 0 {
            0.0
        } else {
            100.0 * (self.rays - self.mismatches()) as f64 / self.rays as f64
        };
        let mut s = format!(
            "{}: {} rays, {} mismatches ({} wrong leaf, {} wrong t), {:.3}% agree",
            self.name,
            self.rays,
            self.mismatches(),
            self.wrong_leaf,
            self.wrong_t,
            agree,
        );
        if self.stats.nodes_visited > 0 {
            s.push_str(&format!(
                ", {:.2} nodes/ray",
                self.stats.nodes_visited as f64 / self.rays as f64
            ));
        }
        s
    }

    /// The summary followed by the kept mismatches.
    pub fn report(&self) -> String {
        let mut s = self.summary();
        for (i, m) in self.first.iter().enumerate() {
            s.push_str(&format!("\n#{} {m}", i + 1));
        }
        s
    }

    /// # Panics
    /// If no ray was compared or any mismatched; the message is
    /// [`Tally::report`].
    pub fn assert_clean(&self) {
        assert!(self.rays > 0, "{}: no rays were compared", self.name);
        assert!(self.mismatches() == 0, "{}", self.report());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ROOT_TICKS;

    #[test]
    fn check_reports_readably() {
        let tree = all_masks_depth1(0b1000_0001);
        let ray = IndexRay::from_planes(0, [0, 0], [ROOT_TICKS, ROOT_TICKS], true, None);
        let never: TraceFn = |_, _, _| None;
        let err = check(never, &tree, &ray).unwrap_err();
        assert_eq!(err.kind, MismatchKind::Leaf);
        let text = err.to_string();
        assert!(
            text.contains("expected: leaf 0 boundary-voxel depth 1 cell [0, 0, 0]"),
            "{text}"
        );
        assert!(text.contains("got:      miss"), "{text}");
        assert!(
            text.contains("IndexRay::from_planes(0, [0, 0], [268435456, 268435456], true, None)"),
            "{text}"
        );
        assert!(check(|t, r, _| reference::trace(t, r), &tree, &ray).is_ok());
    }
}

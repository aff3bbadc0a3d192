//! Test support shared by the sources' unit tests: a brute-force check that
//! classification is conservative and monotone.
//!
//! Not here: anything compiled outside `cfg(test)`.

use octree_core::{CellBox, Class, Frame, Solid};

/// Walk every cell down to `depth` (also below `Inside` and `Outside` cells,
/// to check monotonicity) and check by sampling `k^3` points per cell that
/// `Inside` cells hold only inside points (closed box) and `Outside` cells
/// hold no inside point (open box). Returns how many cells were `Inside`,
/// `Outside` and `Boundary`.
///
/// # Panics
/// On the first cell that breaks the contract.
pub(crate) fn check_conservative(
    solid: &dyn Solid,
    inside: impl Fn([f64; 3]) -> bool,
    depth: u8,
    k: usize,
) -> [usize; 3] {
    let frame = Frame::fit(&solid.bounds(), 0.05).expect("bounds fit");
    let mut counts = [0usize; 3];
    walk(solid, &frame, &inside, CellBox::ROOT, None, depth, k, &mut counts);
    assert!(counts[2] > 0, "no boundary cell at all");
    counts
}

#[allow(clippy::too_many_arguments)] // A test-only recursion that carries its whole context.
fn walk(
    solid: &dyn Solid,
    frame: &Frame,
    inside: &impl Fn([f64; 3]) -> bool,
    cell: CellBox,
    parent: Option<Class>,
    depth: u8,
    k: usize,
    counts: &mut [usize; 3],
) {
    let b = frame.cell_to_world(&cell);
    let c = solid.classify(&b);
    if let Some(pc @ (Class::Inside | Class::Outside)) = parent {
        assert_eq!(c, pc, "not monotone at {cell:?}: parent {pc:?}, child {c:?}");
    }
    match c {
        Class::Inside => counts[0] += 1,
        Class::Outside => counts[1] += 1,
        Class::Boundary => counts[2] += 1,
    }
    if c != Class::Boundary {
        for i in 0..k {
            for j in 0..k {
                for l in 0..k {
                    // Inside: the closed box (corners included); Outside: the open box.
                    let t = |n: usize| match c {
                        Class::Inside => n as f64 / (k - 1) as f64,
                        _ => (n as f64 + 0.5) / k as f64,
                    };
                    let p = [t(i), t(j), t(l)];
                    let p = [0, 1, 2].map(|a| b.min[a] + p[a] * (b.max[a] - b.min[a]));
                    assert_eq!(inside(p), c == Class::Inside, "{c:?} cell {cell:?} wrong at {p:?}");
                }
            }
        }
    }
    if cell.depth() < depth {
        for ch in 0..8 {
            walk(solid, frame, inside, cell.child(ch), Some(c), depth, k, counts);
        }
    }
}

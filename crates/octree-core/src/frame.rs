//! The integer frame: the root cube, cell boxes, child numbering and the
//! world <-> integer transform.
//!
//! Not here: rays (see `octree-trace`) and anything that depends on a tree.

/// log2 of the root cube's edge in integer units.
pub const ROOT_LOG2: u32 = 14;
/// Edge of the root cube in integer units (2^14 = 16384).
pub const ROOT_EDGE: u32 = 1 << ROOT_LOG2;
/// Deepest supported level: at depth 14 a cell is one integer unit.
pub const MAX_DEPTH: u8 = ROOT_LOG2 as u8;

/// Bit of a child index set by the upper half along X.
pub const CHILD_X: u8 = 0b100;
/// Bit of a child index set by the upper half along Y.
pub const CHILD_Y: u8 = 0b010;
/// Bit of a child index set by the upper half along Z.
pub const CHILD_Z: u8 = 0b001;

/// Child index of the octant with the given upper-half flags: `x<<2 | y<<1 | z`.
///
/// O(1).
#[inline]
pub const fn child_index(x: bool, y: bool, z: bool) -> u8 {
    ((x as u8) << 2) | ((y as u8) << 1) | (z as u8)
}

/// The child of a node at depth `depth` (`< MAX_DEPTH`) that holds the
/// integer point `q` (each coordinate below [`ROOT_EDGE`]): bit
/// `MAX_DEPTH - 1 - depth` of each coordinate, as [`child_index`] orders
/// them. O(1).
#[inline]
pub const fn child_index_at(q: [u32; 3], depth: u8) -> u8 {
    let s = MAX_DEPTH - 1 - depth;
    ((((q[0] >> s) & 1) << 2) | (((q[1] >> s) & 1) << 1) | ((q[2] >> s) & 1)) as u8
}

/// The upper-half flag of `child` along `axis` (0 = X, 1 = Y, 2 = Z).
#[inline]
pub const fn child_bit(child: u8, axis: usize) -> u32 {
    ((child >> (2 - axis)) & 1) as u32
}

/// An axis-aligned cell of the octree: origin and depth.
///
/// Invariants (enforced by the constructors): `depth <= MAX_DEPTH`; each
/// origin coordinate is a multiple of the edge `2^(14 - depth)` and the cell
/// lies inside the root cube. Cells are half-open: `[origin, origin + edge)`
/// on every axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct CellBox {
    origin: [u32; 3],
    depth: u8,
}

impl CellBox {
    /// The root cube `[0, 2^14)^3`.
    pub const ROOT: CellBox = CellBox {
        origin: [0; 3],
        depth: 0,
    };

    /// The cell at integer cell coordinates `cell` (in units of the cell's own
    /// edge) at `depth`; `None` if the depth or coordinates are out of range.
    pub fn from_cell(cell: [u32; 3], depth: u8) -> Option<CellBox> {
        if depth > MAX_DEPTH {
            return None;
        }
        let n = 1u32 << depth;
        if cell.iter().any(|&c| c >= n) {
            return None;
        }
        let shift = ROOT_LOG2 - depth as u32;
        Some(CellBox {
            origin: cell.map(|c| c << shift),
            depth,
        })
    }

    /// Origin (lowest corner) in integer units.
    #[inline]
    pub fn origin(&self) -> [u32; 3] {
        self.origin
    }

    /// Depth (0 = root).
    #[inline]
    pub fn depth(&self) -> u8 {
        self.depth
    }

    /// Edge length in integer units: `2^(14 - depth)`.
    #[inline]
    pub fn edge(&self) -> u32 {
        1 << (ROOT_LOG2 - self.depth as u32)
    }

    /// Coordinates in units of this cell's edge (what `octree trace` prints).
    #[inline]
    pub fn cell(&self) -> [u32; 3] {
        let shift = ROOT_LOG2 - self.depth as u32;
        self.origin.map(|o| o >> shift)
    }

    /// The child `idx` (0..8, numbered `x<<2 | y<<1 | z`).
    ///
    /// # Panics
    /// In debug builds, if this cell is already at `MAX_DEPTH` or `idx >= 8`.
    #[inline]
    pub fn child(&self, idx: u8) -> CellBox {
        debug_assert!(self.depth < MAX_DEPTH && idx < 8);
        let half = self.edge() >> 1;
        let mut origin = self.origin;
        for (axis, o) in origin.iter_mut().enumerate() {
            *o += child_bit(idx, axis) * half;
        }
        CellBox {
            origin,
            depth: self.depth + 1,
        }
    }

    /// Whether a face of this cell lies on a face of the root cube.
    #[inline]
    pub fn touches_root_face(&self) -> bool {
        let e = self.edge();
        self.origin.iter().any(|&o| o == 0 || o + e == ROOT_EDGE)
    }

    /// The outward normal of a root-cube face that this cell lies on (the
    /// first found in the order -X, +X, -Y, +Y, -Z, +Z), if any.
    pub fn root_face_normal(&self) -> Option<[f32; 3]> {
        let e = self.edge();
        for axis in 0..3 {
            let mut n = [0.0f32; 3];
            if self.origin[axis] == 0 {
                n[axis] = -1.0;
                return Some(n);
            }
            if self.origin[axis] + e == ROOT_EDGE {
                n[axis] = 1.0;
                return Some(n);
            }
        }
        None
    }
}

/// An axis-aligned box in world units (closed: `min <= max`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Lowest corner.
    pub min: [f64; 3],
    /// Highest corner.
    pub max: [f64; 3],
}

impl Aabb {
    /// The box spanned by two corners.
    pub fn new(min: [f64; 3], max: [f64; 3]) -> Aabb {
        Aabb { min, max }
    }
}

/// The world <-> integer transform: `integer = (world - offset) * scale`.
///
/// Invariant: `scale` is finite and positive, `offset` is finite. The frame
/// maps a cube of world edge `ROOT_EDGE / scale` onto the root.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame {
    scale: f64,
    offset: [f64; 3],
}

impl Frame {
    /// The identity-like frame in which world units are integer units.
    pub const UNIT: Frame = Frame {
        scale: 1.0,
        offset: [0.0; 3],
    };

    /// A frame from an explicit scale and offset; `None` unless both are
    /// finite and the scale positive.
    pub fn new(scale: f64, offset: [f64; 3]) -> Option<Frame> {
        (scale.is_finite() && scale > 0.0 && offset.iter().all(|o| o.is_finite())).then_some(Frame { scale, offset })
    }

    /// The frame that maps `bounds`, made cubic about its centre and padded by
    /// the fraction `margin` of its largest extent on each side, onto the root.
    /// `None` for empty, degenerate or non-finite bounds.
    pub fn fit(bounds: &Aabb, margin: f64) -> Option<Frame> {
        let ext: Vec<f64> = (0..3).map(|a| bounds.max[a] - bounds.min[a]).collect();
        let side = ext.iter().cloned().fold(0.0, f64::max) * (1.0 + 2.0 * margin);
        if !(side.is_finite() && side > 0.0) {
            return None;
        }
        let offset = [0, 1, 2].map(|a| (bounds.min[a] + bounds.max[a]) * 0.5 - side * 0.5);
        Frame::new(ROOT_EDGE as f64 / side, offset)
    }

    /// Integer units per world unit.
    #[inline]
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// World position of the integer origin.
    #[inline]
    pub fn offset(&self) -> [f64; 3] {
        self.offset
    }

    /// World point -> integer frame (as f64, not rounded).
    #[inline]
    pub fn to_integer(&self, p: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|a| (p[a] - self.offset[a]) * self.scale)
    }

    /// World direction -> integer frame (the same ray parameter `t`: a
    /// point `o + t d` maps to `to_integer(o) + t dir_to_integer(d)`).
    #[inline]
    pub fn dir_to_integer(&self, d: [f64; 3]) -> [f64; 3] {
        d.map(|c| c * self.scale)
    }

    /// Integer frame point -> world.
    #[inline]
    pub fn to_world(&self, p: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|a| p[a] / self.scale + self.offset[a])
    }

    /// The world box of a cell.
    pub fn cell_to_world(&self, cell: &CellBox) -> Aabb {
        let o = cell.origin().map(f64::from);
        let e = cell.edge() as f64;
        Aabb::new(self.to_world(o), self.to_world([o[0] + e, o[1] + e, o[2] + e]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn child_numbering_matches_paper() {
        assert_eq!(child_index(true, false, false), 4);
        // The point's child at every depth is the child whose cell holds it.
        let q = [9306, 7679, 4850];
        let mut cell = CellBox::ROOT;
        for depth in 0..MAX_DEPTH {
            let c = child_index_at(q, depth);
            cell = cell.child(c);
            let (o, e) = (cell.origin(), cell.edge());
            assert!(
                (0..3).all(|a| o[a] <= q[a] && q[a] < o[a] + e),
                "depth {depth}: {cell:?}"
            );
        }
        assert_eq!(cell.edge(), 1);
        assert_eq!(child_index(false, true, false), 2);
        assert_eq!(child_index(false, false, true), 1);
        let c = CellBox::ROOT.child(child_index(true, false, true));
        assert_eq!(c.origin(), [8192, 0, 8192]);
        assert_eq!(c.edge(), 8192);
        assert_eq!(c.cell(), [1, 0, 1]);
    }

    #[test]
    fn frame_round_trip_and_cubic() {
        let b = Aabb::new([-1.0, 0.0, 2.0], [1.0, 4.0, 3.0]);
        let f = Frame::fit(&b, 0.0).unwrap();
        assert_eq!(f.scale(), 16384.0 / 4.0);
        let p = [0.25, 1.5, 2.5];
        let q = f.to_world(f.to_integer(p));
        for a in 0..3 {
            assert!((p[a] - q[a]).abs() < 1e-12);
        }
        assert!(Frame::fit(&Aabb::new([0.0; 3], [0.0; 3]), 0.0).is_none());
        assert!(Frame::fit(&Aabb::new([0.0; 3], [f64::NAN; 3]), 0.0).is_none());
    }

    #[test]
    fn from_cell_rejects_out_of_range() {
        assert!(CellBox::from_cell([0, 0, 0], 15).is_none());
        assert!(CellBox::from_cell([2, 0, 0], 1).is_none());
        assert_eq!(CellBox::from_cell([1, 1, 1], 1).unwrap().origin(), [8192; 3]);
    }
}

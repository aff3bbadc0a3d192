//! The spatial index of a large `Union` (issue 14, "slow": 4,700 balls as
//! `Spheres([...])` tested every member in every cell). The tree is the same
//! as the unindexed union's, and the work per cell no longer grows with the
//! member count (counted in classifications, not timed).

use std::sync::atomic::{AtomicU64, Ordering};

use octree_core::{Aabb, BuildOptions, ChannelSpec, Class, Form, Solid, Sphere, Surface, Union, build};

/// Classifications of the members (`MEMBER`) and of the union (`UNION`).
static MEMBER: AtomicU64 = AtomicU64::new(0);
static UNION: AtomicU64 = AtomicU64::new(0);

/// A solid that counts its classifications in `counter`.
struct Counted<S> {
    solid: S,
    counter: &'static AtomicU64,
}

impl<S: Solid> Solid for Counted<S> {
    fn bounds(&self) -> Aabb {
        self.solid.bounds()
    }
    fn classify(&self, b: &Aabb) -> Class {
        self.counter.fetch_add(1, Ordering::Relaxed);
        self.solid.classify(b)
    }
    fn surface(&self, b: &Aabb) -> Surface {
        self.solid.surface(b)
    }
}

/// `n` balls on a jittered grid in [-1, 1]^3, fixed.
fn balls(n: usize) -> Vec<Sphere> {
    let mut s = 0x1234_5678_9abc_def0u64;
    let mut r = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|i| Sphere {
            centre: [r() * 2.0 - 1.0, r() * 2.0 - 1.0, r() * 2.0 - 1.0],
            radius: 0.02 + 0.08 * r(),
            colour: [(i * 7 % 256) as u8, (i * 13 % 256) as u8, 90],
        })
        .collect()
}

fn opts() -> BuildOptions {
    BuildOptions {
        depth: 6,
        form: Form::Volume,
        channels: ChannelSpec::default(),
        threads: 1,
        ..Default::default()
    }
}

fn flat(b: &[Sphere]) -> Union {
    Union::new(b.iter().map(|s| Box::new(*s) as Box<dyn Solid + Send>).collect()).unwrap()
}

/// The same union as groups of at most `Union::INDEXED_FROM` members
/// (none indexed): the same classification, surface and points by the
/// union's rules.
fn grouped(b: &[Sphere]) -> Union {
    let groups = b
        .chunks(Union::INDEXED_FROM)
        .map(|c| Box::new(flat(c)) as Box<dyn Solid + Send>)
        .collect::<Vec<_>>();
    // At most INDEXED_FROM groups per level.
    let mut level = groups;
    while level.len() > Union::INDEXED_FROM {
        let mut next = Vec::new();
        let mut it = level.into_iter().peekable();
        while it.peek().is_some() {
            let chunk: Vec<_> = it.by_ref().take(Union::INDEXED_FROM).collect();
            next.push(Box::new(Union::new(chunk).unwrap()) as Box<dyn Solid + Send>);
        }
        level = next;
    }
    Union::new(level).unwrap()
}

#[test]
fn an_indexed_union_builds_the_same_tree() {
    let b = balls(300);
    let mut o = opts();
    o.channels = ChannelSpec {
        normal: Some(octree_core::NormalEncoding::Oct16),
        colour: Some(octree_core::ColourEncoding::Rgb8),
        ..Default::default()
    };
    let a = build(&flat(&b), &o, &|_| {}).unwrap();
    let g = build(&grouped(&b), &o, &|_| {}).unwrap();
    assert!(a.n_leaves() > 1000, "a real tree: {} leaves", a.n_leaves());
    assert_eq!(a.to_bytes(), g.to_bytes());
}

#[test]
fn an_indexed_union_classifies_only_the_members_near_a_cell() {
    let n = 2000;
    let members = balls(n)
        .into_iter()
        .map(|solid| {
            Box::new(Counted {
                solid,
                counter: &MEMBER,
            }) as Box<dyn Solid + Send>
        })
        .collect();
    let u = Counted {
        solid: Union::new(members).unwrap(),
        counter: &UNION,
    };
    let t = build(&u, &opts(), &|_| {}).unwrap();
    assert!(t.n_leaves() > 1000);
    let per_cell = MEMBER.load(Ordering::Relaxed) as f64 / UNION.load(Ordering::Relaxed) as f64;
    // Unindexed, every cell tested all 2,000 members but those after the
    // first that holds it (measured with the index switched off: 1,921.2
    // per cell).
    assert!(per_cell < 50.0, "{per_cell:.1} member classifications per cell");
}

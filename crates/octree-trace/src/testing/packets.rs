//! Packets around a ray under test: [`packet_trace`] traces a ray as one
//! lane of a packet of eight ([`crate::trace_packet`]) and checks every lane
//! against the single walk, so that every suite written against a
//! [`TraceFn`] tests the packet walk too, lanes interacting.

use octree_core::Tree;

use super::SplitMix64;
use crate::{Hit, IndexRay, ONE, PACKET_LANES, Stats, trace, trace_packet};

/// Eight rays around `ray`, `ray` itself in lane `seed % 8`: the others are
/// its line with both points shifted by a few ticks up to a few units
/// (mostly the same set-up, so that they walk with it), one of them reversed
/// (another set-up, traced in its own packet).
pub fn packet_around(ray: &IndexRay, seed: u64) -> ([IndexRay; PACKET_LANES], usize) {
    let mut rng = SplitMix64::new(seed ^ 0x5eed_0f9a_c4e7);
    let (lower, upper) = ray.planes();
    let me = (seed % PACKET_LANES as u64) as usize;
    let steps = [0, 1, -1, ONE / 2, -ONE / 2, 3 * ONE, -3 * ONE, ONE * 37];
    let mut lanes = [*ray; PACKET_LANES];
    for (l, lane) in lanes.iter_mut().enumerate() {
        if l == me {
            continue;
        }
        let mut d = || rng.pick(&steps);
        let lo = [lower[0] + d(), lower[1] + d()];
        let up = [upper[0] + d(), upper[1] + d()];
        let positive = ray.positive() != (l == (me + 5) % PACKET_LANES);
        *lane = IndexRay::from_planes(ray.main(), lo, up, positive, ray.start());
    }
    (lanes, me)
}

/// [`crate::trace`] of `ray` through the packet walk: `ray` traced in a
/// packet with seven neighbours ([`packet_around`]); returns its lane's hit
/// and adds its lane's counters.
///
/// # Panics
/// When any lane's hit or counters differ from the single walk's (a
/// mismatch of the packet walk, which the caller's test reports).
pub fn packet_trace(tree: &Tree, ray: &IndexRay, stats: &mut Stats) -> Option<Hit> {
    let (lower, upper) = ray.planes();
    let seed = (lower[0] ^ upper[1].rotate_left(17) ^ lower[1].rotate_left(31) ^ upper[0].rotate_left(47)) as u64;
    let (lanes, me) = packet_around(ray, seed);
    let mut hits = [None; PACKET_LANES];
    let mut got = [Stats::default(); PACKET_LANES];
    trace_packet(tree, &lanes, &mut hits, &mut got);
    for l in 0..PACKET_LANES {
        let mut s = Stats::default();
        let single = trace(tree, &lanes[l], &mut s);
        assert!(
            hits[l] == single && got[l] == s,
            "packet lane {l} of {lanes:?}: {:?} {:?}, the single walk {single:?} {s:?}",
            hits[l],
            got[l]
        );
    }
    stats.nodes_visited += got[me].nodes_visited;
    stats.leaves_tested += got[me].leaves_tested;
    hits[me]
}

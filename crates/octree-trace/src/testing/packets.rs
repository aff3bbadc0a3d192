//! Packets around a ray under test: [`packet_trace`] traces a ray as one
//! lane of a packet ([`crate::trace_packet`]) on every SIMD
//! path this CPU has and checks every lane against the single walk, so that
//! every suite written against a [`TraceFn`] tests each path of the packet
//! kernel too, lanes interacting.

use octree_core::Tree;

use super::SplitMix64;
use crate::{Hit, IndexRay, ONE, PACKET_LANES, Simd, Stats, trace, trace_packet};

/// [`PACKET_LANES`] rays around `ray`, `ray` itself in lane `seed % PACKET_LANES`: the others are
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

/// The SIMD paths this CPU runs, the portable one first.
pub fn simd_paths() -> Vec<Simd> {
    Simd::ALL.into_iter().filter(|p| p.available()).collect()
}

/// [`crate::trace`] of `ray` through the packet kernel: `ray` traced in a
/// packet with fifteen neighbours ([`packet_around`]) on every path of
/// (one packet of sixteen on AVX-512, two of eight on the other paths)
/// [`simd_paths`]; returns its lane's hit and adds its lane's counters.
///
/// # Panics
/// When any lane's hit or counters differ from the single walk's on any
/// path (a mismatch of the packet kernel, which the caller's test reports).
pub fn packet_trace(tree: &Tree, ray: &IndexRay, stats: &mut Stats) -> Option<Hit> {
    let (lower, upper) = ray.planes();
    let seed = (lower[0] ^ upper[1].rotate_left(17) ^ lower[1].rotate_left(31) ^ upper[0].rotate_left(47)) as u64;
    let (lanes, me) = packet_around(ray, seed);
    let mut single = [None; PACKET_LANES];
    let mut want = [Stats::default(); PACKET_LANES];
    for l in 0..PACKET_LANES {
        single[l] = trace(tree, &lanes[l], &mut want[l]);
    }
    for path in simd_paths() {
        let mut hits = [None; PACKET_LANES];
        let mut got = [Stats::default(); PACKET_LANES];
        trace_packet(path, tree, &lanes, false, &mut hits, &mut got);
        for l in 0..PACKET_LANES {
            assert!(
                hits[l] == single[l]
                    && hits[l].map(|h| h.t.to_bits()) == single[l].map(|h| h.t.to_bits())
                    && got[l] == want[l],
                "{} packet lane {l} of {lanes:?}: {:?} {:?}, the single walk {:?} {:?}",
                path.name(),
                hits[l],
                got[l],
                single[l],
                want[l]
            );
        }
    }
    stats.nodes_visited += want[me].nodes_visited;
    stats.leaves_tested += want[me].leaves_tested;
    single[me]
}

/// [`crate::trace_packet`] with one filter per ray (`filters[i]` for
/// `rays[i]`) instead of the surface test: each hit the first leaf its own
/// filter accepts, so tests can prove the kernel's leaf tests with filters
/// of their own (the public packet call's only filter is the surface test).
///
/// # Panics
/// If this CPU lacks `simd`, or `filters`, `hits` or `stats` differ from
/// `rays` in length.
pub fn packet_with_filters<F: crate::LeafFilter>(
    simd: Simd,
    tree: &Tree,
    rays: &[IndexRay],
    filters: &mut [F],
    hits: &mut [Option<Hit>],
    stats: &mut [Stats],
) {
    crate::integer::trace_packet_filtered(simd, tree, rays, filters, hits, stats);
}

//! The packet walk (`trace_packet`) against the exact reference and the
//! single walk: every suite of `suites` run with `testing::packet_trace`,
//! which traces each ray as one lane of a packet of eight (seven shifted
//! neighbours, one of them reversed) and fails when any lane's hit or node
//! count differs from `integer::trace`'s; the reference checks the ray's
//! own lane. Small cubes exhaustively, random trees to depth 14 with the
//! hard rays, the structural scenes, generic rays, the 48 symmetries.

mod suites;

use octree_core::{CellBox, Form, NodeKind};
use octree_trace::testing::{aimed_ray, compare, hard_rays, packet_trace, random_ray, random_tree};
use octree_trace::{
    IndexRay, LeafFilter, PACKET_LANES, Stats, reference, trace, trace_packet, trace_packet_with, trace_with,
};
use suites::Slopes;

#[test]
fn depth1_all_masks_every_main_axis_and_direction() {
    for main in 0..3 {
        for positive in [true, false] {
            suites::depth1_all_masks(packet_trace, main, positive, Slopes::Main).assert_clean();
        }
    }
}

#[test]
fn depth1_all_masks_steep_lines() {
    for main in 0..3 {
        suites::depth1_all_masks(packet_trace, main, true, Slopes::Steep).assert_clean();
    }
}

#[test]
fn depth2_random_trees_full_window() {
    suites::small_random_trees(packet_trace, 2, 0..3, 1).assert_clean();
}

#[test]
fn hard_rays_in_random_trees() {
    suites::hard_rays_in_random_trees(packet_trace, &[1, 2, 3, 5, 9, 12, 14]).assert_clean();
}

#[test]
fn hard_rays_in_structural_trees() {
    suites::hard_rays_in_structural_trees(packet_trace, &[1, 3, 9, 14]).assert_clean();
}

#[test]
fn generic_rays() {
    suites::generic_rays(packet_trace, &[4, 9, 14], 400).assert_clean();
}

#[test]
fn all_48_symmetries_on_generic_rays() {
    let res = suites::all_symmetries_generic(packet_trace, 60);
    res.transformed.assert_clean();
    res.metamorphic.assert_clean();
}

/// Random trees of every depth 0 to 14, both forms; random, aimed and hard
/// rays in packets of eight as they come (mixed set-ups, starts inside and
/// outside the cube): every lane the reference's hit and the single walk's
/// counters.
#[test]
fn random_scenes_in_mixed_packets() {
    for depth in 0..=14u8 {
        for (k, form) in [Form::Shell, Form::Volume].into_iter().enumerate() {
            let seed = 1000 + 2 * depth as u64 + k as u64;
            let tree = random_tree(seed, depth, 0.4, form);
            let hard = hard_rays(depth);
            let rays: Vec<IndexRay> = (0..200)
                .map(|s| random_ray(seed * 7919 + s, depth))
                .chain((0..200).map(|s| aimed_ray(seed * 104_729 + s, &tree)))
                .chain(hard.iter().step_by(7).copied())
                .collect();
            let mut hits = vec![None; rays.len()];
            let mut stats = vec![Stats::default(); rays.len()];
            trace_packet(&tree, &rays, &mut hits, &mut stats);
            for (i, ray) in rays.iter().enumerate() {
                let mut s = Stats::default();
                assert_eq!(
                    hits[i],
                    trace(&tree, ray, &mut s),
                    "depth {depth} {form:?} ray {i}: {ray:?}"
                );
                assert_eq!(stats[i], s, "depth {depth} {form:?} ray {i}: counters");
                compare(ray, reference::trace(&tree, ray), hits[i])
                    .unwrap_or_else(|m| panic!("depth {depth} {form:?}: {m}"));
            }
            assert!(rays.len() > PACKET_LANES);
        }
    }
}

/// A filter that rejects the leaves whose index falls in one residue class
/// (a different one per lane), counting what it was asked.
#[derive(Clone, Copy)]
struct Reject {
    modulus: u32,
    class: u32,
    asked: u32,
}

impl LeafFilter for Reject {
    fn accept(&mut self, leaf: u32, _: NodeKind, cell: CellBox) -> bool {
        self.asked += 1;
        (leaf + cell.depth() as u32) % self.modulus != self.class
    }
}

/// The filtered packet walk: each lane's hit is `trace_with`'s with the
/// same filter (a rejected leaf is passed, the lane goes on behind it), and
/// each filter is asked about the same leaves in the same number.
#[test]
fn filtered_packets_equal_the_filtered_single_walk() {
    for depth in [1u8, 2, 4, 7, 9, 12, 14] {
        for (k, form) in [Form::Shell, Form::Volume].into_iter().enumerate() {
            let seed = 5000 + 2 * depth as u64 + k as u64;
            let tree = random_tree(seed, depth, 0.5, form);
            let hard = hard_rays(depth);
            let rays: Vec<IndexRay> = (0..160)
                .map(|s| aimed_ray(seed * 31 + s, &tree))
                .chain((0..80).map(|s| random_ray(seed * 17 + s, depth)))
                .chain(hard.iter().step_by(11).copied())
                .collect();
            let filter = |i: usize| Reject {
                modulus: 2 + (i % 3) as u32,
                class: (i % 2) as u32,
                asked: 0,
            };
            for chunk in (0..rays.len()).collect::<Vec<_>>().chunks(PACKET_LANES) {
                let lane_rays: Vec<IndexRay> = chunk.iter().map(|&i| rays[i]).collect();
                let mut filters: Vec<Reject> = chunk.iter().map(|&i| filter(i)).collect();
                let mut hits = vec![None; chunk.len()];
                let mut stats = vec![Stats::default(); chunk.len()];
                trace_packet_with(&tree, &lane_rays, &mut filters, &mut hits, &mut stats);
                for (j, &i) in chunk.iter().enumerate() {
                    let mut f = filter(i);
                    let mut s = Stats::default();
                    let single = trace_with(&tree, &rays[i], &mut f, &mut s);
                    assert_eq!(hits[j], single, "depth {depth} {form:?} ray {i}: {:?}", rays[i]);
                    assert_eq!(stats[j], s, "depth {depth} {form:?} ray {i}: counters");
                    assert_eq!(
                        filters[j].asked, f.asked,
                        "depth {depth} {form:?} ray {i}: leaves asked"
                    );
                }
            }
            // All rays in one call: the chunks after the first find their
            // filters by the ray's index in the call.
            let mut filters: Vec<Reject> = (0..rays.len()).map(filter).collect();
            let mut hits = vec![None; rays.len()];
            let mut stats = vec![Stats::default(); rays.len()];
            trace_packet_with(&tree, &rays, &mut filters, &mut hits, &mut stats);
            assert!(rays.len() > PACKET_LANES);
            for (i, ray) in rays.iter().enumerate() {
                let mut f = filter(i);
                let mut s = Stats::default();
                let single = trace_with(&tree, ray, &mut f, &mut s);
                assert_eq!(hits[i], single, "one call, depth {depth} {form:?} ray {i}: {ray:?}");
                assert_eq!(stats[i], s, "one call, depth {depth} {form:?} ray {i}: counters");
                assert_eq!(filters[i].asked, f.asked, "one call, ray {i}: leaves asked");
            }
        }
    }
}

//! The packet kernel (`trace_packet`) against the exact reference and
//! the single walk, on every SIMD path this CPU has (the portable one
//! always; AVX2 and AVX-512 where the CPU has them, the others named as
//! skipped by `simd_paths_this_cpu_runs`): every suite of `suites` run with
//! `testing::packet_trace`, which traces each ray as one lane of a packet of
//! eight (seven shifted neighbours, one of them reversed) on each path and
//! fails when any lane's hit or node count differs from `integer::trace`'s;
//! the reference checks the ray's own lane. Small cubes exhaustively,
//! random trees to depth 14 with the hard rays, the structural scenes,
//! generic rays, the 48 symmetries.

mod suites;

use octree_core::Form;
use octree_trace::testing::{
    aimed_ray, compare, hard_rays, packet_trace, packet_with_filters, random_ray, random_tree, simd_paths,
};
use octree_trace::{IndexRay, PACKET_LANES, Query, Simd, Stats, Stop, reference, trace, trace_packet};
use suites::Reject;

suites::stand_in_suites!(packet_trace);

/// Which paths the suites here ran: the portable one always, and the ones
/// this CPU lacks named (as skipped) in the test's output.
#[test]
fn simd_paths_this_cpu_runs() {
    let paths = simd_paths();
    assert_eq!(paths[0], Simd::Scalar);
    for p in Simd::ALL {
        if p.available() {
            assert!(paths.contains(&p));
            println!("packet kernel path {}: tested", p.name());
        } else {
            println!("packet kernel path {}: skipped, this CPU lacks it", p.name());
        }
    }
    assert!(paths.contains(&Simd::detected()));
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
            let rays = suites::mixed_rays(seed, depth, &tree, 200, 7);
            for path in simd_paths() {
                let mut hits = vec![None; rays.len()];
                let mut stats = vec![Stats::default(); rays.len()];
                trace_packet(path, &tree, &rays, false, &mut hits, &mut stats);
                for (i, ray) in rays.iter().enumerate() {
                    let mut s = Stats::default();
                    let single = trace(&tree, ray, &mut s);
                    assert_eq!(hits[i], single, "{path:?} depth {depth} {form:?} ray {i}: {ray:?}");
                    assert_eq!(
                        hits[i].map(|h| h.t.to_bits()),
                        single.map(|h| h.t.to_bits()),
                        "{path:?} depth {depth} {form:?} ray {i}: t's bits"
                    );
                    assert_eq!(stats[i], s, "{path:?} depth {depth} {form:?} ray {i}: counters");
                    compare(ray, reference::trace(&tree, ray), hits[i])
                        .unwrap_or_else(|m| panic!("{path:?} depth {depth} {form:?}: {m}"));
                }
            }
            assert!(rays.len() > PACKET_LANES);
        }
    }
}

/// The filtered packet walk: each lane's hit is the filtered single walk's with the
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
            let filter = Reject::for_ray;
            for path in simd_paths() {
                for chunk in (0..rays.len()).collect::<Vec<_>>().chunks(PACKET_LANES) {
                    let lane_rays: Vec<IndexRay> = chunk.iter().map(|&i| rays[i]).collect();
                    let mut filters: Vec<Reject> = chunk.iter().map(|&i| filter(i)).collect();
                    let mut hits = vec![None; chunk.len()];
                    let mut stats = vec![Stats::default(); chunk.len()];
                    packet_with_filters(path, &tree, &lane_rays, &mut filters, &mut hits, &mut stats);
                    for (j, &i) in chunk.iter().enumerate() {
                        let mut f = filter(i);
                        let mut s = Stats::default();
                        let single = Query::new().stop(Stop::Filter(&mut f)).run(&tree, &rays[i], &mut s);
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
                packet_with_filters(path, &tree, &rays, &mut filters, &mut hits, &mut stats);
                assert!(rays.len() > PACKET_LANES);
                for (i, ray) in rays.iter().enumerate() {
                    let mut f = filter(i);
                    let mut s = Stats::default();
                    let single = Query::new().stop(Stop::Filter(&mut f)).run(&tree, ray, &mut s);
                    assert_eq!(hits[i], single, "one call, depth {depth} {form:?} ray {i}: {ray:?}");
                    assert_eq!(stats[i], s, "one call, depth {depth} {form:?} ray {i}: counters");
                    assert_eq!(filters[i].asked, f.asked, "one call, ray {i}: leaves asked");
                }
            }
        }
    }
}

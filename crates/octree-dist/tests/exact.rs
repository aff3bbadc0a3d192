//! The composite of a partitioned tree equals the single-process frame bit
//! for bit (colour, hit leaf, hit distance) for every number of ranks and
//! parts, through the whole driver (`render_distributed`) on ranks that are
//! threads of this process (`Threads`, a `Comm` over shared memory): the
//! same code path as under MPI but the transport.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Barrier, Mutex};

use octree_core::{Form, Tree};
use octree_dist::partition::{self, MANIFEST};
use octree_dist::{Comm, DistError, Distributed, render_distributed};
use octree_render::{Camera, RenderOptions, RenderedFrame, Schedule, Shading, render, schedule_by_name};
use octree_scene::Scene;

const DEFAULT: &str = include_str!("../../../fixtures/scenes/default.ron");

/// Ranks as threads: each collective writes its slot, waits, reads.
struct Threads {
    rank: usize,
    size: usize,
    slots: Arc<Mutex<Vec<Vec<Vec<u8>>>>>,
    barrier: Arc<Barrier>,
}

impl Threads {
    fn exchange(&self, mine: Vec<Vec<u8>>) -> Vec<Vec<Vec<u8>>> {
        self.slots.lock().unwrap()[self.rank] = mine;
        self.barrier.wait();
        let all = self.slots.lock().unwrap().clone();
        self.barrier.wait();
        all
    }
}

impl Comm for Threads {
    fn rank(&self) -> usize {
        self.rank
    }
    fn size(&self) -> usize {
        self.size
    }
    fn all_gather(&self, mine: &[u8]) -> Vec<Vec<u8>> {
        self.exchange(vec![mine.to_vec()])
            .into_iter()
            .map(|mut v| v.remove(0))
            .collect()
    }
    fn all_to_all(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        let all = self.exchange(out);
        all.into_iter().map(|from| from[self.rank].clone()).collect()
    }
    fn gather(&self, mine: Vec<u8>) -> Option<Vec<Vec<u8>>> {
        let all = self.all_gather(&mine);
        (self.rank == 0).then_some(all)
    }
}

/// Run `f` on `n` thread ranks; rank 0's result.
fn on_ranks<T: Send>(n: usize, f: impl Fn(&dyn Comm) -> T + Sync) -> Vec<T> {
    let slots = Arc::new(Mutex::new(vec![Vec::new(); n]));
    let barrier = Arc::new(Barrier::new(n));
    std::thread::scope(|s| {
        let hs: Vec<_> = (0..n)
            .map(|rank| {
                let c = Threads {
                    rank,
                    size: n,
                    slots: slots.clone(),
                    barrier: barrier.clone(),
                };
                let f = &f;
                s.spawn(move || f(&c))
            })
            .collect();
        hs.into_iter().map(|h| h.join().unwrap()).collect()
    })
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("octree-dist-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn scene(text: &str, depth: u8) -> (Tree, Camera, Shading) {
    let s = Scene::parse(text, "default.ron").unwrap().with_depth(depth).unwrap();
    let tree = s.build(2, None, &|_| {}).unwrap();
    let camera = s.view(&tree).with_size(160, 120).unwrap();
    (tree, camera, s.shading())
}

fn whole(tree: &Tree, cam: &Camera, sh: &Shading, schedule: &dyn Schedule) -> RenderedFrame {
    let opts = RenderOptions {
        threads: 2,
        want_depth: true,
        want_ids: true,
        surface: true,
        simd: None,
    };
    render(tree, cam, sh, schedule, &opts).unwrap()
}

fn distributed(
    dir: &Path,
    ranks: usize,
    cam: &Camera,
    sh: &Shading,
    schedule: &str,
) -> Vec<Result<Distributed, DistError>> {
    let view = |_: &Tree| Ok((*cam, sh.clone()));
    on_ranks(ranks, |c| {
        let s = schedule_by_name(schedule, None, 0).unwrap();
        let opts = RenderOptions {
            threads: 1,
            surface: true,
            ..RenderOptions::default()
        };
        render_distributed(c, dir, &view, s.as_ref(), &opts, Ok(()))
    })
}

fn assert_equal(want: &RenderedFrame, got: &Distributed, what: &str) {
    let f = got.frame.as_ref().expect("rank 0 has the frame");
    assert_eq!((f.width, f.height), (want.width, want.height));
    let differ = |a: &[u32], b: &[u32]| a.iter().zip(b).filter(|(x, y)| x != y).count();
    let ids = differ(&f.ids, want.ids.as_ref().unwrap());
    assert_eq!(ids, 0, "{what}: {ids} pixels with another hit leaf");
    let rgb = f.rgb.iter().zip(&want.rgb).filter(|(x, y)| x != y).count();
    assert_eq!(rgb, 0, "{what}: {rgb} colour channels differ");
    let bits = |d: &[f32]| d.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let depth = differ(&bits(&f.depth), &bits(want.depth.as_ref().unwrap()));
    assert_eq!(depth, 0, "{what}: {depth} pixels with another distance");
}

#[test]
fn composite_equals_the_whole_frame_for_every_rank_and_part_count() {
    let variants = [
        ("default", DEFAULT.to_string(), 7),
        (
            "surface",
            DEFAULT.replace("diffuse: false)", "diffuse: false, surface: Some(Plane8))"),
            7,
        ),
    ];
    for (name, text, depth) in variants {
        assert!(name == "default" || text.contains("Plane8"));
        let (tree, cam, sh) = scene(&text, depth);
        let overview = Camera::overview(&tree, 96, 72).unwrap();
        // Straight down the z axis through the cube's centre: rays along
        // cell boundaries.
        let f = tree.frame();
        let c = f.to_world([8192.0; 3]);
        let axis = Camera::new([c[0], c[1], c[2] + 40.0], c, [0.0, 1.0, 0.0], 30.0, 64, 48).unwrap();
        // From inside the root cube (above the floor, among the objects):
        // rays with a start.
        let inside = Camera::new([-3.0, 1.0, 3.0], [0.5, 1.0, -0.2], [0.0, 1.0, 0.0], 60.0, 64, 48).unwrap();
        let e = f.to_integer(inside.eye());
        assert!(
            e.iter().all(|c| (0.0..16384.0).contains(c)),
            "the eye is inside the root cube: {e:?}"
        );
        for form in [Form::Shell, Form::Volume] {
            let tree = if form == Form::Shell {
                tree.clone()
            } else {
                scene_volume(&text, depth)
            };
            for parts in [1u32, 2, 3, 4, 7] {
                let dir = scratch(&format!("{name}-{}-{parts}", form.name()));
                let m = partition::write(&tree, "t.oct", &dir, parts).unwrap();
                assert_eq!(m.parts.len(), parts as usize);
                assert_eq!(m.parts.iter().map(|p| p.leaves).sum::<u64>(), tree.n_leaves() as u64);
                for (cam, label) in [
                    (&cam, "scene"),
                    (&overview, "overview"),
                    (&axis, "axis"),
                    (&inside, "inside"),
                ] {
                    for schedule in ["full", "exact"] {
                        let want = whole(&tree, cam, &sh, schedule_by_name(schedule, None, 0).unwrap().as_ref());
                        assert!(want.stats.hits > 0, "the view sees the tree");
                        for ranks in 1..=4 {
                            let what = format!("{name} {} {parts} parts {ranks} ranks {label} {schedule}", form.name());
                            let got = distributed(&dir, ranks, cam, &sh, schedule);
                            let r0 = got.into_iter().next().unwrap().unwrap();
                            assert_equal(&want, &r0, &what);
                            assert_eq!(r0.ranks.len(), ranks);
                            let held: usize = r0.ranks.iter().map(|r| r.parts.len()).sum();
                            assert_eq!(held, parts as usize, "{what}: every part on one rank");
                        }
                    }
                }
                std::fs::remove_dir_all(&dir).unwrap();
            }
        }
    }
}

fn scene_volume(text: &str, depth: u8) -> Tree {
    let s = Scene::parse(text, "default.ron").unwrap().with_depth(depth).unwrap();
    s.build(2, Some(Form::Volume), &|_| {}).unwrap()
}

#[test]
fn parts_hold_about_equal_leaves_and_whole_subtrees() {
    let (tree, _, _) = scene(DEFAULT, 8);
    let dir = scratch("balance");
    let m = partition::write(&tree, "t.oct", &dir, 4).unwrap();
    let share = tree.n_leaves() as f64 / 4.0;
    for (i, p) in m.parts.iter().enumerate() {
        let r = p.leaves as f64 / share;
        assert!(
            (0.8..1.2).contains(&r),
            "part {i}: {} leaves against a share of {share}",
            p.leaves
        );
        let part = partition::load_part(&dir, &m, i).unwrap();
        assert_eq!(part.tree.n_leaves() as u64, p.leaves);
        // Leaves are numbered depth by depth, in Morton order within a
        // depth, and a part is a Morton interval: one run per depth at most.
        assert!(
            part.leaf_map.runs() <= tree.depth() as usize + 1,
            "part {i}: {} runs",
            part.leaf_map.runs()
        );
    }
    // No unit is split: every depth-k ancestor of a part's leaves is in that part only.
    let k = m.split_depth;
    let mut owner = std::collections::HashMap::new();
    for i in 0..m.parts.len() {
        let part = partition::load_part(&dir, &m, i).unwrap();
        part.tree.for_each_leaf(|cell, _, _| {
            let d = cell.depth().min(k);
            let key = (cell.origin().map(|c| c >> (14 - d as u32)), d);
            assert_eq!(*owner.entry(key).or_insert(i), i, "unit {key:?} is split");
        });
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_bad_part_stops_every_rank_naming_the_rank_and_file() {
    let (tree, cam, sh) = scene(DEFAULT, 6);
    let dir = scratch("bad");
    let m = partition::write(&tree, "t.oct", &dir, 3).unwrap();
    // Part 2 cut short: its rank cannot load it.
    let p = dir.join(&m.parts[2].tree);
    let bytes = std::fs::read(&p).unwrap();
    std::fs::write(&p, &bytes[..bytes.len() / 2]).unwrap();
    let got = distributed(&dir, 3, &cam, &sh, "full");
    for (r, res) in got.iter().enumerate() {
        let e = res.as_ref().expect_err("every rank fails");
        assert!(e.message().starts_with("rank 2 of 3: "), "rank {r}: {e}");
        assert!(e.message().contains("part-0002.oct"), "{e}");
    }
    // The same length with one byte changed: the manifest's CRC.
    let mut flipped = bytes.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x10;
    std::fs::write(&p, &flipped).unwrap();
    let e = partition::load_part(&dir, &m, 2).unwrap_err();
    assert!(e.message().contains("parts[2].tree_crc32"), "{e}");
    std::fs::write(&p, &bytes).unwrap();
    assert!(partition::load_part(&dir, &m, 2).is_ok());
    // A manifest field of the wrong type is named.
    let text = std::fs::read_to_string(dir.join(MANIFEST)).unwrap();
    std::fs::write(
        dir.join(MANIFEST),
        text.replace("\"version\": 1", "\"version\": \"one\""),
    )
    .unwrap();
    let e = partition::read_manifest(&dir).unwrap_err();
    assert!(e.message().contains("field `version`"), "{e}");
    std::fs::write(
        dir.join(MANIFEST),
        text.replace("part-0001.leaves", "../part-0001.leaves"),
    )
    .unwrap();
    let e = partition::read_manifest(&dir).unwrap_err();
    assert!(e.message().contains("parts[1].map"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn more_ranks_than_parts_leaves_the_rest_idle() {
    let (tree, cam, sh) = scene(DEFAULT, 6);
    let dir = scratch("idle");
    partition::write(&tree, "t.oct", &dir, 2).unwrap();
    let want = whole(&tree, &cam, &sh, &octree_render::FullSchedule);
    let got = distributed(&dir, 4, &cam, &sh, "full");
    let r0 = got.into_iter().next().unwrap().unwrap();
    assert_equal(&want, &r0, "2 parts on 4 ranks");
    assert!(r0.ranks[2].parts.is_empty() && r0.ranks[3].parts.is_empty());
    assert_eq!(
        (r0.ranks[2].bytes_read, r0.ranks[3].bytes_sent),
        (0, 0),
        "idle ranks read and send nothing"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

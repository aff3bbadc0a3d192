//! Load and build times of the file-format fixture scenes (or any scenes
//! given): the median of `RUNS` runs each of loading the source (reading and
//! checking the files, making the solid and the frame: `Scene::solid`) and of
//! building the tree from it (the scene's own channels and form, 2 threads),
//! with the tree's leaves and memory.
//!
//! `cargo run --release -p octree-scene --example formats [SCENE.ron ...]`

use std::path::PathBuf;
use std::time::Instant;

use octree_scene::Scene;

const RUNS: usize = 5;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fixtures/scenes");
    let mut scenes: Vec<PathBuf> = std::env::args().skip(1).map(PathBuf::from).collect();
    if scenes.is_empty() {
        scenes = ["castle", "ct_dicom", "ct_enhanced", "city_lidar"]
            .iter()
            .map(|n| root.join(format!("{n}.ron")))
            .collect();
    }
    println!("scene | load s | build s | leaves | tree bytes");
    for p in scenes {
        let scene = Scene::load(&p)?;
        let mut load = Vec::new();
        let mut build = Vec::new();
        let mut last = None;
        for _ in 0..RUNS {
            let t = Instant::now();
            let (solid, frame) = scene.solid()?;
            load.push(t.elapsed().as_secs_f64());
            let mut opts = scene.build_options(2, None);
            opts.frame = Some(frame);
            let t = Instant::now();
            let tree = octree_core::build(solid.as_ref(), &opts, &|_| {})?;
            build.push(t.elapsed().as_secs_f64());
            last = Some(tree);
        }
        let tree = last.expect("RUNS > 0");
        println!(
            "{} | {:.4} | {:.4} | {} | {}",
            p.file_stem().unwrap_or_default().to_string_lossy(),
            median(load),
            median(build),
            tree.n_leaves(),
            tree.memory().total()
        );
    }
    Ok(())
}

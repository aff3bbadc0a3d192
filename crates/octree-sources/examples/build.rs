//! Build one fixture scene and print the build time and node counts.
//!
//! `cargo run --release -p octree-sources --example build -- SCENE [DEPTH] [BUILDING_DEPTH]`
//! with SCENE one of `molecule`, `ocean-t`, `ocean-v`, `ocean-s`, `mri`, `ct`,
//! `city`. Loading (reading the files and making the solid) is timed
//! separately from building, which builds a shell with Oct32 normals and RGB8
//! colours on one thread.

use std::path::PathBuf;
use std::time::Instant;

use octree_core::{BuildOptions, ChannelSpec, ColourEncoding, Form, NormalEncoding, Solid, build};
use octree_sources::field::{IsoOptions, Isosurface, Side};
use octree_sources::levitus::{GridOptions, Quantity, SEA_OF_JAPAN, read_levitus};

/// Ocean isovalues (all `Side::Above`): water warmer than 10 C (the
/// Tsushima Warm Current's layer, thinning to the polar front); sound
/// faster than 1470 m/s (the warm upper layer and, below about 1300 m, the
/// deep layer where pressure wins: the sound channel lies between); salinity
/// above 34.2 (Tsushima and Pacific water over the uniform 34.07 of the
/// Japan Sea Proper Water).
const OCEAN_T_ISO: f64 = 10.0;
const OCEAN_V_ISO: f64 = 1470.0;
const OCEAN_S_ISO: f64 = 34.2;

/// T1 intensity (uint8) of the scalp: background is below 10, skin and
/// tissue above 40.
const MRI_ISO: f64 = 40.0;
/// Bone in Hounsfield units (soft tissue is 40, bone 700).
const CT_BONE_ISO: f64 = 300.0;
/// Samples per axis of the CT phantom.
const CT_SAMPLES: usize = 160;

fn fixture(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/data")
        .join(rel)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scene = args.first().map(String::as_str).unwrap_or("molecule");
    let depth: u8 = args.get(1).map(|s| s.parse()).transpose()?.unwrap_or(8);
    let depth2: Option<u8> = args.get(2).map(|s| s.parse()).transpose()?;
    let t0 = Instant::now();
    let (solid, build_depth): (Box<dyn Solid + Send>, u8) = match scene {
        "molecule" => (Box::new(octree_sources::pdb::read_pdb(fixture("1a28.pdb.gz"))?), depth),
        "mri" => {
            let v = octree_sources::nifti::read_nifti(fixture("colin27_t1_2mm.nii.gz"))?;
            let opts = IsoOptions {
                colour: [230, 190, 160],
                ..IsoOptions::above(MRI_ISO)
            };
            (Box::new(Isosurface::new(&v.grid, &opts, "colin27")?), depth)
        }
        "ct" => {
            let g = octree_sources::phantom::ct_phantom(CT_SAMPLES);
            let opts = IsoOptions {
                colour: [240, 235, 220],
                ..IsoOptions::above(CT_BONE_ISO)
            };
            (Box::new(Isosurface::new(&g, &opts, "ct phantom")?), depth)
        }
        "ocean-t" | "ocean-v" | "ocean-s" => {
            let ocean = read_levitus(fixture("levitus_sea_of_japan.nc"), &SEA_OF_JAPAN)?;
            let (q, iso, colour) = match scene {
                "ocean-t" => (Quantity::Temperature, OCEAN_T_ISO, [230, 110, 60]),
                "ocean-v" => (Quantity::SoundSpeed, OCEAN_V_ISO, [90, 200, 120]),
                _ => (Quantity::Salinity, OCEAN_S_ISO, [70, 120, 230]),
            };
            // Refine the 1-degree grid so that a refined cell is a few voxels.
            let r = 1usize << depth.saturating_sub(6).min(3);
            let opts = GridOptions {
                refine: [r; 3],
                ..GridOptions::default()
            };
            (Box::new(ocean.isosurface(q, iso, Side::Above, colour, &opts)?), depth)
        }
        "city" => {
            // Terrain at DEPTH, buildings at BUILDING_DEPTH (default DEPTH + 2).
            let building = depth2.unwrap_or(depth + 2);
            let city = octree_sources::city::read_city(fixture("city"), (depth, building))?;
            (Box::new(city), depth.max(building))
        }
        other => return Err(format!("unknown scene {other}").into()),
    };
    let t_load = t0.elapsed();
    let opts = BuildOptions {
        depth: build_depth,
        form: Form::Shell,
        // Normals and colours, so that every boundary voxel asks the solid for
        // its surface (the default spec builds no channel and never does).
        channels: ChannelSpec {
            normal: Some(NormalEncoding::Oct32),
            colour: Some(ColourEncoding::Rgb8),
            diffuse: false,
            surface: None,
        },
        ..BuildOptions::default()
    };
    let t1 = Instant::now();
    let tree = build(solid.as_ref(), &opts, &|_| {})?;
    let t_build = t1.elapsed();
    let k = tree.kind_counts();
    println!(
        "{scene} depth {depth}{}: load {:.3} s, build {:.3} s, boundary voxels {}, boundary terms {}, nodes {}",
        depth2.map(|d| format!(",{d}")).unwrap_or_default(),
        t_load.as_secs_f64(),
        t_build.as_secs_f64(),
        k.boundary_voxel,
        k.boundary_term,
        k.intermediate
    );
    Ok(())
}

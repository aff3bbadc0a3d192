//! What `render` draws: a scene file built in memory, or a built tree with a
//! default view.

use std::path::{Path, PathBuf};
use std::time::Instant;

use octree_core::{Progress, Tree};
use octree_render::{Camera, Lighting, Shading};
use octree_scene::Scene;

use crate::error::CliError;
use crate::progress::bar;

/// The default scene, built into the binary as a last resort.
const DEFAULT_SCENE: &str = include_str!("../../../fixtures/scenes/default.ron");
/// Where the default scene lives relative to a checkout's root.
const DEFAULT_SCENE_REL: &str = "fixtures/scenes/default.ron";

/// A tree ready to render, with its view.
pub struct Loaded {
    /// Where it came from (for messages).
    pub name: String,
    /// The tree.
    pub tree: Tree,
    /// The camera at the requested size.
    pub camera: Camera,
    /// The shading.
    pub shading: Shading,
    /// Seconds spent building (0 for an .oct).
    pub build_seconds: f64,
    /// Bytes of the `.oct` file read, when it was loaded to a depth.
    pub bytes_read: Option<u64>,
}

/// Build a scene's tree with a progress bar.
pub fn build_scene(scene: &Scene, threads: usize, form: Option<octree_core::Form>) -> Result<(Tree, f64), CliError> {
    let pb = bar("building", 1);
    let start = Instant::now();
    let tree = scene.build(threads, form, &|p: Progress| {
        pb.set_length(p.total);
        pb.set_position(p.done);
    });
    pb.finish_and_clear();
    Ok((tree?, start.elapsed().as_secs_f64()))
}

/// The default scene: the file in the current directory, else the one next
/// to this crate's sources, else the built-in copy.
fn default_scene() -> Result<Scene, CliError> {
    let here = PathBuf::from(DEFAULT_SCENE_REL);
    if here.is_file() {
        return Ok(Scene::load(&here)?);
    }
    let src = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(DEFAULT_SCENE_REL);
    if src.is_file() {
        let src = src.canonicalize().unwrap_or(src);
        return Ok(Scene::load(&src)?);
    }
    Ok(Scene::parse(DEFAULT_SCENE, "(built-in default.ron)")?)
}

/// Load `path` (or the default scene) for rendering at an optional size,
/// truncated to `max_depth` when given: a built `.oct` file is
/// read only to that depth (`Tree::load_to_depth`: a progressive file's
/// prefix), a scene is built and then truncated.
pub fn load_to_depth(
    path: Option<&Path>,
    width: Option<u32>,
    height: Option<u32>,
    threads: usize,
    max_depth: Option<u8>,
) -> Result<Loaded, CliError> {
    let mut bytes_read = None;
    // Whether the view is the automatic framing (made again at the final size, so that the scene box fits
    // whatever the aspect ratio).
    let framed;
    let (name, camera, tree, shading, build_seconds) = match path {
        None => {
            let scene = default_scene()?;
            let (tree, s) = build_scene(&scene, threads, None)?;
            framed = scene.camera().is_none();
            (scene.file().to_string(), scene.view(&tree), tree, scene.shading(), s)
        }
        Some(p) if is_oct(p) => {
            let tree = match max_depth {
                None => Tree::load(p)?,
                Some(d) => {
                    let (t, read) = Tree::load_to_depth(p, d)?;
                    bytes_read = Some(read);
                    t
                }
            };
            let (camera, shading) = oct_view(&tree, width.unwrap_or(800), height.unwrap_or(600))?;
            framed = false;
            (p.display().to_string(), camera, tree, shading, 0.0)
        }
        Some(p) if is_ron(p) => {
            let scene = Scene::load(p)?;
            let (tree, s) = build_scene(&scene, threads, None)?;
            framed = scene.camera().is_none();
            (p.display().to_string(), scene.view(&tree), tree, scene.shading(), s)
        }
        Some(p) => {
            return Err(CliError(format!(
                "{}: unknown scene type: expected a .ron scene or a built .oct tree",
                p.display()
            )));
        }
    };
    let w = width.unwrap_or(camera.width());
    let h = height.unwrap_or(camera.height());
    let camera = camera
        .with_size(w, h)
        .map_err(|e| CliError(format!("--width/--height: {e}")))?;
    let camera = if framed {
        octree_render::framing_camera(tree.frame(), w, h)?
    } else {
        camera
    };
    Ok(Loaded {
        name,
        tree,
        camera,
        shading,
        build_seconds,
        bytes_read,
    })
}

/// The view of a bare `.oct` tree at `width x height`: the overview camera
/// framed at that size and the default lights, on its normals (or on its
/// precomputed diffuse channel when it has that and no normals). Depends
/// only on the frame and the channels, so every part of a partition gets
/// the whole tree's view.
pub fn oct_view(tree: &Tree, width: u32, height: u32) -> Result<(Camera, Shading), CliError> {
    let camera = Camera::overview(tree, width, height).map_err(|e| CliError(format!("--width/--height: {e}")))?;
    let ch = tree.channels();
    let shading = Shading {
        lighting: if ch.normal.is_none() && ch.diffuse.is_some() {
            Lighting::Precomputed
        } else {
            Lighting::Normals
        },
        ..Shading::default()
    };
    Ok((camera, shading))
}

fn has_ext(p: &Path, ext: &str) -> bool {
    p.extension().is_some_and(|e| e.eq_ignore_ascii_case(ext))
}

/// Whether `p` names a built tree.
pub fn is_oct(p: &Path) -> bool {
    has_ext(p, "oct")
}

/// Whether `p` names a scene file.
pub fn is_ron(p: &Path) -> bool {
    has_ext(p, "ron")
}

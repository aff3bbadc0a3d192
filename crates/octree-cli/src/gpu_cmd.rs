//! `octree render --gpu`: the surfel renderer of `octree-gpu`, in builds
//! with the `gpu` feature; without it, a clear error.

use octree_render::{RenderOptions, RenderedFrame};

use crate::error::CliError;
use crate::{RenderArgs, input};

#[cfg(feature = "gpu")]
pub fn render(loaded: &input::Loaded, a: &RenderArgs, opts: &RenderOptions) -> Result<RenderedFrame, CliError> {
    use octree_gpu::{Gpu, SurfelShape};
    let shape = match a.surfel.unwrap_or(crate::SurfelArg::Cube) {
        crate::SurfelArg::Cube => SurfelShape::Cube,
        crate::SurfelArg::Square => SurfelShape::Square,
        crate::SurfelArg::Disc => SurfelShape::Disc,
    };
    let err = |e: octree_gpu::GpuError| CliError(format!("--gpu: {e}"));
    let gpu = Gpu::new().map_err(err)?;
    let scene = gpu
        .upload(&loaded.tree, &loaded.shading, shape, opts.surface)
        .map_err(err)?;
    eprintln!(
        "gpu: {}; {} surfels ({:.1} MB, {} B each) uploaded in {:.3} s",
        gpu.adapter(),
        scene.count(),
        scene.bytes() as f64 / 1e6,
        std::mem::size_of::<octree_gpu::Surfel>(),
        scene.upload_seconds()
    );
    gpu.render(
        &loaded.tree,
        &scene,
        &loaded.camera,
        &loaded.shading,
        opts.want_depth,
        opts.want_ids,
    )
    .map_err(err)
}

#[cfg(not(feature = "gpu"))]
pub fn render(_: &input::Loaded, _: &RenderArgs, _: &RenderOptions) -> Result<RenderedFrame, CliError> {
    Err(CliError(
        "--gpu: this octree was built without GPU support; build it with `cargo build --release -p octree-cli --features gpu`".into(),
    ))
}

//! # octree-cli
//!
//! The `octree` command (each subcommand's `--help` is its contract): `render`, `build`, `info`,
//! `trace`, `export-leaves`, `csg`, `partition` and `view` (a window). `trace` and `export-leaves` print the
//! line formats that black-box exactness checks rely on; they must not
//! change.
//!
//! What this binary must never do: panic or print a backtrace on bad input
//! (every fault is one message on stderr naming the file and field, and a
//! non-zero exit status), write a partial output file (writes are atomic),
//! or hold logic that belongs in a library crate (it only parses arguments,
//! calls the libraries and formats their results).
#![forbid(unsafe_code)]

mod camera_args;
mod cleanup;
mod csg_cmd;
mod dist_cmd;
mod error;
mod gpu_cmd;
mod input;
mod memory;
mod orbit;
mod outputs;
mod progress;
mod render_cmd;
mod trace_cmd;
mod tree_cmds;
mod view;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

use crate::error::CliError;

/// Voxel octrees rendered by discrete integer ray casting.
#[derive(Parser, Debug)]
#[command(name = "octree", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Render a scene (.ron) or a built tree (.oct) to a PNG.
    #[command(long_about = "Render a scene to an RGB8 PNG.\n\n\
        SCENE is a .ron scene file (built in memory first, with a progress bar) or a built .oct tree \
        (rendered with a default camera looking at the scene box from the upper right front, and the \
        default lights). Without SCENE the default scene fixtures/scenes/default.ron is rendered \
        (looked up in the current directory, then next to the source tree, else the copy built into \
        the binary).\n\n\
        Prints one summary line, or the full statistics with --stats (rays traced, restarts at a fork \
        node, fallbacks, effective rays, nodes visited, seconds, microseconds per ray), or JSON with --json.\n\n\
        Rays are traced by the packet kernel's widest path this CPU has (AVX-512: 16 rays at a time, AVX2: 8, \
        else one at a time); every path gives the same image. OCTANT_SIMD=scalar|avx2|avx512 forces one; \
        `octree info --cpu` lists them, --stats says which ran.")]
    Render(RenderArgs),
    /// Build a scene file into an .oct tree.
    #[command(
        long_about = "Build the octree of a .ron scene and write it as an .oct file (checked, \
        zstd-compressed sections; written to a temporary file and renamed). Shows a progress bar on a terminal."
    )]
    Build(BuildArgs),
    /// Describe a built .oct tree.
    #[command(
        long_about = "Print a tree's depth, form, node counts per kind, boundary voxels, bytes in \
        memory per part (nodes and each channel; for a volume tree also its shell form), bytes on disk, \
        the world <-> integer transform (integer = (world - offset) * scale), and for a progressive file \
        (`octree build --progressive`) the depth and bytes of each level."
    )]
    Info(InfoArgs),
    /// Trace rays from a file and print the first leaf each one hits.
    #[command(long_about = "Trace rays through a built tree with the integer traversal.\n\n\
        RAYS holds one ray per line: `ox oy oz dx dy dz` (decimal numbers: origin and direction, in world \
        units, or with --integer-frame in units of the 2^14 integer cube). `#` starts a comment; blank \
        lines are skipped. A malformed line is an error naming the file, line and field; nothing is \
        printed then.\n\n\
        Output, one line per ray, exactly:\n  hit DEPTH X Y Z KIND T\n  miss\n\
        where X Y Z are the leaf's integer cell coordinates at its depth (origin / edge), KIND is one of \
        interior-voxel, interior-term, boundary-voxel, boundary-term, and T is the ray parameter where \
        the ray enters the leaf (the world distance for a unit direction; 0 when the ray starts inside).

        Exactness: each ray is held as its two points on the root cube's lower and upper planes of its         main axis, in fixed point of 2^-14 integer units, and the traversal returns exactly the leaf an         exact rational oracle returns for that fixed-point ray (half-open cells). A ray given exactly         through an edge or a corner of a cell is answered for its rounding, which may pass a hair to one         side of that edge. Leaves are voxel hits: the sub-voxel surface channel is a render option.")]
    Trace(TraceArgs),
    /// Print every leaf of a built tree.
    #[command(
        name = "export-leaves",
        long_about = "Print every leaf of a built tree, one per line, in leaf-index order:\n  DEPTH X Y Z KIND\n\
        X Y Z are the integer cell coordinates at the leaf's depth, KIND as for `octree trace`."
    )]
    ExportLeaves(ExportArgs),
    /// Combine two volume trees: union, intersection, difference or xor.
    #[command(
        long_about = "Combine two built volume trees with a boolean operation, node by node \
        (no re-voxelising), and write the result as an .oct file (written to a temporary file and renamed).\n\n\
        A and B must be volume trees (`octree build SCENE.ron --form volume`, or `form: Volume` in the scene) \
        in the same frame: scenes with the same `scene_box` (and `margin`) share one. Their channels must \
        match (a palette against RGB colours is accepted). The result has the depth of the deeper tree; \
        difference is A with B cut away, xor is (A - B) + (B - A). A precomputed diffuse channel is reset \
        to zero. Shows a spinner on a terminal."
    )]
    Csg(CsgArgs),
    /// Look around a scene (.ron) or a built tree (.oct) in a window.
    #[command(
        long_about = "Show the live render of a scene (.ron, built in memory first) or a built .oct tree in \
        a window, and look around it.\n\n\
        Mouse: drag with the left button to orbit about the target, with the right button (or shift + left) to \
        pan, wheel to zoom. Keys: arrows orbit, shift + arrows pan, +/- or PageUp/PageDown zoom; S cycles the \
        schedule (exact, full, linear, area), L the level of detail (off, 1, 2, 4 pixels); P writes a screenshot \
        (the exact full-size frame, the PNG `octree render --camera` writes for that camera) and prints its \
        camera; C prints the camera as a RON block for --camera or a scene's `camera`; R resets the view; H \
        prints the keys; Esc or Q quits.\n\n\
        While the view moves, frames are rendered at a fraction of the window's size (1/2 at first, adapted to \
        stay under 40 ms a frame) and scaled up; when it has been still for 120 ms the full-size frame is \
        rendered with the chosen schedule. The title shows frames per second, microseconds per ray, the \
        schedule, the threads and the resolution of the last frame.\n\n\
        Needs an X11 display (DISPLAY; libX11 is loaded at run time): without one it fails with a message and \
        status 1."
    )]
    View(view::ViewArgs),
    /// Split a built tree by subtrees into parts for `render --distributed`.
    #[command(
        long_about = "Split a built .oct tree into parts of about equal leaf counts, each a whole set of \
        subtrees, written as a folder: partition.json (the manifest) and per part an .oct tree and a leaf map \
        (docs/FORMAT.md section 10). `mpirun -n N octree render DIR --distributed` then has each rank read only \
        its parts (docs/DISTRIBUTED.md)."
    )]
    Partition(dist_cmd::PartitionArgs),
}

/// Pixel schedules that `--schedule` accepts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum ScheduleArg {
    /// Every pixel traced in full from the root.
    Full,
    /// The paper's linear schedule: reference rays `--spacing` apart along each row, the others restarted at fork nodes.
    Linear,
    /// The paper's area schedule: base rows by the linear schedule, the rows between from their paths.
    Area,
    /// Equals full tracing by construction: per `--spacing` x `--spacing` block a cone proves the rays empty up
    /// to a depth, and each ray resumes there (docs/COHERENCE.md).
    Exact,
}

impl ScheduleArg {
    /// The name `octree_render::schedule_by_name` knows it by.
    fn name(self) -> &'static str {
        match self {
            ScheduleArg::Full => "full",
            ScheduleArg::Linear => "linear",
            ScheduleArg::Area => "area",
            ScheduleArg::Exact => "exact",
        }
    }
}

/// Tree forms for `--form`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum FormArg {
    /// Boundary leaves only (rendering).
    Shell,
    /// Every node kind (boolean operations and rendering).
    Volume,
}

#[derive(clap::Args, Debug)]
struct RenderArgs {
    /// A .ron scene or a built .oct tree [default: fixtures/scenes/default.ron].
    scene: Option<PathBuf>,
    /// Output PNG (RGB8). Every output (-o, --depth-out, --id-out) is written to a temporary file beside
    /// it and all are renamed into place only when all are written; an output that is an existing
    /// directory, symbolic link, FIFO or device, the input, or another output is refused.
    #[arg(short, long, default_value = "octant.png")]
    output: PathBuf,
    /// Image width in pixels [default: the scene's, 800 for an .oct].
    #[arg(long)]
    width: Option<u32>,
    /// Image height in pixels [default: the scene's, 600 for an .oct].
    #[arg(long)]
    height: Option<u32>,
    /// Worker threads for building and rendering; 0 = one per core, at most 1024. The image does not depend on it.
    #[arg(long, default_value_t = 0, value_parser = parse_threads)]
    threads: usize,
    #[command(flatten)]
    budget: memory::BudgetArgs,
    /// How pixels get their hits: full tracing or a trajectory-coherence schedule [default: full]. Not with
    /// --direct or --lod (which replace it).
    #[arg(long, value_enum)]
    schedule: Option<ScheduleArg>,
    /// Distance in pixels between reference rays of linear and area (default 4, the paper's), or the block
    /// side of exact (default 8, measured fastest); 2..=16. Only with those schedules.
    #[arg(long, value_parser = clap::value_parser!(u32).range(2..=16))]
    spacing: Option<u32>,
    /// Colour coherence of the paper's schedules (linear, area): a pixel between two neighbours whose colours
    /// differ by less than T in every channel gets their mean, untraced; 0 turns it off. Only with linear and
    /// area (not full, exact, --lod or --direct).
    #[arg(long, value_name = "T", default_value_t = 0)]
    colour_tolerance: u8,
    /// Use the back-to-front direct renderer (leaves splatted over their projected footprint) instead of ray casting.
    /// Not with --schedule or --lod.
    #[arg(long)]
    direct: bool,
    /// Also render with full tracing and report the pixels whose hit leaf or colour differs, PSNR and the largest channel difference.
    #[arg(long)]
    verify: bool,
    /// Print all frame statistics.
    #[arg(long)]
    stats: bool,
    /// Print the statistics as one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Write the hit distance per pixel: raw little-endian f32, row-major from the top-left, +inf for a miss.
    #[arg(long, value_name = "FILE")]
    depth_out: Option<PathBuf>,
    /// Write the hit leaf index per pixel: raw little-endian u32, row-major from the top-left, 4294967295 for a miss.
    #[arg(long, value_name = "FILE")]
    id_out: Option<PathBuf>,
    /// Level of detail: stop descending at nodes smaller than PIXELS on screen and shade them from their
    /// aggregates (built on load when missing); 0 = exact. Replaces --schedule.
    #[arg(long, value_name = "PIXELS", default_value_t = 0.0)]
    lod: f64,
    /// Render the tree truncated to depth D (nodes at D become leaves carrying their aggregates). From a
    /// progressive .oct file (`octree build --progressive`) only the levels up to D are read.
    #[arg(long, value_name = "D", value_parser = clap::value_parser!(u8).range(0..=octree_core::MAX_DEPTH as i64))]
    max_depth: Option<u8>,
    /// Hit the voxels, not the surface: ignore the tree's sub-voxel surface planes
    /// (`channels.surface`). By default a tree with that channel puts each hit on its leaf's plane and
    /// passes leaves whose plane the ray misses; the traversal to the candidate leaves stays exact, the
    /// plane test is f64. Without the channel this changes nothing.
    #[arg(long)]
    no_surface: bool,
    /// Draw the shell's boundary leaves as surfels on the GPU (Vulkan through wgpu; Mesa's lavapipe on a
    /// machine without a GPU) instead of ray casting: a rasteriser, not the exact traversal (--verify says
    /// by how much). Writes the same outputs. Needs the command built with `--features gpu`. Not with
    /// --schedule, --direct or --lod.
    #[arg(long)]
    gpu: bool,
    /// The surfel shape of --gpu: the leaf's cell as a cube (the ray caster's leaves, the default), a
    /// square or a disc across the leaf's normal (needs a normal channel).
    #[arg(long, value_enum, value_name = "SHAPE")]
    surfel: Option<SurfelArg>,
    /// Sort-last across MPI ranks (`mpirun -n N octree render DIR --distributed`): SCENE is a partition folder
    /// (`octree partition`); each rank reads only its parts, and the frames are composited by nearest hit,
    /// exactly: the image, --depth-out and --id-out equal `octree render TREE.oct`'s bit for bit. More than one
    /// rank needs the command built with `--features mpi`. Schedules full and exact only; --stats prints each
    /// rank's memory and bytes sent (docs/DISTRIBUTED.md).
    #[arg(long)]
    distributed: bool,
    /// Turntable: write N frames with the eye turned about the camera's up axis through its target by 360/N
    /// degrees each (frame 0 is the camera itself; positive turns move the eye to its right), as numbered PNGs
    /// beside -o (`-o turn.png` writes turn-000.png, turn-001.png, ...). Shows a progress bar, prints the total
    /// and per-frame times. Not with --depth-out, --id-out, --verify or --stats. Under `mpirun -n R` (a build with
    /// `--features mpi`) the frames are spread over the ranks, each holding the whole tree and writing the frames
    /// it rendered: the same files as one process.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=100_000))]
    orbit: Option<u32>,
    #[command(flatten)]
    camera: camera_args::CameraArgs,
}

/// Surfel shapes of `render --gpu`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum SurfelArg {
    /// The leaf's cell (its three faces towards the eye).
    Cube,
    /// A square across the normal, as wide as the cell.
    Square,
    /// A disc across the normal circumscribing that square.
    Disc,
}

/// Boolean operations for `octree csg`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum OpArg {
    /// Cells in A or B.
    Union,
    /// Cells in A and B.
    Intersection,
    /// Cells in A but not in B (B's surface becomes a cut surface of A).
    Difference,
    /// Cells in exactly one of A and B.
    Xor,
}

#[derive(clap::Args, Debug)]
struct CsgArgs {
    /// The operation.
    #[arg(value_enum)]
    op: OpArg,
    /// The left operand: a volume-form .oct tree.
    a: PathBuf,
    /// The right operand: a volume-form .oct tree in the same frame.
    b: PathBuf,
    /// Output .oct file (written to a temporary and renamed; not A or B, not an existing directory,
    /// symbolic link, FIFO or device).
    #[arg(short, long)]
    output: PathBuf,
    /// Form of the result: volume (combine it further) or shell (render it).
    #[arg(long, value_enum, default_value_t = FormArg::Volume)]
    form: FormArg,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args, Debug)]
struct BuildArgs {
    /// The .ron scene file.
    scene: PathBuf,
    /// Output .oct file (written to a temporary and renamed; not the scene, not an existing directory,
    /// symbolic link, FIFO or device).
    #[arg(short, long)]
    output: PathBuf,
    /// Form to build [default: the scene's `form`].
    #[arg(long, value_enum)]
    form: Option<FormArg>,
    /// Worker threads; 0 = one per core, at most 1024. The tree does not depend on it.
    #[arg(long, default_value_t = 0, value_parser = parse_threads)]
    threads: usize,
    #[command(flatten)]
    budget: memory::BudgetArgs,
    /// Write a progressive file: the tree truncated to every depth from 0 up, coarsest first, each level
    /// a complete tree with node aggregates, so that `octree render --max-depth D` reads only the file's
    /// prefix up to level D (costs disk: 1.5x the plain file for the molecule; docs/FORMAT.md section 9).
    #[arg(long)]
    progressive: bool,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args, Debug)]
struct InfoArgs {
    /// A built .oct tree.
    #[arg(required_unless_present = "cpu")]
    tree: Option<PathBuf>,
    /// Print this CPU's paths of the packet kernel instead (scalar, avx2, avx512: which it has, which
    /// `render` takes, and what OCTANT_SIMD asks for); no tree needed.
    #[arg(long)]
    cpu: bool,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args, Debug)]
struct TraceArgs {
    /// A built .oct tree.
    tree: PathBuf,
    /// The ray file (see above).
    #[arg(long, value_name = "FILE")]
    rays: PathBuf,
    /// Rays are in integer-frame units (the root cube is [0, 16384)^3) instead of world units.
    #[arg(long)]
    integer_frame: bool,
}

#[derive(clap::Args, Debug)]
struct ExportArgs {
    /// A built .oct tree.
    tree: PathBuf,
}

/// The most worker threads `--threads` accepts (more only costs the time to
/// start them: 100,000 took 11.8 s to fail).
const MAX_THREADS: usize = 1024;

fn parse_threads(s: &str) -> Result<usize, String> {
    let n: usize = s
        .parse()
        .map_err(|e| format!("{e} (expected a whole number, 0 = one per core)"))?;
    if n > MAX_THREADS {
        return Err(format!(
            "{n} is more than the {MAX_THREADS} threads allowed (0 = one per core)"
        ));
    }
    Ok(n)
}

fn resolve_threads(threads: usize) -> usize {
    if threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        threads
    }
}

fn run(cli: Cli) -> Result<(), CliError> {
    // A bad OCTANT_SIMD is not fatal (the kernel takes the widest path the
    // CPU has) but is said once.
    if let (_, Some(why)) = octree_trace::Simd::choice(std::env::var("OCTANT_SIMD").ok().as_deref()) {
        eprintln!("octree: warning: {why}");
    }
    match cli.command {
        Command::Render(a) => {
            a.budget.apply()?;
            render_cmd::run(&a)
        }
        Command::Build(a) => {
            a.budget.apply()?;
            tree_cmds::build(&a)
        }
        Command::Info(a) => tree_cmds::info(&a),
        Command::Trace(a) => trace_cmd::run(&a),
        Command::ExportLeaves(a) => tree_cmds::export_leaves(&a),
        Command::Csg(a) => csg_cmd::run(&a),
        Command::View(a) => view::run(&a),
        Command::Partition(a) => dist_cmd::partition(&a),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    cleanup::install();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        // Another MPI rank reports this failure (`dist_cmd`).
        Err(e) if e.0.is_empty() => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("octree: error: {e}");
            ExitCode::FAILURE
        }
    }
}

//! `octree view`: the live render in a window, with orbit, pan and zoom by
//! mouse and keys.
//!
//! The window is minifb's (X11, libX11 opened at run time): it needs no
//! system library to build, and a machine without a display gets one clear
//! error. While the view moves, frames are rendered at a fraction of the
//! window's resolution (1/2 at first, adapted to keep a frame under
//! [`MOVING_BUDGET`]) and scaled up; when nothing has moved for
//! [`SETTLE`], the exact full-resolution frame is rendered. A screenshot
//! (P) is that exact frame, written as `octree render` writes it for the
//! same camera; C prints the camera as a RON block for `--camera`.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use minifb::{Key, KeyRepeat, MouseButton, MouseMode, Window, WindowOptions};
use octree_core::Tree;
use octree_render::framing::{orbit, pan, zoom};
use octree_render::{Camera, LodSchedule, RenderOptions, RenderedFrame, render, schedule_by_name, write_png};

use crate::camera_args::{CameraArgs, block};
use crate::error::{CliError, stdout_error};
use crate::input;
use crate::outputs::Outputs;

/// A moving frame should take at most this long (25 frames per second).
const MOVING_BUDGET: Duration = Duration::from_millis(40);
/// Nothing moved for this long: render the exact frame.
const SETTLE: Duration = Duration::from_millis(120);
/// The coarsest moving resolution: 1/MAX_COARSE of the window per axis.
const MAX_COARSE: u32 = 8;
/// Orbit speed of the arrow keys, radians per second.
const KEY_TURN: f64 = 1.5;
/// Orbit per pixel of mouse drag, radians.
const DRAG_TURN: f64 = 0.01;
/// Pan speed of shift + arrow keys, image widths per second.
const KEY_PAN: f64 = 0.5;
/// Zoom per wheel step (and per second of a held zoom key, squared).
const WHEEL_ZOOM: f64 = 0.9;

/// Keys, as `H` prints them.
const HELP: &str = "octree view keys: drag (left button) or arrows = orbit; drag (right button) or shift+arrows = pan; \
wheel, +/- or PageUp/PageDown = zoom; S = next schedule (exact, full, linear, area); L = level of detail \
(off, 1, 2, 4 pixels); P = screenshot (the exact frame, as `octree render --camera` writes it); \
C = print the camera as a RON block; R = reset the view; H = this help; Esc or Q = quit";

/// The schedules S cycles through.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ViewSchedule {
    /// `ExactSchedule` (equals full tracing).
    Exact,
    /// `FullSchedule`.
    Full,
    /// The paper's linear schedule.
    Linear,
    /// The paper's area schedule.
    Area,
}

impl ViewSchedule {
    fn next(self) -> ViewSchedule {
        match self {
            ViewSchedule::Exact => ViewSchedule::Full,
            ViewSchedule::Full => ViewSchedule::Linear,
            ViewSchedule::Linear => ViewSchedule::Area,
            ViewSchedule::Area => ViewSchedule::Exact,
        }
    }

    /// The `--schedule` name of `octree render`.
    fn name(self) -> &'static str {
        match self {
            ViewSchedule::Exact => "exact",
            ViewSchedule::Full => "full",
            ViewSchedule::Linear => "linear",
            ViewSchedule::Area => "area",
        }
    }
}

/// The level-of-detail thresholds L cycles through, pixels (0 = off).
const LODS: [f64; 4] = [0.0, 1.0, 2.0, 4.0];

/// `octree view`'s arguments.
#[derive(clap::Args, Debug)]
pub struct ViewArgs {
    /// A .ron scene or a built .oct tree [default: fixtures/scenes/default.ron].
    scene: Option<PathBuf>,
    /// Window width in pixels [default: the scene's, 800 for an .oct].
    #[arg(long)]
    width: Option<u32>,
    /// Window height in pixels [default: the scene's, 600 for an .oct].
    #[arg(long)]
    height: Option<u32>,
    /// Worker threads for building and rendering; 0 = one per core.
    #[arg(long, default_value_t = 0)]
    threads: usize,
    /// Screenshots (P) are written as PREFIX-000.png, PREFIX-001.png, ... (next free number).
    #[arg(long, value_name = "PREFIX", default_value = "octree-view")]
    shots: PathBuf,
    /// For tests and timing: render N frames with the view turning (as if an arrow key were held, a fixed
    /// 2 degrees per frame) and N still frames at full resolution, print the frames per second of each, then
    /// quit (keys still work meanwhile).
    #[arg(long, value_name = "N")]
    bench: Option<u32>,
    #[command(flatten)]
    camera: CameraArgs,
}

/// The viewer's state between frames.
struct Viewer {
    tree: Tree,
    /// A copy with node aggregates, made the first time LOD is turned on.
    lod_tree: Option<Tree>,
    shading: octree_render::Shading,
    opts: RenderOptions,
    home: Camera,
    cam: Camera,
    schedule: ViewSchedule,
    lod: usize,
    coarse: u32,
    name: String,
}

impl Viewer {
    fn schedule_label(&self) -> String {
        if LODS[self.lod] > 0.0 {
            format!("lod {} px", LODS[self.lod])
        } else {
            self.schedule.name().to_string()
        }
    }

    /// Render the current view at `1/div` of the window per axis.
    fn frame(&mut self, div: u32) -> Result<RenderedFrame, CliError> {
        let (w, h) = (self.cam.width().div_ceil(div), self.cam.height().div_ceil(div));
        let cam = if div == 1 { self.cam } else { self.cam.with_size(w, h)? };
        let lod = LODS[self.lod];
        if lod > 0.0 {
            // The tree's own aggregates, or a copy with them made once.
            if self.tree.aggregates().is_none() && self.lod_tree.is_none() {
                self.lod_tree = Some(self.tree.clone().with_aggregates(octree_core::ColourFilter::Mean));
            }
            let tree = self.lod_tree.as_ref().unwrap_or(&self.tree);
            return Ok(render(
                tree,
                &cam,
                &self.shading,
                &LodSchedule { threshold: lod },
                &self.opts,
            )?);
        }
        Ok(render(
            &self.tree,
            &cam,
            &self.shading,
            // The same mapping as `octree render --schedule NAME`.
            schedule_by_name(self.schedule.name(), None, 0)?.as_ref(),
            &self.opts,
        )?)
    }
}

/// Copy an RGB frame into the window's 0RGB buffer, each pixel repeated
/// `div` times per axis (cut at the window's edge).
fn blit(rgb: &[u8], fw: u32, div: u32, w: usize, h: usize, buf: &mut [u32]) {
    let div = div as usize;
    let fw = fw as usize;
    for y in 0..h {
        let row = &rgb[(y / div) * fw * 3..];
        for x in 0..w {
            let p = &row[(x / div) * 3..];
            buf[y * w + x] = (p[0] as u32) << 16 | (p[1] as u32) << 8 | p[2] as u32;
        }
    }
}

/// The first `PREFIX-NNN.png` not on disk.
fn next_shot(prefix: &Path) -> PathBuf {
    let stem = prefix
        .file_name()
        .map_or_else(|| "octree-view".into(), |s| s.to_string_lossy().into_owned());
    (0..)
        .map(|i| prefix.with_file_name(format!("{stem}-{i:03}.png")))
        .find(|p| !p.exists())
        .unwrap_or_else(|| prefix.with_extension("png"))
}

fn say(text: &str) -> Result<(), CliError> {
    let out = std::io::stdout();
    let mut out = out.lock();
    writeln!(out, "{text}").map_err(stdout_error)?;
    out.flush().map_err(stdout_error)
}

/// Why no window can open here, when that is clear before trying.
fn no_display() -> Option<&'static str> {
    let set = |v: &str| std::env::var_os(v).is_some_and(|s| !s.is_empty());
    if set("DISPLAY") {
        None
    } else if set("WAYLAND_DISPLAY") {
        Some("only a Wayland display is set (WAYLAND_DISPLAY); the viewer needs X11 (DISPLAY, e.g. XWayland)")
    } else {
        Some("no display: DISPLAY is not set (run it on a desktop, over `ssh -X`, or under `xvfb-run`)")
    }
}

/// `octree view`.
pub fn run(a: &ViewArgs) -> Result<(), CliError> {
    if let Some(why) = no_display() {
        return Err(CliError(format!(
            "view: {why}; `octree render` writes the same image to a PNG"
        )));
    }
    let inputs: Vec<&Path> = a
        .scene
        .as_deref()
        .into_iter()
        .chain(a.camera.camera.as_deref())
        .collect();
    // The screenshot folder must be usable before the window opens.
    Outputs::plan(&[("--shots", &a.shots.with_extension("png"))], &inputs)?;
    let threads = crate::resolve_threads(a.threads);
    let loaded = input::load_to_depth(a.scene.as_deref(), a.width, a.height, threads, None)?;
    let cam = crate::camera_args::apply(&a.camera, &loaded.camera)?;
    let (w, h) = (cam.width() as usize, cam.height() as usize);
    let mut window = Window::new(
        &format!("octree view - {}", loaded.name),
        w,
        h,
        WindowOptions::default(),
    )
    .map_err(|e| CliError(format!("view: cannot open a window on DISPLAY: {e}")))?;
    window.set_target_fps(0);
    let mut v = Viewer {
        tree: loaded.tree,
        lod_tree: None,
        shading: loaded.shading,
        opts: RenderOptions {
            threads,
            want_depth: false,
            want_ids: false,
            surface: true,
            simd: None,
        },
        home: cam,
        cam,
        schedule: ViewSchedule::Exact,
        lod: 0,
        coarse: 2,
        name: loaded.name,
    };
    let mut buf = vec![0u32; w * h];
    let mut last_move = Instant::now() - SETTLE * 2;
    let mut exact_shown = false;
    let mut last_mouse: Option<(f32, f32)> = None;
    let mut last_tick = Instant::now();
    let mut fps = 0.0f64;
    let mut bench = a.bench.map(|n| (n, 0u32, Vec::new(), Vec::new()));
    say(&format!(
        "octree view: {} ({w}x{h}, {threads} threads); H prints the keys",
        v.name
    ))?;
    while window.is_open() {
        let now = Instant::now();
        let dt = now.duration_since(last_tick).as_secs_f64().min(0.1);
        last_tick = now;
        let before = v.cam;
        let shift = window.is_key_down(Key::LeftShift) || window.is_key_down(Key::RightShift);
        // Held keys: orbit, pan, zoom. A move that would make an invalid camera (zoomed into the
        // target, out to infinity) is not made.
        let axis = |neg: Key, pos: Key| f64::from(window.is_key_down(pos)) - f64::from(window.is_key_down(neg));
        let (kx, ky) = (axis(Key::Left, Key::Right), axis(Key::Down, Key::Up));
        if kx != 0.0 || ky != 0.0 {
            v.cam = if shift {
                pan(&v.cam, -kx * KEY_PAN * dt, -ky * KEY_PAN * dt).unwrap_or(v.cam)
            } else {
                orbit(&v.cam, kx * KEY_TURN * dt, ky * KEY_TURN * dt).unwrap_or(v.cam)
            };
        }
        let kz = f64::from(
            window.is_key_down(Key::Minus) || window.is_key_down(Key::NumPadMinus) || window.is_key_down(Key::PageDown),
        ) - f64::from(
            window.is_key_down(Key::Equal) || window.is_key_down(Key::NumPadPlus) || window.is_key_down(Key::PageUp),
        );
        if kz != 0.0 {
            v.cam = zoom(&v.cam, (1.0 / WHEEL_ZOOM).powf(2.0 * kz * dt)).unwrap_or(v.cam);
        }
        // Mouse: drag to orbit (left) or pan (right, or shift + left); wheel to zoom.
        let mouse = window.get_mouse_pos(MouseMode::Discard);
        let (left, right) = (
            window.get_mouse_down(MouseButton::Left),
            window.get_mouse_down(MouseButton::Right),
        );
        if let (Some((x, y)), Some((lx, ly))) = (mouse, last_mouse)
            && (left || right)
        {
            let (dx, dy) = (f64::from(x - lx), f64::from(y - ly));
            if dx != 0.0 || dy != 0.0 {
                v.cam = if right || shift {
                    pan(&v.cam, -dx / w as f64, dy / h as f64).unwrap_or(v.cam)
                } else {
                    orbit(&v.cam, -dx * DRAG_TURN, dy * DRAG_TURN).unwrap_or(v.cam)
                };
            }
        }
        last_mouse = if left || right { mouse } else { None };
        if let Some((_, s)) = window.get_scroll_wheel()
            && s != 0.0
        {
            v.cam = zoom(&v.cam, WHEEL_ZOOM.powf(f64::from(s.signum()))).unwrap_or(v.cam);
        }
        // Pressed keys: toggles and actions.
        let mut quit = false;
        let mut shot = false;
        for k in window.get_keys_pressed(KeyRepeat::No) {
            match k {
                Key::Escape | Key::Q => quit = true,
                Key::S => {
                    v.schedule = v.schedule.next();
                    exact_shown = false;
                }
                Key::L => {
                    v.lod = (v.lod + 1) % LODS.len();
                    exact_shown = false;
                }
                Key::R => v.cam = v.home,
                Key::C => say(&block(&v.cam))?,
                Key::H => say(HELP)?,
                Key::P => shot = true,
                _ => {}
            }
        }
        if quit {
            break;
        }
        // The bench: turn for N frames, then N still full frames.
        let mut force_exact = false;
        if let Some((n, i, _, _)) = &mut bench {
            if *i < *n {
                v.cam = orbit(&v.cam, 2f64.to_radians(), 0.0).unwrap_or(v.cam);
            } else {
                force_exact = true;
            }
            *i += 1;
        }
        let moved = v.cam != before;
        if moved {
            last_move = now;
            exact_shown = false;
        }
        let settled = now.duration_since(last_move) >= SETTLE;
        if shot {
            let path = next_shot(&a.shots);
            let outputs = Outputs::plan(&[("--shots", &path)], &inputs)?;
            let f = v.frame(1)?;
            write_png(outputs.temp(0), f.width, f.height, &f.rgb)?;
            outputs.commit()?;
            say(&format!(
                "screenshot {} ({}x{}, {}): {}",
                path.display(),
                f.width,
                f.height,
                v.schedule_label(),
                block(&v.cam)
            ))?;
        }
        let stats = if moved && !force_exact {
            let t = Instant::now();
            let f = v.frame(v.coarse)?;
            blit(&f.rgb, f.width, v.coarse, w, h, &mut buf);
            let took = t.elapsed();
            // Adapt the moving resolution to the budget.
            if took > MOVING_BUDGET && v.coarse < MAX_COARSE {
                v.coarse += 1;
            } else if took * 3 < MOVING_BUDGET && v.coarse > 1 {
                v.coarse -= 1;
            }
            Some((f.stats, format!("moving 1/{}", v.coarse)))
        } else if force_exact || (settled && !exact_shown) {
            let f = v.frame(1)?;
            blit(&f.rgb, f.width, 1, w, h, &mut buf);
            exact_shown = true;
            Some((f.stats, "still".to_string()))
        } else {
            None
        };
        let shown = Instant::now();
        if let Some((s, mode)) = &stats {
            let secs = shown.duration_since(now).as_secs_f64().max(1e-6);
            fps = if fps == 0.0 { 1.0 / secs } else { 0.8 * fps + 0.2 / secs };
            window.set_title(&format!(
                "octree view - {} - {fps:.1} fps - {:.3} us/ray - {} - {} threads - {mode} {}x{}",
                v.name,
                s.us_per_ray,
                v.schedule_label(),
                s.threads,
                s.width,
                s.height
            ));
            window
                .update_with_buffer(&buf, w, h)
                .map_err(|e| CliError(format!("view: cannot draw into the window: {e}")))?;
            if let Some((n, i, moving, still)) = &mut bench {
                let secs = Instant::now().duration_since(now).as_secs_f64();
                if *i <= *n {
                    moving.push(secs)
                } else {
                    still.push(secs)
                }
                if *i >= 2 * *n {
                    let rate = |v: &[f64]| v.len() as f64 / v.iter().sum::<f64>().max(1e-9);
                    say(&format!(
                        "bench: {} {w}x{h}, {} threads, {}: moving {:.1} fps ({} frames at 1/{} resolution at the end), \
                         still {:.1} fps ({} full frames)",
                        v.name,
                        threads,
                        v.schedule_label(),
                        rate(moving),
                        moving.len(),
                        v.coarse,
                        rate(still),
                        still.len()
                    ))?;
                    break;
                }
            }
        } else {
            // Nothing to draw: poll input without spinning.
            window.update();
            std::thread::sleep(Duration::from_millis(5));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blit_repeats_pixels_and_cuts_at_the_edge() {
        let rgb = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12];
        let mut buf = vec![0; 3 * 3];
        blit(&rgb, 2, 2, 3, 3, &mut buf);
        let a = 0x010203;
        let b = 0x040506;
        let c = 0x070809;
        assert_eq!(buf, vec![a, a, b, a, a, b, c, c, 0x0a0b0c]);
    }

    #[test]
    fn schedules_cycle_through_all_four() {
        let mut s = ViewSchedule::Exact;
        let mut seen = vec![];
        for _ in 0..4 {
            seen.push(s.name());
            s = s.next();
        }
        assert_eq!(s, ViewSchedule::Exact);
        assert_eq!(seen, ["exact", "full", "linear", "area"]);
    }
}

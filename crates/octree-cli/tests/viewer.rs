//! `octree view` in a real window under Xvfb: mouse and key events sent
//! with xdotool orbit the camera, the screenshot key writes a PNG, and that
//! PNG equals `octree render` of the printed camera pixel for pixel.
//!
//! The window tests need `Xvfb` and `xdotool` (Debian packages `xvfb` and
//! `xdotool`); `.ci/run` installs them and runs them with `--ignored`, from
//! its build of the command with the `gpu` and `mpi` features (by hand,
//! with or without them: `cargo test -p octree-cli --test viewer --
//! --ignored`). Without the packages those tests fail, they do not skip.
//! The no-display test runs everywhere.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_octree");

const BOX_SCENE: &str = r#"Scene(
    source: Union([
        Box((min: (0.0, 0.0, 0.0), max: (1.0, 1.0, 1.0), colour: (10, 200, 30))),
        Sphere((centre: (1.2, 0.5, 0.4), radius: 0.35, colour: (200, 40, 30))),
    ]),
    depth: 6,
    camera: (eye: (2.5, 2.0, 3.0), target: (0.5, 0.5, 0.5), fov_y: 40),
    image: (width: 160, height: 120),
)
"#;

fn temp_dir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("view-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("scene.ron"), BOX_SCENE).unwrap();
    d
}

#[test]
fn without_a_display_view_fails_with_a_message() {
    let d = temp_dir("nodisplay");
    let o = Command::new(BIN)
        .args(["view", "scene.ron"])
        .current_dir(&d)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("no display") && err.contains("DISPLAY"), "{err}");
    assert_eq!(err.lines().count(), 1, "{err}");
    // A display that cannot be opened is an error too, not a panic.
    let o = Command::new(BIN)
        .args(["view", "scene.ron"])
        .current_dir(&d)
        .env("DISPLAY", ":9999")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("cannot open a window") && !err.contains("panicked"),
        "{err}"
    );
}

/// An Xvfb server on a free display, killed when dropped.
struct Xvfb {
    child: Child,
    display: String,
}

impl Xvfb {
    fn start() -> Xvfb {
        let mut child = Command::new("Xvfb")
            .args(["-displayfd", "1", "-screen", "0", "1024x768x24", "-nolisten", "tcp"])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("Xvfb (Debian package xvfb) is needed: .ci/run installs it");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let n: u32 = line.trim().parse().unwrap_or_else(|_| panic!("Xvfb printed {line:?}"));
        Xvfb {
            child,
            display: format!(":{n}"),
        }
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn xdotool(x: &Xvfb, args: &[&str]) -> std::process::Output {
    Command::new("xdotool")
        .args(args)
        .env("DISPLAY", &x.display)
        .output()
        .expect("xdotool (Debian package xdotool) is needed: .ci/run installs it")
}

/// Wait for `child` to exit (at most `limit`), then return its stdout.
fn finish(mut child: Child, limit: Duration) -> (std::process::ExitStatus, String, String) {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut out = String::new();
            let mut err = String::new();
            child.stdout.take().unwrap().read_to_string(&mut out).unwrap();
            child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
            return (status, out, err);
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            panic!("octree view did not quit within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn camera_of(line: &str) -> &str {
    &line[line.find("Camera(").unwrap_or_else(|| panic!("no camera in {line:?}"))..]
}

#[test]
#[ignore = "needs Xvfb and xdotool; .ci/run installs them and runs this with --ignored"]
fn screenshot_after_orbit_equals_render_of_the_printed_camera() {
    let d = temp_dir("window");
    let x = Xvfb::start();
    let child = Command::new(BIN)
        .args(["view", "scene.ron", "--threads", "2"])
        .current_dir(&d)
        .env("DISPLAY", &x.display)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let found = xdotool(&x, &["search", "--sync", "--name", "octree view"]);
    let win = String::from_utf8_lossy(&found.stdout)
        .lines()
        .next()
        .unwrap_or_default()
        .to_string();
    assert!(
        !win.is_empty(),
        "no viewer window: {}",
        String::from_utf8_lossy(&found.stderr)
    );
    let w = win.as_str();
    // Orbit with a left-button drag, then with a held arrow key, pan with a right-button drag; let the
    // exact frame settle, then screenshot (P), print the camera (C) and quit (Escape).
    let script: &[&[&str]] = &[
        &[
            "mousemove",
            "--window",
            w,
            "80",
            "60",
            "sleep",
            "0.3",
            "mousedown",
            "1",
            "sleep",
            "0.3",
        ],
        &[
            "mousemove",
            "--window",
            w,
            "120",
            "70",
            "sleep",
            "0.3",
            "mousemove",
            "--window",
            w,
            "130",
            "40",
        ],
        &["sleep", "0.3", "mouseup", "1", "sleep", "0.3"],
        &[
            "keydown", "--window", w, "Left", "sleep", "0.4", "keyup", "--window", w, "Left", "sleep", "0.5",
        ],
        &[
            "keydown", "--window", w, "p", "sleep", "0.3", "keyup", "--window", w, "p", "sleep", "0.3",
        ],
        &[
            "keydown", "--window", w, "c", "sleep", "0.3", "keyup", "--window", w, "c", "sleep", "0.3",
        ],
    ];
    for s in script {
        let o = xdotool(&x, s);
        assert!(
            o.status.success(),
            "xdotool {s:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    // The window closes on key down; the key up may then find no window.
    let _ = xdotool(&x, &["keydown", "--window", w, "Escape"]);
    let (status, out, err) = finish(child, Duration::from_secs(60));
    assert!(status.success(), "octree view: {status}: {err}");
    let shot = out
        .lines()
        .find(|l| l.starts_with("screenshot "))
        .unwrap_or_else(|| panic!("{out}"));
    let printed = out
        .lines()
        .find(|l| l.starts_with("Camera("))
        .unwrap_or_else(|| panic!("{out}"));
    assert_eq!(camera_of(shot), printed, "the screenshot's camera is the one C printed");
    assert!(
        !printed.contains("eye: (2.5, 2.0, 3.0)"),
        "the events did not move the camera: {printed}"
    );
    let file = shot["screenshot ".len()..].split(' ').next().unwrap();
    assert_eq!(file, "octree-view-000.png");
    std::fs::write(d.join("cam.ron"), printed).unwrap();
    let o = Command::new(BIN)
        .args(["render", "scene.ron", "--camera", "cam.ron", "-o", "ref.png"])
        .current_dir(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a = image::open(d.join(file)).unwrap().to_rgb8();
    let b = image::open(d.join("ref.png")).unwrap().to_rgb8();
    assert_eq!(a.dimensions(), (160, 120));
    assert_eq!(a.dimensions(), b.dimensions());
    let differ = a.pixels().zip(b.pixels()).filter(|(p, q)| p != q).count();
    assert_eq!(
        differ, 0,
        "{differ} pixels differ between the screenshot and octree render"
    );
    // And it is not the starting view.
    let o = Command::new(BIN)
        .args(["render", "scene.ron", "-o", "start.png"])
        .current_dir(&d)
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_ne!(image::open(d.join("start.png")).unwrap().to_rgb8(), a);
}

#[test]
#[ignore = "needs Xvfb; .ci/run installs it and runs this with --ignored"]
fn bench_mode_reports_moving_and_still_frame_rates() {
    let d = temp_dir("bench");
    let x = Xvfb::start();
    let o = Command::new(BIN)
        .args(["view", "scene.ron", "--bench", "10", "--threads", "1"])
        .current_dir(&d)
        .env("DISPLAY", &x.display)
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let line = out
        .lines()
        .find(|l| l.starts_with("bench: "))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(
        line.contains("(10 frames") && line.contains("(10 full frames)"),
        "{line}"
    );
}

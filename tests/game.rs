//! The game window, rendered under Xvfb on Mesa's software Vulkan: screenshots must show the
//! board, and a session recorded in the window must replay in it. (Needs `xvfb-run`;
//! `.ci/run` installs it.)
#![cfg(feature = "render")]

use std::path::Path;
use std::process::Command;

fn under_xvfb(args: &[&str], shot: &Path) {
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x800x24"])
        .arg(env!("CARGO_BIN_EXE_labyrinth"))
        .args(args)
        .arg("--screenshot")
        .arg(shot)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("xvfb-run runs (install xvfb)");
    assert!(
        out.status.success(),
        "labyrinth {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Checks that a screenshot shows the board: much light wood, some black holes, contrast.
fn assert_shows_the_board(shot: &Path, size: (u32, u32)) {
    let img = image::open(shot).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), size);
    let n = (img.width() * img.height()) as f64;
    // The plate's light wood: red well above blue, not dark.
    let wood = img
        .pixels()
        .filter(|p| {
            let [r, g, b] = p.0.map(i32::from);
            r > 120 && r - b > 40 && g > b && r >= g
        })
        .count() as f64;
    // Holes: nearly black.
    let dark = img.pixels().filter(|p| p.0.iter().all(|&c| c < 30)).count();
    let mean = img.pixels().map(|p| p.0[1] as f64).sum::<f64>() / n;
    let var = img
        .pixels()
        .map(|p| (p.0[1] as f64 - mean).powi(2))
        .sum::<f64>()
        / n;
    assert!(
        wood / n > 0.12,
        "{}: wood covers {:.1} % of the image",
        shot.display(),
        100.0 * wood / n
    );
    assert!(dark > 200, "{}: {dark} dark pixels", shot.display());
    assert!(
        var.sqrt() > 20.0,
        "{}: nearly uniform (σ {:.1})",
        shot.display(),
        var.sqrt()
    );
}

#[test]
fn a_screenshot_of_brio_easy_shows_the_board_and_its_recording_replays() {
    let dir = tempfile::tempdir().unwrap();
    let shot = dir.path().join("out.png");
    let rec = dir.path().join("session.csv");
    under_xvfb(
        &[
            "play",
            "--level",
            "brio-easy",
            "--frames",
            "120",
            "--size",
            "800x500",
            "--controller",
            "pid",
            "--record",
            rec.to_str().unwrap(),
        ],
        &shot,
    );
    assert_shows_the_board(&shot, (800, 500));
    let recording = labyrinth::record::read_recording(&rec).unwrap();
    assert_eq!(recording.header.level, "brio-easy");
    assert!(
        recording.records.len() > 20,
        "{} ticks",
        recording.records.len()
    );
    assert!(
        recording
            .records
            .iter()
            .all(|r| r.actor == labyrinth::signals::Actor::Pid)
    );
    // A moment where the ball was seen and had moved in the second before: the replay, paused
    // there, must draw it where the recording says it was then, not where it was a second off.
    let records = &recording.records;
    let at = |t: f64| {
        let k = records.partition_point(|r| r.time_s <= t);
        let r = &records[k.saturating_sub(1)];
        r.measured.unwrap_or(r.position)
    };
    let moment = records[records.len() / 3..]
        .iter()
        .find(|r| {
            let (p, q) = (at(r.time_s), at(r.time_s - 1.0));
            r.measured.is_some() && (p[0] - q[0]).hypot(p[1] - q[1]) > 0.03
        })
        .expect("the ball moved during the recording");
    let replayed = dir.path().join("replay.png");
    let t = format!("{}", moment.time_s);
    under_xvfb(
        &[
            "replay",
            rec.to_str().unwrap(),
            "--at",
            &t,
            "--paused",
            "--frames",
            "30",
        ],
        &replayed,
    );
    assert_shows_the_board(&replayed, (1280, 800));
    let level = labyrinth::level::find_level("brio-easy").unwrap();
    let drawn = ball_on_board(&replayed, &level.markers);
    let err = |p: [f64; 2]| 1e3 * (drawn[0] - p[0]).hypot(drawn[1] - p[1]);
    let (now, before) = (at(moment.time_s), at(moment.time_s - 1.0));
    eprintln!(
        "replay at {t} s: ball drawn at ({:.4}, {:.4}) m, recorded ({:.4}, {:.4}): {:.1} mm off",
        drawn[0],
        drawn[1],
        now[0],
        now[1],
        err(now)
    );
    assert!(err(now) < 6.0, "{:.1} mm from the recorded ball", err(now));
    assert!(err(before) > 20.0, "as near where it was a second earlier");
}

/// Centroid of the pixels that pass `keep`, within `area` (x0, y0, x1, y1).
fn centroid(
    img: &image::RgbImage,
    area: (u32, u32, u32, u32),
    keep: impl Fn([i32; 3]) -> bool,
) -> Option<[f64; 2]> {
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
    for y in area.1..area.3 {
        for x in area.0..area.2 {
            if keep(img.get_pixel(x, y).0.map(i32::from)) {
                sx += x as f64;
                sy += y as f64;
                n += 1.0;
            }
        }
    }
    (n >= 10.0).then(|| [sx / n, sy / n])
}

/// Where on the board (metres) a screenshot shows the steel ball: the four coloured markers
/// give the homography from the board to the image, the ball is the bright grey blob within
/// them.
fn ball_on_board(shot: &Path, markers: &[[f64; 2]]) -> [f64; 2] {
    let img = image::open(shot).unwrap().to_rgb8();
    let whole = (0, 0, img.width(), img.height());
    // Red, green, blue, yellow, as the level lists them; none of them is the wood's orange.
    let tests: [&dyn Fn([i32; 3]) -> bool; 4] = [
        &|[r, g, b]| r > 200 && r - g > 85 && (g - b).abs() < 35,
        &|[r, g, b]| g > 170 && g - r > 50 && g - b > 50,
        &|[r, g, b]| b > 190 && b - r > 80 && b - g > 40,
        &|[r, g, b]| r > 200 && g > 190 && (r - g).abs() < 20 && g - b > 55,
    ];
    let image_markers: Vec<[f64; 2]> = tests
        .iter()
        .enumerate()
        .map(|(k, t)| {
            centroid(&img, whole, t).unwrap_or_else(|| panic!("marker {k} not in the screenshot"))
        })
        .collect();
    let h = labyrinth::vision::Homography::from_points(markers, &image_markers).unwrap();
    let (xs, ys): (Vec<f64>, Vec<f64>) = image_markers.iter().map(|p| (p[0], p[1])).unzip();
    let area = (
        xs.iter().cloned().fold(f64::MAX, f64::min) as u32,
        ys.iter().cloned().fold(f64::MAX, f64::min) as u32,
        xs.iter().cloned().fold(0.0, f64::max) as u32,
        ys.iter().cloned().fold(0.0, f64::max) as u32,
    );
    let ball = centroid(&img, area, |[r, g, b]| {
        r.min(g).min(b) > 140 && r.max(g).max(b) - r.min(g).min(b) < 18
    })
    .expect("the ball in the screenshot");
    h.inverse().unwrap().apply(ball)
}

/// Share of light-wood pixels (the plate in a camera image) and of mid-grey ones (the
/// rectified plate).
fn wood_and_grey(shot: &Path) -> (f64, f64) {
    let img = image::open(shot).unwrap().to_rgb8();
    let n = (img.width() * img.height()) as f64;
    let wood = img
        .pixels()
        .filter(|p| {
            let [r, g, b] = p.0.map(i32::from);
            r > 150 && r - b > 40 && g > b && r >= g
        })
        .count() as f64;
    let grey = img
        .pixels()
        .filter(|p| {
            let [r, g, b] = p.0.map(i32::from);
            (60..160).contains(&r) && (r - g).abs() < 4 && (r - b).abs() < 4
        })
        .count() as f64;
    (wood / n, grey / n)
}

#[cfg(feature = "servo")]
#[test]
fn the_real_board_windows_show_the_camera_and_the_rectified_plate() {
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    let status = Command::new(env!("CARGO_BIN_EXE_labyrinth"))
        .args([
            "vision",
            "render",
            "--level",
            "brio-easy",
            "--frames",
            "30",
            "--out",
        ])
        .arg(&frames)
        .status()
        .unwrap();
    assert!(status.success());
    let config = dir.path().join("hardware.ron");
    let common = [
        "--camera",
        frames.to_str().unwrap(),
        "--loop-frames",
        "--servo",
        "none",
        "--level",
        "brio-easy",
        "--config",
        config.to_str().unwrap(),
        "--frames",
        "90",
    ];
    for command in ["hardware", "calibrate"] {
        let shot = dir.path().join(format!("{command}.png"));
        let mut args = vec![command];
        args.extend(common);
        under_xvfb(&args, &shot);
        let (wood, grey) = wood_and_grey(&shot);
        assert!(wood > 0.04, "{command}: wood covers {:.1} %", 100.0 * wood);
        assert!(
            grey > 0.08,
            "{command}: grey plate covers {:.1} %",
            100.0 * grey
        );
    }
}

/// `vision render --renderer bevy`: the game's scene seen from the webcam, then the pipeline
/// with no camera file at all (the focal length from the markers), as a user would.
#[test]
fn the_pipeline_finds_the_ball_in_frames_of_the_3d_scene() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x800x24"])
        .arg(env!("CARGO_BIN_EXE_labyrinth"))
        .args([
            "vision",
            "render",
            "--renderer",
            "bevy",
            "--level",
            "brio-medium",
        ])
        .args(["--frames", "40", "--seed", "5", "--out"])
        .arg(dir.path())
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("xvfb-run runs (install xvfb)");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::remove_file(dir.path().join("camera.ron")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_labyrinth"))
        .args(["vision", "run", "--level", "brio-medium", "--frames"])
        .arg(dir.path())
        .arg("--truth")
        .arg(dir.path().join("truth.csv"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let value = |key: &str| -> f64 {
        let line = text.lines().find(|l| l.starts_with(key)).unwrap();
        line[key.len()..]
            .split_whitespace()
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    assert!(value("# detection rate: ") >= 99.0, "{text}");
    assert!(value("# RMS error: ") < 0.5, "{text}");
    assert_eq!(value("# false detections: "), 0.0, "{text}");
    assert!(
        text.contains("# focal length estimated from the markers"),
        "{text}"
    );
}

/// Frames with the board in view before the ball is looked for (2.7 frames a second here).
#[cfg(feature = "servo")]
const FRAMES_IN_VIEW: usize = 8;

/// `board-sim --renderer bevy` serves the game's 3D scene as its camera: frames stamped with
/// their exposure, in which the vision finds the four markers and the ball where `--truth` says
/// it was then (the realistic board's tilt offset rolls it away from the start meanwhile:
/// CI once found it 0.2 m from there, correctly); one Ctrl-C then ends it and removes its
/// port's folder.
#[cfg(feature = "servo")]
#[test]
fn board_sim_streams_the_3d_scene_as_its_camera() {
    use std::io::{BufRead, BufReader};
    use std::os::unix::process::CommandExt;
    use std::process::Stdio;
    use std::time::{Duration, Instant};

    use labyrinth::camera::{Grab, HttpCamera};
    use labyrinth::vision::{MarkerState, Vision, VisionConfig};

    let dir = tempfile::tempdir().unwrap();
    let truth = dir.path().join("truth.csv");
    let mut sim = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x800x24"])
        .arg(env!("CARGO_BIN_EXE_labyrinth"))
        .args(["board-sim", "--renderer", "bevy", "--level", "brio-easy"])
        .args(["--seconds", "60", "--truth"])
        .arg(&truth)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        // Its own process group, so that xvfb-run, Xvfb and board-sim all stop with it.
        .process_group(0)
        .spawn()
        .expect("xvfb-run runs (install xvfb)");
    let mut lines = BufReader::new(sim.stdout.take().unwrap()).lines();
    let url = lines
        .find_map(|l| l.ok()?.strip_prefix("camera: ").map(str::to_string))
        .expect("board-sim prints its camera");
    let level = labyrinth::level::find_level("brio-easy").unwrap();
    let mut vision = Vision::new(VisionConfig::default(), level.surface, &level.markers);
    let started = Instant::now();
    let mut seen = None;
    while seen.is_none() && started.elapsed() < Duration::from_secs(50) {
        let Ok(mut camera) = HttpCamera::open(&url, Duration::from_secs(20)) else {
            std::thread::sleep(Duration::from_millis(500));
            continue;
        };
        // Frames until the board is in them, and more so that the pipeline's background
        // settles. board-sim sends none until the renderer has compiled all its pipelines: it
        // once did, and on a loaded machine the walls' shadows came after the lit board, so
        // a spot above brio-easy's lowest wall, at [0.163, 0.026], was taken for the ball.
        let mut in_view = 0;
        while in_view < FRAMES_IN_VIEW && started.elapsed() < Duration::from_secs(50) {
            let Ok(raw) = camera.grab() else { break };
            let detection = vision.process(&raw.decode().expect("a JPEG"));
            in_view += usize::from(detection.markers == [MarkerState::Seen; 4]);
            seen = (in_view >= FRAMES_IN_VIEW).then(|| (detection, camera.exposed_at()));
        }
    }
    // One Ctrl-C, as a person ends a session, to board-sim itself (xvfb-run's child).
    let board_sim = Command::new("pgrep")
        .args(["-P", &sim.id().to_string(), "-x", "labyrinth"])
        .output()
        .ok()
        .and_then(|o| {
            String::from_utf8_lossy(&o.stdout)
                .trim()
                .parse::<u32>()
                .ok()
        });
    let ended = board_sim.map(|pid| {
        let _ = Command::new("kill")
            .args(["-INT", &pid.to_string()])
            .status();
        let proc = std::path::PathBuf::from(format!("/proc/{pid}"));
        let until = Instant::now() + Duration::from_secs(30);
        while proc.exists() && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(100));
        }
        let folder = std::env::temp_dir().join(format!("labyrinth-board-sim-{pid}"));
        (!proc.exists(), folder.exists())
    });
    let _ = Command::new("kill")
        .args(["-KILL", "--", &format!("-{}", sim.id())])
        .status();
    let _ = sim.wait();
    assert_eq!(
        ended,
        Some((true, false)),
        "(ended by one Ctrl-C within 30 s, its port's folder left)"
    );
    let (detection, exposed_at) = seen.expect("frames from the 3D renderer");
    assert_eq!(detection.markers, [MarkerState::Seen; 4], "{detection:?}");
    let ball = detection.position.expect("the ball seen");
    let exposed_at = exposed_at
        .expect("frames carry their exposure time")
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    let text = std::fs::read_to_string(&truth).unwrap();
    let (t, x, y) = text
        .lines()
        .skip(1)
        .filter_map(|l| {
            let v: Vec<f64> = l.split(',').filter_map(|f| f.parse().ok()).collect();
            (v.len() == 3).then(|| (v[0], v[1], v[2]))
        })
        .min_by(|a, b| {
            (a.0 - exposed_at)
                .abs()
                .total_cmp(&(b.0 - exposed_at).abs())
        })
        .expect("truth rows");
    assert!((t - exposed_at).abs() < 0.011, "no truth at {exposed_at}");
    let error = (ball[0] - x).hypot(ball[1] - y);
    assert!(error < 0.005, "ball seen at {ball:?}, truly at [{x}, {y}]");
}

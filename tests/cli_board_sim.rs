//! The hardware loop played closed against the simulated board behind the real interfaces, in
//! real time: `board-sim` decodes the servo protocol on a pseudo-terminal and serves its camera
//! as MJPEG over HTTP; `sysid` identifies the board through them, and `hardware --headless`
//! plays it with that model. The fewest sessions that prove the loop closes: the emulator's
//! plumbing (protocols, frame stamps, faults, the person's rules, Ctrl-C) is tested on a stepped
//! clock in `hardware::emulator`. Flat-sine rather than a maze: what is tested is the plumbing,
//! and on brio-easy whole sessions went by with the PID falling in every run.

#![cfg(feature = "servo")]

mod common;

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::{Mutex, OnceLock};

/// Real-time sessions one at a time: two at once on a 2-core machine would miss their ticks.
static REAL_TIME: Mutex<()> = Mutex::new(());

const LEVEL: &str = "flat-sine";

/// A file made once per test binary in its own temporary folder by `make` (given the folder),
/// kept for every test that needs it.
fn made_once(
    cell: &'static OnceLock<(tempfile::TempDir, PathBuf)>,
    make: impl FnOnce(&std::path::Path) -> PathBuf,
) -> &'static PathBuf {
    &cell
        .get_or_init(|| {
            let dir = tempfile::tempdir().unwrap();
            let path = make(dir.path());
            (dir, path)
        })
        .1
}

/// Runs a `labyrinth` command to success, or fails the test with what it said.
fn run_ok(command: &mut Command) {
    let out = command.output().expect("labyrinth runs");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The board's estimator model, identified once through its camera and servos by `sysid`, as
/// a real board's is; what sysid printed with it.
fn model() -> &'static (PathBuf, String) {
    static MODEL: OnceLock<(tempfile::TempDir, (PathBuf, String))> = OnceLock::new();
    &MODEL
        .get_or_init(|| {
            let dir = tempfile::tempdir().unwrap();
            let config = config_in(dir.path());
            let path = dir.path().join("board.ron");
            let _one = REAL_TIME.lock().unwrap_or_else(|e| e.into_inner());
            let board = BoardSim::start(LEVEL, "maestro", &[]);
            let out = common::command()
                .args(["sysid", "--level", LEVEL, "--seconds", "60"])
                .args(["--camera", &board.camera, "--servo", &board.servo])
                .args([
                    "--protocol",
                    "maestro",
                    "--config",
                    config.to_str().unwrap(),
                ])
                .arg("--out")
                .arg(&path)
                .output()
                .expect("sysid runs");
            let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
            assert!(
                out.status.success(),
                "{stdout}\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
            (dir, (path, stdout))
        })
        .1
}

/// A config folder for `hardware` and `sysid`: the camera's calibration beside the (absent)
/// calibration file, where they look for it.
fn config_in(dir: &std::path::Path) -> PathBuf {
    std::fs::copy(calibration(), dir.join("camera.ron")).unwrap();
    dir.join("hardware.ron")
}

struct BoardSim {
    child: Child,
    level: String,
    servo: String,
    camera: String,
}

impl BoardSim {
    fn start(level: &str, protocol: &str, faults: &[&str]) -> BoardSim {
        // Made before the board's clock starts: the calibration takes seconds (more on a busy
        // machine), and a fault scheduled at 5 s must not fire before hardware has opened the
        // port (CI, once: the cut came first and hardware found no servo port).
        calibration();
        let mut child = common::command()
            .args(["board-sim", "--level", level, "--protocol", protocol])
            // Longer than any test plays (killed when dropped).
            .args(["--seconds", "240"])
            .args(faults)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("board-sim starts");
        let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
        let mut value = |prefix: &str| {
            let line = lines.next().expect("a line").expect("text");
            line.strip_prefix(prefix)
                .unwrap_or_else(|| panic!("expected {prefix:?}, got {line:?}"))
                .to_string()
        };
        let servo = value("servo port: ");
        let camera = value("camera: ");
        BoardSim {
            child,
            level: level.to_string(),
            servo,
            camera,
        }
    }

    /// Ctrl-C, as a person ends a session; the exit status once it has ended (None if it is
    /// still running after 30 s).
    fn interrupt(&mut self) -> Option<std::process::ExitStatus> {
        let pid = self.child.id().to_string();
        let _ = Command::new("bash")
            .args(["-c", &format!("kill -INT {pid}")])
            .status();
        let until = std::time::Instant::now() + std::time::Duration::from_secs(30);
        while std::time::Instant::now() < until {
            if let Ok(Some(status)) = self.child.try_wait() {
                return Some(status);
            }
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        None
    }
}

impl Drop for BoardSim {
    fn drop(&mut self) {
        // Interrupted first, so that it removes its port's folder; killed if that fails.
        let running = matches!(self.child.try_wait(), Ok(None));
        if running && self.interrupt().is_none() {
            let _ = self.child.kill();
        }
        let _ = self.child.wait();
    }
}

/// The synthetic webcam's calibration from rendered checkerboard views, made once, as a real
/// board's first session makes one (`calibrate camera`): the identified model's measurement
/// noise is a calibrated camera's (0.15 mm), and an uncalibrated lens errs by about 0.85 mm, so
/// with the model and no calibration the filter trusts the measurements far too much
/// (measured: the PID finished 1 of 6 runs on brio-easy in 90 s uncalibrated, 3 of 3
/// calibrated).
fn calibration() -> &'static PathBuf {
    static CALIBRATION: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    made_once(&CALIBRATION, |dir| {
        let views = dir.join("views");
        let path = dir.join("camera.ron");
        run_ok(
            common::command()
                .args(["vision", "render", "--checkerboard", "--out"])
                .arg(&views),
        );
        run_ok(
            common::command()
                .args(["calibrate", "camera", "--frames"])
                .arg(&views)
                .arg("--out")
                .arg(&path),
        );
        path
    })
}

/// Plays `seconds` of the PID, with the estimator `model` (`None`: hardware's nominal one); the
/// runs' lines (finished, duration) and what it said on stderr.
fn play(
    board: &BoardSim,
    protocol: &str,
    seconds: u32,
    model: Option<&PathBuf>,
) -> (Vec<(bool, f64)>, String, String) {
    let tmp = tempfile::tempdir().unwrap();
    let config = config_in(tmp.path());
    let out = common::command()
        .args([
            "hardware",
            "--headless",
            "--level",
            &board.level,
            "--controller",
            "pid",
        ])
        .args(
            model
                .map(|m| [PathBuf::from("--model"), m.clone()])
                .into_iter()
                .flatten(),
        )
        .args(["--camera", &board.camera, "--servo", &board.servo])
        .args(["--protocol", protocol, "--seconds", &seconds.to_string()])
        .args(["--config", config.to_str().unwrap()])
        .output()
        .expect("hardware runs");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "hardware failed: {stdout}\n{stderr}");
    let runs = stdout
        .lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f.len() == 6).then(|| (f[3] == "true", f[4].parse().unwrap()))
        })
        .collect();
    let last = stdout.lines().last().unwrap_or_default().to_string();
    assert!(last.starts_with("finished "), "{stdout}");
    (runs, stderr, last)
}

/// `sysid` excites the board behind board-sim through its servo line and camera, as it would a
/// real board: the measurements' lag comes from the frames' stamps (the webcam's two ticks and
/// what encoding, HTTP and decoding add), little is left to identify, and the model predicts the
/// ball a tick ahead to within the camera's noise.
#[test]
fn sysid_identifies_the_board_through_its_camera_and_servos() {
    let (path, stdout) = model();
    // The frames' stamps give the webcam's latency; what is left for identification is small.
    let latency: usize = stdout
        .split("identified latency ")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{stdout}"));
    assert!(latency <= 2, "{stdout}");
    let rms: Vec<f64> = stdout
        .split("RMS one-step prediction error: ")
        .nth(1)
        .map(|l| {
            l.split(" mm")
                .filter_map(|p| p.rsplit(' ').next()?.parse().ok())
                .collect()
        })
        .unwrap_or_default();
    assert!(rms.len() == 2 && rms.iter().all(|e| *e < 1.0), "{stdout}");
    let model = labyrinth::estimation::EstimatorModel::load(path).unwrap();
    assert_eq!(model.latency_ticks, latency);
}

/// The serial line is cut at 5 s and the camera frozen at 10 s, each for 2 s: the loop holds the
/// board level, reconnects, and finishes runs after both. On `flat-sine` (no holes, runs of about
/// 6 s): on brio-easy a fall the cut caused and a 25 s run left too little of a minute to see
/// a run after the faults (CI, once: falls at 8 and 19 s).
#[test]
fn a_cut_serial_line_and_a_frozen_camera_are_survived() {
    let model = &model().0;
    let _one = REAL_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let board = BoardSim::start(
        "flat-sine",
        "maestro",
        &["--drop-serial-at", "5", "--freeze-camera-at", "10"],
    );
    let (runs, stderr, _) = play(&board, "maestro", 45, Some(model));
    assert!(stderr.contains("reconnecting"), "{stderr}");
    assert!(stderr.contains("1 reconnects"), "{stderr}");
    assert!(stderr.contains("no camera frames"), "{stderr}");
    // Run durations add up to less than the wall time (held and waiting time is in none), so a
    // run that ends past 12 s of them ended after both faults.
    let mut at = 0.0;
    let late_finished = runs
        .iter()
        .filter(|(finished, duration)| {
            at += duration;
            *finished && at > 12.0
        })
        .count();
    assert!(late_finished >= 2, "{runs:?}\n{stderr}");
    // Every frame says when it was exposed, so measurements are stamped with their tick:
    // "…; K of N timestamped by the camera)". Nearly all, not all: a stamp more than 10 s
    // from the clock is rightly taken for no stamp (a fresh-clone CI once saw 433 of 8548 so,
    // the machine stalled).
    let counts: Vec<u64> = stderr
        .split(" timestamped by the camera")
        .next()
        .and_then(|head| head.rsplit("; ").next())
        .map(|kn| kn.split(" of ").filter_map(|v| v.parse().ok()).collect())
        .unwrap_or_default();
    assert!(
        counts.len() == 2 && counts[0] as f64 >= 0.9 * counts[1] as f64 && counts[0] > 0,
        "{counts:?}\n{stderr}"
    );
}

/// A slow webcam: frames sent 200 ms after exposure, over 10 loop ticks old when used. The
/// estimator puts each where it belongs and the PID finishes runs (CI, once, with frames 199 ms
/// old on a loaded machine and the estimator keeping 160 ms: every measurement dropped as too
/// late, 0 of 16 runs finished).
#[test]
fn a_slow_camera_is_played_through() {
    let model = &model().0;
    let _one = REAL_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let board = BoardSim::start("flat-sine", "maestro", &["--camera-latency", "0.2"]);
    let (runs, stderr, _) = play(&board, "maestro", 40, Some(model));
    let mean_age_ms: f64 = stderr
        .split(" ms old on average")
        .next()
        .and_then(|head| head.rsplit(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_default();
    assert!(mean_age_ms > 200.0, "{stderr}");
    let finished = runs.iter().filter(|r| r.0).count();
    assert!(finished >= 2, "{runs:?}\n{stderr}");
}

/// Ctrl-C ends a session without `--seconds` cleanly: the exit is a success and the folder of
/// its serial port is gone (before, every interrupted session left one in the temporary folder).
#[test]
fn ctrl_c_ends_board_sim_and_removes_its_serial_port() {
    let _one = REAL_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let mut board = BoardSim::start(LEVEL, "maestro", &[]);
    let port = PathBuf::from(&board.servo);
    let folder = port
        .parent()
        .expect("the port lies in a folder")
        .to_path_buf();
    assert!(port.exists(), "{}", port.display());
    let status = board.interrupt().expect("board-sim ends on Ctrl-C");
    assert!(status.success(), "{status}");
    assert!(!folder.exists(), "{} is left behind", folder.display());
}

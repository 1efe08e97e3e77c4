//! The hardware loop played closed against the simulated board behind the real interfaces:
//! `board-sim` decodes the servo protocol on a pseudo-terminal and serves its camera as MJPEG over
//! HTTP; `hardware --headless` plays it through them in real time, on flat-sine, with the
//! estimator's model identified first (`sysid`). Flat-sine rather than a maze: what is tested is
//! the plumbing, and on brio-easy whole sessions went by with the PID falling in every run (CI:
//! Maestro 0 of 18 runs finished in 180 s, SSC-32 0 of 14; alone, the same test passed). With
//! no model (the nominal hobby servo) the PID finished no run in 55 s through SSC-32 once in CI,
//! so the tests do not rely on it.

#![cfg(feature = "servo")]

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

fn labyrinth() -> Command {
    Command::new(env!("CARGO_BIN_EXE_labyrinth"))
}

/// The simulated board's estimator model, identified once (board-sim's default seed, 1).
fn model() -> &'static PathBuf {
    static MODEL: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    made_once(&MODEL, |dir| {
        let path = dir.join("board.ron");
        run_ok(
            labyrinth()
                .args(["sysid", "--level", LEVEL, "--seed", "1", "--seconds", "90"])
                .arg("--out")
                .arg(&path),
        );
        path
    })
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
        let mut child = labyrinth()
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
            labyrinth()
                .args(["vision", "render", "--checkerboard", "--out"])
                .arg(&views),
        );
        run_ok(
            labyrinth()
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
    let config = tmp.path().join("hardware.ron");
    // hardware finds the camera's calibration beside its config file.
    std::fs::copy(calibration(), tmp.path().join("camera.ron")).unwrap();
    let out = labyrinth()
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

/// A flat-sine run takes the PID about 7 s in `train`, so 180 s leave room for many; one must
/// finish. (On brio-easy, 25 s a run, CI saw the PID finish none in 55 s, 90 s and 180 s.)
fn finishes_runs_through(protocol: &str, model: Option<&PathBuf>) {
    let _one = REAL_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let board = BoardSim::start(LEVEL, protocol, &[]);
    let (runs, stderr, last) = play(&board, protocol, 180, model);
    let finished = runs.iter().filter(|r| r.0).count();
    assert!(finished >= 1, "{protocol}: {runs:?} ({last})\n{stderr}");
    assert!(stderr.contains("0 write errors"), "{stderr}");
    assert_eq!(
        stderr.contains("assuming a nominal hobby servo"),
        model.is_none(),
        "{stderr}"
    );
    // Every frame says when it was exposed, so measurements are stamped with their tick:
    // "…; K of N timestamped by the camera)". Nearly all, not all: a stamp more than 10 s
    // from the clock is rightly taken for no stamp, and a fresh-clone CI once saw 433 of 8548
    // so (frames 1.45 s old on average, the loop twice without frames: the machine stalled).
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

#[test]
fn the_pid_finishes_runs_through_the_maestro_protocol_and_the_http_camera() {
    finishes_runs_through("maestro", Some(model()));
}

#[test]
fn the_pid_finishes_runs_through_the_ssc32_protocol() {
    finishes_runs_through("ssc32", Some(model()));
}

#[test]
fn the_pid_finishes_runs_through_the_arduino_protocol() {
    finishes_runs_through("arduino", Some(model()));
}

/// The serial line is cut at 5 s and the camera frozen at 10 s, each for 2 s: the loop holds the
/// board level, reconnects, and finishes runs after both. On `flat-sine` (no holes, runs of about
/// 6 s): on brio-easy a fall the cut caused and a 25 s run left too little of a minute to see
/// a run after the faults (CI, once: falls at 8 and 19 s).
#[test]
fn a_cut_serial_line_and_a_frozen_camera_are_survived() {
    let model = model();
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
}

/// A slow webcam: frames sent 200 ms after exposure, over 10 loop ticks old when used. The
/// estimator puts each where it belongs and the PID finishes runs (CI, once, with frames 199 ms
/// old on a loaded machine and the estimator keeping 160 ms: every measurement dropped as too
/// late, 0 of 16 runs finished).
#[test]
fn a_slow_camera_is_played_through() {
    let model = model();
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

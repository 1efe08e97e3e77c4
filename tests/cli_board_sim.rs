//! The hardware loop played closed against the simulated board behind the real interfaces:
//! `board-sim` decodes the servo protocol on a pseudo-terminal and serves its camera as MJPEG over
//! HTTP; `hardware --headless` plays it through them in real time. On `flat-sine`, which the PID
//! finishes (the BRIO mazes it does not yet: issue 18).

#![cfg(feature = "servo")]

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;

/// Real-time sessions one at a time: two at once on a 2-core machine would miss their ticks.
static REAL_TIME: Mutex<()> = Mutex::new(());

struct BoardSim {
    child: Child,
    servo: String,
    camera: String,
}

impl BoardSim {
    fn start(protocol: &str, faults: &[&str]) -> BoardSim {
        let mut child = Command::new(env!("CARGO_BIN_EXE_labyrinth"))
            .args(["board-sim", "--level", "flat-sine", "--protocol", protocol])
            .args(["--seconds", "90"])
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
            servo,
            camera,
        }
    }
}

impl Drop for BoardSim {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Plays `seconds` of the PID; the runs' lines (run, direction, rmsoe, finished, duration) and
/// what it said on stderr.
fn play(board: &BoardSim, protocol: &str, seconds: u32) -> (Vec<(bool, f64)>, String, String) {
    let tmp = tempfile::tempdir().unwrap();
    let config = tmp.path().join("hardware.ron");
    let out = Command::new(env!("CARGO_BIN_EXE_labyrinth"))
        .args([
            "hardware",
            "--headless",
            "--level",
            "flat-sine",
            "--controller",
            "pid",
        ])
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

fn finishes_runs_through(protocol: &str) {
    let _one = REAL_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let board = BoardSim::start(protocol, &[]);
    let (runs, stderr, last) = play(&board, protocol, 24);
    let finished = runs.iter().filter(|r| r.0).count();
    assert!(finished >= 2, "{protocol}: {runs:?} ({last})\n{stderr}");
    assert!(stderr.contains("0 write errors"), "{stderr}");
}

#[test]
fn the_pid_finishes_runs_through_the_maestro_protocol_and_the_http_camera() {
    finishes_runs_through("maestro");
}

#[test]
fn the_pid_finishes_runs_through_the_ssc32_protocol() {
    finishes_runs_through("ssc32");
}

#[test]
fn the_pid_finishes_runs_through_the_arduino_protocol() {
    finishes_runs_through("arduino");
}

/// The serial line is cut at 8 s and the camera frozen at 16 s, each for 2 s: the loop holds the
/// board level, reconnects, and finishes runs after both.
#[test]
fn a_cut_serial_line_and_a_frozen_camera_are_survived() {
    let _one = REAL_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let board = BoardSim::start(
        "maestro",
        &["--drop-serial-at", "8", "--freeze-camera-at", "16"],
    );
    let (runs, stderr, _) = play(&board, "maestro", 36);
    assert!(stderr.contains("reconnecting"), "{stderr}");
    assert!(stderr.contains("1 reconnects"), "{stderr}");
    assert!(stderr.contains("no camera frames"), "{stderr}");
    // Run durations add up to less than the wall time (held and waiting time is in none), so a
    // run that ends past 19 s of them ended after both faults.
    let mut at = 0.0;
    let late_finished = runs
        .iter()
        .filter(|(finished, duration)| {
            at += duration;
            *finished && at > 19.0
        })
        .count();
    assert!(late_finished >= 1, "{runs:?}\n{stderr}");
}

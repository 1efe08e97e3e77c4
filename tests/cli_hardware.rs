//! `labyrinth hardware` and `calibrate --check` as a user runs them, with a folder of rendered
//! frames for the webcam and a pseudo-terminal for the servo controller: neutral first, commands
//! in range, neutral on exit, on Ctrl-C and on a panic; clear errors for missing devices.
#![cfg(feature = "servo")]

mod common;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

use common::{labyrinth_fails, labyrinth_ok};
use serialport::{SerialPort, TTYPort};

const NEUTRAL: [u8; 8] = [0x84, 0, 0x70, 0x2E, 0x84, 1, 0x70, 0x2E];

/// Frames of brio-easy from the synthetic camera, rendered once for all tests here.
fn frames() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().to_str().unwrap().to_string();
        labyrinth_ok([
            "vision",
            "render",
            "--level",
            "brio-easy",
            // The folder plays in real time from its opening, before the loop's first tick: 40
            // frames left the loop 29-31 ticks of commands on a quiet machine and 20 on a loaded
            // one (the test wants more than 20); 120 give it three times as long.
            "--frames",
            "120",
            "--out",
            &out,
        ]);
        dir
    })
    .path()
}

/// A config path that does not exist: the default calibration, whatever the user's folder has.
fn no_config(dir: &tempfile::TempDir) -> String {
    dir.path()
        .join("hardware.ron")
        .to_string_lossy()
        .into_owned()
}

/// The servo controller's side of a pty, read on a thread into `bytes`.
struct Board {
    path: String,
    bytes: Arc<Mutex<Vec<u8>>>,
    /// Held open so the line stays up when the program closes its end.
    _port: TTYPort,
}

impl Board {
    fn new() -> Board {
        let (mut master, slave) = TTYPort::pair().expect("a pseudo-terminal pair");
        master.set_timeout(Duration::from_millis(100)).unwrap();
        let path = slave.name().expect("the pty's name");
        let bytes = Arc::new(Mutex::new(Vec::new()));
        let sink = bytes.clone();
        std::thread::spawn(move || {
            let mut buf = [0u8; 256];
            loop {
                match master.read(&mut buf) {
                    Ok(n) => sink.lock().unwrap().extend_from_slice(&buf[..n]),
                    Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                    Err(_) => return,
                }
            }
        });
        Board {
            path,
            bytes,
            _port: slave,
        }
    }

    /// The Maestro's set-target commands received so far, both axes in each (after the speed
    /// limits the link sends first on opening).
    fn commands(&self) -> Vec<[u8; 8]> {
        let b = self.bytes.lock().unwrap();
        b.chunks_exact(8)
            .map(|c| <[u8; 8]>::try_from(c).unwrap())
            .filter(|c| c[0] == 0x84)
            .collect()
    }

    /// Waits until the line has been quiet for a moment (all bytes read).
    fn settle(&self) {
        let mut last = usize::MAX;
        loop {
            std::thread::sleep(Duration::from_millis(150));
            let n = self.bytes.lock().unwrap().len();
            if n == last {
                return;
            }
            last = n;
        }
    }
}

fn pulses(c: &[u8; 8]) -> [f64; 2] {
    [0, 4].map(|i| (c[i + 2] as u16 | (c[i + 3] as u16) << 7) as f64 / 4.0)
}

fn hardware_args<'a>(board: &'a Board, config: &'a str, extra: &[&'a str]) -> Vec<String> {
    let mut args: Vec<String> = [
        "hardware",
        "--headless",
        "--camera",
        frames().to_str().unwrap(),
        "--servo",
        &board.path,
        "--level",
        "brio-easy",
        "--config",
        config,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

#[test]
fn a_headless_run_levels_first_commands_within_range_and_levels_on_exit() {
    let tmp = tempfile::tempdir().unwrap();
    let config = no_config(&tmp);
    let board = Board::new();
    let record = tmp.path().join("session.csv");
    let mut args = hardware_args(&board, &config, &["--controller", "lwpr4"]);
    args.extend(["--record".into(), record.to_string_lossy().into_owned()]);
    let out = labyrinth_ok(&args);
    assert!(out.starts_with("run,direction,rmsoe_mm"), "{out}");
    let last = out.lines().last().unwrap_or_default();
    assert!(
        last.starts_with("finished ") && last.ends_with(" runs"),
        "the last line counts the runs: {out}"
    );
    board.settle();
    let commands = board.commands();
    assert!(commands.len() > 20, "{} commands", commands.len());
    assert_eq!(commands[0], NEUTRAL, "neutral before anything else");
    assert_eq!(*commands.last().unwrap(), NEUTRAL, "neutral on exit");
    let all: Vec<[f64; 2]> = commands.iter().map(pulses).collect();
    assert!(
        all.iter().flatten().all(|p| (1100.0..=1900.0).contains(p)),
        "within the calibrated range"
    );
    assert!(
        all.iter().any(|p| p != &[1500.0, 1500.0]),
        "the controller acted"
    );
    let summary = labyrinth_ok(["replay", record.to_str().unwrap(), "--summary"]);
    assert!(
        summary.contains("scenario hardware, camera sensing"),
        "{summary}"
    );
    // The session teaches a learner for the next one.
    let again = Board::new();
    let mut args = hardware_args(
        &again,
        &config,
        &["--controller", "lwpr4", "--seconds", "0.3"],
    );
    args.extend(["--pretrain".into(), record.to_string_lossy().into_owned()]);
    let out = Command::new(env!("CARGO_BIN_EXE_labyrinth"))
        .args(&args)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    let taught: usize = stderr
        .split("pretrained on ")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no pretraining line: {stderr}"));
    assert!(taught > 10, "{taught} transitions");
}

#[test]
fn a_camera_that_cannot_be_opened_is_an_error_after_the_board_was_levelled() {
    let tmp = tempfile::tempdir().unwrap();
    let config = no_config(&tmp);
    let board = Board::new();
    let record = tmp.path().join("session.csv");
    let args = [
        "hardware",
        "--headless",
        "--camera",
        "99",
        "--servo",
        &board.path,
        "--config",
        &config,
        "--record",
        record.to_str().unwrap(),
    ];
    let err = labyrinth_fails(args);
    assert!(err.contains("cannot open camera 99"), "{err}");
    // The recording is created only once the devices are open: none is left to block the next
    // start.
    assert!(!record.exists(), "a recording was left behind");
    board.settle();
    let commands = board.commands();
    assert!(
        !commands.is_empty() && commands.iter().all(|c| *c == NEUTRAL),
        "{commands:?}"
    );
}

#[test]
fn a_servo_port_that_cannot_be_opened_is_a_clear_error() {
    let tmp = tempfile::tempdir().unwrap();
    let frames = frames().to_str().unwrap();
    let config = no_config(&tmp);
    let args = [
        "hardware",
        "--headless",
        "--camera",
        frames,
        "--servo",
        "/dev/no-such-port",
        "--config",
        &config,
    ];
    let err = labyrinth_fails(args);
    assert!(
        err.contains("cannot open the servo controller on /dev/no-such-port"),
        "{err}"
    );
}

/// Starts a run that would last long, waits for the controller to command the board.
fn start_long_run(board: &Board, config: &str, extra: &[&str]) -> std::process::Child {
    let mut args = hardware_args(board, config, &["--seconds", "60"]);
    args.push("--loop-frames".into());
    args.extend(extra.iter().map(|s| s.to_string()));
    let child = Command::new(env!("CARGO_BIN_EXE_labyrinth"))
        .args(&args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while board.commands().len() < 20 {
        assert!(start.elapsed() < Duration::from_secs(20), "no commands");
        std::thread::sleep(Duration::from_millis(20));
    }
    child
}

fn wait_with_limit(child: std::process::Child, limit: Duration) -> std::process::Output {
    let pid = child.id();
    let waiter = std::thread::spawn(move || child.wait_with_output().unwrap());
    let start = Instant::now();
    while !waiter.is_finished() {
        if start.elapsed() > limit {
            let _ = Command::new("kill")
                .args(["-KILL", &pid.to_string()])
                .status();
            panic!("the run did not end within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    waiter.join().unwrap()
}

#[test]
fn ctrl_c_levels_the_board_and_exits() {
    let tmp = tempfile::tempdir().unwrap();
    let config = no_config(&tmp);
    let board = Board::new();
    let child = start_long_run(&board, &config, &[]);
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
    let out = wait_with_limit(child, Duration::from_secs(15));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("Ctrl-C; servos set to neutral"), "{stderr}");
    board.settle();
    assert_eq!(*board.commands().last().unwrap(), NEUTRAL);
}

#[test]
fn a_panic_levels_the_board() {
    let tmp = tempfile::tempdir().unwrap();
    let config = no_config(&tmp);
    let board = Board::new();
    let child = start_long_run(&board, &config, &["--panic-after-ticks", "60"]);
    let out = wait_with_limit(child, Duration::from_secs(15));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(stderr.contains("panic; servos set to neutral"), "{stderr}");
    board.settle();
    assert_eq!(*board.commands().last().unwrap(), NEUTRAL);
}

#[test]
fn calibrate_check_finds_the_four_markers_and_saves_the_plate() {
    let tmp = tempfile::tempdir().unwrap();
    let plate: PathBuf = tmp.path().join("plate.png");
    let config = no_config(&tmp);
    let out = labyrinth_ok([
        "calibrate",
        "--check",
        "--camera",
        frames().to_str().unwrap(),
        "--servo",
        "none",
        "--level",
        "brio-easy",
        "--config",
        &config,
        "--plate",
        plate.to_str().unwrap(),
    ]);
    assert_eq!(out.matches(": Seen at").count(), 4, "{out}");
    assert!(out.contains("ball: ("), "{out}");
    let img = image::open(&plate).unwrap();
    assert!(img.width() > 250 && img.height() > 200);
}

#[test]
fn cameras_lists_devices_or_says_there_are_none() {
    let out = labyrinth_ok(["cameras"]);
    let lines: Vec<&str> = out.lines().collect();
    assert!(!lines.is_empty());
    if lines[0].starts_with("no video devices") {
        assert_eq!(lines.len(), 1, "{out}");
    } else {
        // "N: /dev/videoN  NAME", then its modes indented.
        assert!(lines[0].contains(": /dev/video"), "{out}");
        assert!(
            lines[1..]
                .iter()
                .all(|l| l.starts_with("    ") || l.contains(": /dev/video"))
        );
    }
}

#[test]
fn the_saved_calibration_is_what_the_run_uses() {
    let tmp = tempfile::tempdir().unwrap();
    let config = tmp.path().join("hardware.ron");
    let mut calibration = labyrinth::hardware::HardwareConfig::default();
    calibration.calibration.outer.neutral_us = 1520.0;
    calibration.calibration.inner.channel = 3;
    calibration.save(&config).unwrap();
    let board = Board::new();
    let config = config.to_string_lossy().into_owned();
    let args = hardware_args(&board, &config, &["--seconds", "0.3"]);
    let out = Command::new(env!("CARGO_BIN_EXE_labyrinth"))
        .args(&args)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains(&format!("calibration: {config}")),
        "{stderr}"
    );
    board.settle();
    let first = board.commands()[0];
    // Channel 0 at 1520 µs (6080 quarter-µs = 0x17C0), channel 3 at 1500 µs.
    assert_eq!(first, [0x84, 0, 0x40, 0x2F, 0x84, 3, 0x70, 0x2E]);
    assert_eq!(
        *board.commands().last().unwrap(),
        first,
        "its neutral on exit too"
    );
}

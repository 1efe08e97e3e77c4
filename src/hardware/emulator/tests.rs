//! The emulator on a stepped clock: what board-sim's real-time sessions rehearse, decided
//! without waiting.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime};

use super::person::{LEVEL_WAIT_S, PUT_BACK_S};
use super::*;
use crate::camera::SyntheticConfig;
use crate::level::find_level;
use crate::sim::{RunStatus, SimConfig};

const STARTED: Duration = Duration::from_secs(1_800_000_000);

fn emulator(level: &str, protocol: Protocol, seconds: f64, faults: Faults) -> BoardEmulator {
    let level = find_level(level).unwrap();
    let mut sim = BoardSim::new(&level, SimConfig::default()).unwrap();
    sim.place_ball(level.start, [0.0, 0.0]);
    BoardEmulator {
        sim,
        level,
        calibration: Calibration::default(),
        protocol,
        seconds: Some(seconds),
        faults,
        received: Arc::new(Mutex::new(Received::default())),
        cut: Arc::new(AtomicBool::new(false)),
        truth: None,
        over: Arc::new(AtomicBool::new(false)),
        clock: Arc::new(SteppedClock::new(SystemTime::UNIX_EPOCH + STARTED)),
    }
}

/// The frames a run hands out: (exposure time after the start, seconds; JPEG size).
fn frames_of(board: BoardEmulator, latency_steps: u64) -> Vec<(f64, usize)> {
    let sent = Arc::new(Mutex::new(Vec::new()));
    let camera = SyntheticCamera::new(&board.level, SyntheticConfig::default());
    let frames = Frames::Synthetic {
        camera: Box::new(camera),
        exposure_s: 0.0,
        latency_steps,
        in_flight: VecDeque::new(),
        send: {
            let sent = sent.clone();
            Box::new(move |jpeg: Vec<u8>, at: SystemTime| {
                let t = at.duration_since(SystemTime::UNIX_EPOCH).unwrap() - STARTED;
                sent.lock().unwrap().push((t.as_secs_f64(), jpeg.len()));
            })
        },
    };
    board.run(frames).unwrap();
    Arc::try_unwrap(sent).unwrap().into_inner().unwrap()
}

/// Every step's frame is stamped with the end of its step and leaves `latency_steps` later;
/// the frozen camera sends none for its two seconds, and the serial line is cut when planned.
#[test]
fn frames_are_stamped_delayed_and_frozen_as_planned() {
    let faults = Faults {
        drop_serial_at: Some(0.3),
        freeze_camera_at: Some(0.5),
    };
    let board = emulator("flat-sine", Protocol::Maestro, 3.0, faults);
    let cut = board.cut.clone();
    let frames = frames_of(board, 5);
    assert!(cut.load(Ordering::SeqCst), "the line was not cut");
    // Of the 150 steps, the frozen ones send nothing, and the last ones' frames are still in
    // flight at the end (a frame of step k leaves at step k + 1 + 5).
    let expected = (0u64..150)
        .filter(|&k| !faults.frozen(k as f64 * STEP_S) && k + 6 < 150)
        .count();
    assert!(expected > 30 && expected < 60, "{expected}");
    assert_eq!(frames.len(), expected);
    for (k, (t, bytes)) in frames.iter().enumerate() {
        assert!(*bytes > 1000, "frame {k} is {bytes} bytes");
        assert!(!faults.frozen(*t - STEP_S), "frame {k} at {t} s was frozen");
    }
    assert!((frames[0].0 - STEP_S).abs() < 1e-9, "{:?}", frames[0]);
    let steps: Vec<f64> = frames.windows(2).map(|w| w[1].0 - w[0].0).collect();
    assert!(
        steps.iter().all(|d| (d - STEP_S).abs() < 1e-6 || *d > 1.9),
        "{steps:?}"
    );
}

/// What each protocol's encoder writes turns into the tilt it was asked for; the Arduino's
/// sketch levels the board half a second after the last command, the others hold it.
#[test]
fn every_protocol_commands_the_tilt_and_only_the_arduino_levels_when_silent() {
    let calibration = Calibration::default();
    let wanted = [0.12, -0.05];
    for protocol in [Protocol::Maestro, Protocol::Ssc32, Protocol::Arduino] {
        let received = Mutex::new(Received::default());
        assert_eq!(commanded(&received, &calibration, protocol, 0.0), [0.0; 2]);
        let mut side = ControllerSide::new(protocol, [0, 1]);
        let encoder = protocol.encoder();
        let mut bytes = encoder.on_open([0, 1], calibration.max_rate_us_per_s);
        bytes.extend(encoder.set_targets([0, 1], calibration.pulses(wanted)));
        side.receive(&bytes, &received, 1.0);
        let u = commanded(&received, &calibration, protocol, 1.2);
        for i in 0..2 {
            assert!(
                (u[i] - wanted[i]).abs() < 2.0 / 630.0,
                "{protocol:?}: {u:?}"
            );
        }
        let later = commanded(
            &received,
            &calibration,
            protocol,
            1.0 + ARDUINO_SILENCE_S + 0.1,
        );
        assert_eq!(
            later == [0.0; 2],
            protocol == Protocol::Arduino,
            "{protocol:?}"
        );
    }
}

/// On a maze a fallen ball is back at the start a second later; one left away from the start
/// while the board is held level is put there after the wait; on a flat board the ball at the
/// goal stays (runs alternate).
#[test]
fn the_person_puts_the_ball_back_when_a_person_would() {
    let maze = find_level("brio-easy").unwrap();
    let mut sim = BoardSim::new(&maze, SimConfig::default()).unwrap();
    let mut person = Person::new(&maze);
    let hole = maze.holes[0].centre;
    sim.place_ball(hole, [0.0, 0.0]);
    let mut t = 0.0;
    let mut put_back_at = None;
    while t < 3.0 && put_back_at.is_none() {
        sim.advance([0.02, 0.0], STEP_S);
        t += STEP_S;
        if person.after_step(&mut sim, t, [0.02, 0.0]) {
            put_back_at = Some(t);
        }
    }
    let at = put_back_at.expect("the fallen ball was put back");
    assert!((PUT_BACK_S..PUT_BACK_S + 1.0).contains(&at), "{at} s");
    assert_eq!(sim.status(), RunStatus::Rolling);
    let p = sim.ball().position;
    assert!(
        (p[0] - maze.start[0]).hypot(p[1] - maze.start[1]) < 1e-6,
        "{p:?}"
    );

    // Away from the start with the board level: put back after the wait and a second.
    let away = [maze.start[0] + 0.03, maze.start[1]];
    let level_wait = |sim: &mut BoardSim, person: &mut Person| {
        let mut t = 10.0;
        while t < 20.0 {
            sim.place_ball(away, [0.0, 0.0]);
            t += STEP_S;
            if person.after_step(sim, t, [0.0, 0.0]) {
                return Some(t - 10.0);
            }
        }
        None
    };
    let waited = level_wait(&mut sim, &mut Person::new(&maze)).expect("put back");
    assert!(waited >= LEVEL_WAIT_S + PUT_BACK_S - 1e-9, "{waited} s");

    let flat = find_level("flat-sine").unwrap();
    let mut sim = BoardSim::new(&flat, SimConfig::default()).unwrap();
    let mut person = Person::new(&flat);
    sim.place_ball(flat.goal.centre, [0.0, 0.0]);
    for k in 0..200 {
        assert!(!person.after_step(&mut sim, k as f64 * STEP_S, [0.0, 0.0]));
    }
}

/// `over` ends a session without `seconds` (as Ctrl-C does), and the truth file holds a line
/// per step with the time its frame is stamped with.
#[test]
fn over_ends_the_session_and_the_truth_has_a_line_per_step() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("truth.csv");
    let mut board = emulator("flat-sine", Protocol::Ssc32, 1.0, Faults::default());
    board.seconds = None;
    board.truth = Some(TruthLog::create(&path).unwrap());
    let over = board.over.clone();
    let latest = Arc::new(Mutex::new(None));
    let stopper = {
        let latest = latest.clone();
        std::thread::spawn(move || {
            // The shared frame shows up within the first steps; then the session is ended.
            while latest.lock().unwrap().is_none() {
                std::thread::yield_now();
            }
            over.store(true, Ordering::SeqCst);
        })
    };
    board.run(Frames::Shared { latest }).unwrap();
    stopper.join().unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "exposed_at_unix_s,x_m,y_m");
    assert!(lines.len() > 1, "{text}");
    let first: f64 = lines[1].split(',').next().unwrap().parse().unwrap();
    assert!(
        (first - (STARTED.as_secs_f64() + STEP_S)).abs() < 1e-5,
        "{first}"
    );
}

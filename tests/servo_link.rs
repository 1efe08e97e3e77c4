//! The real board's loop with the servo thread on real pseudo-terminals: commands arrive, a line
//! that goes away is levelled (where it still takes bytes) and reconnected, the loop keeps
//! ticking meanwhile, dropping the link levels the board, and the board is held level while the
//! ball is out of sight, the camera is gone or its frames are too old to use, then play resumes.
#![cfg(feature = "servo")]

use std::io::Read;
use std::sync::atomic::{AtomicU8, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime};

use labyrinth::app::Shell;
use labyrinth::camera::{BoardView, Capture, Grab, GrabError, PixelFormat, RawFrame};
use labyrinth::camera::{SyntheticCamera, SyntheticConfig};
use labyrinth::hardware::{
    Calibration, HardwareConfig, HardwareSetup, HardwareStatus, Hold, Port, Protocol, ServoLink,
    ServoOutput, Wanted,
};
use labyrinth::level::find_level;
use labyrinth::signals::ControlSignal;
use labyrinth::{LoopConfig, LoopTick, StepTicks};
use serialport::{SerialPort, TTYPort};

const NEUTRAL: [u8; 8] = [0x84, 0, 0x70, 0x2E, 0x84, 1, 0x70, 0x2E];

/// An opener that makes a fresh pty pair each time, keeping the board's ends for the test.
fn pty_opener(boards: Arc<Mutex<Vec<TTYPort>>>) -> labyrinth::hardware::PortOpener {
    Box::new(move || {
        let (mut board, mut port) = TTYPort::pair()?;
        board.set_timeout(Duration::from_millis(500))?;
        port.set_timeout(Duration::from_millis(100))?;
        boards.lock().unwrap().push(board);
        Ok(Box::new(port) as Box<dyn Port>)
    })
}

fn wait_for(what: &str, limit: Duration, mut ok: impl FnMut() -> bool) {
    let start = Instant::now();
    while !ok() {
        assert!(start.elapsed() < limit, "{what}: not within {limit:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn read_8(board: &mut TTYPort) -> [u8; 8] {
    let mut b = [0u8; 8];
    board.read_exact(&mut b).expect("a command arrives");
    b
}

/// A Maestro opened by the link is first given its speed limits (one 8-byte command a channel).
fn skip_limits(board: &mut TTYPort) {
    for _ in 0..2 {
        assert_eq!(read_8(board)[0], 0x87, "speed limit first");
    }
}

#[test]
fn a_line_that_goes_away_is_levelled_reconnected_and_commanded_again() {
    let boards = Arc::new(Mutex::new(Vec::new()));
    let retry = Duration::from_millis(50);
    let mut link = ServoLink::spawn(
        pty_opener(boards.clone()),
        Protocol::Maestro,
        Calibration::default(),
        retry,
    );
    wait_for("first open", Duration::from_secs(5), || {
        link.status().opens == 1
    });
    let mut first = boards.lock().unwrap().remove(0);
    skip_limits(&mut first);
    assert_eq!(read_8(&mut first), NEUTRAL, "neutral on opening");
    link.command(Wanted::Tilt([0.01, 0.0]));
    assert_ne!(read_8(&mut first), NEUTRAL, "a tilt arrives");
    // Unplugged: the board's end closes; writes fail from now on.
    drop(first);
    let mut k = 0;
    wait_for("a write error and a reopen", Duration::from_secs(5), || {
        k += 1;
        link.command(Wanted::Tilt([0.01 * (k % 3) as f64, 0.0]));
        let s = link.status();
        s.write_errors >= 1 && s.opens >= 2
    });
    let s = link.status();
    assert!(
        s.neutral_attempts >= 1,
        "neutral attempted after the error: {s:?}"
    );
    assert!(
        s.last_error.as_deref().unwrap_or("").contains("writing"),
        "{s:?}"
    );
    // The rest is read as it comes: once the link closes its end, a pty can no longer be read.
    let second = boards.lock().unwrap().remove(0);
    let received = Arc::new(Mutex::new(Vec::new()));
    let reader = {
        let received = received.clone();
        std::thread::spawn(move || {
            let mut board = second;
            let mut buf = [0u8; 64];
            while let Ok(n) = board.read(&mut buf) {
                received.lock().unwrap().extend_from_slice(&buf[..n]);
            }
        })
    };
    let commands = || -> Vec<[u8; 8]> {
        let bytes = received.lock().unwrap().clone();
        // Set-target commands only (the speed limits come first).
        bytes
            .chunks_exact(8)
            .map(|c| <[u8; 8]>::try_from(c).unwrap())
            .filter(|c| c[0] == 0x84)
            .collect()
    };
    wait_for("neutral on the new line", Duration::from_secs(2), || {
        !commands().is_empty()
    });
    assert_eq!(commands()[0], NEUTRAL, "neutral first on the new line");
    // 0.02 rad is 1512.6 µs; the rate limit takes it there in steps (80 µs per 20 ms).
    wait_for(
        "the new tilt reaches the new line",
        Duration::from_secs(3),
        || {
            std::thread::sleep(Duration::from_millis(20));
            link.command(Wanted::Tilt([0.02, 0.0]));
            commands().iter().any(|c| c[..4] == [0x84, 0, 0x22, 0x2F])
        },
    );
    drop(link);
    // The reader ends when the link's end closes, after the last command.
    wait_for("the link closes its end", Duration::from_secs(2), || {
        reader.is_finished()
    });
    let all = commands();
    assert_eq!(
        *all.last().unwrap(),
        NEUTRAL,
        "dropping the link levels the board: {:?}",
        &all[all.len().saturating_sub(3)..]
    );
}

/// The real board's loop, stepped by the test, with `capture` for the camera and a servo thread
/// on ptys whose board ends are kept in the returned list.
fn board_app(
    level: &labyrinth::level::Level,
    capture: Capture,
    config: HardwareConfig,
) -> (bevy::app::App, Arc<Mutex<Vec<TTYPort>>>) {
    let boards = Arc::new(Mutex::new(Vec::new()));
    let servos = ServoLink::spawn(
        pty_opener(boards.clone()),
        Protocol::Maestro,
        Calibration::default(),
        Duration::from_millis(50),
    );
    let app = HardwareSetup {
        config,
        model: Default::default(),
        play: Default::default(),
        capture,
        servos: Some(servos),
    }
    .build(Shell::Stepped(LoopConfig::default()), level)
    .unwrap();
    (app, boards)
}

/// Frames of the board with the ball at the path's start, at 50 fps; while `hidden` says so
/// for the time since `start`, without the ball.
struct Rendered {
    camera: SyntheticCamera,
    ball: [f64; 3],
    n: u32,
    start: Instant,
    hidden: fn(f64) -> bool,
}

impl Rendered {
    /// The camera of `level` showing `ball` while `hidden` does not say otherwise.
    fn new(level: &labyrinth::level::Level, ball: [f64; 3], hidden: fn(f64) -> bool) -> Rendered {
        Rendered {
            camera: SyntheticCamera::new(level, SyntheticConfig::default()),
            ball,
            n: 0,
            start: Instant::now(),
            hidden,
        }
    }
}

impl Grab for Rendered {
    fn grab(&mut self) -> Result<RawFrame, GrabError> {
        std::thread::sleep(Duration::from_millis(20));
        self.n += 1;
        let hidden = (self.hidden)(self.start.elapsed().as_secs_f64());
        let f = self.camera.render(&BoardView {
            tilt: [0.0; 2],
            ball: (!hidden).then_some(self.ball),
            ball_exposure_start: None,
            ball_radius: 0.006,
            time_s: self.n as f64 * 0.02,
            ball_path: None,
        });
        Ok(RawFrame {
            width: f.width,
            height: f.height,
            format: PixelFormat::Rgb,
            bytes: f.rgb,
            time_s: f.time_s,
        })
    }
}

#[test]
fn the_loop_keeps_ticking_while_the_servo_line_is_gone() {
    let level = find_level("brio-easy").unwrap();
    let ball = [level.start[0], level.start[1], 0.006];
    let camera_level = level.clone();
    let capture = Capture::spawn(
        Box::new(move || {
            Ok(Box::new(Rendered::new(&camera_level, ball, |_| false)) as Box<dyn Grab>)
        }),
        Duration::from_millis(100),
    );
    let (mut app, boards) = board_app(&level, capture, HardwareConfig::default());
    let mut sent_before = 0;
    for k in 0..150 {
        app.step_ticks(1);
        std::thread::sleep(Duration::from_millis(10));
        if k == 75 {
            sent_before = app
                .world()
                .resource::<HardwareStatus>()
                .servos
                .as_ref()
                .unwrap()
                .sent;
            // The line goes away mid-run: every board end so far is closed.
            boards.lock().unwrap().clear();
        }
    }
    assert_eq!(app.world().resource::<LoopTick>().0, 150, "every tick ran");
    let status = app.world().resource::<HardwareStatus>().clone();
    let s = status.servos.expect("servo status");
    assert!(sent_before > 10, "commands went out before: {sent_before}");
    assert!(s.write_errors >= 1, "{s:?}");
    assert!(s.neutral_attempts >= 1, "{s:?}");
    assert!(s.opens + s.failed_opens >= 2, "reconnect attempts: {s:?}");
    assert!(status.camera.frames > 20, "{:?}", status.camera);
    // The world still owns the link; dropping it ends the thread.
    drop(app.world_mut().remove_resource::<ServoOutput>());
}

/// What the test camera shows: 0 the empty board, 1 the ball, 2 nothing (unplugged).
static SCENE: AtomicU8 = AtomicU8::new(0);

/// The test camera: the scene `SCENE` says, at 50 fps.
struct Scripted {
    inner: Rendered,
}

impl Grab for Scripted {
    fn grab(&mut self) -> Result<RawFrame, GrabError> {
        match SCENE.load(Ordering::SeqCst) {
            2 => Err(GrabError::Lost("unplugged".into())),
            _ => self.inner.grab(),
        }
    }
}

/// Ticks the loop in real time until the board's hold is `want` (at most 10 s).
fn until(app: &mut bevy::app::App, want: Option<Hold>, what: &str) {
    let start = Instant::now();
    loop {
        app.step_ticks(1);
        let hold = app.world().resource::<HardwareStatus>().hold;
        if hold == want {
            let u = app.world().resource::<ControlSignal>().u;
            if want.is_some() {
                assert_eq!(u, [0.0, 0.0], "{what}: held level, and the loop knows it");
            }
            return;
        }
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "{what}: hold {hold:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn the_board_is_held_level_while_the_ball_is_hidden_or_the_camera_gone_then_play_resumes() {
    let level = find_level("brio-easy").unwrap();
    let ball = [level.start[0] + 0.01, level.start[1], 0.006];
    let camera_level = level.clone();
    let capture = Capture::spawn(
        Box::new(move || {
            if SCENE.load(Ordering::SeqCst) == 2 {
                return Err("no such device".into());
            }
            Ok(Box::new(Scripted {
                inner: Rendered::new(&camera_level, ball, |_| SCENE.load(Ordering::SeqCst) != 1),
            }) as Box<dyn Grab>)
        }),
        Duration::from_millis(100),
    );
    // The ball counts as lost only after a second here, so that a camera gap (0.25 s) is seen
    // on its own.
    let config = HardwareConfig {
        lost_ball_s: 1.0,
        ..HardwareConfig::default()
    };
    let (mut app, _boards) = board_app(&level, capture, config);
    // The vision learns the empty board first: no ball, the board waits level.
    until(&mut app, Some(Hold::BallLost), "no ball yet");
    SCENE.store(1, Ordering::SeqCst);
    until(&mut app, None, "ball put on");
    SCENE.store(0, Ordering::SeqCst);
    until(&mut app, Some(Hold::BallLost), "ball gone");
    SCENE.store(1, Ordering::SeqCst);
    until(&mut app, None, "ball back");
    for _ in 0..5 {
        app.step_ticks(1);
    }
    let run_time = |app: &bevy::app::App| {
        app.world()
            .resource::<labyrinth::runs::RunProtocol>()
            .elapsed_s()
    };
    assert!(run_time(&app) > 0.0, "a run is under way");
    SCENE.store(2, Ordering::SeqCst);
    until(&mut app, Some(Hold::NoFrames), "camera unplugged");
    // The run in progress is void at once (before the ball would count as lost), and no new
    // one starts while the camera is gone.
    app.step_ticks(1);
    assert_eq!(run_time(&app), 0.0, "no run while there are no frames");
    SCENE.store(1, Ordering::SeqCst);
    until(&mut app, None, "camera back, ball seen");
    let camera = app.world().resource::<HardwareStatus>().camera.clone();
    assert!(camera.failed_opens >= 1 && camera.opens >= 2, "{camera:?}");
    drop(app.world_mut().remove_resource::<ServoOutput>());
}

/// How long before its arrival the delayed camera says its frame was exposed, in ms.
static DELAY_MS: AtomicU64 = AtomicU64::new(0);
/// Whether the delayed camera shows the ball.
static DELAYED_BALL: AtomicU8 = AtomicU8::new(0);

/// The test camera with timestamps: the ball as `DELAYED_BALL` says, exposed `DELAY_MS` ago.
struct Delayed {
    inner: Rendered,
}

impl Grab for Delayed {
    fn grab(&mut self) -> Result<RawFrame, GrabError> {
        self.inner.grab()
    }

    fn exposed_at(&self) -> Option<SystemTime> {
        SystemTime::now().checked_sub(Duration::from_millis(DELAY_MS.load(Ordering::SeqCst)))
    }
}

#[test]
fn frames_too_old_for_the_estimator_hold_the_board_level_until_they_are_fresh_again() {
    let level = find_level("brio-easy").unwrap();
    let ball = [level.start[0] + 0.01, level.start[1], 0.006];
    let camera_level = level.clone();
    let capture = Capture::spawn(
        Box::new(move || {
            Ok(Box::new(Delayed {
                inner: Rendered::new(&camera_level, ball, |_| {
                    DELAYED_BALL.load(Ordering::SeqCst) == 0
                }),
            }) as Box<dyn Grab>)
        }),
        Duration::from_millis(100),
    );
    let (mut app, _boards) = board_app(&level, capture, HardwareConfig::default());
    until(&mut app, Some(Hold::BallLost), "no ball yet");
    DELAYED_BALL.store(1, Ordering::SeqCst);
    until(&mut app, None, "ball put on, frames fresh");
    // A second's delay is twice what the filters keep at 50 Hz: every frame would be dropped.
    DELAY_MS.store(1000, Ordering::SeqCst);
    until(
        &mut app,
        Some(Hold::FramesTooOld { limit_ms: 500 }),
        "frames a second old",
    );
    let status = app.world().resource::<HardwareStatus>().clone();
    assert!(
        status.camera.frames > 0 && status.frame_too_old,
        "{status:?}"
    );
    assert!(
        Hold::FramesTooOld { limit_ms: 500 }
            .to_string()
            .contains("too old for the estimator"),
        "the reason is said"
    );
    DELAY_MS.store(100, Ordering::SeqCst);
    until(&mut app, None, "frames fresh again");
    drop(app.world_mut().remove_resource::<ServoOutput>());
}

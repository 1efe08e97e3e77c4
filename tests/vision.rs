//! The vision pipeline on synthetic frames of a simulated run (a webcam's lens distortion and
//! exposure, the camera calibrated from rendered checkerboard views as a user would): accuracy,
//! detection, no ghost detections after a fall, a hidden marker, a ball that stands still.

use labyrinth::camera::{
    BoardView, Frame, FramePixels, LazyFrame, PixelRect, SyntheticCamera, SyntheticConfig,
};
use labyrinth::level::{Level, find_level};
use labyrinth::rng::SplitMix64;
use labyrinth::sim::{BoardSim, RunStatus, SensingConfig, SimConfig};
use labyrinth::vision::background::FAST_START_FRAMES;
use labyrinth::vision::corners::calibrate_synthetic;
use labyrinth::vision::{MarkerState, Vision, VisionConfig};

/// A webcam's exposure, seconds (the realistic board's camera).
const EXPOSURE_S: f64 = 0.01;

/// The default pipeline with the synthetic camera calibrated from rendered checkerboards.
fn calibrated() -> VisionConfig {
    let c = calibrate_synthetic(&SyntheticConfig::default()).unwrap();
    VisionConfig {
        intrinsics: Some(c.intrinsics),
        ..VisionConfig::default()
    }
}

struct Scored {
    visible: usize,
    detected: usize,
    false_detections: usize,
    rms_mm: f64,
}

/// Runs `frames` frames of the sim with random tilt through camera and pipeline; `edit` may
/// change a frame before the pipeline sees it.
fn run(
    level: &Level,
    frames: usize,
    seed: u64,
    fall_at: Option<usize>,
    mut edit: impl FnMut(usize, &mut Frame),
    mut check: impl FnMut(usize, &labyrinth::vision::Detection),
) -> Scored {
    let mut camera = SyntheticCamera::new(
        level,
        SyntheticConfig {
            seed,
            ..SyntheticConfig::default()
        },
    );
    let mut vision = Vision::new(calibrated(), level.surface, &level.markers);
    let mut sim = BoardSim::new(level, SimConfig::default()).unwrap();
    let mut rng = SplitMix64::new(seed);
    let mut u = [0.0f64; 2];
    let mut s = Scored {
        visible: 0,
        detected: 0,
        false_detections: 0,
        rms_mm: 0.0,
    };
    let mut se = 0.0;
    for k in 0..frames {
        let placed = k >= 5;
        let visible = placed && sim.status() != RunStatus::Lost;
        let mut view = sim.camera_view(EXPOSURE_S);
        if !placed {
            (view.ball, view.ball_exposure_start) = (None, None);
        }
        // A perfect camera sees the ball where it was on average over the exposure.
        let b = sim.mean_position(EXPOSURE_S);
        let mut frame = camera.render(&view);
        edit(k, &mut frame);
        let d = vision.process(&frame);
        check(k, &d);

        if visible {
            s.visible += 1;
            if let Some(p) = d.position {
                s.detected += 1;
                se += (p[0] - b[0]).powi(2) + (p[1] - b[1]).powi(2);
            }
        } else if k > 0 && d.position.is_some() {
            s.false_detections += 1;
        }
        if Some(k) == fall_at {
            // Roll the ball into the nearest hole; it stays gone for a while.
            let hole = &level.holes[0];
            sim.reset();
            sim.place_ball([hole.centre[0] - 0.015, hole.centre[1]], [0.15, 0.0]);
            u = [0.0, 0.0];
        }
        let in_fall = fall_at.is_some_and(|f| k >= f && k < f + 40);
        if in_fall {
            sim.advance([0.0, 0.0], 0.02);
        } else if placed {
            for v in &mut u {
                *v = (0.97 * *v + 0.012 * rng.gauss()).clamp(-0.09, 0.09);
            }
            sim.advance(u, 0.02);
            if sim.status() != RunStatus::Rolling && rng.u01() < 0.05 {
                sim.reset();
            }
        }
    }
    s.rms_mm = 1e3 * (se / s.detected.max(1) as f64).sqrt();
    s
}

#[test]
fn finds_the_ball_to_half_a_millimetre_and_nothing_after_a_fall() {
    let level = find_level("brio-medium").unwrap();
    let s = run(&level, 240, 3, None, |_, _| {}, |_, _| {});
    let s2 = run(&level, 240, 4, Some(120), |_, _| {}, |_, _| {});
    for s in [&s, &s2] {
        eprintln!(
            "visible {} detected {} false {} RMS {:.3} mm",
            s.visible, s.detected, s.false_detections, s.rms_mm
        );
        assert!(s.rms_mm < 0.5, "RMS {}", s.rms_mm);
        assert!(
            s.detected * 100 >= s.visible * 99,
            "{} of {}",
            s.detected,
            s.visible
        );
        assert_eq!(s.false_detections, 0);
    }
    assert!(
        s2.visible < 240 - 5 - 20,
        "the second run must include frames after a fall ({})",
        s2.visible
    );
}

/// Where the red marker is in a frame, in whole pixels.
fn red_marker_centre(frame: &Frame) -> (u32, u32) {
    let (mut sx, mut sy, mut n) = (0u32, 0u32, 0u32);
    for y in 0..frame.height {
        for x in 0..frame.width {
            if labyrinth::vision::markers::classify(frame.pixel(x, y)) == Some(0) {
                (sx, sy, n) = (sx + x, sy + y, n + 1);
            }
        }
    }
    (sx / n.max(1), sy / n.max(1))
}

#[test]
fn a_hidden_marker_does_not_stop_the_positions() {
    let level = find_level("brio-easy").unwrap();
    let mut hidden_seen = 0;
    let s = run(
        &level,
        120,
        5,
        None,
        |k, frame| {
            // A hand over the red marker (lower left) for 20 frames.
            if (60..80).contains(&k) {
                let (cx, cy) = red_marker_centre(frame);
                for y in cy.saturating_sub(30)..(cy + 30).min(frame.height) {
                    for x in cx.saturating_sub(30)..(cx + 30).min(frame.width) {
                        let i = ((y * frame.width + x) * 3) as usize;
                        frame.rgb[i..i + 3].copy_from_slice(&[200, 170, 150]);
                    }
                }
            }
        },
        |k, d| {
            if (61..80).contains(&k) {
                assert_eq!(d.markers[0], MarkerState::Missing, "frame {k}");
                assert!(d.homography_age > 0);
                hidden_seen += d.position.is_some() as usize;
            }
            if k > 85 {
                assert_eq!(
                    d.markers,
                    [MarkerState::Seen; 4],
                    "frame {k}: the marker is found again"
                );
            }
        },
    );
    assert!(
        hidden_seen >= 18,
        "positions while the marker was hidden: {hidden_seen}"
    );
    assert!(s.rms_mm < 0.6, "{}", s.rms_mm);
}

#[test]
fn a_bad_marker_detection_is_rejected() {
    let level = find_level("brio-easy").unwrap();
    let mut rejected = 0;
    let s = run(
        &level,
        100,
        6,
        None,
        |k, frame| {
            // Frames 50–70: the red marker covered, and a red patch 18 px to its right.
            if (50..70).contains(&k) {
                let (cx, cy) = red_marker_centre(frame);
                for y in cy.saturating_sub(9)..cy + 9 {
                    for x in cx.saturating_sub(9)..cx + 28 {
                        let i = ((y * frame.width + x) * 3) as usize;
                        let colour = if x >= cx + 12 {
                            [215, 35, 35]
                        } else {
                            [120, 82, 50]
                        };
                        frame.rgb[i..i + 3].copy_from_slice(&colour);
                    }
                }
            }
        },
        |k, d| {
            if (51..70).contains(&k) {
                rejected += (d.markers[0] == MarkerState::Rejected) as usize;
            }
        },
    );
    assert!(
        rejected >= 15,
        "the shifted red marker was rejected in only {rejected} of 19 frames"
    );
    assert!(s.rms_mm < 0.6, "{}", s.rms_mm);
}

/// A yellow patch on the plate from the first frame, larger than the yellow marker (light wood
/// can pass for yellow through a webcam): it is not taken for the marker, which is found where
/// the other three put it, and the ball is measured as well as without the patch.
#[test]
fn a_yellow_patch_on_the_plate_is_not_the_yellow_marker() {
    let level = find_level("flat-sine").unwrap();
    let mut states = Vec::new();
    let s = run(
        &level,
        60,
        4,
        None,
        |_, frame| {
            for y in 300..330 {
                for x in 250..280 {
                    let i = ((y * frame.width + x) * 3) as usize;
                    frame.rgb[i..i + 3].copy_from_slice(&[235, 205, 35]);
                }
            }
        },
        |_, d| states.push(d.markers[3]),
    );
    // Rejected on the first frame, then seen where it is.
    assert_eq!(states[0], MarkerState::Rejected, "{states:?}");
    assert!(
        states[1..].iter().all(|m| *m == MarkerState::Seen),
        "{states:?}"
    );
    assert!(
        s.detected >= s.visible - 1,
        "{} of {}",
        s.detected,
        s.visible
    );
    assert!(s.rms_mm < 0.6, "{}", s.rms_mm);
}

#[test]
fn a_ball_still_from_the_first_frame_is_found_and_never_swallowed() {
    let level = find_level("flat-sine").unwrap();
    let mut camera = SyntheticCamera::new(&level, SyntheticConfig::default());
    let mut vision = Vision::new(calibrated(), level.surface, &level.markers);
    for k in 0..300 {
        // The ball lies still from the first frame for 150 frames, then rolls away and stops.
        let x = 0.08 + 0.002 * (k.clamp(150, 190) - 150) as f64;
        let d = vision.process(&camera.render(&BoardView {
            tilt: [0.0, 0.0],
            ball: Some([x, 0.1, 0.006]),
            ball_exposure_start: None,
            ball_radius: 0.006,
            time_s: 0.0,
            ball_path: None,
        }));
        let p = d
            .position
            .unwrap_or_else(|| panic!("frame {k}: ball not seen"));
        assert!(
            (p[0] - x).abs() < 0.001 && (p[1] - 0.1).abs() < 0.001,
            "frame {k}: {p:?}"
        );
    }
}

#[test]
fn an_empty_board_gives_no_ball_at_the_start() {
    let level = find_level("brio-medium").unwrap();
    let mut camera = SyntheticCamera::new(&level, SyntheticConfig::default());
    let mut vision = Vision::new(calibrated(), level.surface, &level.markers);
    for k in 0..30 {
        let d = vision.process(&camera.render(&BoardView {
            tilt: [0.01 * (k as f64 * 0.2).sin(), 0.0],
            ball: None,
            ball_exposure_start: None,
            ball_radius: 0.006,
            time_s: 0.0,
            ball_path: None,
        }));
        assert_eq!(d.position, None, "frame {k}");
    }
}

#[test]
fn the_loop_can_sense_through_the_camera_instead_of_the_simulated_sensor() {
    use bevy::prelude::*;
    use labyrinth::signals::{BallMeasurement, ControlSignal};
    use labyrinth::sim::VisionPlugin;
    use labyrinth::sim::{SimBoard, SimPlugin};
    use labyrinth::vision::MarkerStatus;
    use labyrinth::{LoopConfig, LoopSystems, StepTicks, headless_app};

    #[derive(Resource, Default)]
    struct Errors(Vec<f64>);
    let level = find_level("flat-sine").unwrap();
    let mut board = BoardSim::new(&level, SimConfig::default()).unwrap();
    board.place_ball([0.08, 0.1], [0.05, 0.02]);
    let mut app = headless_app(LoopConfig::default());
    app.add_plugins(SimPlugin::new(board, None))
        .add_plugins(
            // No latency: the measurement is compared with the board of the same tick.
            VisionPlugin::calibrated(&SensingConfig {
                delay_ticks: 0,
                ..SensingConfig::default()
            })
            .unwrap(),
        )
        .init_resource::<Errors>()
        .add_systems(
            FixedUpdate,
            (|m: Res<BallMeasurement>, b: Res<SimBoard>, mut e: ResMut<Errors>| {
                if let Some(p) = m.position {
                    let t = b.0.ball().position;
                    e.0.push((p[0] - t[0]).hypot(p[1] - t[1]));
                }
            })
            .in_set(LoopSystems::Estimate),
        );
    app.world_mut().resource_mut::<ControlSignal>().u = [0.01, 0.0];
    app.step_ticks(30);
    let errors = &app.world().resource::<Errors>().0;
    // The ball is on the board from the first frame: found by its look, then by the background.
    assert_eq!(errors.len(), 30, "measured in {} of 30 ticks", errors.len());
    assert!(errors.iter().all(|e| *e < 0.0008), "{errors:?}");
    assert_eq!(
        app.world().resource::<MarkerStatus>().markers,
        [MarkerState::Seen; 4]
    );
}

/// A finished run's ball is put at the next run's start while the camera's frames in flight
/// still show it at the goal: the new run's estimate begins where the ball was put, not there
/// (it began there once, and the filter's reacquiring and the PID's answer to the jump kicked
/// the ball: the reverse runs at 5-9 mm of `eval --sensing vision`).
#[test]
fn a_new_run_does_not_start_from_frames_of_the_run_before() {
    use labyrinth::StepTicks;
    use labyrinth::runs::{RunLog, RunSetup, SensingMode, runs_app};
    use labyrinth::signals::BallState;
    use labyrinth::sim::SimBoard;

    let level = find_level("flat-sine").unwrap();
    let setup = RunSetup {
        sensing_mode: SensingMode::Vision,
        ..RunSetup::default()
    };
    let mut app = runs_app(&level, setup).unwrap();
    let ball = |app: &bevy::prelude::App| app.world().resource::<SimBoard>().0.ball().position;
    let mut at_goal = ball(&app);
    for _ in 0..1500 {
        if !app.world().resource::<RunLog>().runs.is_empty() {
            break;
        }
        at_goal = ball(&app);
        app.step_ticks(1);
    }
    assert_eq!(
        app.world().resource::<RunLog>().runs.len(),
        1,
        "no run ended"
    );
    let start = ball(&app);
    let moved = (start[0] - at_goal[0]).hypot(start[1] - at_goal[1]);
    assert!(
        moved > 0.004,
        "put back only {moved} m away: the test shows nothing"
    );
    let mut estimated = 0;
    for k in 0..20 {
        app.step_ticks(1);
        let state = app.world().resource::<BallState>();
        if state.stale {
            continue;
        }
        estimated += 1;
        let truth = ball(&app);
        let off = (state.position[0] - truth[0]).hypot(state.position[1] - truth[1]);
        assert!(
            off < 0.002,
            "tick {k} of the new run: the estimate {off} m off"
        );
    }
    assert!(estimated >= 15, "estimated in {estimated} of 20 ticks");
}

/// In the loop, the vision plugin keeps the pipeline's error against the ball the synthetic
/// camera drew: every frame that reached the pipeline is counted, the ball found in (nearly)
/// all of them, and the error is the pipeline's (sub-millimetre, not zero).
#[test]
fn the_loop_keeps_the_cameras_error_against_the_drawn_ball() {
    use labyrinth::StepTicks;
    use labyrinth::runs::{RunSetup, SensingMode, runs_app};
    use labyrinth::vision::CameraErrorRecord;

    let level = find_level("flat-sine").unwrap();
    let setup = RunSetup {
        sensing_mode: SensingMode::Vision,
        ..RunSetup::default()
    };
    let latency = setup.sensing.delay_ticks as u64;
    let mut app = runs_app(&level, setup).unwrap();
    app.step_ticks(200);
    let s = app
        .world()
        .resource::<CameraErrorRecord>()
        .0
        .summary()
        .expect("detections");
    assert_eq!(s.frames, 200 - latency, "{s}");
    assert!(s.detected as f64 >= 0.99 * s.frames as f64, "{s}");
    assert_eq!(s.outliers, 0, "{s}");
    for i in 0..2 {
        assert!(s.rms_mm[i] > 0.0 && s.rms_mm[i] < 0.5, "{s}");
        assert!(s.sd_mm[i] <= s.rms_mm[i] + 1e-12, "{s}");
    }
}

/// A frame the pipeline reads, the rects it asked for kept.
struct Asked<'a> {
    frame: &'a mut LazyFrame,
    rects: Vec<PixelRect>,
}

impl FramePixels for Asked<'_> {
    fn need(&mut self, rect: PixelRect) {
        self.rects.push(rect);
        self.frame.need(rect);
    }

    fn frame(&self) -> &Frame {
        self.frame.frame()
    }

    fn into_frame(self: Box<Self>) -> Frame {
        self.frame.frame().clone()
    }
}

/// The webcam's frames painted only where the pipeline reads them: in every rect it asked for,
/// the pixels of the whole render; the same detections as from whole frames; and while it
/// tracks the ball, a small part of each frame painted.
#[test]
fn the_pipeline_reads_only_what_was_painted_and_it_is_the_whole_renders() {
    let level = find_level("flat-sine").unwrap();
    let config = SyntheticConfig::webcam(labyrinth::camera::WebcamPreset::Vga30, 9);
    let (mut whole_camera, mut camera) = (
        SyntheticCamera::new(&level, config),
        SyntheticCamera::new(&level, config),
    );
    let mut whole_vision = Vision::new(calibrated(), level.surface, &level.markers);
    let mut vision = Vision::new(calibrated(), level.surface, &level.markers);
    let (mut shares, mut found) = (Vec::new(), Vec::new());
    for k in 0..40 {
        let x = 0.06 + 0.003 * k as f64;
        let view = BoardView {
            tilt: [0.02 * (k as f64 * 0.3).sin(), -0.01],
            ball: Some([x, 0.1 + 0.001 * k as f64, 0.006]),
            ball_exposure_start: Some([x - 0.001, 0.1, 0.006]),
            ball_radius: 0.006,
            time_s: k as f64 / 30.0,
            ball_path: None,
        };
        let whole = whole_camera.render(&view);
        let mut lazy = camera.take(&view);
        let mut asked = Asked {
            frame: &mut lazy,
            rects: Vec::new(),
        };
        let d = vision.process_pixels(&mut asked);
        assert_eq!(d, whole_vision.process(&whole), "frame {k}");
        found.push(d.position.is_some());
        for r in &asked.rects {
            for y in r.y0..r.y1 {
                for x in r.x0..r.x1 {
                    assert_eq!(
                        asked.frame.frame().pixel(x, y),
                        whole.pixel(x, y),
                        "frame {k} ({x}, {y})"
                    );
                }
            }
        }
        shares.push(lazy.painted_share());
    }
    assert!(found.iter().filter(|f| **f).count() >= 38, "{found:?}");
    // The first frame is read whole; while the background starts, the whole board is read each
    // frame; then the markers' and the ball's windows and a stripe of the background, unless
    // the ball was lost the frame before.
    assert!(shares[0] > 0.99, "{shares:?}");
    let start = FAST_START_FRAMES as usize;
    assert!(shares[1..start].iter().all(|s| *s > 0.5), "{shares:?}");
    for k in start + 1..shares.len() {
        if found[k - 1] {
            assert!(shares[k] < 0.3, "frame {k}: shares painted {shares:?}");
        }
    }
}

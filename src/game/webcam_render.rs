//! `vision render --renderer bevy`: the game's 3D scene — its lights, shadows and the steel
//! ball's highlights — seen from the webcam's pose, saved frame by frame (a window's
//! screenshots; run it under Xvfb without a display), with the same truth as the synthetic
//! renderer. A pinhole camera: no lens distortion, no exposure blur.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy::window::WindowResolution;

use super::scene::{self, Ball, Poses};
use crate::camera::CameraPose;
use crate::camera::Intrinsics;
use crate::level::Level;
use crate::sim::wander::{FrameTruth, Wander};
use crate::sim::{BoardSim, SimBoard, SimConfig};

pub struct WebcamRenderOptions {
    pub level: Level,
    pub run: Wander,
    pub frames: usize,
    pub out: PathBuf,
    pub intrinsics: Intrinsics,
    pub pose: CameraPose,
}

/// Frames drawn after a pose is set before its screenshot is taken (transforms propagate, the
/// shadow map follows).
const SETTLE_FRAMES: u32 = 2;

#[derive(Resource)]
struct Job {
    run: Wander,
    frames: usize,
    out: PathBuf,
    truth: String,
    /// Frames saved so far.
    saved: usize,
    /// Frames drawn since this frame's pose was set (`None`: no pose set yet).
    settled: Option<u32>,
    in_flight: bool,
    outcome: Arc<Mutex<Option<Result<(), String>>>>,
}

/// Renders the frames into `out` (frame_NNNNN.png and truth.csv).
pub fn run(options: WebcamRenderOptions) -> anyhow::Result<()> {
    let k = options.intrinsics;
    let board = BoardSim::new(&options.level, SimConfig::default())?;
    // A window of the webcam's size and nothing else in it (no panels).
    let mut app = App::new();
    app.add_plugins(DefaultPlugins.set(WindowPlugin {
        primary_window: Some(Window {
            title: format!("labyrinth webcam — {}", options.level.name),
            resolution: WindowResolution::new(k.width, k.height),
            resizable: false,
            ..default()
        }),
        ..default()
    }));
    let outcome = Arc::new(Mutex::new(None));
    app.insert_resource(SimBoard(board))
        .insert_resource(Job {
            run: options.run,
            frames: options.frames,
            out: options.out,
            truth: format!("{}\n", FrameTruth::CSV_HEADER),
            saved: 0,
            settled: None,
            in_flight: false,
            outcome: outcome.clone(),
        })
        .insert_resource(WebcamPose(options.pose, k))
        .add_plugins(scene::drawn_board)
        .add_systems(Startup, spawn_webcam)
        .add_systems(Update, next_frame.before(scene::PlaceBoard));
    let exit = app.run();
    if let Some(result) = outcome.lock().ok().and_then(|o| o.clone()) {
        result.map_err(|e| anyhow::anyhow!(e))?;
    }
    match exit {
        AppExit::Success => Ok(()),
        AppExit::Error(code) => anyhow::bail!("the renderer ended with error {code}"),
    }
}

#[derive(Resource)]
struct WebcamPose(CameraPose, Intrinsics);

fn spawn_webcam(mut commands: Commands, pose: Res<WebcamPose>) {
    let (p, k) = (&pose.0, &pose.1);
    // The room frame (pivot at the origin, z up) as the scene's world.
    let to_world = scene::board_to_bevy();
    let v = |a: [f64; 3]| to_world * Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32);
    // Image "up" is the room's +y, as for the synthetic camera.
    let up = to_world * Vec3::Y;
    commands.spawn((
        Camera3d::default(),
        Projection::Perspective(PerspectiveProjection {
            fov: (2.0 * (k.height as f64 / 2.0 / k.fy).atan()) as f32,
            near: 0.01,
            ..default()
        }),
        Transform::from_translation(v(p.position)).looking_at(v(p.look_at), up),
    ));
}

fn next_frame(
    mut commands: Commands,
    mut job: ResMut<Job>,
    mut poses: ResMut<Poses>,
    mut ball: Query<&mut Visibility, With<Ball>>,
    mut exit: MessageWriter<AppExit>,
) {
    if job.in_flight {
        return;
    }
    match job.settled {
        Some(n) if n < SETTLE_FRAMES => job.settled = Some(n + 1),
        Some(_) => {
            job.in_flight = true;
            let path = job.out.join(format!("frame_{:05}.png", job.saved));
            commands.spawn(Screenshot::primary_window()).observe(
                move |captured: On<ScreenshotCaptured>, mut job: ResMut<Job>| {
                    let saved = super::save_screenshot(&captured, &path);
                    if let Err(e) = saved
                        && let Ok(mut o) = job.outcome.lock()
                    {
                        *o = Some(Err(e));
                    }
                    job.saved += 1;
                    job.settled = None;
                    job.in_flight = false;
                },
            );
        }
        None => {
            let failed = job.outcome.lock().map(|o| o.is_some()).unwrap_or(true);
            if job.saved >= job.frames || failed {
                let result = std::fs::write(job.out.join("truth.csv"), &job.truth)
                    .map_err(|e| format!("{}: {e}", job.out.display()));
                if let Ok(mut o) = job.outcome.lock()
                    && o.is_none()
                {
                    *o = Some(result);
                }
                exit.write(AppExit::Success);
                return;
            }
            let (view, truth) = job.run.next_frame();
            let at = view.ball.unwrap_or([0.0, 0.0, 0.0]);
            poses.hold(
                [view.tilt[0] as f32, view.tilt[1] as f32],
                [at[0] as f32, at[1] as f32, at[2] as f32],
            );
            for mut v in &mut ball {
                *v = if view.ball.is_some() {
                    Visibility::Inherited
                } else {
                    Visibility::Hidden
                };
            }
            let row = truth.csv_row();
            let _ = writeln!(job.truth, "{row}");
            job.settled = Some(0);
        }
    }
}

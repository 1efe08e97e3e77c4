//! `vision render --renderer bevy`: the game's 3D scene — its lights, shadows and the steel
//! ball's highlights — seen from the webcam's pose, saved frame by frame (a window's
//! screenshots; run it under Xvfb without a display), with the same truth as the synthetic
//! renderer. A pinhole camera: no lens distortion, no exposure blur. `stream` draws the same
//! scene live for `board-sim --renderer bevy`.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::SystemTime;

use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy::window::WindowResolution;

use super::scene::{self, Ball, Poses};
use super::{GameError, exit_result};
use crate::camera::{BoardView, CameraPose, Frame, Intrinsics};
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

/// Whether every pipeline the renderer has been asked for is compiled, as the render world last
/// saw. Until then a frame lacks what the waiting pipelines draw: Bevy compiles them in the
/// background, and on a loaded machine the lit board came before the walls' shadows, whose
/// arrival the vision's background took for the ball (CI, twice, above brio-easy's lowest wall).
#[derive(Resource, Clone, Default)]
struct PipelinesReady(Arc<AtomicBool>);

impl PipelinesReady {
    fn get(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
}

/// Keeps [`PipelinesReady`] in the main world from the render world's pipeline cache.
fn watch_pipelines(app: &mut App) {
    use bevy::render::render_resource::PipelineCache;
    use bevy::render::{Render, RenderApp, RenderSystems};
    let ready = PipelinesReady::default();
    app.insert_resource(ready.clone());
    let note = |cache: Res<PipelineCache>, ready: Res<PipelinesReady>| {
        let all_compiled = cache.waiting_pipelines().next().is_none();
        ready.0.store(
            all_compiled && cache.pipelines().next().is_some(),
            Ordering::SeqCst,
        );
    };
    if let Some(render) = app.get_sub_app_mut(RenderApp) {
        render
            .insert_resource(ready)
            .add_systems(Render, note.in_set(RenderSystems::Cleanup));
    }
}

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
pub fn run(options: WebcamRenderOptions) -> Result<(), GameError> {
    let k = options.intrinsics;
    let board = BoardSim::new(&options.level, SimConfig::default())?;
    let mut app = webcam_window(format!("labyrinth webcam — {}", options.level.name), &k);
    watch_pipelines(&mut app);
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
        result.map_err(GameError::Screenshot)?;
    }
    exit_result(exit, "renderer")
}

/// An app with one window of the webcam's size and nothing else in it (no panels).
fn webcam_window(title: String, k: &Intrinsics) -> App {
    let mut app = App::new();
    app.add_plugins(DefaultPlugins.set(WindowPlugin {
        primary_window: Some(Window {
            title,
            resolution: WindowResolution::new(k.width, k.height),
            resizable: false,
            ..default()
        }),
        ..default()
    }));
    app
}

/// Poses the board and the ball (hidden when the view has none) as `view` shows them.
fn show_view(view: &BoardView, poses: &mut Poses, ball: &mut Query<&mut Visibility, With<Ball>>) {
    let centre = view.ball.unwrap_or([0.0, 0.0, 0.0]);
    poses.hold(
        [view.tilt[0] as f32, view.tilt[1] as f32],
        [centre[0] as f32, centre[1] as f32, centre[2] as f32],
    );
    for mut v in ball.iter_mut() {
        *v = if view.ball.is_some() {
            Visibility::Inherited
        } else {
            Visibility::Hidden
        };
    }
}

#[derive(Resource)]
struct WebcamPose(CameraPose, Intrinsics);

fn spawn_webcam(mut commands: Commands, pose: Res<WebcamPose>) {
    commands.spawn(webcam_camera(&pose));
}

/// A 3D camera at the webcam's pose with its field of view.
fn webcam_camera(pose: &WebcamPose) -> impl Bundle {
    let (p, k) = (&pose.0, &pose.1);
    // The room frame (pivot at the origin, z up) as the scene's world.
    let to_world = scene::board_to_bevy();
    let v = |a: [f64; 3]| to_world * Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32);
    // Image "up" is the room's +y, as for the synthetic camera.
    let up = to_world * Vec3::Y;
    (
        Camera3d::default(),
        Projection::Perspective(PerspectiveProjection {
            fov: (2.0 * (k.height as f64 / 2.0 / k.fy).atan()) as f32,
            near: 0.01,
            ..default()
        }),
        Transform::from_translation(v(p.position)).looking_at(v(p.look_at), up),
    )
}

fn next_frame(
    mut commands: Commands,
    mut job: ResMut<Job>,
    mut poses: ResMut<Poses>,
    mut ball: Query<&mut Visibility, With<Ball>>,
    mut exit: MessageWriter<AppExit>,
    ready: Res<PipelinesReady>,
) {
    if job.in_flight {
        return;
    }
    match job.settled {
        Some(n) if n < SETTLE_FRAMES || !ready.get() => job.settled = Some(n + 1),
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
            show_view(&view, &mut poses, &mut ball);
            let row = truth.csv_row();
            let _ = writeln!(job.truth, "{row}");
            job.settled = Some(0);
        }
    }
}

/// What `board-sim --renderer bevy` streams: the game's scene from the webcam's pose, drawn
/// every frame; a frame that shows a new view from `latest` goes to the sink.
pub struct WebcamStreamOptions {
    pub level: Level,
    pub intrinsics: Intrinsics,
    pub pose: CameraPose,
    /// The board as it is now, and when that was (the frame's exposure time); taken.
    pub latest: Arc<Mutex<Option<(BoardView, SystemTime)>>>,
    /// Set when the session is over (by the board loop); the window then closes.
    pub over: Arc<AtomicBool>,
    /// Gets each frame with its exposure time (called on the render app's thread).
    pub sink: Box<dyn FnMut(Frame, SystemTime) + Send + Sync>,
}

#[derive(Resource)]
struct Stream {
    latest: Arc<Mutex<Option<(BoardView, SystemTime)>>>,
    over: Arc<AtomicBool>,
    shared: Arc<Mutex<StreamShared>>,
}

/// What the readback's observer needs: the sink, and the exposure times of the frames drawn and
/// not yet read back, oldest first (one readback comes back per frame drawn).
struct StreamShared {
    sink: Box<dyn FnMut(Frame, SystemTime) + Send + Sync>,
    drawn: std::collections::VecDeque<Option<SystemTime>>,
}

/// Streams frames until the session is `over`: the camera draws into an image that is read back
/// every frame (a window's screenshot takes about a second here, a readback a frame). The
/// window stays (the renderer needs one under winit): run it under Xvfb without a display.
pub fn stream(options: WebcamStreamOptions) -> Result<(), GameError> {
    let k = options.intrinsics;
    let board = BoardSim::new(&options.level, SimConfig::default())?;
    let title = format!("labyrinth board-sim webcam — {}", options.level.name);
    let mut app = webcam_window(title, &k);
    watch_pipelines(&mut app);
    app.insert_resource(SimBoard(board))
        .insert_resource(Stream {
            latest: options.latest,
            over: options.over,
            shared: Arc::new(Mutex::new(StreamShared {
                sink: options.sink,
                drawn: Default::default(),
            })),
        })
        .insert_resource(WebcamPose(options.pose, k))
        .add_plugins(scene::drawn_board)
        .add_systems(Startup, spawn_streaming_webcam)
        .add_systems(Update, stream_frame.before(scene::PlaceBoard));
    exit_result(app.run(), "renderer")
}

/// The webcam drawing into an image, read back every frame into the sink.
fn spawn_streaming_webcam(
    mut commands: Commands,
    pose: Res<WebcamPose>,
    stream: Res<Stream>,
    mut images: ResMut<Assets<Image>>,
) {
    use bevy::camera::RenderTarget;
    use bevy::render::gpu_readback::{Readback, ReadbackComplete};
    use bevy::render::render_resource::{TextureFormat, TextureUsages};
    let k = pose.1;
    let mut image =
        Image::new_target_texture(k.width, k.height, TextureFormat::Rgba8UnormSrgb, None);
    image.texture_descriptor.usage |= TextureUsages::COPY_SRC;
    let target = images.add(image);
    let camera = webcam_camera(&pose);
    commands.spawn((camera, RenderTarget::Image(target.clone().into())));
    let shared = stream.shared.clone();
    let (w, h) = (k.width, k.height);
    commands
        .spawn(Readback::texture(target))
        .observe(move |done: On<ReadbackComplete>| {
            let Ok(mut shared) = shared.lock() else {
                return;
            };
            // A frame that shows no new view is not sent.
            let Some(Some(at)) = shared.drawn.pop_front() else {
                return;
            };
            // RGBA rows, each padded to the copy alignment (none at 640 pixels).
            let (row, stride) = (4 * w as usize, done.data.len() / h.max(1) as usize);
            if stride < row {
                return;
            }
            let mut frame = Frame::new(w, h, 0.0);
            let rows = frame.rgb.chunks_exact_mut(3 * w as usize);
            for (out, padded) in rows.zip(done.data.chunks_exact(stride)) {
                for (rgb, rgba) in out.chunks_exact_mut(3).zip(padded[..row].chunks_exact(4)) {
                    rgb.copy_from_slice(&rgba[..3]);
                }
            }
            (shared.sink)(frame, at);
        });
}

/// Poses the board as the loop last saw it; every frame drawn is noted with the time of the
/// view it shows (its readback comes back a few frames later).
fn stream_frame(
    stream: Res<Stream>,
    mut poses: ResMut<Poses>,
    mut ball: Query<&mut Visibility, With<Ball>>,
    mut exit: MessageWriter<AppExit>,
    ready: Res<PipelinesReady>,
) {
    if stream.over.load(Ordering::SeqCst) {
        exit.write(AppExit::Success);
        return;
    }
    let Ok(mut shared) = stream.shared.lock() else {
        return;
    };
    // Only a new view makes a frame to send (none while the camera is frozen: the same frame
    // again would be a stale one stamped as new), and only once the scene is drawn whole.
    let new = stream.latest.lock().ok().and_then(|mut l| l.take());
    let at = new.map(|(view, at)| {
        show_view(&view, &mut poses, &mut ball);
        at
    });
    shared.drawn.push_back(at.filter(|_| ready.get()));
}

/// The emulated board drawn by the game's 3D scene: the board steps on another thread (the
/// renderer needs the main one, its window) and hands it views; frames leave through `publish`
/// as JPEG as soon as they are drawn (their age is the renderer's time). A renderer that ends
/// (its window closed, a signal) or fails (no display) stops the board too.
#[cfg(feature = "servo")]
pub fn stream_emulator(
    board: crate::hardware::emulator::BoardEmulator,
    mut publish: crate::hardware::emulator::FrameSink,
) -> Result<(), GameError> {
    use crate::hardware::emulator::{Frames, jpeg};
    let latest = Arc::new(Mutex::new(None));
    let (level, over) = (board.level.clone(), board.over.clone());
    let looping = {
        let (latest, over) = (latest.clone(), over.clone());
        std::thread::spawn(move || {
            let result = board.run(Frames::Shared { latest });
            over.store(true, Ordering::SeqCst);
            result
        })
    };
    let rendered = stream(WebcamStreamOptions {
        level,
        intrinsics: Intrinsics::default(),
        pose: CameraPose::default(),
        latest,
        over: over.clone(),
        sink: Box::new(move |frame, exposed_at| match jpeg(&frame) {
            Ok(bytes) => publish(bytes, exposed_at),
            Err(e) => eprintln!("board-sim: encoding a camera frame: {e}"),
        }),
    });
    over.store(true, Ordering::SeqCst);
    let looped = looping
        .join()
        .map_err(|_| GameError::Panicked("the board loop"))?;
    rendered?;
    Ok(looped?)
}

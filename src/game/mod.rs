//! The game (feature `render`): the simulated board in a window, to play yourself or to watch
//! the learners improve live. The loop is the same as headless (`runs::add_run_plugins`); this
//! module adds the scene (`scene`, `meshes`), the camera, the person's input, the speed
//! control, the panels and the overlay, each a small plugin.

#[cfg(feature = "servo")]
pub mod calibrate;
mod camera;
pub mod camera_view;
pub mod display;
#[cfg(feature = "servo")]
pub mod hardware_view;
mod input;
pub mod meshes;
mod overlay;
mod panel;
mod race;
mod recording;
pub mod replay;
pub mod scene;
mod session;
mod speed;
pub mod webcam_render;

use std::path::PathBuf;

use bevy::prelude::*;
use bevy::render::view::screenshot::{Screenshot, ScreenshotCaptured};
use bevy::window::WindowResolution;
use bevy_egui::EguiPlugin;

use crate::app::{Shell, build_loop};
use crate::control::{Mapping, Policy};
use crate::level::Level;
use crate::record::{RecordPlugin, RecordingWriter};
use crate::runs::RunSetup;
use crate::signals::PlayMode;

pub use input::stick_command;
pub use session::BestTimes;
pub use speed::{STEPS, Speed};

/// How the window opens.
pub struct GameOptions {
    pub level: Level,
    pub mode: PlayMode,
    /// Simulated seconds per wall-clock second (infinite: as fast as possible).
    pub speed: f64,
    /// Save a screenshot after this many frames and exit.
    pub screenshot: Option<(PathBuf, u32)>,
    pub record: Option<RecordingWriter>,
    pub size: (u32, u32),
    /// The board, its sensing and the estimator (the learners are the game's own).
    pub setup: RunSetup,
    /// Start in race mode (the panel switches it too).
    pub race: bool,
}

/// What became of `--screenshot`.
#[derive(Resource, Default, Clone)]
struct ScreenshotPlan {
    path: Option<PathBuf>,
    after_frames: u32,
    frames: u32,
    outcome: std::sync::Arc<std::sync::Mutex<Option<Result<(), String>>>>,
}

/// Why a window could not be opened or ended badly.
#[derive(Debug, thiserror::Error)]
pub enum GameError {
    #[error(transparent)]
    Board(#[from] crate::sim::SimError),
    #[error(transparent)]
    Build(#[from] crate::app::BuildError),
    #[cfg(feature = "servo")]
    #[error("the board: {0}")]
    Emulator(#[from] crate::hardware::emulator::EmulatorError),
    #[error("{0} panicked")]
    Panicked(&'static str),
    #[error("{0}")]
    Screenshot(String),
    #[error("the {what} ended with error {code}")]
    Exit {
        what: &'static str,
        code: std::num::NonZeroU8,
    },
}

/// Opens the window and runs until it is closed (or the screenshot is taken).
pub fn run(options: GameOptions) -> Result<(), GameError> {
    // Both learners learn from every tick, whoever plays; the acting one is handed the board.
    let mut setup = options.setup.clone();
    setup.play.policy = setup.play.policy.with_learner_or(Mapping::Lwpr4);
    let title = format!("labyrinth — {}", options.level.name);
    let shell = Shell::Window {
        title,
        size: options.size,
    };
    let mut app = build_loop(
        shell,
        &options.level,
        setup.board(),
        setup.model,
        setup.play,
    )?;
    // The PID's level on this board: the traditional controller alone, as the setup has it.
    let mut reference = options.setup;
    reference.play.policy = Policy::Traditional(reference.play.policy.signs());
    app.insert_resource(session::PidReference(reference));
    add_player_input(&mut app, options.mode);
    app.insert_resource(Speed::from_factor(options.speed))
        .add_plugins((
            scene::plugin,
            camera::plugin,
            speed::plugin,
            panel::plugin,
            session::plugin,
            overlay::plugin,
            race::plugin,
        ));
    if options.race {
        race::start_racing(&mut app);
    }
    app.add_plugins(recording::plugin);
    match options.record {
        Some(writer) => app.add_plugins(RecordPlugin::new(writer)),
        None => app.add_plugins(recording::without_initial_recording),
    };
    add_screenshot(&mut app, options.screenshot);
    finish(app)
}

/// The person at the board, on an app with the run plugins and Bevy's input: both learners for
/// the session, the board handed to `mode`, the keys, the mouse and the gamepads (a gamepad's
/// left stick tilts the board while you play), and the game's keys (who plays, restart, pause,
/// speed). The window adds it; so can a headless test.
pub fn add_player_input(app: &mut App, mode: PlayMode) {
    input::start_session(app.world_mut(), mode);
    app.init_resource::<panel::PointerOverUi>()
        .init_resource::<Speed>()
        .add_plugins(input::plugin);
}

/// An app with Bevy's default plugins, one window and egui.
pub(crate) fn window_app(title: String, size: (u32, u32)) -> App {
    let mut app = App::new();
    app.add_plugins(DefaultPlugins.set(WindowPlugin {
        primary_window: Some(Window {
            title,
            resolution: WindowResolution::new(size.0, size.1),
            ..default()
        }),
        ..default()
    }))
    .add_plugins(EguiPlugin::default());
    app
}

/// A `Ui` over the whole window, for the panels to attach to its edges.
pub(crate) fn root_ui(ctx: &bevy_egui::egui::Context, id: &'static str) -> bevy_egui::egui::Ui {
    use bevy_egui::egui;
    egui::Ui::new(
        ctx.clone(),
        id.into(),
        egui::UiBuilder::new()
            .layer_id(egui::LayerId::background())
            .max_rect(ctx.viewport_rect()),
    )
}

/// With `Some((path, n))`: save a screenshot after n frames and exit.
pub(crate) fn add_screenshot(app: &mut App, screenshot: Option<(PathBuf, u32)>) {
    let plan = ScreenshotPlan {
        path: screenshot.as_ref().map(|s| s.0.clone()),
        after_frames: screenshot.as_ref().map_or(0, |s| s.1),
        ..default()
    };
    app.insert_resource(plan)
        .add_systems(Update, take_screenshot);
}

/// Runs the app to its end; a failed screenshot or an error exit is an error.
fn finish(mut app: App) -> Result<(), GameError> {
    let outcome = app.world().resource::<ScreenshotPlan>().outcome.clone();
    let exit = app.run();
    if let Some(result) = outcome.lock().ok().and_then(|o| o.clone()) {
        result.map_err(GameError::Screenshot)?;
    }
    exit_result(exit, "window")
}

/// An app's exit as a result; `what` names the app in the error.
pub(crate) fn exit_result(exit: AppExit, what: &'static str) -> Result<(), GameError> {
    match exit {
        AppExit::Success => Ok(()),
        AppExit::Error(code) => Err(GameError::Exit { what, code }),
    }
}

/// Writes a captured screenshot as an RGB PNG.
pub(crate) fn save_screenshot(
    captured: &ScreenshotCaptured,
    path: &std::path::Path,
) -> Result<(), String> {
    captured
        .image
        .clone()
        .try_into_dynamic()
        .map_err(|e| format!("the screenshot is not an image: {e}"))
        .and_then(|img| {
            img.to_rgb8()
                .save(path)
                .map_err(|e| format!("{}: {e}", path.display()))
        })
}

fn take_screenshot(
    mut commands: Commands,
    mut plan: ResMut<ScreenshotPlan>,
    mut exit: MessageWriter<AppExit>,
) {
    let Some(path) = plan.path.clone() else {
        return;
    };
    plan.frames += 1;
    if plan.frames == plan.after_frames.max(1) {
        let outcome = plan.outcome.clone();
        commands.spawn(Screenshot::primary_window()).observe(
            move |captured: On<ScreenshotCaptured>, mut exit: MessageWriter<AppExit>| {
                let saved = save_screenshot(&captured, &path);
                if let Ok(mut o) = outcome.lock() {
                    *o = Some(saved);
                }
                exit.write(AppExit::Success);
            },
        );
    }
    // A screenshot that never comes (a renderer that cannot read back) must not hang a test.
    if plan.frames > plan.after_frames + 600 {
        if let Ok(mut o) = plan.outcome.lock() {
            *o = Some(Err("no screenshot after 600 more frames".into()));
        }
        exit.write(AppExit::error());
    }
}

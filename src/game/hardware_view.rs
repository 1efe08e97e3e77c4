//! The real board's window (`labyrinth hardware`): the camera with its markers, the rectified
//! plate with the path, ball and target, the state of camera and servos, pause, who plays (you
//! with keys or a gamepad, the PID, or a learner), and the same learning panel as the game.

use std::path::PathBuf;

use bevy::prelude::*;
use bevy_egui::{EguiContexts, EguiPrimaryContextPass, egui};

use super::camera_view::{CameraView, PlateOverlay, ViewTextures, camera_image, plate_image};
use super::input::{MODE_KEYS, keys_and_sticks, set_mode, start_session};
use super::panel::learning_plots;
use super::panel::mode_name;
use super::session::ActorTally;
use crate::app::{BuildError, Shell};
use crate::control::Controllers;
use crate::control::Mapping;
use crate::hardware::{HardwareSetup, HardwareStatus, Paused};
use crate::learning::Learning;
use crate::level::{ActiveLevel, Level};
use crate::planning::Planner;
use crate::runs::{RunLog, RunProtocol};
use crate::schedule::LoopSystems;
use crate::signals::{
    Actor, BallMeasurement, BallState, ControlSignal, PlayMode, Target, WhoPlays,
};
use crate::vision::{LatestFrame, MarkerStatus, Pipeline};

/// The window app for the real board, `mode` playing first; `app.run()` plays until the window
/// is closed or Ctrl-C.
pub fn app(
    level: &Level,
    mut setup: HardwareSetup,
    mode: PlayMode,
    size: (u32, u32),
    screenshot: Option<(PathBuf, u32)>,
) -> Result<App, BuildError> {
    // The learner learns from every tick, whoever plays, so it can be handed the board.
    setup.play.policy = setup.play.policy.with_learner_or(Mapping::Lwpr4);
    let title = format!("labyrinth — real board — {}", level.name);
    let mut app = setup.build(Shell::Window { title, size }, level)?;
    start_session(app.world_mut(), mode);
    app.add_systems(Update, human_command)
        .init_resource::<CameraView>()
        .init_resource::<ViewTextures>()
        .init_resource::<RunActors>()
        .add_systems(FixedUpdate, keep_view.in_set(LoopSystems::Estimate))
        .add_systems(
            FixedUpdate,
            (
                count_actor.in_set(LoopSystems::Score),
                close_runs.in_set(LoopSystems::Record),
            ),
        )
        .add_systems(Update, pause_key)
        .add_systems(Startup, super::camera_view::spawn_ui_camera)
        .add_systems(EguiPrimaryContextPass, panels);
    super::add_screenshot(&mut app, screenshot);
    Ok(app)
}

/// Takes the newest frame after Perceive (nothing reads it later), so the window shows it
/// however the ticks fall.
pub(super) fn keep_view(
    mut latest: ResMut<LatestFrame>,
    pipeline: Res<Pipeline>,
    markers: Res<MarkerStatus>,
    measurement: Res<BallMeasurement>,
    mut view: ResMut<CameraView>,
) {
    if let Some(frame) = latest.0.take() {
        view.update(
            frame.into_frame(),
            &pipeline.0,
            markers.markers,
            measurement.position,
        );
    }
}

/// Who played each run (most of its commands), for the learning plot's colours.
#[derive(Resource, Default)]
struct RunActors(Vec<Actor>, ActorTally);

fn count_actor(signal: Res<ControlSignal>, mut actors: ResMut<RunActors>) {
    actors.1.count(signal.actor);
}

fn close_runs(log: Res<RunLog>, mut actors: ResMut<RunActors>) {
    while actors.0.len() < log.runs.len() {
        let (actor, _) = actors.1.close_run();
        actors.0.push(actor);
    }
}

fn pause_key(
    keys: Res<ButtonInput<KeyCode>>,
    mut paused: ResMut<Paused>,
    mut who: ResMut<WhoPlays>,
    mut learning: ResMut<Learning>,
    mut protocol: ResMut<RunProtocol>,
) {
    if keys.just_pressed(KeyCode::Space) {
        paused.0 = !paused.0;
    }
    for (key, mode) in MODE_KEYS {
        if keys.just_pressed(key) {
            set_mode(mode, &mut who, &mut learning, &mut protocol);
        }
    }
}

/// Your command from the keys or a gamepad (used while you play).
fn human_command(
    keys: Res<ButtonInput<KeyCode>>,
    gamepads: Query<&Gamepad>,
    controllers: Res<Controllers>,
    mut who: ResMut<WhoPlays>,
) {
    let c = keys_and_sticks(&keys, &gamepads).clamp_length_max(1.0);
    let limit = controllers.gains.limit;
    who.human_u = [c.x as f64 * limit, c.y as f64 * limit];
}

/// What the real board's panels change: pause, the run, who plays, the learners.
#[derive(bevy::ecs::system::SystemParam)]
struct Controls<'w> {
    paused: ResMut<'w, Paused>,
    protocol: ResMut<'w, RunProtocol>,
    learning: ResMut<'w, Learning>,
    who: ResMut<'w, WhoPlays>,
}

/// What the real board's panels show.
#[derive(bevy::ecs::system::SystemParam)]
struct Shown<'w> {
    view: Res<'w, CameraView>,
    pipeline: Res<'w, Pipeline>,
    level: Res<'w, ActiveLevel>,
    status: Res<'w, HardwareStatus>,
    log: Res<'w, RunLog>,
    actors: Res<'w, RunActors>,
    planner: Res<'w, Planner>,
    state: Res<'w, BallState>,
    target: Res<'w, Target>,
    signal: Res<'w, ControlSignal>,
}

fn panels(
    mut contexts: EguiContexts,
    mut images: ResMut<Assets<Image>>,
    mut textures: ResMut<ViewTextures>,
    mut c: Controls,
    shown: Shown,
) -> Result {
    let (view, status, signal) = (&shown.view, &shown.status, &shown.signal);
    textures.refresh(&mut images, &mut contexts, view);
    let ctx = contexts.ctx_mut()?.clone();
    let mut root = super::root_ui(&ctx, "hardware");
    egui::Panel::bottom("status").show(&mut root, |ui| {
        ui.label(format!(
            "camera {:.0} fps · {} frames · {} reopens · acting: {:?} · u = ({:+.3}, {:+.3}) rad",
            view.fps,
            status.camera.frames,
            status.camera.opens.saturating_sub(1),
            signal.actor,
            signal.u[0],
            signal.u[1],
        ));
    });
    egui::Panel::right("learning")
        .default_size(340.0)
        .show(&mut root, |ui| board_panel(ui, &mut c, &shown));
    let (level, pipeline, state, target) =
        (&shown.level, &shown.pipeline, &shown.state, &shown.target);
    egui::CentralPanel::default().show(&mut root, |ui| {
        let width = (ui.available_width() / 2.0 - 8.0).max(100.0);
        ui.horizontal_top(|ui| {
            ui.vertical(|ui| {
                ui.label("Camera (rings: markers found)");
                camera_image(ui, &textures, view, width);
            });
            ui.vertical(|ui| {
                ui.label("Rectified plate: path, ball seen (red), estimate (blue), target (green)");
                plate_image(
                    ui,
                    &textures,
                    view,
                    &pipeline.0,
                    PlateOverlay {
                        path: &level.0.path,
                        measured: view.ball,
                        estimated: (!state.stale).then_some(state.position),
                        target: Some(target.point),
                    },
                    width,
                );
            });
        });
    });
    Ok(())
}

/// The board's state (held or playing, servos, camera), pause and restart, who plays, the run
/// and the learning plots.
fn board_panel(ui: &mut egui::Ui, c: &mut Controls, shown: &Shown) {
    let status = &shown.status;
    ui.heading("labyrinth — real board");
    match status.hold {
        Some(why) => ui.colored_label(
            egui::Color32::from_rgb(230, 150, 20),
            format!("Board held level: {why}"),
        ),
        None => ui.colored_label(egui::Color32::from_rgb(40, 170, 90), "Playing"),
    };
    ui.horizontal(|ui| {
        let label = if c.paused.0 {
            "Resume (Space)"
        } else {
            "Pause, level (Space)"
        };
        if ui.button(label).clicked() {
            c.paused.0 = !c.paused.0;
        }
        if ui.button("Restart run").clicked() {
            c.protocol.restart = true;
        }
    });
    ui.label("Who plays (1–4; you: arrows/WASD or a gamepad's stick):");
    ui.horizontal(|ui| {
        for (_, mode) in MODE_KEYS {
            if ui
                .selectable_label(c.who.mode == mode, mode_name(mode))
                .clicked()
            {
                set_mode(mode, &mut c.who, &mut c.learning, &mut c.protocol);
            }
        }
    });
    match &status.servos {
        Some(s) => ui.label(format!(
            "Servos: {} · pulses {} · {} sent · {} errors · {} reconnects",
            if s.connected {
                "connected"
            } else {
                "reconnecting"
            },
            s.last_pulses
                .map_or("-".into(), |p| format!("{:.0}/{:.0} µs", p[0], p[1])),
            s.sent,
            s.write_errors,
            s.opens.saturating_sub(1),
        )),
        None => ui.label("Servos: dry run (nothing is sent)"),
    };
    if let Some(e) = status
        .camera
        .last_error
        .as_ref()
        .filter(|_| !status.camera.open)
    {
        ui.colored_label(egui::Color32::RED, format!("Camera: {e}"));
    }
    ui.separator();
    ui.label(format!(
        "Run {} ({:?}), {:.1} s",
        shown.log.runs.len() + 1,
        shown.planner.direction,
        c.protocol.elapsed_s()
    ));
    // Coloured by who played most of each run.
    learning_plots(ui, &shown.log, &shown.actors.0, None);
    if let Some(l) = &c.learning.learner {
        ui.label(format!(
            "Receptive fields: {:?} {}",
            l.mapping,
            l.receptive_fields()
        ));
    }
}

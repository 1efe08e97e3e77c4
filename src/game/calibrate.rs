//! `labyrinth calibrate`: per axis the servo's neutral pulse, limits, direction and pulses per
//! radian, tried live on the board; the camera with the detected markers and the rectified plate,
//! to check the marker setup; saved to the config file `labyrinth hardware` reads.

use std::path::PathBuf;

use bevy::prelude::*;
use bevy_egui::{EguiContexts, EguiPrimaryContextPass, egui};

use super::camera_view::{CameraView, PlateOverlay, ViewTextures, camera_image, plate_image};
use crate::camera::Capture;
use crate::hardware::{
    AxisCalibration, CameraInput, HardwareConfig, ServoLink, ServoOutput, Wanted,
};
use crate::level::Level;
use crate::vision::{MarkerState, Pipeline, Vision};

/// What the calibration window starts from.
pub struct CalibrateSetup {
    pub level: Level,
    pub config: HardwareConfig,
    /// Where Save writes (`None`: no config folder; Save is disabled).
    pub config_path: Option<PathBuf>,
    pub capture: Capture,
    pub servos: Option<ServoLink>,
}

#[derive(Resource)]
struct Calibrating {
    level: Level,
    config: HardwareConfig,
    path: Option<PathBuf>,
    /// The tilt being tried, radians per axis.
    test_tilt: [f64; 2],
    saved: Option<Result<String, String>>,
}

pub fn app(setup: CalibrateSetup, size: (u32, u32), screenshot: Option<(PathBuf, u32)>) -> App {
    let mut app = super::window_app("labyrinth — calibrate the real board".into(), size);
    let vision = Vision::new(
        setup.config.vision,
        setup.level.surface,
        &setup.level.markers,
    );
    app.insert_resource(CameraInput(setup.capture))
        .insert_resource(ServoOutput(setup.servos))
        .insert_resource(Pipeline(vision))
        .insert_resource(Calibrating {
            level: setup.level,
            config: setup.config,
            path: setup.config_path,
            test_tilt: [0.0; 2],
            saved: None,
        })
        .init_resource::<CameraView>()
        .init_resource::<ViewTextures>()
        .add_systems(Update, (look, drive_servos))
        .add_systems(Startup, super::camera_view::spawn_ui_camera)
        .add_systems(EguiPrimaryContextPass, panels);
    super::add_screenshot(&mut app, screenshot);
    app
}

fn look(camera: Res<CameraInput>, mut pipeline: ResMut<Pipeline>, mut view: ResMut<CameraView>) {
    if let Some(c) = camera.0.take_new() {
        let d = pipeline.0.process(&c.frame);
        view.update(c.frame, &pipeline.0, d.markers, d.position);
    }
}

/// Sends the calibration being edited and the tilt being tried, every frame.
fn drive_servos(state: Res<Calibrating>, mut servos: ResMut<ServoOutput>) {
    if let Some(link) = servos.0.as_mut() {
        link.set_calibration(state.config.calibration);
        link.command(Wanted::Tilt(state.test_tilt));
    }
}

fn axis_controls(ui: &mut egui::Ui, name: &str, a: &mut AxisCalibration, tilt: &mut f64) {
    ui.strong(name);
    ui.horizontal(|ui| {
        ui.label("channel");
        ui.add(egui::DragValue::new(&mut a.channel).range(0..=23));
    });
    ui.add(egui::Slider::new(&mut a.neutral_us, 1000.0..=2000.0).text("neutral µs"));
    ui.add(egui::Slider::new(&mut a.min_us, 500.0..=2500.0).text("min µs"));
    ui.add(egui::Slider::new(&mut a.max_us, 500.0..=2500.0).text("max µs"));
    let mut reversed = a.us_per_rad < 0.0;
    let mut gain = a.us_per_rad.abs();
    ui.add(egui::Slider::new(&mut gain, 100.0..=2000.0).text("µs per radian"));
    ui.checkbox(
        &mut reversed,
        "reversed (a positive tilt rolls the ball the wrong way)",
    );
    a.us_per_rad = if reversed { -gain } else { gain };
    a.min_us = a.min_us.min(a.neutral_us);
    a.max_us = a.max_us.max(a.neutral_us);
    ui.add(egui::Slider::new(tilt, -0.1..=0.1).text("try tilt (rad)"));
}

fn panels(
    mut contexts: EguiContexts,
    mut images: ResMut<Assets<Image>>,
    mut textures: ResMut<ViewTextures>,
    view: Res<CameraView>,
    pipeline: Res<Pipeline>,
    servos: Res<ServoOutput>,
    mut state: ResMut<Calibrating>,
) -> Result {
    textures.refresh(&mut images, &mut contexts, &view);
    let ctx = contexts.ctx_mut()?.clone();
    let mut root = super::root_ui(&ctx, "calibrate");
    let state = &mut *state;
    egui::Panel::left("servos")
        .default_size(380.0)
        .show(&mut root, |ui| servo_panel(ui, state, &servos));
    egui::CentralPanel::default().show(&mut root, |ui| {
        let names = ["red", "green", "blue", "yellow"];
        let found: Vec<String> = names
            .iter()
            .zip(view.marker_states)
            .map(|(n, s)| match s {
                MarkerState::Seen => format!("{n} ✔"),
                MarkerState::Missing => format!("{n} missing"),
                MarkerState::Rejected => format!("{n} rejected (not where the others say)"),
            })
            .collect();
        ui.label(format!(
            "Markers: {} · camera {:.0} fps",
            found.join(" · "),
            view.fps
        ));
        let width = (ui.available_width() / 2.0 - 8.0).max(100.0);
        ui.horizontal_top(|ui| {
            ui.vertical(|ui| camera_image(ui, &textures, &view, width));
            ui.vertical(|ui| {
                plate_image(
                    ui,
                    &textures,
                    &view,
                    &pipeline.0,
                    PlateOverlay {
                        path: &state.level.path,
                        measured: view.ball,
                        estimated: None,
                        target: None,
                    },
                    width,
                );
            });
        });
    });
    Ok(())
}

/// The servos' calibration: each axis, the rate limit, the link's state, and saving.
fn servo_panel(ui: &mut egui::Ui, state: &mut Calibrating, servos: &ServoOutput) {
    ui.heading("Servos");
    ui.small(
        "1. Neutral: adjust until a ball in the middle stays put. \
         2. Direction: a positive try tilt must roll the ball right (outer) or away \
         from you (inner). 3. µs per radian: try 0.05 rad (2.9°), measure the plate's \
         tilt, adjust until they agree. 4. Limits: just short of the board's stops.",
    );
    let c = &mut state.config.calibration;
    axis_controls(
        ui,
        "Outer axis (ball along x)",
        &mut c.outer,
        &mut state.test_tilt[0],
    );
    ui.separator();
    axis_controls(
        ui,
        "Inner axis (ball along y)",
        &mut c.inner,
        &mut state.test_tilt[1],
    );
    ui.separator();
    ui.add(egui::Slider::new(&mut c.max_rate_us_per_s, 500.0..=10000.0).text("rate limit µs/s"));
    if ui.button("Level (both tilts 0)").clicked() {
        state.test_tilt = [0.0; 2];
    }
    match servos.0.as_ref().map(|l| l.status()) {
        Some(s) => ui.label(format!(
            "{} · pulses {}",
            if s.connected {
                "connected"
            } else {
                "reconnecting"
            },
            s.last_pulses
                .map_or("-".into(), |p| format!("{:.0} / {:.0} µs", p[0], p[1]))
        )),
        None => ui.label("no servos (--servo none): the values are only edited"),
    };
    ui.separator();
    match &state.path {
        Some(path) => {
            if ui.button(format!("Save to {}", path.display())).clicked() {
                state.saved = Some(
                    state
                        .config
                        .save(path)
                        .map(|()| format!("saved {}", path.display()))
                        .map_err(|e| e.to_string()),
                );
            }
        }
        None => {
            ui.label("no config folder: cannot save (give --config FILE)");
        }
    }
    match &state.saved {
        Some(Ok(m)) => {
            ui.label(m);
        }
        Some(Err(e)) => {
            ui.colored_label(egui::Color32::RED, e);
        }
        None => {}
    }
}

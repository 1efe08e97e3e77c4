//! The panels: who plays, the level, the speed, and how the learner is doing — the learning
//! curve (RMSOE per run, the PID's level as a line), the learner's share per run, its receptive
//! fields — plus a status line of what the loop sees.

use bevy::prelude::*;
use bevy_egui::{EguiContexts, EguiPrimaryContextPass, egui};
use egui_plot::{HLine, Legend, Line, Plot, PlotPoints, Points};

use super::camera::ViewArea;
use super::input::set_mode;
use super::race::{RaceMode, set_race};
use super::session::Session;
use super::speed::Speed;
use crate::control::Mapping;
use crate::learning::Learning;
use crate::level::level_files;
use crate::planning::Planner;
use crate::runs::{RunLog, RunProtocol};
use crate::signals::{Actor, BallState, ControlSignal, PlayMode, WhoPlays};
use crate::sim::SimBoard;

/// Whether the pointer is over a panel (so drags and wheel there do not tilt or zoom).
#[derive(Resource, Default)]
pub struct PointerOverUi(pub bool);

/// The level names offered by the picker.
#[derive(Resource, Default)]
pub struct LevelNames(pub Vec<String>);

pub fn plugin(app: &mut App) {
    let names = level_files(&crate::level::default_levels_dir())
        .map(|files| {
            files
                .iter()
                .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
                .collect()
        })
        .unwrap_or_default();
    app.init_resource::<PointerOverUi>()
        .insert_resource(LevelNames(names))
        .add_systems(EguiPrimaryContextPass, panels);
}

fn actor_colour(actor: Actor) -> egui::Color32 {
    match actor {
        Actor::Human => egui::Color32::from_rgb(230, 160, 20),
        Actor::Pid => egui::Color32::from_rgb(120, 120, 120),
        Actor::Lwpr2 => egui::Color32::from_rgb(40, 170, 90),
        Actor::Lwpr4 => egui::Color32::from_rgb(40, 110, 230),
        Actor::Teacher => egui::Color32::from_rgb(170, 60, 170),
        Actor::Lqr => egui::Color32::from_rgb(200, 80, 60),
        Actor::Excitation => egui::Color32::from_rgb(20, 170, 170),
        Actor::Nobody => egui::Color32::WHITE,
    }
}

pub(super) fn mode_name(mode: PlayMode) -> &'static str {
    match mode {
        PlayMode::Human => "You",
        PlayMode::Pid => "PID",
        PlayMode::Learner(Mapping::Lwpr2) => "LWPR-2",
        PlayMode::Learner(Mapping::Lwpr4) => "LWPR-4",
    }
}

/// What the panels change: who plays, the learners, the run, the speed, the session, the race.
#[derive(bevy::ecs::system::SystemParam)]
struct Controls<'w> {
    who: ResMut<'w, WhoPlays>,
    learning: ResMut<'w, Learning>,
    protocol: ResMut<'w, RunProtocol>,
    speed: ResMut<'w, Speed>,
    session: ResMut<'w, Session>,
    planner: ResMut<'w, Planner>,
    race: ResMut<'w, RaceMode>,
}

/// What the panels show.
#[derive(bevy::ecs::system::SystemParam)]
struct Shown<'w> {
    levels: Res<'w, LevelNames>,
    log: Res<'w, RunLog>,
    board: Res<'w, SimBoard>,
    state: Res<'w, BallState>,
    signal: Res<'w, ControlSignal>,
    record: Res<'w, super::recording::RecordStatus>,
}

fn panels(
    mut contexts: EguiContexts,
    (mut over_ui, mut view_area): (ResMut<PointerOverUi>, ResMut<ViewArea>),
    mut c: Controls,
    shown: Shown,
) -> Result {
    let ctx = contexts.ctx_mut()?.clone();
    let mut root = super::root_ui(&ctx, "labyrinth");
    let level_name = shown.board.0.level().name.clone();
    egui::Panel::bottom("status").show(&mut root, |ui| {
        let estimate = if shown.state.stale { "stale" } else { "fresh" };
        ui.label(format!(
            "sensing: simulated · estimate: {estimate} · acting: {:?} · speed {}{} · level {level_name}",
            shown.signal.actor,
            c.speed.label(),
            if c.speed.paused { " (paused)" } else { "" },
        ));
    });
    egui::Panel::right("learning")
        .default_size(330.0)
        .show(&mut root, |ui| {
            ui.heading("labyrinth");
            level_choice(ui, &level_name, &shown.levels, &mut c.session);
            ui.separator();
            who_and_speed(ui, &mut c);
            ui.separator();
            run_and_race(ui, &level_name, &mut c, &shown.log);
            ui.separator();
            let pid_level = c.session.pid_level.lock().ok().and_then(|l| *l);
            learning_plots(ui, &shown.log, &c.session.run_actors, pid_level);
            if let Some(l) = &c.learning.learner {
                let others: Vec<String> = c
                    .learning
                    .others
                    .iter()
                    .map(|o| format!("{:?} {}", o.mapping, o.receptive_fields()))
                    .collect();
                ui.label(format!(
                    "Receptive fields: {:?} {} (also learning: {})",
                    l.mapping,
                    l.receptive_fields(),
                    others.join(", ")
                ));
            }
            if !shown.record.0.is_empty() {
                ui.label(&shown.record.0);
            }
            ui.separator();
            ui.small(
                "Tilt: arrows/WASD, left-drag, gamepad stick · orbit: right-drag · zoom: wheel · \
                 view: C · restart: R · pause: Space · record: F9",
            );
        });
    over_ui.0 = ctx.is_pointer_over_egui() || ctx.egui_wants_pointer_input();
    view_area.0 = Some(free_rect(&root));
    Ok(())
}

/// The level menu; a new choice waits in the session to be switched to.
fn level_choice(ui: &mut egui::Ui, level_name: &str, levels: &LevelNames, session: &mut Session) {
    let mut chosen = level_name.to_string();
    egui::ComboBox::from_label("level")
        .selected_text(&chosen)
        .show_ui(ui, |ui| {
            for name in &levels.0 {
                ui.selectable_value(&mut chosen, name.clone(), name);
            }
        });
    if chosen != level_name {
        session.pending_level = Some(chosen);
    }
    if let Some(e) = &session.level_error {
        ui.colored_label(egui::Color32::RED, e);
    }
}

/// Who plays, and the speed with pause.
fn who_and_speed(ui: &mut egui::Ui, c: &mut Controls) {
    ui.label("Who plays (1–4, Tab):");
    ui.horizontal(|ui| {
        for mode in [
            PlayMode::Human,
            PlayMode::Pid,
            PlayMode::Learner(Mapping::Lwpr2),
            PlayMode::Learner(Mapping::Lwpr4),
        ] {
            if ui
                .selectable_label(c.who.mode == mode, mode_name(mode))
                .clicked()
            {
                set_mode(mode, &mut c.who, &mut c.learning, &mut c.protocol);
            }
        }
    });
    let speed = &mut c.speed;
    ui.horizontal(|ui| {
        ui.label("Speed (+/−):");
        if ui.button("−").clicked() {
            speed.slower();
        }
        ui.label(speed.label());
        if ui.button("+").clicked() {
            speed.faster();
        }
        let pause = if speed.paused { "resume" } else { "pause" };
        if ui.button(pause).clicked() {
            speed.paused = !speed.paused;
        }
    });
}

/// The run (its number, direction, time, falls, your best), restart, and the race's switch.
fn run_and_race(ui: &mut egui::Ui, level_name: &str, c: &mut Controls, log: &RunLog) {
    let best = c
        .session
        .best
        .0
        .get(level_name)
        .map_or("none yet".to_string(), |b| format!("{b:.2} s"));
    ui.label(format!(
        "Run {} ({:?}), {:.1} s · falls {} · your best {best}",
        log.runs.len() + 1,
        c.planner.direction,
        c.protocol.elapsed_s(),
        c.session.falls
    ));
    if ui.button("Restart run (R)").clicked() {
        c.protocol.restart = true;
    }
    let mut racing = c.race.on;
    ui.horizontal(|ui| {
        ui.checkbox(&mut racing, "Race")
            .on_hover_text("top speed up after a finished run, down after a fall");
        if c.race.on {
            let best = c.race.race.best.as_ref().map_or("none yet".into(), |b| {
                format!("{:.2} s (run {}, the ghost)", b.seconds, b.run)
            });
            ui.label(format!(
                "top speed {:.3} m/s · best {best}",
                c.planner.follower.config.speed
            ));
        }
    });
    set_race(racing, &mut c.race, &mut c.planner, log);
}

/// What the panels attached to `root` leave of the window, for the 3D view.
pub fn free_rect(root: &egui::Ui) -> Rect {
    let r = root.available_rect_before_wrap();
    Rect::new(r.min.x, r.min.y, r.max.x, r.max.y)
}

/// The learning curve (RMSOE per run, coloured by who played, the PID's level as a line) and the
/// learner's share per run; `actors[k]` played run k.
pub fn learning_plots(ui: &mut egui::Ui, log: &RunLog, actors: &[Actor], pid_level: Option<f64>) {
    ui.label("RMSOE per run (mm), coloured by who played:");
    Plot::new("learning_curve")
        .height(190.0)
        .legend(Legend::default())
        .include_y(0.0)
        .show(ui, |plot| {
            for actor in [
                Actor::Human,
                Actor::Pid,
                Actor::Lwpr2,
                Actor::Lwpr4,
                Actor::Teacher,
            ] {
                let points: Vec<[f64; 2]> = log
                    .runs
                    .iter()
                    .zip(actors)
                    .enumerate()
                    .filter(|(_, (_, a))| **a == actor)
                    .map(|(k, (r, _))| [(k + 1) as f64, r.score.rmsoe_mm.min(20.0)])
                    .collect();
                if !points.is_empty() {
                    plot.points(
                        Points::new(format!("{actor:?}"), PlotPoints::from(points))
                            .radius(2.5)
                            .color(actor_colour(actor)),
                    );
                }
            }
            if let Some(level) = pid_level {
                plot.hline(
                    HLine::new(format!("PID {level:.2} mm"), level).color(actor_colour(Actor::Pid)),
                );
            }
        });
    ui.label("Learner's share of the commands per run:");
    Plot::new("share")
        .height(110.0)
        .include_y(0.0)
        .include_y(1.0)
        .show(ui, |plot| {
            let points: Vec<[f64; 2]> = log
                .runs
                .iter()
                .enumerate()
                .map(|(k, r)| [(k + 1) as f64, r.learner_share])
                .collect();
            plot.line(Line::new("share", PlotPoints::from(points)));
        });
}

//! `labyrinth replay FILE…`: a recording's ball and tilt on the board, with pause, seek and
//! speed; further recordings ride along as see-through ghost balls (a player racing a best run).

use bevy::prelude::*;
use bevy_egui::{EguiContexts, EguiPrimaryContextPass, egui};

use super::scene::{self, Plate, Poses};
use crate::level::Level;
use crate::record::{Record, Recording, summarise};
use crate::sim::{BoardSim, SimBoard, SimConfig};

/// What to replay.
pub struct ReplayOptions {
    pub level: Level,
    /// The first is shown as the ball, the others as ghosts.
    pub recordings: Vec<Recording>,
    pub size: (u32, u32),
    /// Save a screenshot after this many frames and exit.
    pub screenshot: Option<(std::path::PathBuf, u32)>,
    /// Start this many seconds in.
    pub start_s: f64,
    /// Open paused (at `start_s`).
    pub paused: bool,
}

#[derive(Resource)]
struct Playback {
    recordings: Vec<Recording>,
    time_s: f64,
    speed: f64,
    paused: bool,
    duration_s: f64,
}

#[derive(Component)]
struct Ghost(usize);

fn at(records: &[Record], time_s: f64) -> Option<&Record> {
    let k = records.partition_point(|r| r.time_s <= time_s);
    records.get(k.saturating_sub(1))
}

/// The ball the recording saw (measured, else estimated) and the estimated tilt.
fn pose_of(r: &Record, radius: f32) -> ([f32; 2], [f32; 3]) {
    let p = r.measured.unwrap_or(r.position);
    (
        [r.tilt[0] as f32, r.tilt[1] as f32],
        [p[0] as f32, p[1] as f32, radius],
    )
}

/// Opens the replay window.
pub fn run(options: ReplayOptions) -> Result<(), super::GameError> {
    let board = BoardSim::new(&options.level, SimConfig::default())?;
    let duration_s = options
        .recordings
        .iter()
        .filter_map(|r| r.records.last().map(|l| l.time_s))
        .fold(0.0, f64::max);
    let mut app = super::window_app(
        format!("labyrinth replay — {}", options.level.name),
        options.size,
    );
    app.insert_resource(SimBoard(board))
        .insert_resource(Playback {
            recordings: options.recordings,
            time_s: options.start_s,
            speed: 1.0,
            paused: options.paused,
            duration_s,
        })
        .add_plugins((scene::drawn_board, super::camera::plugin))
        .init_resource::<super::panel::PointerOverUi>()
        .add_systems(Startup, spawn_ghosts.after(scene::spawn_level))
        .add_systems(
            Update,
            (keys, advance, show).chain().before(scene::PlaceBoard),
        )
        .add_systems(EguiPrimaryContextPass, panel);
    super::add_screenshot(&mut app, options.screenshot);
    super::finish(app)
}

fn spawn_ghosts(
    mut commands: Commands,
    playback: Res<Playback>,
    board: Res<SimBoard>,
    plate: Query<Entity, With<Plate>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<StandardMaterial>>,
) {
    let Ok(plate) = plate.single() else {
        return;
    };
    let radius = board.0.config().ball_radius as f32;
    let mesh = meshes.add(Sphere::new(radius).mesh().uv(32, 16));
    let ghost = scene::steel(&mut materials, 0.35);
    for k in 1..playback.recordings.len() {
        commands.entity(plate).with_child((
            Ghost(k),
            Mesh3d(mesh.clone()),
            MeshMaterial3d(ghost.clone()),
            Transform::default(),
        ));
    }
}

fn keys(keys: Res<ButtonInput<KeyCode>>, mut playback: ResMut<Playback>) {
    if keys.just_pressed(KeyCode::Space) {
        playback.paused = !playback.paused;
    }
    if keys.just_pressed(KeyCode::ArrowRight) {
        playback.time_s += 2.0;
    }
    if keys.just_pressed(KeyCode::ArrowLeft) {
        playback.time_s -= 2.0;
    }
    if keys.just_pressed(KeyCode::Equal) {
        playback.speed = (playback.speed * 2.0).min(64.0);
    }
    if keys.just_pressed(KeyCode::Minus) {
        playback.speed = (playback.speed / 2.0).max(0.125);
    }
    if keys.just_pressed(KeyCode::Home) {
        playback.time_s = 0.0;
    }
    let end = playback.duration_s;
    playback.time_s = playback.time_s.clamp(0.0, end);
}

fn advance(time: Res<Time>, mut playback: ResMut<Playback>) {
    if !playback.paused {
        let dt = time.delta_secs_f64() * playback.speed;
        playback.time_s = (playback.time_s + dt).min(playback.duration_s);
    }
}

fn show(
    playback: Res<Playback>,
    board: Res<SimBoard>,
    mut poses: ResMut<Poses>,
    mut ghosts: Query<(&Ghost, &mut Transform)>,
) {
    let radius = board.0.config().ball_radius as f32;
    if let Some(r) = playback
        .recordings
        .first()
        .and_then(|rec| at(&rec.records, playback.time_s))
    {
        let (tilt, ball) = pose_of(r, radius);
        poses.hold(tilt, ball);
    }
    for (ghost, mut t) in &mut ghosts {
        if let Some(r) = at(&playback.recordings[ghost.0].records, playback.time_s) {
            t.translation = Vec3::from(pose_of(r, radius).1);
        }
    }
}

fn panel(
    mut contexts: EguiContexts,
    mut playback: ResMut<Playback>,
    mut view_area: ResMut<super::camera::ViewArea>,
) -> Result {
    let mut root = super::root_ui(contexts.ctx_mut()?, "replay");
    let playback = &mut *playback;
    egui::Panel::right("replay").default_size(330.0).show(&mut root, |ui| {
        ui.heading("replay");
        for (k, rec) in playback.recordings.iter().enumerate() {
            let role = if k == 0 { "ball" } else { "ghost" };
            ui.label(format!(
                "{role}: {} on {}, {} ({} ticks)",
                rec.header.controller,
                rec.header.level,
                rec.header.date,
                rec.records.len()
            ));
        }
        ui.separator();
        let end = playback.duration_s;
        ui.add(egui::Slider::new(&mut playback.time_s, 0.0..=end.max(0.01)).text("s"));
        ui.horizontal(|ui| {
            let label = if playback.paused { "play" } else { "pause" };
            if ui.button(label).clicked() {
                playback.paused = !playback.paused;
            }
            if ui.button("−").clicked() {
                playback.speed = (playback.speed / 2.0).max(0.125);
            }
            ui.label(format!("{}×", playback.speed));
            if ui.button("+").clicked() {
                playback.speed = (playback.speed * 2.0).min(64.0);
            }
        });
        if let Some(rec) = playback.recordings.first()
            && let Some(r) = at(&rec.records, playback.time_s)
        {
            ui.label(format!(
                "run {} ({:?}) · acting: {:?} · {}",
                r.run + 1,
                r.direction,
                r.actor,
                if r.measured.is_some() { "ball seen" } else { "ball not seen" }
            ));
            let runs = summarise(&rec.records);
            if let Some(s) = runs.iter().find(|s| s.run == r.run)
                && let Some((outcome, rmsoe, seconds)) = s.end
            {
                ui.label(format!("this run: {outcome:?}, {rmsoe:.2} mm, {seconds:.1} s"));
            }
        }
        ui.separator();
        ui.small("Space: pause · Left/Right: seek 2 s · +/-: speed · Home: start · right-drag: orbit");
    });
    view_area.0 = Some(super::panel::free_rect(&root));
    Ok(())
}

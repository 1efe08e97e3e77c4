//! The record key (F9): starts a recording of the session into a new file in the current
//! folder, and stops it again. `--record FILE` records from the start instead.

use bevy::prelude::*;

use crate::record::{Header, Recorder, RecordingWriter, add_recorder_system};
use crate::runs::RunLog;
use crate::signals::WhoPlays;
use crate::sim::SimBoard;

/// The last thing the record key did, for the panel.
#[derive(Resource, Default)]
pub struct RecordStatus(pub String);

pub fn plugin(app: &mut App) {
    app.init_resource::<RecordStatus>()
        .add_systems(Update, toggle);
}

/// The recorder system, for a game that does not record from the start.
pub fn without_initial_recording(app: &mut App) {
    add_recorder_system(app);
}

fn toggle(
    mut commands: Commands,
    keys: Res<ButtonInput<KeyCode>>,
    recorder: Option<ResMut<Recorder>>,
    board: Res<SimBoard>,
    log: Res<RunLog>,
    who: Res<WhoPlays>,
    mut status: ResMut<RecordStatus>,
) {
    if !keys.just_pressed(KeyCode::F9) {
        return;
    }
    if recorder.is_some() {
        commands.queue(|world: &mut World| {
            if let Some(r) = world.remove_resource::<Recorder>() {
                let path = r.writer.path().display().to_string();
                let text = match r.writer.finish() {
                    Ok(rows) => format!("recorded {rows} ticks to {path}"),
                    Err(e) => format!("recording failed: {e}"),
                };
                info!("{text}");
                world.resource_mut::<RecordStatus>().0 = text;
            }
        });
        return;
    }
    let stamp = humantime::format_rfc3339_seconds(std::time::SystemTime::now())
        .to_string()
        .replace(':', "-");
    let path = std::path::PathBuf::from(format!("labyrinth-{stamp}.csv"));
    let level = board.0.level();
    let header = Header::for_session(level, "-", "sim", &format!("{:?}", who.mode).to_lowercase());
    match RecordingWriter::create(&path, &header, false) {
        Ok(writer) => {
            status.0 = format!("recording to {} (F9 stops)", path.display());
            commands.insert_resource(Recorder::starting_at(writer, log.runs.len() as u32));
        }
        Err(e) => status.0 = format!("cannot record: {e}"),
    }
}

//! The person at the board, headless: a gamepad announced and moved as gilrs announces and
//! moves one, and keys as the window delivers them, through the game's input into the tilt
//! command, the player switch and a recording of that play.
#![cfg(all(feature = "render", feature = "gamepad"))]

use bevy::input::ButtonState;
use bevy::input::InputPlugin;
use bevy::input::gamepad::{
    Gamepad, GamepadAxis, GamepadConnection, GamepadConnectionEvent, RawGamepadAxisChangedEvent,
    RawGamepadEvent,
};
use bevy::input::keyboard::{Key, KeyboardInput};
use bevy::prelude::*;
use labyrinth::StepTicks;
use labyrinth::control::{Controllers, Learner, Mapping};
use labyrinth::game::{add_player_input, stick_command};
use labyrinth::level::find_level;
use labyrinth::record::{Header, RecordPlugin, Recorder, RecordingWriter, read_recording};
use labyrinth::runs::{RunSetup, runs_app};
use labyrinth::signals::{Actor, ControlSignal, PlayMode, WhoPlays};

fn key(app: &mut App, key_code: KeyCode, state: ButtonState) {
    app.world_mut().write_message(KeyboardInput {
        key_code,
        logical_key: Key::Unidentified(bevy::input::keyboard::NativeKey::Unidentified),
        state,
        text: None,
        repeat: false,
        window: Entity::PLACEHOLDER,
    });
}

/// A key pressed for one frame and released in the next.
fn tap(app: &mut App, key_code: KeyCode) {
    key(app, key_code, ButtonState::Pressed);
    app.step_ticks(1);
    key(app, key_code, ButtonState::Released);
    app.step_ticks(1);
}

fn stick(app: &mut App, pad: Entity, axis: GamepadAxis, value: f32) {
    app.world_mut()
        .write_message(RawGamepadEvent::Axis(RawGamepadAxisChangedEvent::new(
            pad, axis, value,
        )));
}

/// Frames of one loop tick each: input is read in a frame's Update, after that frame's ticks,
/// so a command shows in the next frame's tick.
fn frames(app: &mut App, n: u32) {
    for _ in 0..n {
        app.step_ticks(1);
    }
}

fn signal(app: &App) -> ControlSignal {
    *app.world().resource::<ControlSignal>()
}

#[test]
fn a_gamepad_and_keys_tilt_the_board_hand_it_over_and_are_recorded() {
    let level = find_level("flat-sine").unwrap();
    let mut app = runs_app(
        &level,
        RunSetup {
            play: labyrinth::app::PlayConfig {
                policy: labyrinth::control::Policy::Learner(Learner::new(Mapping::Lwpr4)),
                ..Default::default()
            },
            ..RunSetup::default()
        },
    )
    .unwrap();
    app.add_plugins(InputPlugin);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("play.csv");
    let header = Header::for_session(&level, "-", "sim", "human");
    let writer = RecordingWriter::create(&path, &header, false).unwrap();
    app.add_plugins(RecordPlugin::new(writer));
    add_player_input(&mut app, PlayMode::Pid);
    let limit = app.world().resource::<Controllers>().gains.limit;

    app.step_ticks(5);
    assert_eq!(signal(&app).actor, Actor::Pid);

    // Key 1 hands the board to you; nothing pressed, nothing commanded.
    tap(&mut app, KeyCode::Digit1);
    assert_eq!(app.world().resource::<WhoPlays>().mode, PlayMode::Human);
    app.step_ticks(1);
    assert_eq!(signal(&app).actor, Actor::Human);
    assert_eq!(signal(&app).u, [0.0, 0.0]);

    // A gamepad connects, as gilrs announces one: an entity, then the connection.
    let pad = app.world_mut().spawn_empty().id();
    app.world_mut().write_message(GamepadConnectionEvent::new(
        pad,
        GamepadConnection::Connected {
            name: "test pad".into(),
            vendor_id: None,
            product_id: None,
        },
    ));
    app.step_ticks(1);
    assert!(
        app.world().get::<Gamepad>(pad).is_some(),
        "the pad is known"
    );

    // A worn stick resting slightly off centre is inside the dead zone: still nothing.
    stick(&mut app, pad, GamepadAxis::LeftStickX, 0.1);
    frames(&mut app, 2);
    let rest = app.world().get::<Gamepad>(pad).unwrap().left_stick();
    assert!(rest.x > 0.0, "Bevy passes the deflection on: {rest}");
    assert_eq!(signal(&app).u, [0.0, 0.0], "inside the dead zone");

    // Half right and a little away from the player: the command follows the stick past the
    // dead zone, scaled to the limit, with +x right and +y away.
    stick(&mut app, pad, GamepadAxis::LeftStickX, 0.5);
    stick(&mut app, pad, GamepadAxis::LeftStickY, 0.3);
    frames(&mut app, 2);
    let s = app.world().get::<Gamepad>(pad).unwrap().left_stick();
    let want = stick_command(s);
    let u = signal(&app).u;
    assert!(want.x > 0.3 && want.y > 0.1, "{want}");
    assert!(
        (u[0] - want.x as f64 * limit).abs() < 1e-6 && (u[1] - want.y as f64 * limit).abs() < 1e-6,
        "command {u:?} for stick {s}, want {want} × {limit}"
    );
    assert_eq!(signal(&app).actor, Actor::Human);
    let stick_u = u;
    frames(&mut app, 20);

    // The stick back to centre and the up arrow held: the keys command 60 % of the limit.
    stick(&mut app, pad, GamepadAxis::LeftStickX, 0.0);
    stick(&mut app, pad, GamepadAxis::LeftStickY, 0.0);
    key(&mut app, KeyCode::ArrowUp, ButtonState::Pressed);
    frames(&mut app, 2);
    let u = signal(&app).u;
    assert!(
        u[0].abs() < 1e-9 && (u[1] - 0.6 * limit).abs() < 1e-6,
        "{u:?}"
    );
    key(&mut app, KeyCode::ArrowUp, ButtonState::Released);
    frames(&mut app, 2);
    assert_eq!(signal(&app).u, [0.0, 0.0]);

    // Key 2: the PID plays again, whatever the stick says.
    stick(&mut app, pad, GamepadAxis::LeftStickX, 1.0);
    tap(&mut app, KeyCode::Digit2);
    app.step_ticks(1);
    assert_eq!(app.world().resource::<WhoPlays>().mode, PlayMode::Pid);
    assert_eq!(signal(&app).actor, Actor::Pid);

    // The recording holds your play: the stick's command while you held it, then the PID.
    let recorder = app.world_mut().remove_resource::<Recorder>().unwrap();
    recorder.writer.finish().unwrap();
    let rec = read_recording(&path).unwrap();
    assert!(rec.warnings.is_empty(), "{:?}", rec.warnings);
    let human: Vec<_> = rec
        .records
        .iter()
        .filter(|r| r.actor == Actor::Human)
        .collect();
    assert!(human.len() > 25, "{} ticks of human play", human.len());
    let with_stick = human.iter().filter(|r| r.u == stick_u).count();
    assert!(
        with_stick >= 20,
        "{with_stick} ticks with the stick's command"
    );
    assert!(
        human
            .iter()
            .any(|r| r.u[0].abs() < 1e-9 && (r.u[1] - 0.6 * limit).abs() < 1e-6),
        "the arrow key's command is recorded"
    );
    assert_eq!(rec.records.last().unwrap().actor, Actor::Pid);
    assert!(rec.records.first().unwrap().actor == Actor::Pid);
}

//! The person's command: arrow keys or WASD, a left-button drag on the board, or a gamepad's
//! left stick (with a dead zone), as a tilt command that goes to the simulated servos like any
//! controller's. And the game's keys: who plays (1–4, Tab), restart (R), pause (Space), speed
//! (+/−).

use bevy::input::mouse::AccumulatedMouseMotion;
use bevy::prelude::*;

use super::panel::PointerOverUi;
use super::speed::Speed;
use crate::control::Controllers;
use crate::control::Mapping;
use crate::learning::Learning;
use crate::runs::RunProtocol;
use crate::signals::{PlayMode, WhoPlays};

/// Share of the command limit a held key asks for.
const KEY_SHARE: f64 = 0.6;
/// Stick deflection below this is ignored (worn sticks rest off centre).
const DEAD_ZONE: f32 = 0.12;
/// Pixels of drag for the full command.
const DRAG_FULL: f32 = 150.0;

/// A left-button drag in progress: how far the mouse has moved since the press.
#[derive(Resource, Default)]
pub struct Drag(Option<Vec2>);

pub fn plugin(app: &mut App) {
    app.init_resource::<Drag>()
        .add_systems(Update, (human_command, game_keys));
}

/// The gamepad stick past the dead zone, rescaled so that the edge of the zone is zero.
pub fn stick_command(stick: Vec2) -> Vec2 {
    let len = stick.length();
    if len <= DEAD_ZONE {
        return Vec2::ZERO;
    }
    stick / len * ((len - DEAD_ZONE) / (1.0 - DEAD_ZONE)).min(1.0)
}

/// The mouse: its left button and how far it moved, and whether it is over a panel.
#[derive(bevy::ecs::system::SystemParam)]
struct Mouse<'w> {
    buttons: Res<'w, ButtonInput<MouseButton>>,
    motion: Res<'w, AccumulatedMouseMotion>,
    over_ui: Res<'w, PointerOverUi>,
}

fn human_command(
    keys: Res<ButtonInput<KeyCode>>,
    mouse: Mouse,
    gamepads: Query<&Gamepad>,
    controllers: Res<Controllers>,
    mut drag: ResMut<Drag>,
    mut who: ResMut<WhoPlays>,
) {
    let Mouse {
        buttons,
        motion,
        over_ui,
    } = mouse;
    let limit = controllers.gains.limit;
    let mut command = keys_and_sticks(&keys, &gamepads);
    if buttons.just_pressed(MouseButton::Left) && !over_ui.0 {
        drag.0 = Some(Vec2::ZERO);
    }
    if !buttons.pressed(MouseButton::Left) {
        drag.0 = None;
    }
    if let Some(d) = &mut drag.0 {
        *d += motion.delta;
        // Screen y grows downward; dragging up pushes the far side down.
        command = Vec2::new(d.x, -d.y) / DRAG_FULL;
    }
    let command = command.clamp_length_max(1.0);
    who.human_u = [command.x as f64 * limit, command.y as f64 * limit];
}

/// Arrow keys or WASD, or a gamepad's left stick (which wins when deflected), as a command in
/// the unit square. Right is +x, away from the player is +y: the ball rolls where the board is
/// pushed down.
pub fn keys_and_sticks(keys: &ButtonInput<KeyCode>, gamepads: &Query<&Gamepad>) -> Vec2 {
    let axis = |neg: [KeyCode; 2], pos: [KeyCode; 2]| {
        let down = |k: [KeyCode; 2]| keys.any_pressed(k) as i8 as f32;
        (down(pos) - down(neg)) * KEY_SHARE as f32
    };
    let mut command = Vec2::new(
        axis(
            [KeyCode::ArrowLeft, KeyCode::KeyA],
            [KeyCode::ArrowRight, KeyCode::KeyD],
        ),
        axis(
            [KeyCode::ArrowDown, KeyCode::KeyS],
            [KeyCode::ArrowUp, KeyCode::KeyW],
        ),
    );
    for pad in gamepads {
        let stick = stick_command(pad.left_stick());
        if stick != Vec2::ZERO {
            command = stick;
        }
    }
    command
}

/// The keys that hand the board to someone: 1 you, 2 the PID, 3 LWPR-2, 4 LWPR-4.
pub const MODE_KEYS: [(KeyCode, PlayMode); 4] = [
    (KeyCode::Digit1, PlayMode::Human),
    (KeyCode::Digit2, PlayMode::Pid),
    (KeyCode::Digit3, PlayMode::Learner(Mapping::Lwpr2)),
    (KeyCode::Digit4, PlayMode::Learner(Mapping::Lwpr4)),
];

fn game_keys(
    keys: Res<ButtonInput<KeyCode>>,
    mut who: ResMut<WhoPlays>,
    mut learning: ResMut<Learning>,
    mut protocol: ResMut<RunProtocol>,
    mut speed: ResMut<Speed>,
) {
    let modes = MODE_KEYS;
    for (key, mode) in modes {
        if keys.just_pressed(key) {
            set_mode(mode, &mut who, &mut learning, &mut protocol);
        }
    }
    if keys.just_pressed(KeyCode::Tab) {
        let k = modes.iter().position(|m| m.1 == who.mode).unwrap_or(0);
        set_mode(
            modes[(k + 1) % modes.len()].1,
            &mut who,
            &mut learning,
            &mut protocol,
        );
    }
    if keys.just_pressed(KeyCode::KeyR) {
        protocol.restart = true;
    }
    if keys.just_pressed(KeyCode::Space) {
        speed.paused = !speed.paused;
    }
    if keys.just_pressed(KeyCode::Equal) || keys.just_pressed(KeyCode::NumpadAdd) {
        speed.faster();
    }
    if keys.just_pressed(KeyCode::Minus) || keys.just_pressed(KeyCode::NumpadSubtract) {
        speed.slower();
    }
}

/// Starts a session with both learners: the one the run plugins were given acts, one of the
/// other mapping learns beside it, and the board is handed to `mode`.
pub fn start_session(world: &mut World, mode: PlayMode) {
    let mut learning = world
        .remove_resource::<Learning>()
        .expect("the run plugins are added first");
    let mut protocol = world
        .remove_resource::<RunProtocol>()
        .expect("the run plugins are added first");
    if let Some(acting) = learning.learner.as_ref() {
        let other = match acting.mapping {
            Mapping::Lwpr2 => Mapping::Lwpr4,
            Mapping::Lwpr4 => Mapping::Lwpr2,
        };
        // Set up and signed as the acting one.
        let other =
            crate::control::Learner::with_config(other, acting.config).with_signs(acting.signs);
        learning.others.push(other);
    }
    let mut who = WhoPlays {
        mode,
        human_u: [0.0; 2],
    };
    set_mode(mode, &mut who, &mut learning, &mut protocol);
    world.insert_resource(learning);
    world.insert_resource(protocol);
    world.insert_resource(who);
}

/// Hands the board to `mode`: a learner of that mapping becomes the acting one (all of them
/// keep learning); a person plays forward runs only, the controllers the paper's alternation.
pub fn set_mode(
    mode: PlayMode,
    who: &mut WhoPlays,
    learning: &mut Learning,
    protocol: &mut RunProtocol,
) {
    if let PlayMode::Learner(m) = mode
        && learning.learner.as_ref().is_some_and(|l| l.mapping != m)
        && let Some(k) = learning.others.iter().position(|l| l.mapping == m)
    {
        let current = learning.learner.take().expect("checked above");
        learning.learner = Some(learning.others.swap_remove(k));
        learning.others.push(current);
    }
    // A person plays from the start; the controllers the way the level's runs go.
    protocol.alternate =
        mode != PlayMode::Human && protocol.directions == crate::runs::Directions::Alternate;
    who.mode = mode;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stick_has_a_dead_zone_and_reaches_full_command() {
        assert_eq!(stick_command(Vec2::new(0.1, 0.0)), Vec2::ZERO);
        assert!((stick_command(Vec2::new(1.0, 0.0)).x - 1.0).abs() < 1e-6);
        let half = stick_command(Vec2::new(0.0, 0.56));
        assert!(half.x == 0.0 && (half.y - 0.5).abs() < 0.01, "{half}");
    }
}

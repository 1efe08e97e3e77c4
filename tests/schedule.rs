//! The loop's stages run in order within one fixed tick, and ticks can be stepped in bulk.

use bevy::prelude::*;
use labyrinth::{LoopConfig, LoopSystems, LoopTick, StepTicks, headless_app};

#[derive(Resource, Default)]
struct Trace(Vec<(u64, LoopSystems)>);

fn tracer(stage: LoopSystems) -> impl FnMut(ResMut<Trace>, Res<LoopTick>) {
    move |mut trace: ResMut<Trace>, tick: Res<LoopTick>| trace.0.push((tick.0, stage))
}

#[test]
fn stages_run_in_order_within_each_tick() {
    let mut app = headless_app(LoopConfig::default());
    app.init_resource::<Trace>();
    // Registered in reverse so that only the declared chain can put them in order.
    for stage in LoopSystems::ALL.into_iter().rev() {
        app.add_systems(FixedUpdate, tracer(stage).in_set(stage));
    }
    app.step_ticks(3);
    let trace = &app.world().resource::<Trace>().0;
    let expected: Vec<(u64, LoopSystems)> = (1..=3)
        .flat_map(|tick| LoopSystems::ALL.map(|s| (tick, s)))
        .collect();
    assert_eq!(trace, &expected);
}

#[test]
fn n_ticks_advance_in_one_call() {
    let mut app = headless_app(LoopConfig { rate_hz: 100.0 });
    app.step_ticks(1000);
    assert_eq!(app.world().resource::<LoopTick>().0, 1000);
    let elapsed = app.world().resource::<Time<Fixed>>().elapsed_secs_f64();
    assert!((elapsed - 10.0).abs() < 1e-6, "{elapsed}");
    app.step_ticks(5);
    assert_eq!(app.world().resource::<LoopTick>().0, 1005);
}

#[test]
fn level_loads_as_a_bevy_asset() {
    use bevy::asset::{AssetPlugin, LoadState};
    use labyrinth::level::{LevelAsset, LevelPlugin};
    let mut app = headless_app(LoopConfig::default());
    app.add_plugins((
        AssetPlugin {
            file_path: env!("CARGO_MANIFEST_DIR").to_string(),
            ..default()
        },
        LevelPlugin,
    ));
    app.step_ticks(0);
    let handle: Handle<LevelAsset> = app
        .world()
        .resource::<AssetServer>()
        .load("levels/brio-medium.ron");
    for _ in 0..2000 {
        app.update();
        let state = app.world().resource::<AssetServer>().load_state(&handle);
        if state.is_loaded() || matches!(state, LoadState::Failed(_)) {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    let levels = app.world().resource::<Assets<LevelAsset>>();
    let level = &levels.get(&handle).expect("level asset loaded").0;
    assert_eq!(level.name, "brio-medium");
    assert_eq!(level.holes.len(), 16);
}

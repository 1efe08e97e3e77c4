//! Exact rolling on the open plate agrees with rapier's contact solver, and hands the ball to
//! rapier near contacts and back.

use labyrinth::level::{Level, find_level};
use labyrinth::sim::{BoardSim, RunStatus, SimConfig};

/// A tilt sequence that moves the ball about the middle of the plate: radians.
fn tilt(t: f64) -> [f64; 2] {
    let tau = std::f64::consts::TAU;
    [
        1.5f64.to_radians() * (tau * 0.8 * t).sin(),
        1.0f64.to_radians() * (tau * 1.3 * t + 0.4).sin() + 0.3f64.to_radians(),
    ]
}

/// The ball's path over `seconds` of [`tilt`] from `start`, and whether exact rolling had it at
/// every step.
fn run(level: &Level, config: SimConfig, start: [f64; 2], seconds: f64) -> (Vec<[f64; 2]>, bool) {
    let hz = config.physics_hz;
    let mut sim = BoardSim::new(level, config).unwrap();
    sim.hold_tilt(Some(tilt(0.0)));
    sim.place_ball(start, [0.03, -0.02]);
    let mut all_exact = true;
    let mut path = Vec::new();
    let steps = (seconds * hz).round() as usize;
    for k in 1..=steps {
        sim.hold_tilt(Some(tilt(k as f64 / hz)));
        sim.step([0.0, 0.0]);
        all_exact &= sim.rolls_exactly();
        path.push(sim.ball().position);
    }
    assert_eq!(sim.status(), RunStatus::Rolling);
    (path, all_exact)
}

fn gap(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[test]
fn on_the_open_plate_exact_rolling_and_rapier_agree_within_a_twentieth_of_a_millimetre() {
    let level = find_level("flat-sine").unwrap();
    let start = [0.14, 0.115];
    for (name, config) in [
        ("ideal", SimConfig::ideal()),
        ("realistic", SimConfig::realistic(3).for_level(&level)),
    ] {
        let (exact, all) = run(&level, config.clone(), start, 1.0);
        assert!(all, "{name}: exact rolling let go on the open plate");
        // Rapier's semi-implicit steps are first order: resolved finer it is the reference.
        let fine = SimConfig {
            exact_rolling: false,
            physics_hz: 8000.0,
            ..config.clone()
        };
        let coarse = SimConfig {
            exact_rolling: false,
            ..config
        };
        let (reference, _) = run(&level, fine, start, 1.0);
        let (rapier, _) = run(&level, coarse, start, 1.0);
        let end = *exact.last().unwrap();
        let d = gap(end, *reference.last().unwrap());
        let d_rapier = gap(*rapier.last().unwrap(), *reference.last().unwrap());
        let moved = gap(end, start);
        eprintln!(
            "{name}: moved {:.1} mm; exact at 1 kHz {:.4} mm from rapier at 8 kHz, rapier at 1 kHz {:.4} mm",
            moved * 1e3,
            d * 1e3,
            d_rapier * 1e3
        );
        assert!(moved > 0.02, "{name}: the ball hardly moved ({moved} m)");
        assert!(d < 5e-5, "{name}: {d} m apart after 1 s");
    }
}

/// flat-sine with one more wall, the ball put at `start` rolling at `velocity` on the plate
/// held at `tilt`: where it is and how fast after `seconds`, and at each step whether exact
/// rolling had it.
fn beside_a_wall(
    wall: labyrinth::level::Wall,
    (start, velocity, tilt): ([f64; 2], [f64; 2], [f64; 2]),
    (exact_rolling, physics_hz, seconds): (bool, f64, f64),
) -> (labyrinth::sim::BallTruth, Vec<bool>) {
    let mut level = find_level("flat-sine").unwrap();
    level.walls.push(wall);
    let config = SimConfig {
        exact_rolling,
        physics_hz,
        ..SimConfig::ideal()
    };
    let mut sim = BoardSim::new(&level, config).unwrap();
    sim.hold_tilt(Some(tilt));
    sim.place_ball(start, velocity);
    let mut modes = Vec::new();
    for _ in 0..(seconds * physics_hz).round() as usize {
        sim.step([0.0, 0.0]);
        modes.push(sim.rolls_exactly());
    }
    (sim.ball(), modes)
}

/// Whether exact rolling had the ball at first, let it go, and took it back.
fn let_go_and_took_back(modes: &[bool]) -> bool {
    let Some(let_go) = modes.iter().position(|m| !m) else {
        return false;
    };
    modes[0] && modes[let_go..].iter().any(|m| *m)
}

#[test]
fn rolling_past_a_wall_within_the_band_the_ball_changes_hands_without_a_jump() {
    // The ball passes the wall's face 1 mm off: rapier has it there, but nothing touches.
    let wall = labyrinth::level::Wall {
        from: [0.1 + 0.006 + 0.001 + 0.0025, 0.08],
        to: [0.1 + 0.006 + 0.001 + 0.0025, 0.11],
        thickness: 0.005,
        height: 0.01,
    };
    let set_up = ([0.1, 0.05], [0.0, 0.1], [0.0, 0.2f64.to_radians()]);
    let (exact, modes) = beside_a_wall(wall.clone(), set_up, (true, 1000.0, 1.0));
    let (rapier, _) = beside_a_wall(wall.clone(), set_up, (false, 1000.0, 1.0));
    let (reference, _) = beside_a_wall(wall, set_up, (false, 8000.0, 1.0));
    assert!(let_go_and_took_back(&modes), "the ball never changed hands");
    let d = gap(exact.position, reference.position);
    let d_rapier = gap(rapier.position, reference.position);
    eprintln!(
        "past the wall, from rapier at 8 kHz: {:.4} mm (rapier at 1 kHz alone {:.4} mm)",
        d * 1e3,
        d_rapier * 1e3
    );
    assert!(
        exact.position[1] > 0.13,
        "the ball did not get past: {exact:?}"
    );
    // While rapier has the ball its steps' first-order error is the board's; the hand-overs
    // add nothing to it.
    assert!(d < d_rapier + 1e-5, "{d} m from the reference");
}

#[test]
fn at_a_wall_rapier_bounces_the_ball_and_exact_rolling_takes_it_back() {
    let wall = labyrinth::level::Wall {
        from: [0.15, 0.05],
        to: [0.15, 0.18],
        thickness: 0.005,
        height: 0.01,
    };
    // Tilted away from the wall, so that the ball rolls back onto the open plate.
    let set_up = ([0.08, 0.115], [0.3, 0.0], [-0.5f64.to_radians(), 0.0]);
    let (exact, modes) = beside_a_wall(wall.clone(), set_up, (true, 1000.0, 1.5));
    let (rapier, _) = beside_a_wall(wall, set_up, (false, 1000.0, 1.5));
    assert!(let_go_and_took_back(&modes), "the ball never changed hands");
    // The bounce magnifies any difference in the approach (the impact's timing within a step):
    // compare how fast the ball comes back, not where it is.
    let (v, v_rapier) = (exact.velocity[0], rapier.velocity[0]);
    eprintln!("after the bounce: {v:.4} m/s, rapier alone {v_rapier:.4} m/s");
    assert!(v < 0.0, "the ball did not bounce: {exact:?}");
    assert!(
        (v - v_rapier).abs() < 0.05 * v_rapier.abs(),
        "{v} vs {v_rapier}"
    );
}

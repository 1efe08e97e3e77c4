//! The simulated board behaves like the real game: rolling (not sliding) at 5/7·g·sin θ, rolling
//! resistance, walls that hold, real holes, servo dynamics, the paper's reversal, determinism.

use labyrinth::level::{Hole, Level, Wall, find_level};
use labyrinth::sim::{BoardSim, RunStatus, SimConfig};

fn flat() -> Level {
    find_level("flat-sine").unwrap()
}

fn sim(level: &Level) -> BoardSim {
    BoardSim::new(level, SimConfig::default()).unwrap()
}

#[test]
fn rolls_at_five_sevenths_g_sin_theta() {
    let mut sim = sim(&flat());
    let theta = 5f64.to_radians();
    sim.hold_tilt(Some([theta, 0.0]));
    sim.place_ball([0.05, 0.115], [0.0, 0.0]);
    sim.advance([0.0, 0.0], 0.05); // settle the contact
    let (x0, v0) = (sim.ball().position[0], sim.ball().velocity[0]);
    let t = 0.2;
    sim.advance([0.0, 0.0], t);
    let x1 = sim.ball().position[0];
    let a = 2.0 * (x1 - x0 - v0 * t) / (t * t);
    let expected = 5.0 / 7.0 * 9.81 * theta.sin();
    eprintln!("measured a = {a:.5} m/s², 5/7 g sin θ = {expected:.5} m/s²");
    assert_eq!(sim.status(), RunStatus::Rolling);
    assert!(
        (a - expected).abs() < 0.03 * expected,
        "a = {a}, 5/7 g sin θ = {expected}"
    );
    assert!(
        (sim.ball().position[1] - 0.115).abs() < 1e-3,
        "no sideways drift: y = {}",
        sim.ball().position[1]
    );
}

#[test]
fn slows_to_rest_on_a_level_plate() {
    let mut level_sim = sim(&flat());
    level_sim.place_ball([0.05, 0.1], [0.05, 0.0]);
    level_sim.advance([0.0, 0.0], 6.0);
    let v = level_sim.ball().velocity;
    assert!(v[0].hypot(v[1]) < 1e-3, "still moving at {v:?}");
    // Without rolling resistance the same ball keeps rolling.
    let config = SimConfig {
        rolling_resistance: 0.0,
        ..SimConfig::default()
    };
    let mut free = BoardSim::new(&flat(), config).unwrap();
    free.place_ball([0.05, 0.1], [0.05, 0.0]);
    free.advance([0.0, 0.0], 2.0);
    assert!(free.ball().velocity[0] > 0.04, "{:?}", free.ball().velocity);
}

#[test]
fn walls_stop_the_ball_up_to_two_metres_per_second() {
    let mut level = flat();
    level.walls.push(Wall {
        from: [0.15, 0.02],
        to: [0.15, 0.21],
        thickness: 0.005,
        height: 0.006,
    });
    for speed in [0.3, 1.0, 2.0] {
        let mut sim = sim(&level);
        sim.place_ball([0.05, 0.1], [speed, 0.0]);
        let mut max_x: f64 = 0.0;
        for _ in 0..300 {
            sim.step([0.0, 0.0]);
            max_x = max_x.max(sim.ball().position[0]);
        }
        let wall_face = 0.15 - 0.0025;
        assert!(
            max_x <= wall_face - 0.006 + 5e-4,
            "at {speed} m/s the ball reached x = {max_x}"
        );
        assert!(
            sim.ball().position[0] < wall_face,
            "at {speed} m/s it ended behind the wall"
        );
    }
}

#[test]
fn falls_into_a_hole_but_not_past_its_edge() {
    let mut level = flat();
    level.holes.push(Hole {
        centre: [0.15, 0.1],
        radius: 0.0075,
    });
    let mut over = sim(&level);
    over.place_ball([0.05, 0.1], [0.3, 0.0]);
    over.advance([0.0, 0.0], 1.0);
    assert_eq!(over.status(), RunStatus::Lost);
    // Centre passing 1 mm outside the hole's edge: the ball stays on the plate.
    let mut past = sim(&level);
    past.place_ball([0.05, 0.1 + 0.0075 + 0.001], [0.3, 0.0]);
    past.advance([0.0, 0.0], 0.6);
    assert_eq!(past.status(), RunStatus::Rolling);
    assert!(past.ball().position[0] > 0.2, "{:?}", past.ball());
    assert!(past.ball().height > 0.0059);
}

#[test]
fn servo_step_matches_the_model_integrated_alone() {
    let mut sim = sim(&flat());
    let config = SimConfig::default();
    let u = 0.03;
    let dt = sim.physics_dt() / 100.0;
    let (mut angle, mut rate) = (0.0f64, 0.0f64);
    for k in 1..=300 {
        sim.step([u, -u]);
        // Euler at a hundredth of the physics step, no limits (the step stays below them).
        for _ in 0..100 {
            let (da, dr) = config.servo.derivative(angle, rate, u);
            angle += dt * da;
            rate += dt * dr;
        }
        let tilt = sim.tilt();
        assert!(
            (tilt[0] - angle).abs() < 2e-4 * u.max(angle.abs()) + 1e-6,
            "step {k}: {} vs {angle}",
            tilt[0]
        );
        assert!((tilt[1] + angle).abs() < 2e-4 * u.max(angle.abs()) + 1e-6);
    }
    assert!((angle - u).abs() < 0.02 * u, "settled near K₂u");
}

#[test]
fn reversal_flips_the_outer_axis_in_the_bottom_half() {
    // The shipped 2b level: flat-sine with the outer axis reversed in the bottom half.
    let run = |level: &str, y: f64| {
        let mut sim = BoardSim::new(&find_level(level).unwrap(), SimConfig::default()).unwrap();
        sim.place_ball([0.138, y], [0.0, 0.0]);
        sim.advance([0.05, 0.0], 0.4);
        sim.ball().position[0] - 0.138
    };
    let (normal_bottom, reversed_bottom) =
        (run("flat-sine", 0.05), run("flat-sine-reversal", 0.05));
    assert!(
        normal_bottom > 0.005 && reversed_bottom < -0.005,
        "{normal_bottom} {reversed_bottom}"
    );
    let (normal_top, reversed_top) = (run("flat-sine", 0.18), run("flat-sine-reversal", 0.18));
    assert!(
        normal_top > 0.005 && (reversed_top - normal_top).abs() < 1e-9,
        "{normal_top} {reversed_top}"
    );
}

#[test]
fn same_commands_give_identical_trajectories() {
    let level = find_level("brio-medium").unwrap();
    let trajectory = || {
        let mut sim = sim(&level);
        let mut out = Vec::new();
        for k in 0..3000 {
            let t = k as f64 * 1e-3;
            sim.step([0.04 * (3.0 * t).sin(), 0.04 * (2.0 * t).cos()]);
            let b = sim.ball();
            out.push((b.position, b.velocity, sim.tilt()));
        }
        out
    };
    let (a, b) = (trajectory(), trajectory());
    assert!(a.iter().zip(&b).all(|(x, y)| x == y), "trajectories differ");
    // A reset returns to the same start without rebuilding.
    let mut s = sim(&level);
    s.advance([0.05, 0.05], 0.5);
    s.reset();
    assert_eq!(s.ball().position, sim(&level).ball().position);
    assert_eq!(s.tilt(), [0.0, 0.0]);
}

#[test]
fn a_bump_pushes_the_ball_away_where_it_is() {
    use labyrinth::level::Bump;
    let mut level = flat();
    level.unevenness.bumps.push(Bump {
        centre: [0.10, 0.10],
        radius: 0.01,
        height: 0.0003,
    });
    let mut bumpy = sim(&level);
    bumpy.place_ball([0.11, 0.10], [0.0, 0.0]);
    bumpy.advance([0.0, 0.0], 0.5);
    assert!(
        bumpy.ball().position[0] > 0.115,
        "rolled off the bump: {:?}",
        bumpy.ball()
    );
    // Far from the bump the plate is flat and the ball stays put.
    let mut far = sim(&level);
    far.place_ball([0.20, 0.10], [0.0, 0.0]);
    far.advance([0.0, 0.0], 0.5);
    assert!(
        (far.ball().position[0] - 0.20).abs() < 1e-4,
        "{:?}",
        far.ball()
    );
}

//! Level files: the shipped ones are valid, and each rule rejects a bad level with its message.

use std::path::PathBuf;

use labyrinth::level::{
    Effect, Hole, Level, LevelError, Perturbation, Region, ServoAxis, Wall, level_files,
    load_level, parse_level, perturbed,
};

fn levels_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("levels")
}

fn flat_sine_source() -> String {
    std::fs::read_to_string(levels_dir().join("flat-sine.ron")).unwrap()
}

fn base() -> Level {
    load_level(&levels_dir().join("flat-sine.ron")).unwrap()
}

/// The problems of a level after a round trip through RON (as a user would have written it).
fn problems_of(level: &Level) -> Vec<String> {
    let text = ron::ser::to_string_pretty(level, ron::ser::PrettyConfig::default()).unwrap();
    match parse_level(&text, "test.ron") {
        Ok(_) => vec![],
        Err(e) => e.to_string().lines().map(str::to_string).collect(),
    }
}

fn assert_rejected(level: &Level, item: &str, words: &str) {
    let problems = problems_of(level);
    assert!(
        problems
            .iter()
            .any(|p| p.contains(item) && p.contains(words)),
        "expected a problem with {item:?} and {words:?}, got {problems:#?}"
    );
}

#[test]
fn every_shipped_level_loads_and_validates() {
    let files = level_files(&levels_dir()).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|f| f.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    for expected in [
        "flat-sine",
        "flat-maze-path",
        "brio-easy",
        "brio-medium",
        "brio-hard",
    ] {
        assert!(
            names.iter().any(|n| n == expected),
            "missing level {expected}"
        );
    }
    for file in files {
        let level = load_level(&file).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(level.name, file.file_stem().unwrap().to_string_lossy());
    }
}

#[test]
fn brio_boards_carry_the_measured_geometry() {
    let hard = load_level(&levels_dir().join("brio-hard.ron")).unwrap();
    assert_eq!(hard.holes.len(), 40);
    assert_eq!(hard.walls.len(), 53);
    assert_eq!(hard.path.len(), 71);
    assert!(
        (hard.path_length() - 1.95).abs() < 0.01,
        "{}",
        hard.path_length()
    );
    assert_eq!(hard.surface, [0.276, 0.231]);
    let easy = load_level(&levels_dir().join("brio-easy.ron")).unwrap();
    assert_eq!((easy.holes.len(), easy.walls.len()), (8, 32));
}

#[test]
fn hole_outside_the_board_is_rejected() {
    let mut level = base();
    level.holes.push(Hole {
        centre: [0.3, 0.1],
        radius: 0.0075,
    });
    assert_rejected(&level, "hole 0", "outside");
}

#[test]
fn start_inside_a_hole_is_rejected() {
    let mut level = base();
    level.holes.push(Hole {
        centre: [level.start[0] + 0.002, level.start[1]],
        radius: 0.0075,
    });
    assert_rejected(&level, "start", "inside hole 0");
}

#[test]
fn path_crossing_a_wall_is_rejected() {
    let mut level = base();
    let (a, b) = (level.path[10], level.path[11]);
    let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    level.walls.push(Wall {
        from: [mid[0] - 0.02, mid[1]],
        to: [mid[0] + 0.02, mid[1]],
        thickness: 0.005,
        height: 0.006,
    });
    assert_rejected(&level, "path point 10", "crosses wall 0");
}

#[test]
fn non_positive_radius_is_rejected() {
    let mut level = base();
    level.holes.push(Hole {
        centre: [0.1, 0.1],
        radius: 0.0,
    });
    assert_rejected(&level, "hole 0", "radius must be positive");
    let mut level = base();
    level.goal.radius = -0.01;
    assert_rejected(&level, "goal", "radius must be positive");
}

#[test]
fn nan_and_inf_are_rejected() {
    let mut level = base();
    level.path[3][0] = f64::NAN;
    assert_rejected(&level, "path point 3", "finite");
    let mut level = base();
    level.holes.push(Hole {
        centre: [0.1, f64::INFINITY],
        radius: 0.0075,
    });
    assert_rejected(&level, "hole 0", "finite");
    let mut level = base();
    level
        .perturbations
        .push(bottom_half(Effect::Offset(f64::NAN)));
    assert_rejected(&level, "perturbation 0", "finite");
    let mut level = base();
    level
        .perturbations
        .push(bottom_half(Effect::Gain(f64::INFINITY)));
    assert_rejected(&level, "perturbation 0", "finite");
}

fn bottom_half(effect: Effect) -> Perturbation {
    Perturbation {
        axis: ServoAxis::Outer,
        region: Region {
            min: [0.0, 0.0],
            max: [0.276, 0.1155],
        },
        effect,
    }
}

#[test]
fn perturbation_regions_must_lie_on_the_surface_and_be_ordered() {
    let mut level = base();
    let mut p = bottom_half(Effect::Reversal);
    p.region.max = [0.3, 0.1155];
    level.perturbations.push(p);
    assert_rejected(&level, "perturbation 0", "must lie on the surface");
    let mut level = base();
    let mut p = bottom_half(Effect::Reversal);
    p.region.min = [0.2, 0.0];
    p.region.max = [0.1, 0.1];
    level.perturbations.push(p);
    assert_rejected(&level, "perturbation 0", "must be below max");
}

/// A perturbation file written as the README shows it loads, and a misspelled axis names its
/// line; the shipped 2a and 2b levels are such files.
#[test]
fn perturbations_are_read_from_level_files_and_a_bad_axis_names_its_line() {
    let source = flat_sine_source().replace(
        "    surface: (0.276, 0.231),",
        "    surface: (0.276, 0.231),\n    perturbations: [\n        (axis: Inner, region: (min: (0.0, 0.1), max: (0.1, 0.2)), effect: Gain(0.5)),\n        (axis: Outer, region: (min: (0.0, 0.0), max: (0.276, 0.1155)), effect: Reversal),\n    ],",
    );
    let level = parse_level(&source, "mine.ron").unwrap();
    assert_eq!(level.perturbations.len(), 2);
    assert_eq!(level.perturbations[0].axis, ServoAxis::Inner);
    assert_eq!(level.perturbations[0].effect, Effect::Gain(0.5));
    // Inside the first region the inner command is halved, outside it is not; both regions
    // overlap at (0.05, 0.11), where the outer command is reversed too.
    assert_eq!(
        perturbed(&level.perturbations, [0.02, 0.04], [0.05, 0.15]),
        [0.02, 0.02]
    );
    assert_eq!(
        perturbed(&level.perturbations, [0.02, 0.04], [0.05, 0.11]),
        [-0.02, 0.02]
    );
    assert_eq!(
        perturbed(&level.perturbations, [0.02, 0.04], [0.2, 0.2]),
        [0.02, 0.04]
    );
    // A broken rule names the file, the element's line and the item.
    let outside = source.replace("max: (0.1, 0.2)", "max: (0.3, 0.2)");
    let err = parse_level(&outside, "mine.ron").unwrap_err().to_string();
    let line = 1 + source
        .lines()
        .position(|l| l.contains("axis: Inner"))
        .unwrap();
    assert!(
        err.contains(&format!("mine.ron:{line}:"))
            && err.contains("perturbation 0: region")
            && err.contains("must lie on the surface"),
        "{err}"
    );
    let typo = source.replace("axis: Inner", "axis: Innr");
    let err = parse_level(&typo, "mine.ron").unwrap_err().to_string();
    assert!(err.contains("mine.ron:") && err.contains("Innr"), "{err}");
    for (name, effect) in [
        ("flat-sine-offset.ron", Effect::Offset(0.02)),
        ("flat-sine-reversal.ron", Effect::Reversal),
    ] {
        let shipped = load_level(&levels_dir().join(name)).unwrap();
        assert_eq!(shipped.perturbations, vec![bottom_half(effect)], "{name}");
    }
}

#[test]
fn empty_path_is_rejected() {
    let mut level = base();
    level.path.clear();
    assert_rejected(&level, "path", "at least 2 points");
}

#[test]
fn overlapping_holes_are_rejected() {
    let mut level = base();
    level.holes.push(Hole {
        centre: [0.05, 0.1],
        radius: 0.0075,
    });
    level.holes.push(Hole {
        centre: [0.06, 0.1],
        radius: 0.0075,
    });
    assert_rejected(&level, "hole 0", "overlaps hole 1");
}

#[test]
fn collinear_markers_are_rejected() {
    let mut level = base();
    level.markers[2] = [0.1, level.markers[0][1]];
    assert_rejected(&level, "marker", "collinear");
}

#[test]
fn syntax_error_reports_line_and_column() {
    let source =
        flat_sine_source().replacen("surface: (0.276, 0.231),", "surface: (0.276 0.231),", 1);
    let line = source.lines().position(|l| l.contains("surface:")).unwrap() + 1;
    let err = parse_level(&source, "levels/broken.ron").unwrap_err();
    let text = err.to_string();
    assert!(
        text.starts_with(&format!("levels/broken.ron:{line}:")),
        "{text}"
    );
    let column: usize = text.split(':').nth(2).unwrap().parse().unwrap();
    assert!(column > 10, "column should point into the line: {text}");
}

#[test]
fn semantic_error_names_file_line_and_item() {
    let source = std::fs::read_to_string(levels_dir().join("brio-easy.ron")).unwrap();
    let source = source.replacen(
        "Hole(centre: (0.055, 0.128), radius: 0.0075)",
        "Hole(centre: (0.055, 0.128), radius: -1.0)",
        1,
    );
    let line = source
        .lines()
        .position(|l| l.contains("radius: -1.0"))
        .unwrap()
        + 1;
    let err = parse_level(&source, "brio-easy.ron").unwrap_err();
    let LevelError::Invalid { problems, .. } = &err else {
        panic!("{err}")
    };
    assert_eq!(problems.len(), 1, "{err}");
    assert_eq!(problems[0].item, "hole 1");
    assert_eq!(problems[0].location.map(|l| l.line), Some(line), "{err}");
    assert!(
        err.to_string().starts_with(&format!(
            "brio-easy.ron:{line}:9: hole 1: radius must be positive"
        )),
        "{err}"
    );
}

#[test]
fn a_level_sets_its_own_imperfections_and_bad_ones_are_rejected() {
    use labyrinth::sim::{Imperfections, SimConfig};
    // A subset in the file; the rest keep their defaults.
    let source = flat_sine_source();
    // The new item before the level's closing parenthesis.
    let end = source.rfind(')').unwrap();
    let source = format!(
        "{}    imperfections: Some((backlash_rad: (0.01, 0.02), rolling_spread: 0.2)),\n{}",
        &source[..end],
        &source[end..]
    );
    let level = parse_level(&source, "own.ron").unwrap();
    let own = level.imperfections.clone().unwrap();
    assert_eq!(own.backlash_rad, [0.01, 0.02]);
    assert_eq!(own.rolling_spread, 0.2);
    assert_eq!(own.deadband_rad, Imperfections::default().deadband_rad);
    // The realistic board takes them; the ideal board stays ideal.
    assert_eq!(SimConfig::realistic(1).for_level(&level).imperfections, own);
    assert_eq!(
        SimConfig::ideal().for_level(&level).imperfections,
        Imperfections::none()
    );
    let mut bad = base();
    bad.imperfections = Some(Imperfections {
        backlash_rad: [-0.01, 0.01],
        ..Imperfections::default()
    });
    assert_rejected(&bad, "imperfections", "backlash_rad");
    bad.imperfections = Some(Imperfections {
        rolling_spread: f64::NAN,
        ..Imperfections::default()
    });
    assert_rejected(&bad, "imperfections", "rolling_spread");
}

#[test]
fn the_planner_moves_the_brio_routes_away_from_holes_and_not_into_walls() {
    use labyrinth::level::{BALL_RADIUS_M, WallMap};
    use labyrinth::planning::{PathFollower, PlannerConfig};
    for name in ["brio-hard", "brio-medium", "brio-easy"] {
        let level = load_level(&levels_dir().join(format!("{name}.ron"))).unwrap();
        let room_to_holes = |p: [f64; 2]| {
            level
                .holes
                .iter()
                .map(|h| (p[0] - h.centre[0]).hypot(p[1] - h.centre[1]) - h.radius)
                .fold(f64::INFINITY, f64::min)
        };
        let dense = |path: &[[f64; 2]]| -> Vec<[f64; 2]> {
            path.windows(2)
                .flat_map(|w| {
                    (0..20).map(move |k| {
                        let t = k as f64 / 20.0;
                        [
                            w[0][0] + t * (w[1][0] - w[0][0]),
                            w[0][1] + t * (w[1][1] - w[0][1]),
                        ]
                    })
                })
                .collect()
        };
        let least = |path: &[[f64; 2]]| {
            dense(path)
                .into_iter()
                .map(room_to_holes)
                .fold(f64::INFINITY, f64::min)
        };
        let follower = PathFollower::for_level(&level, PlannerConfig::default());
        let route = follower.path();
        let (before, after) = (least(&level.path), least(route));
        if name == "brio-hard" {
            // The traced route's tightest pass: 2.5 mm between the ball's centre and an edge.
            assert!((before - 0.0025).abs() < 5e-4, "{before}");
            assert!(after > 0.0045, "room {before} -> {after}");
        } else {
            // Where a wall stands behind the tightest pass there is nothing to win.
            assert!(after > before - 1e-4, "{name}: room {before} -> {after}");
        }
        assert_eq!(route[0], level.path[0]);
        assert_eq!(route.last(), level.path.last());
        let walls = WallMap::for_level(&level, BALL_RADIUS_M);
        let tightest = |path: &[[f64; 2]]| {
            dense(path)
                .into_iter()
                .map(|p| walls.room(p).0)
                .fold(f64::INFINITY, f64::min)
        };
        // The traced route grazes walls (0.6 mm into the ball's room on brio-hard); where a
        // hole faces a wall the moved one may graze a little more, never more than a millimetre.
        let (traced, moved) = (tightest(&level.path), tightest(route));
        assert!(
            moved > traced.min(0.0) - 1e-3,
            "{name}: wall room {traced} -> {moved}"
        );
    }
}

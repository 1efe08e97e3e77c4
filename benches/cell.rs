//! One cell of the evaluation's table (scenario 1, the PID, the realistic board of tuning seed
//! 101, its estimator identified once beforehand) played with the simulated sensor and with the
//! webcam through the vision pipeline. `LABYRINTH_BENCH_VISION_200=1` adds the 200-run cell
//! through the webcam (about 3 minutes a sample, half an hour in all).

use criterion::{Criterion, criterion_group, criterion_main};
use labyrinth::control::{Policy, Signs};
use labyrinth::eval::{EvalOptions, Scenario, evaluate};
use labyrinth::level::find_level;
use labyrinth::runs::SensingMode;
use labyrinth::sim::BoardKind;
use labyrinth::sim::excitation::identify_board;

fn cell(c: &mut Criterion) {
    let seed = 101;
    let level = find_level(Scenario::S1.level_name()).unwrap();
    let board = BoardKind::Realistic;
    let model = identify_board(
        &level,
        board.sim(seed, &level),
        board.sensing(seed),
        60.0,
        seed,
    )
    .unwrap();
    let options = |runs, sensing| EvalOptions {
        sensing,
        board,
        model: Some(model.clone()),
        ..EvalOptions::for_scenario(Scenario::S1, runs, seed)
    };
    let play = |options: &EvalOptions| {
        let policy = Policy::Traditional(Signs::Paper);
        evaluate(Scenario::S1, policy, options, None, &|_| {}).unwrap()
    };
    let mut group = c.benchmark_group("cell");
    group.sample_size(10);
    let mut cases = vec![
        ("sim/200", options(200, SensingMode::Sim)),
        ("sim/20", options(20, SensingMode::Sim)),
        ("vision/20", options(20, SensingMode::Vision)),
    ];
    if std::env::var_os("LABYRINTH_BENCH_VISION_200").is_some() {
        cases.push(("vision/200", options(200, SensingMode::Vision)));
    }
    for (name, options) in cases {
        group.bench_function(name, |b| b.iter(|| play(&options)));
    }
    group.finish();
}

criterion_group!(benches, cell);
criterion_main!(benches);

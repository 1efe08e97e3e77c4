//! The vision pipeline on 640 × 480 synthetic frames of brio-medium (the webcam's lens,
//! calibrated): tracking a rolling ball, and with the ball lost (the whole board searched every
//! frame); and the synthetic camera's rendering of a frame.

use criterion::{Criterion, criterion_group, criterion_main};
use labyrinth::camera::{BoardView, SyntheticCamera, SyntheticConfig};
use labyrinth::level::find_level;
use labyrinth::vision::corners::calibrate_synthetic;
use labyrinth::vision::{Vision, VisionConfig};

fn view(k: usize, ball: bool) -> BoardView {
    let at = |k: usize| [0.05 + 0.003 * (k % 40) as f64, 0.12, 0.006];
    BoardView {
        tilt: [0.02, -0.01],
        ball: ball.then(|| at(k)),
        ball_exposure_start: ball.then(|| at(k.saturating_sub(1))),
        ball_radius: 0.006,
        time_s: 0.0,
        ball_path: None,
    }
}

fn pipeline(c: &mut Criterion) {
    let level = find_level("brio-medium").unwrap();
    let config = SyntheticConfig::default();
    let mut camera = SyntheticCamera::new(&level, config);
    let vision_config = VisionConfig {
        intrinsics: Some(calibrate_synthetic(&config).unwrap().intrinsics),
        ..VisionConfig::default()
    };
    for (name, ball) in [("tracking", true), ("lost", false)] {
        let frames: Vec<_> = (0..40).map(|k| camera.render(&view(k, ball))).collect();
        let mut vision = Vision::new(vision_config, level.surface, &level.markers);
        // Past the background model's fast start.
        for f in frames.iter().cycle().take(60) {
            vision.process(f);
        }
        let mut k = 0;
        c.bench_function(&format!("vision/pipeline/{name}/640x480"), |b| {
            b.iter(|| {
                k = (k + 1) % frames.len();
                std::hint::black_box(vision.process(&frames[k]))
            })
        });
    }
    let mut k = 0;
    c.bench_function("vision/render/640x480", |b| {
        b.iter(|| {
            k += 1;
            std::hint::black_box(camera.render(&view(k, true)))
        })
    });
}

criterion_group!(benches, pipeline);
criterion_main!(benches);

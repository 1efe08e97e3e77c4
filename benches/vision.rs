//! The vision pipeline on one 640 × 480 synthetic frame of brio-medium (ball rolling).

use criterion::{Criterion, criterion_group, criterion_main};
use labyrinth::camera::{BoardView, SyntheticCamera, SyntheticConfig};
use labyrinth::level::find_level;
use labyrinth::vision::{Vision, VisionConfig};

fn pipeline(c: &mut Criterion) {
    let level = find_level("brio-medium").unwrap();
    let mut camera = SyntheticCamera::new(&level, SyntheticConfig::default());
    let frames: Vec<_> = (0..32)
        .map(|k| {
            camera.render(&BoardView {
                tilt: [0.02, -0.01],
                ball: (k > 0).then_some([0.05 + 0.003 * k as f64, 0.12, 0.006]),
                ball_radius: 0.006,
                time_s: 0.0,
            })
        })
        .collect();
    let mut vision = Vision::new(VisionConfig::default(), level.surface, &level.markers);
    for f in &frames {
        vision.process(f);
    }
    let mut k = 0;
    c.bench_function("vision/pipeline/640x480", |b| {
        b.iter(|| {
            k = (k + 1) % frames.len();
            std::hint::black_box(vision.process(&frames[k]))
        })
    });
    c.bench_function("vision/render/640x480", |b| {
        b.iter(|| {
            std::hint::black_box(camera.render(&BoardView {
                tilt: [0.0, 0.0],
                ball: Some([0.1, 0.1, 0.006]),
                ball_radius: 0.006,
                time_s: 0.0,
            }))
        })
    });
}

criterion_group!(benches, pipeline);
criterion_main!(benches);

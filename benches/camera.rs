//! Decoding what a webcam sends, on the capture thread: a 640 × 480 synthetic frame as MJPEG
//! (with and without its Huffman tables, as webcams send it) and as YUYV.

use criterion::{Criterion, criterion_group, criterion_main};
use image::codecs::jpeg::JpegEncoder;
use labyrinth::camera::raw::{decode_mjpeg, strip_huffman_tables};
use labyrinth::camera::{BoardView, PixelFormat, RawFrame, SyntheticCamera, SyntheticConfig};
use labyrinth::level::find_level;

fn decoding(c: &mut Criterion) {
    let level = find_level("brio-easy").unwrap();
    let frame = SyntheticCamera::new(&level, SyntheticConfig::default()).render(&BoardView {
        tilt: [0.0; 2],
        ball: Some([0.1, 0.1, 0.006]),
        ball_exposure_start: None,
        ball_radius: 0.006,
        time_s: 0.0,
        ball_path: None,
    });
    let mut jpeg = Vec::new();
    JpegEncoder::new_with_quality(&mut jpeg, 80)
        .encode(
            &frame.rgb,
            frame.width,
            frame.height,
            image::ExtendedColorType::Rgb8,
        )
        .unwrap();
    let stripped = strip_huffman_tables(&jpeg).unwrap();
    c.bench_function("camera/mjpeg/640x480", |b| {
        b.iter(|| std::hint::black_box(decode_mjpeg(&jpeg, 0.0).unwrap()))
    });
    c.bench_function("camera/mjpeg-without-tables/640x480", |b| {
        b.iter(|| std::hint::black_box(decode_mjpeg(&stripped, 0.0).unwrap()))
    });
    let yuyv = RawFrame {
        width: frame.width,
        height: frame.height,
        format: PixelFormat::Yuyv,
        bytes: vec![128; (frame.width * frame.height * 2) as usize],
        time_s: 0.0,
    };
    c.bench_function("camera/yuyv/640x480", |b| {
        b.iter(|| std::hint::black_box(yuyv.decode().unwrap()))
    });
}

criterion_group!(benches, decoding);
criterion_main!(benches);

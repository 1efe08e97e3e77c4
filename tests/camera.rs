//! The webcam path without a webcam: MJPEG frames from a real encoder decoded (with and without
//! their Huffman tables, as webcams send them), a folder of image files replayed through the
//! capture thread and its latest-frame slot, and a camera that goes away and comes back.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use labyrinth::camera::raw::{decode_mjpeg, strip_huffman_tables};
use labyrinth::camera::{Capture, FolderCamera, Grab, GrabError, PixelFormat, RawFrame};

fn data(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/camera")
        .join(name)
}

/// The frames of a raw MJPEG stream (each from its start-of-image to its end-of-image marker).
fn mjpeg_frames(stream: &[u8]) -> Vec<&[u8]> {
    let mut frames = Vec::new();
    let mut start = 0;
    for i in 0..stream.len().saturating_sub(1) {
        if stream[i] == 0xFF && stream[i + 1] == 0xD9 {
            frames.push(&stream[start..i + 2]);
            start = i + 2;
        }
    }
    frames
}

fn mean_abs_diff(a: &[u8], b: &[u8]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(&x, &y)| (x as f64 - y as f64).abs())
        .sum::<f64>()
        / a.len() as f64
}

fn wait_for(what: &str, limit: Duration, mut ok: impl FnMut() -> bool) {
    let start = Instant::now();
    while !ok() {
        assert!(start.elapsed() < limit, "{what}: not within {limit:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_real_mjpeg_frame_decodes_as_ffmpeg_decodes_it() {
    let stream = std::fs::read(data("testsrc2_422.mjpeg")).unwrap();
    let frames = mjpeg_frames(&stream);
    assert_eq!(frames.len(), 2);
    let ours = decode_mjpeg(frames[0], 0.0).unwrap();
    assert_eq!((ours.width, ours.height), (320, 240));
    let reference = image::open(data("testsrc2_422_ffmpeg.png"))
        .unwrap()
        .to_rgb8();
    // Decoders differ in chroma upsampling and rounding: a grey level or two on average.
    let diff = mean_abs_diff(&ours.rgb, reference.as_raw());
    assert!(
        diff < 3.0,
        "mean difference from ffmpeg's decoding: {diff:.2}"
    );
}

#[test]
fn a_frame_without_huffman_tables_decodes_with_the_standard_ones() {
    let stream = std::fs::read(data("testsrc2_422.mjpeg")).unwrap();
    let frame = mjpeg_frames(&stream)[1];
    let stripped = strip_huffman_tables(frame).unwrap();
    assert!(stripped.len() < frame.len());
    assert!(
        !stripped.windows(2).any(|w| w == [0xFF, 0xC4]),
        "no DHT segment left"
    );
    // A strict JPEG decoder refuses such a frame: the tables have to be put in.
    assert!(image::load_from_memory_with_format(&stripped, image::ImageFormat::Jpeg).is_err());
    let with = decode_mjpeg(frame, 0.0).unwrap();
    let without = decode_mjpeg(&stripped, 0.0).unwrap();
    assert_eq!(with, without);
    // Garbage is an error, never a panic.
    for cut in [10, 200, stripped.len() / 2] {
        let _ = decode_mjpeg(&stripped[..cut], 0.0);
    }
}

#[test]
fn a_folder_replays_through_the_capture_thread_in_file_order() {
    let dir = tempfile::tempdir().unwrap();
    // Three PNG frames of growing width, then the two MJPEG frames as .jpg files.
    for (k, w) in [8u32, 9, 10].iter().enumerate() {
        let img = image::RgbImage::from_pixel(*w, 6, image::Rgb([k as u8 * 50, 0, 0]));
        img.save(dir.path().join(format!("frame_{k}.png"))).unwrap();
    }
    let stream = std::fs::read(data("testsrc2_422.mjpeg")).unwrap();
    for (k, f) in mjpeg_frames(&stream).iter().enumerate() {
        std::fs::write(dir.path().join(format!("frame_{}.jpg", k + 3)), f).unwrap();
    }
    std::fs::write(dir.path().join("notes.txt"), "not a frame").unwrap();
    let path = dir.path().to_path_buf();
    let capture = Capture::spawn(
        Box::new(move || {
            FolderCamera::open(&path, 100.0, false)
                .map(|c| Box::new(c) as Box<dyn Grab>)
                .map_err(|e| e.to_string())
        }),
        Duration::from_millis(50),
    );
    let mut widths = Vec::new();
    let mut last_sequence = 0;
    wait_for("the folder to end", Duration::from_secs(5), || {
        if let Some(c) = capture.take_new() {
            assert!(c.sequence > last_sequence, "frames in order");
            last_sequence = c.sequence;
            widths.push(c.frame.width);
        }
        capture.status().ended
    });
    while let Some(c) = capture.take_new() {
        widths.push(c.frame.width);
    }
    let status = capture.status();
    assert_eq!(status.frames, 5, "{status:?}");
    assert_eq!(status.decode_errors, 0);
    assert_eq!(
        widths.last(),
        Some(&320),
        "the last file, a JPEG, arrives last"
    );
    assert!(widths.windows(2).all(|w| w[0] <= w[1]), "{widths:?}");
}

/// A camera that delivers `frames_per_open` frames then is unplugged; the first reopen fails.
struct Flaky {
    left: u32,
}

impl Grab for Flaky {
    fn grab(&mut self) -> Result<RawFrame, GrabError> {
        std::thread::sleep(Duration::from_millis(5));
        if self.left == 0 {
            return Err(GrabError::Lost("unplugged".into()));
        }
        self.left -= 1;
        Ok(RawFrame {
            width: 2,
            height: 2,
            format: PixelFormat::Gray,
            bytes: vec![self.left as u8; 4],
            time_s: 0.0,
        })
    }
}

#[test]
fn an_unplugged_camera_is_retried_and_resumes_when_back() {
    let attempts = Arc::new(AtomicU32::new(0));
    let counted = attempts.clone();
    let capture = Capture::spawn(
        Box::new(move || match counted.fetch_add(1, Ordering::SeqCst) {
            1 => Err("no such device".to_string()),
            _ => Ok(Box::new(Flaky { left: 5 }) as Box<dyn Grab>),
        }),
        Duration::from_millis(20),
    );
    wait_for("frames after two unplugs", Duration::from_secs(5), || {
        capture.status().frames >= 15
    });
    let s = capture.status();
    assert!(s.opens >= 3, "{s:?}");
    assert_eq!(s.failed_opens, 1, "{s:?}");
    assert!(!s.ended);
    assert!(capture.take_new().is_some(), "frames flow again");
}

/// Every other frame is corrupt MJPEG.
struct Corrupting {
    n: u32,
}

impl Grab for Corrupting {
    fn grab(&mut self) -> Result<RawFrame, GrabError> {
        std::thread::sleep(Duration::from_millis(2));
        self.n += 1;
        if self.n > 20 {
            return Err(GrabError::Ended);
        }
        let bytes = if self.n.is_multiple_of(2) {
            vec![0xFF, 0xD8, 0xFF, 0xDB, 0x00]
        } else {
            std::fs::read(data("testsrc2_422.mjpeg")).unwrap()
        };
        Ok(RawFrame {
            width: 0,
            height: 0,
            format: PixelFormat::Mjpeg,
            bytes,
            time_s: 0.0,
        })
    }
}

#[test]
fn a_corrupt_frame_is_counted_and_skipped() {
    let capture = Capture::spawn(
        Box::new(|| Ok(Box::new(Corrupting { n: 0 }) as Box<dyn Grab>)),
        Duration::from_millis(20),
    );
    wait_for("the source to end", Duration::from_secs(5), || {
        capture.status().ended
    });
    let s = capture.status();
    assert_eq!((s.frames, s.decode_errors), (10, 10), "{s:?}");
    assert!(s.last_error.unwrap().contains("MJPEG"));
}

/// A camera served as MJPEG over HTTP (as an IP-webcam app serves one) reaches the loop through
/// the capture thread; a stream that freezes counts as a lost camera after the stall time, and
/// when the server comes back on its port the capture reconnects and frames flow again.
#[test]
fn an_http_mjpeg_camera_streams_stalls_and_reconnects() {
    use labyrinth::camera::{HttpCamera, MjpegServer};
    let stream = std::fs::read(data("testsrc2_422.mjpeg")).unwrap();
    let jpegs: Vec<Vec<u8>> = mjpeg_frames(&stream).iter().map(|f| f.to_vec()).collect();
    let server = MjpegServer::bind("127.0.0.1:0").unwrap();
    let (address, url) = (server.address(), server.url());
    let publishing = Arc::new(std::sync::atomic::AtomicBool::new(true));
    let done = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let server = Arc::new(std::sync::Mutex::new(Some(server)));
    let feeder = {
        let (server, publishing, jpegs) = (server.clone(), publishing.clone(), jpegs.clone());
        let done = done.clone();
        std::thread::spawn(move || {
            for k in 0.. {
                if done.load(Ordering::SeqCst) {
                    break;
                }
                std::thread::sleep(Duration::from_millis(20));
                if publishing.load(Ordering::SeqCst)
                    && let Some(s) = server.lock().unwrap().as_ref()
                {
                    s.publish(jpegs[k % jpegs.len()].clone());
                }
            }
        })
    };
    let capture = Capture::spawn(
        Box::new(move || {
            HttpCamera::open(&url, Duration::from_millis(300)).map(|c| Box::new(c) as Box<dyn Grab>)
        }),
        Duration::from_millis(50),
    );
    wait_for("frames over HTTP", Duration::from_secs(10), || {
        capture.status().frames >= 10
    });
    let frame = capture.take_new().unwrap().frame;
    assert_eq!(
        (frame.width, frame.height),
        (
            decode_mjpeg(&jpegs[0], 0.0).unwrap().width,
            decode_mjpeg(&jpegs[0], 0.0).unwrap().height
        )
    );
    // Frozen: no frames, and after the stall the capture counts the camera lost and reopens.
    publishing.store(false, Ordering::SeqCst);
    wait_for("the stall noticed", Duration::from_secs(10), || {
        capture.status().opens >= 2
    });
    assert!(
        capture
            .status()
            .last_error
            .unwrap_or_default()
            .contains("no frame"),
        "{:?}",
        capture.status()
    );
    publishing.store(true, Ordering::SeqCst);
    // The server goes away and comes back on the same port.
    *server.lock().unwrap() = None;
    std::thread::sleep(Duration::from_millis(200));
    let before = capture.status().frames;
    *server.lock().unwrap() = Some(MjpegServer::bind(&address.to_string()).unwrap());
    wait_for(
        "frames after the server came back",
        Duration::from_secs(10),
        || capture.status().frames >= before + 10,
    );
    assert_eq!(capture.status().decode_errors, 0);
    drop(capture);
    done.store(true, Ordering::SeqCst);
    feeder.join().unwrap();
}

//! Opening the real board's devices from the command line: the camera (a webcam, or a folder of
//! frames standing in for one) and the servo controller's serial port, each on its own thread,
//! with the first open awaited so that a missing device is a clear error at start.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::bail;
use clap::Args;
#[cfg(feature = "webcam")]
use labyrinth::camera::PixelFormat;
use labyrinth::camera::{Capture, FolderCamera, Grab, HttpCamera};
use labyrinth::hardware::{Calibration, Port, Protocol, ServoLink};

/// Which camera, and in which mode.
#[derive(Args, Debug, Clone)]
pub struct CameraArgs {
    /// Webcam index or path (0, /dev/video0; see `labyrinth cameras`), an MJPEG stream over HTTP
    /// (http://HOST:PORT/PATH, as IP-webcam apps and network cameras serve), or a folder of
    /// PNG/JPEG frames played as a camera.
    #[arg(long, value_name = "DEV")]
    pub camera: String,
    /// Frame size, e.g. 640x480 (default: the offered size nearest 640x480).
    #[arg(long, value_name = "WxH")]
    pub resolution: Option<String>,
    /// Frames per second (default: the fastest offered from 50 up; a folder plays at 50).
    #[arg(long)]
    pub fps: Option<u32>,
    /// Pixel format (default: MJPEG where offered).
    #[arg(long, value_enum)]
    pub format: Option<CameraFormat>,
    /// A folder of frames starts again from its first frame when it has played.
    #[arg(long)]
    pub loop_frames: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CameraFormat {
    Mjpeg,
    Yuyv,
    Gray,
    Rgb,
    Bgr,
}

impl CameraFormat {
    #[cfg(feature = "webcam")]
    pub fn pixel_format(self) -> PixelFormat {
        match self {
            CameraFormat::Mjpeg => PixelFormat::Mjpeg,
            CameraFormat::Yuyv => PixelFormat::Yuyv,
            CameraFormat::Gray => PixelFormat::Gray,
            CameraFormat::Rgb => PixelFormat::Rgb,
            CameraFormat::Bgr => PixelFormat::Bgr,
        }
    }
}

/// A stream that sends no frame for this long counts as a lost camera (and is reopened).
const HTTP_STALL: Duration = Duration::from_secs(2);

fn parse_resolution(s: &str) -> anyhow::Result<(u32, u32)> {
    let parsed = s
        .split_once('x')
        .and_then(|(w, h)| Some((w.trim().parse().ok()?, h.trim().parse().ok()?)));
    match parsed {
        Some((w, h)) if w > 0 && h > 0 => Ok((w, h)),
        _ => bail!("--resolution: expected WIDTHxHEIGHT such as 640x480, got {s:?}"),
    }
}

/// Waits up to `limit` for a device thread's first open; `Err` carries the reason it failed.
fn first_open(
    limit: Duration,
    mut outcome: impl FnMut() -> Option<Result<(), String>>,
) -> Result<(), String> {
    let start = Instant::now();
    while start.elapsed() < limit {
        if let Some(result) = outcome() {
            return result;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    Err(format!("no answer within {} s", limit.as_secs()))
}

/// A device thread's first open: done, failed (with why), or not yet tried.
fn opened_yet(opens: u32, failed: u32, error: Option<String>) -> Option<Result<(), String>> {
    if opens > 0 {
        Some(Ok(()))
    } else if failed > 0 {
        Some(Err(error.unwrap_or_default()))
    } else {
        None
    }
}

impl CameraArgs {
    /// Starts the capture thread and waits for the camera to open; a camera that cannot be
    /// opened is an error.
    pub fn open(&self, retry: Duration) -> anyhow::Result<Capture> {
        let (width, height) = match &self.resolution {
            Some(s) => parse_resolution(s).map(|(w, h)| (Some(w), Some(h)))?,
            None => (None, None),
        };
        let dir = PathBuf::from(&self.camera);
        let is_url = self.camera.contains("://");
        let opener: labyrinth::camera::capture::Opener = if is_url {
            if !self.camera.starts_with("http://") {
                bail!(
                    "camera {}: only http:// streams are supported (MJPEG over plain HTTP)",
                    self.camera
                );
            }
            if width.is_some() || self.format.is_some() || self.fps.is_some() {
                bail!("--resolution, --fps and --format are for webcams; a stream sends its own");
            }
            let url = self.camera.clone();
            Box::new(move || {
                HttpCamera::open(&url, HTTP_STALL).map(|c| Box::new(c) as Box<dyn Grab>)
            })
        } else if dir.is_dir() {
            if width.is_some() || self.format.is_some() {
                bail!("--resolution and --format are for webcams, not a folder of frames");
            }
            let (fps, looped) = (self.fps.unwrap_or(50) as f64, self.loop_frames);
            // Fail now, with the reason, rather than retrying a folder that will never work;
            // the thread starts with the folder opened here.
            let mut first = Some(FolderCamera::open(&dir, fps, looped)?);
            Box::new(move || {
                first
                    .take()
                    .map_or_else(|| FolderCamera::open(&dir, fps, looped), Ok)
                    .map(|c| Box::new(c) as Box<dyn Grab>)
                    .map_err(|e| e.to_string())
            })
        } else {
            webcam_opener(self, width, height)?
        };
        let capture = Capture::spawn(opener, retry);
        let opened = first_open(Duration::from_secs(10), || {
            let s = capture.status();
            opened_yet(s.opens, s.failed_opens, s.last_error)
        });
        if let Err(why) = opened {
            bail!("cannot open camera {}: {why}", self.camera);
        }
        Ok(capture)
    }
}

#[cfg(feature = "webcam")]
fn webcam_opener(
    args: &CameraArgs,
    width: Option<u32>,
    height: Option<u32>,
) -> anyhow::Result<labyrinth::camera::capture::Opener> {
    use labyrinth::camera::webcam::{ModeRequest, Webcam, parse_device};
    let index = parse_device(&args.camera).map_err(anyhow::Error::msg)?;
    let request = ModeRequest {
        width,
        height,
        fps: args.fps,
        format: args.format.map(CameraFormat::pixel_format),
    };
    Ok(Box::new(move || {
        let cam = Webcam::open(index, request)?;
        eprintln!("camera /dev/video{index}: {}", cam.mode());
        Ok(Box::new(cam) as Box<dyn Grab>)
    }))
}

#[cfg(not(feature = "webcam"))]
fn webcam_opener(
    args: &CameraArgs,
    _: Option<u32>,
    _: Option<u32>,
) -> anyhow::Result<labyrinth::camera::capture::Opener> {
    bail!(
        "camera {}: not a folder, and this labyrinth was built without the `webcam` feature",
        args.camera
    )
}

/// The servo controller's port.
#[derive(Args, Debug, Clone)]
pub struct ServoArgs {
    /// Serial port of the servo controller (/dev/ttyACM0), or `none` for a dry run that shows
    /// the commands without sending them.
    #[arg(long, value_name = "PORT")]
    pub servo: String,
    #[arg(long, value_enum, default_value_t = Protocol::Maestro)]
    pub protocol: Protocol,
    /// Baud rate (the Maestro's USB port ignores it).
    #[arg(long, default_value_t = 115_200)]
    pub baud: u32,
}

impl ServoArgs {
    /// Starts the servo thread, which commands neutral as soon as the port is open, and waits for
    /// that; `None` for `--servo none`.
    pub fn open(
        &self,
        calibration: Calibration,
        retry: Duration,
    ) -> anyhow::Result<Option<ServoLink>> {
        if self.servo == "none" {
            return Ok(None);
        }
        let (path, baud) = (self.servo.clone(), self.baud);
        // An Arduino boots for about 2 s after the reset that opening the port causes.
        let timeout = match self.protocol {
            Protocol::Arduino => Duration::from_secs(3),
            Protocol::Maestro | Protocol::Ssc32 => Duration::from_millis(200),
        };
        let opener = Box::new(move || {
            serialport::new(&path, baud)
                .timeout(timeout)
                .open_native()
                .map(|p| Box::new(p) as Box<dyn Port>)
                .map_err(std::io::Error::from)
        });
        let link = ServoLink::spawn(opener, self.protocol, calibration, retry);
        let opened = first_open(Duration::from_secs(10), || {
            let s = link.status();
            opened_yet(s.opens, s.failed_opens, s.last_error)
        });
        if let Err(why) = opened {
            bail!("cannot open the servo controller on {}: {why}", self.servo);
        }
        Ok(Some(link))
    }
}

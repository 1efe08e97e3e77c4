//! How a USB webcam forms its image, for the synthetic camera: a rolling shutter (each row
//! exposed a readout's share later than the one above), an exposure the ball blurs over, mains
//! flicker integrated per row (banding), a slow drift of the auto exposure and white balance,
//! shot and read noise that depend on the light, and MJPEG compression. The presets name common
//! cameras; their sizes and sources are in docs/vision.md.

use serde::{Deserialize, Serialize};

use super::{Frame, PixelRect};
use crate::rng::SplitMix64;

/// A webcam's timing and image formation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WebcamModel {
    /// Frames per second.
    pub fps: f64,
    /// Exposure of each row, seconds.
    pub exposure_s: f64,
    /// Time from the first row's exposure to the last's, seconds (the rolling shutter).
    pub readout_s: f64,
    /// From the end of the last row's exposure to the frame reaching the application, seconds
    /// (transfer, decoding, the driver's buffer).
    pub latency_s: f64,
    /// Electrons a white pixel collects (the sensor's well at the gain the room's light needs):
    /// shot noise is the square root of the electrons.
    pub white_electrons: f64,
    /// Read noise, electrons.
    pub read_electrons: f64,
    /// MJPEG quality, 1–100.
    pub jpeg_quality: u8,
    /// The light's flicker, Hz (twice the mains frequency), and its depth (share of the mean).
    pub flicker_hz: f64,
    pub flicker_depth: f64,
    /// The auto exposure's and the white balance's slow drift: SD of the brightness and of each
    /// channel's gain, shares, and their correlation time, seconds.
    pub exposure_drift: f64,
    pub white_balance_drift: f64,
    pub drift_time_s: f64,
}

/// Common USB webcams.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::ValueEnum, Serialize, Deserialize)]
pub enum WebcamPreset {
    /// 640×480 MJPEG at 30 fps: the common USB webcam (the realistic board's).
    #[default]
    Vga30,
    /// 640×480 MJPEG at 60 fps.
    Vga60,
}

impl WebcamPreset {
    pub fn model(self) -> WebcamModel {
        let vga30 = WebcamModel {
            fps: 30.0,
            exposure_s: 0.015,
            readout_s: 0.025,
            latency_s: 0.045,
            white_electrons: 2500.0,
            read_electrons: 6.0,
            jpeg_quality: 80,
            flicker_hz: 100.0,
            flicker_depth: 0.3,
            exposure_drift: 0.03,
            white_balance_drift: 0.015,
            drift_time_s: 5.0,
        };
        match self {
            WebcamPreset::Vga30 => vga30,
            WebcamPreset::Vga60 => WebcamModel {
                fps: 60.0,
                exposure_s: 0.008,
                readout_s: 0.014,
                latency_s: 0.030,
                white_electrons: 1500.0,
                ..vga30
            },
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            WebcamPreset::Vga30 => "vga30",
            WebcamPreset::Vga60 => "vga60",
        }
    }
}

impl WebcamModel {
    /// Every size finite and in range.
    pub fn check(&self) -> Result<(), String> {
        let positive = [("fps", self.fps), ("white_electrons", self.white_electrons)];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be positive, got {v}"));
            }
        }
        let non_negative = [
            ("exposure_s", self.exposure_s),
            ("readout_s", self.readout_s),
            ("latency_s", self.latency_s),
            ("read_electrons", self.read_electrons),
            ("flicker_hz", self.flicker_hz),
            ("flicker_depth", self.flicker_depth),
            ("exposure_drift", self.exposure_drift),
            ("white_balance_drift", self.white_balance_drift),
            ("drift_time_s", self.drift_time_s),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be finite and non-negative, got {v}"));
            }
        }
        // Rows expose while others read out: only the readout and each exposure fit a frame.
        if self.readout_s.max(self.exposure_s) > 1.0 / self.fps + 1e-9 {
            return Err("exposure_s and readout_s must each fit in a frame".into());
        }
        if !(1..=100).contains(&self.jpeg_quality) {
            return Err(format!(
                "jpeg_quality must be 1 to 100, got {}",
                self.jpeg_quality
            ));
        }
        Ok(())
    }

    /// Row `row` of `rows`: when its exposure starts, seconds after the first row's.
    pub fn row_start_s(&self, row: usize, rows: usize) -> f64 {
        self.readout_s * row as f64 / (rows.max(2) - 1) as f64
    }
}

/// Gaussian values the noise draws from, per frame at a random offset.
const NOISE_LEN: usize = 1 << 18;

/// A webcam's image formation over a session: its drifting exposure and white balance.
#[derive(Clone)]
pub struct ImageFormation {
    model: WebcamModel,
    rng: SplitMix64,
    noise: Vec<f32>,
    /// The drift now: brightness, and each channel's gain, as shares off 1.
    brightness: f64,
    balance: [f64; 3],
}

impl ImageFormation {
    pub fn new(model: WebcamModel, seed: u64) -> ImageFormation {
        let mut rng = SplitMix64::new(seed ^ 0x3ebc_a400);
        let noise = (0..NOISE_LEN).map(|_| rng.gauss() as f32).collect();
        let brightness = model.exposure_drift * rng.gauss();
        let balance = [0; 3].map(|_| model.white_balance_drift * rng.gauss());
        ImageFormation {
            model,
            rng,
            noise,
            brightness,
            balance,
        }
    }

    pub fn model(&self) -> &WebcamModel {
        &self.model
    }

    /// Forms `frame` (rendered clean, at the light's mean) as the webcam delivers it, its first
    /// row's exposure starting at `start_s` (the light's clock): flicker per row, the drift,
    /// noise, then the JPEG round trip.
    pub fn form(&mut self, frame: &mut Frame, start_s: f64) {
        let drawn = self.draw();
        let whole = PixelRect::whole(frame.width, frame.height);
        self.apply(&drawn, frame, start_s, whole);
        jpeg_round_trip(frame, self.model.jpeg_quality);
    }

    /// The next frame's drift and the phase of its noise (a frame's draws, whatever of it is
    /// developed).
    pub fn draw(&mut self) -> Formed {
        let m = self.model;
        let phi = (-1.0 / (m.fps * m.drift_time_s.max(1e-9))).exp();
        let drive = (1.0 - phi * phi).sqrt();
        self.brightness = phi * self.brightness + m.exposure_drift * drive * self.rng.gauss();
        for b in &mut self.balance {
            *b = phi * *b + m.white_balance_drift * drive * self.rng.gauss();
        }
        Formed {
            brightness: self.brightness,
            balance: self.balance,
            offset: (self.rng.next_u64() % NOISE_LEN as u64) as usize,
        }
    }

    /// Flicker, drift and noise as `drawn` says over `rect` of `frame` (before the JPEG round
    /// trip); any rect gives the pixels the whole frame has there.
    pub fn apply(&self, drawn: &Formed, frame: &mut Frame, start_s: f64, rect: PixelRect) {
        let m = self.model;
        let (w, h) = (frame.width as usize, frame.height as usize);
        let scale = 255.0 / m.white_electrons;
        let (x0, x1) = (rect.x0 as usize * 3, rect.x1 as usize * 3);
        for row in rect.y0 as usize..rect.y1 as usize {
            let light = (1.0 + drawn.brightness) * self.flicker(start_s + m.row_start_s(row, h));
            let gains = drawn.balance.map(|b| (light * (1.0 + b)) as f32);
            let base = row * w * 3;
            for (i, v) in frame.rgb[base + x0..base + x1].iter_mut().enumerate() {
                let i = i + x0;
                let signal = *v as f32 * gains[i % 3];
                let electrons = signal.max(0.0) / scale as f32;
                let sigma = (electrons + (m.read_electrons * m.read_electrons) as f32).sqrt();
                let n = self.noise[(drawn.offset + (base + i) * 7) % NOISE_LEN];
                // Rounded as `round` does for the non-negative values kept (libm's is slow).
                *v = (signal + sigma * scale as f32 * n + 0.5).clamp(0.0, 255.0) as u8;
            }
        }
    }

    /// The light's mean over a row's exposure from `start_s`: 1 + depth · mean of the cosine.
    fn flicker(&self, start_s: f64) -> f64 {
        let m = &self.model;
        if m.flicker_depth == 0.0 || m.flicker_hz == 0.0 {
            return 1.0;
        }
        let w = std::f64::consts::TAU * m.flicker_hz;
        let mean = if m.exposure_s > 0.0 {
            ((w * (start_s + m.exposure_s)).sin() - (w * start_s).sin()) / (w * m.exposure_s)
        } else {
            (w * start_s).cos()
        };
        1.0 + m.flicker_depth * mean
    }
}

/// One frame's draws of the image formation.
#[derive(Debug, Clone, Copy)]
pub struct Formed {
    brightness: f64,
    balance: [f64; 3],
    offset: usize,
}

/// Compresses `frame` to JPEG at `quality` and decodes it again, as an MJPEG webcam's frames
/// reach the application (kept as it was if either step fails, which a frame of our own size
/// never does).
pub fn jpeg_round_trip(frame: &mut Frame, quality: u8) {
    let mut bytes = Vec::new();
    let encoder = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, quality);
    let encoded = image::ImageEncoder::write_image(
        encoder,
        &frame.rgb,
        frame.width,
        frame.height,
        image::ExtendedColorType::Rgb8,
    );
    if encoded.is_err() {
        return;
    }
    if let Ok(decoded) = image::load_from_memory_with_format(&bytes, image::ImageFormat::Jpeg) {
        let rgb = decoded.to_rgb8();
        if rgb.width() == frame.width && rgb.height() == frame.height {
            frame.rgb = rgb.into_raw();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grey(level: u8) -> Frame {
        let mut f = Frame::new(64, 48, 0.0);
        f.rgb.fill(level);
        f
    }

    fn row_mean(f: &Frame, row: usize) -> f64 {
        let w = f.width as usize * 3;
        f.rgb[row * w..(row + 1) * w]
            .iter()
            .map(|&v| v as f64)
            .sum::<f64>()
            / w as f64
    }

    #[test]
    fn noise_grows_with_the_light_as_shot_noise_does() {
        let model = WebcamModel {
            flicker_depth: 0.0,
            exposure_drift: 0.0,
            white_balance_drift: 0.0,
            jpeg_quality: 100,
            ..WebcamPreset::Vga30.model()
        };
        let sd = |level: u8| {
            let mut formation = ImageFormation::new(model, 1);
            let mut f = grey(level);
            formation.form(&mut f, 0.0);
            let mean = f.rgb.iter().map(|&v| v as f64).sum::<f64>() / f.rgb.len() as f64;
            (f.rgb
                .iter()
                .map(|&v| (v as f64 - mean).powi(2))
                .sum::<f64>()
                / f.rgb.len() as f64)
                .sqrt()
        };
        let (dark, bright) = (sd(30), sd(200));
        // Shot noise: σ ∝ √signal, so about √(200/30) ≈ 2.6 times more in the bright frame
        // (JPEG at 100 smooths a little of both).
        assert!(bright > 1.8 * dark, "dark {dark}, bright {bright}");
        let expected =
            (200.0 / 255.0 * model.white_electrons).sqrt() * 255.0 / model.white_electrons;
        assert!(
            (bright - expected).abs() < 0.35 * expected,
            "{bright} vs {expected}"
        );
    }

    #[test]
    fn flicker_bands_the_rows_and_a_whole_period_of_exposure_does_not() {
        let quiet = WebcamModel {
            exposure_drift: 0.0,
            white_balance_drift: 0.0,
            read_electrons: 0.0,
            white_electrons: 1e9,
            jpeg_quality: 100,
            ..WebcamPreset::Vga30.model()
        };
        let spread = |model: WebcamModel| {
            let mut formation = ImageFormation::new(model, 2);
            let mut f = grey(128);
            formation.form(&mut f, 0.0);
            let rows: Vec<f64> = (0..48).map(|r| row_mean(&f, r)).collect();
            let (lo, hi) = rows
                .iter()
                .fold((f64::MAX, f64::MIN), |(l, h), v| (l.min(*v), h.max(*v)));
            hi - lo
        };
        // 15 ms of exposure under 100 Hz flicker: bands across the 25 ms readout.
        assert!(spread(quiet) > 5.0, "{}", spread(quiet));
        // 10 ms, one whole period: every row sees the same light.
        let whole = WebcamModel {
            exposure_s: 0.01,
            ..quiet
        };
        assert!(spread(whole) < 1.5, "{}", spread(whole));
    }

    #[test]
    fn the_jpeg_round_trip_leaves_blocks_on_a_sharp_edge() {
        let mut f = Frame::new(64, 48, 0.0);
        for (i, px) in f.rgb.chunks_mut(3).enumerate() {
            let x = i % 64;
            px.fill(if x < 29 { 40 } else { 220 });
        }
        let before = f.clone();
        jpeg_round_trip(&mut f, 60);
        assert_eq!((f.width, f.height, f.rgb.len()), (64, 48, before.rgb.len()));
        // Ringing beside the edge; far from it the flat grey survives.
        let changed = f
            .rgb
            .iter()
            .zip(&before.rgb)
            .filter(|(a, b)| a.abs_diff(**b) > 3)
            .count();
        assert!(changed > 0, "JPEG changed nothing");
        assert!(f.rgb[3 * 2].abs_diff(40) <= 3, "{}", f.rgb[6]);
    }

    #[test]
    fn presets_are_valid_and_fit_their_frames() {
        for p in [WebcamPreset::Vga30, WebcamPreset::Vga60] {
            p.model().check().unwrap();
        }
        let bad = WebcamModel {
            readout_s: 0.04,
            ..WebcamPreset::Vga30.model()
        };
        assert!(bad.check().is_err());
    }
}

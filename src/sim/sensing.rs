//! Simulated sensing for runs without vision: the true ball position with Gaussian noise (white,
//! plus on the realistic board a constant and a part correlated in time, as the vision
//! pipeline's error is), misses and false detections, deterministic per seed. One measurement a
//! tick a latency of whole ticks late, or (the realistic board) a webcam's frames at its own
//! rate and latency with the error the pipeline makes on them (`error_model`).

use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

use super::error_model::{CameraErrorModel, NEAR_WALL_M};
use crate::camera::WebcamPreset;
use crate::level::{BALL_RADIUS_M, WallMap};
use crate::rng::SplitMix64;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SensingConfig {
    /// Standard deviation of the position noise per axis, metres.
    pub noise_sigma: f64,
    /// Ticks between a position and its measurement (the truth the estimator's identified
    /// `latency_ticks` is checked against; nothing outside the simulator reads it).
    #[serde(alias = "latency_ticks")]
    pub delay_ticks: usize,
    /// Probability that a tick has no measurement.
    pub dropout: f64,
    pub seed: u64,
    /// Exposure time, seconds: the measured position is the ball's mean over it (0: an
    /// instant).
    #[serde(default)]
    pub exposure_s: f64,
    /// Standard deviation of the slowly varying part of the error per axis, metres: a camera's
    /// error (shading, the highlight, the lens model's residual) changes only as the ball moves
    /// on, so it holds for a few tenths of a second.
    #[serde(default)]
    pub correlated_sigma: f64,
    /// Correlation time of that part, seconds (a first-order process).
    #[serde(default = "default_correlation_s")]
    pub correlation_s: f64,
    /// Time between measurements, seconds: the loop's tick, one camera frame.
    #[serde(default = "default_frame_s")]
    pub frame_s: f64,
    /// A constant error per axis, metres: a calibrated camera's systematic residual (the
    /// ball's shading, the lens model), the same wherever the ball is.
    #[serde(default)]
    pub offset: [f64; 2],
    /// The webcam the sensor stands in for: its frames come at its own rate, exposure,
    /// readout and latency, not one a tick (`None`: one a tick, `delay_ticks` late). The
    /// synthetic camera of `--sensing vision` is this webcam too.
    #[serde(default)]
    pub camera: Option<WebcamPreset>,
    /// Probability that a frame's detection is a false one (somewhere else on the board).
    #[serde(default)]
    pub false_rate: f64,
    /// Beside a wall (within `error_model::NEAR_WALL_M`): the mean error away from it and the
    /// extra SD, metres.
    #[serde(default)]
    pub near_wall_bias: f64,
    #[serde(default)]
    pub near_wall_sigma: f64,
}

fn default_correlation_s() -> f64 {
    0.4
}

fn default_frame_s() -> f64 {
    0.02
}

impl Default for SensingConfig {
    /// The ideal board's camera: about half a millimetre of noise, one frame late, an instant's
    /// exposure.
    fn default() -> Self {
        SensingConfig {
            noise_sigma: 0.0005,
            delay_ticks: 1,
            dropout: 0.0,
            seed: 1,
            exposure_s: 0.0,
            correlated_sigma: 0.0,
            correlation_s: default_correlation_s(),
            frame_s: default_frame_s(),
            offset: [0.0; 2],
            camera: None,
            false_rate: 0.0,
            near_wall_bias: 0.0,
            near_wall_sigma: 0.0,
        }
    }
}

impl SensingConfig {
    /// The realistic board's camera: a `vga30` USB webcam (30 fps MJPEG, its exposure, rolling
    /// shutter and latency: docs/vision.md), with the error this project's vision pipeline makes
    /// on its frames as `labyrinth vision error-model` measured it
    /// (assets/camera/vga30-error.ron).
    pub fn realistic(seed: u64) -> SensingConfig {
        SensingConfig::webcam(
            WebcamPreset::Vga30,
            &CameraErrorModel::builtin(WebcamPreset::Vga30),
            seed,
        )
    }

    /// The webcam `camera` with the pipeline's error `model` on its frames.
    pub fn webcam(camera: WebcamPreset, model: &CameraErrorModel, seed: u64) -> SensingConfig {
        let m = camera.model();
        SensingConfig {
            noise_sigma: model.white_sigma_m,
            correlated_sigma: model.correlated_sigma_m,
            correlation_s: model.correlation_s,
            offset: model.bias_m,
            dropout: model.miss_rate,
            false_rate: model.false_rate,
            near_wall_bias: model.near_wall_bias_m,
            near_wall_sigma: model.near_wall_sigma_m,
            // What the loop waits for a frame, in whole ticks (for reports; the frames' own
            // timing is the webcam's).
            delay_ticks: ((m.latency_s + m.readout_s / 2.0 + m.exposure_s / 2.0)
                / default_frame_s())
            .round() as usize,
            exposure_s: m.exposure_s,
            camera: Some(camera),
            seed,
            ..SensingConfig::default()
        }
    }

    /// This sensor with its measurements `ticks` late instead (`sysid --latency` on the
    /// simulated board).
    pub fn late_by(self, ticks: usize) -> SensingConfig {
        SensingConfig {
            delay_ticks: ticks,
            ..self
        }
    }

    /// The line `sysid` prints beside an identification on the simulated board: the truth it
    /// was not told.
    pub fn latency_truth_line(&self) -> String {
        format!(
            "true latency {} ticks (not told to the identification)",
            self.delay_ticks
        )
    }

    /// The emulated board's camera latency in loop steps of `step_s` (`board-sim`): the one
    /// given, or this sensor's.
    pub fn camera_latency_steps(&self, given_s: Option<f64>, step_s: f64) -> u64 {
        given_s.map_or(self.delay_ticks as u64, |s| (s / step_s).round() as u64)
    }

    /// The mean time, seconds, from the ball's state a measurement shows to the tick (of
    /// `tick_s`) it is used in: the truth that identification's latency is checked against.
    pub fn mean_delay_s(&self, tick_s: f64) -> f64 {
        match self.camera {
            // The middle row's exposure's middle, the latency, then the wait for the next tick.
            Some(c) => {
                let m = c.model();
                m.readout_s / 2.0 + m.exposure_s / 2.0 + m.latency_s + tick_s / 2.0
            }
            None => self.delay_ticks as f64 * tick_s + self.exposure_s / 2.0,
        }
    }
}

/// Turns true positions into measurements.
#[derive(Debug, Clone)]
pub struct SimSensor {
    config: SensingConfig,
    rng: SplitMix64,
    pipeline: VecDeque<Option<[f64; 2]>>,
    /// The slowly varying part of the error now, per axis.
    correlated: [f64; 2],
    /// The board's ball placement the measurements in flight belong to.
    placement: u64,
    /// With a webcam: its clock, its next frame's end, and the frames in flight with when
    /// each arrives.
    webcam: Option<WebcamClock>,
    walls: Option<WallMap>,
}

/// The board's surface size and the nearest wall's room and direction away from it.
type Surroundings = ([f64; 2], (f64, [f64; 2]));

#[derive(Debug, Clone)]
struct WebcamClock {
    clock_s: f64,
    next_end_s: f64,
    in_flight: VecDeque<(Option<[f64; 2]>, f64)>,
}

impl SimSensor {
    pub fn new(config: SensingConfig) -> SimSensor {
        let mut rng = SplitMix64::new(config.seed);
        // The slow part starts where it would be at any time, not at zero.
        let correlated = if config.correlated_sigma > 0.0 {
            [0; 2].map(|_| config.correlated_sigma * rng.gauss())
        } else {
            [0.0; 2]
        };
        let webcam = config.camera.map(|c| WebcamClock {
            clock_s: -config.frame_s,
            next_end_s: rng.u01() / c.model().fps,
            in_flight: VecDeque::new(),
        });
        SimSensor {
            rng,
            pipeline: VecDeque::new(),
            correlated,
            placement: 0,
            webcam,
            walls: None,
            config,
        }
    }

    pub fn config(&self) -> &SensingConfig {
        &self.config
    }

    /// Feeds this tick's truth (`None`: no ball to see) and returns this tick's measurement.
    pub fn measure(&mut self, truth: Option<[f64; 2]>) -> Option<[f64; 2]> {
        let seen = self.corrupt(truth, self.config.frame_s, None);
        self.pipeline.push_back(seen);
        if self.pipeline.len() > self.config.delay_ticks {
            self.pipeline.pop_front().flatten()
        } else {
            None
        }
    }

    /// One frame's measurement of `truth`, `frame_s` after the last: the noise, its slow part,
    /// the constant, a miss or a false detection (anywhere on `board`, a surface's size) and
    /// the bias beside a wall (`wall`: the room to it and the direction away).
    fn corrupt(
        &mut self,
        truth: Option<[f64; 2]>,
        frame_s: f64,
        board: Option<Surroundings>,
    ) -> Option<[f64; 2]> {
        // Draw every tick's random numbers whatever happens, so runs stay comparable.
        let (nx, ny, drop) = (self.rng.gauss(), self.rng.gauss(), self.rng.u01());
        let mut sigma = self.config.noise_sigma;
        if self.config.correlated_sigma > 0.0 {
            // First order, stationary at correlated_sigma.
            let phi = (-frame_s / self.config.correlation_s.max(1e-9)).exp();
            let drive = self.config.correlated_sigma * (1.0 - phi * phi).sqrt();
            for c in &mut self.correlated {
                *c = phi * *c + drive * self.rng.gauss();
            }
        }
        let [cx, cy] = self.correlated;
        let [mut ox, mut oy] = self.config.offset;
        let truth = truth.filter(|_| drop >= self.config.dropout)?;
        if let Some((surface, (room, away))) = board {
            if self.config.false_rate > 0.0 && self.rng.u01() < self.config.false_rate {
                return Some([surface[0] * self.rng.u01(), surface[1] * self.rng.u01()]);
            }
            if room < NEAR_WALL_M {
                ox += self.config.near_wall_bias * away[0];
                oy += self.config.near_wall_bias * away[1];
                sigma = sigma.hypot(self.config.near_wall_sigma);
            }
        }
        Some([
            truth[0] + ox + sigma * nx + cx,
            truth[1] + oy + sigma * ny + cy,
        ])
    }

    /// Looks at `board` this tick: the ball (its mean over the exposure) unless it fell, and
    /// returns this tick's measurement. Measurements in flight from before the ball was last
    /// put somewhere are dropped ([`BoardSim::placement`](crate::sim::BoardSim::placement)).
    /// With a webcam, its frames come at its own rate, each showing the ball over the middle
    /// row's exposure, and this tick's measurement is the newest that has arrived.
    pub fn observe(&mut self, board: &crate::sim::BoardSim) -> Option<[f64; 2]> {
        if board.placement() != self.placement {
            self.placement = board.placement();
            self.pipeline.clear();
            if let Some(w) = &mut self.webcam {
                w.in_flight.clear();
            }
        }
        let seen = board.status() != crate::sim::RunStatus::Lost;
        let Some(camera) = self.config.camera else {
            let exposure = self.config.exposure_s;
            let truth = seen.then(|| {
                if exposure > 0.0 {
                    board.mean_position(exposure)
                } else {
                    board.ball().position
                }
            });
            return self.measure(truth);
        };
        let m = camera.model();
        let surface = board.level().surface;
        if self.walls.is_none() {
            self.walls = Some(WallMap::for_level(board.level(), BALL_RADIUS_M));
        }
        let mut webcam = self.webcam.take()?;
        webcam.clock_s += self.config.frame_s;
        while webcam.next_end_s <= webcam.clock_s + 1e-9 {
            let path = board.ball_path(webcam.clock_s - webcam.next_end_s);
            let end_ago = m.readout_s / 2.0;
            let n = 6;
            let truth = seen.then(|| {
                let sum = (0..n).fold([0.0; 2], |s, i| {
                    let p = path.at(end_ago + m.exposure_s * (i as f64 + 0.5) / n as f64);
                    [s[0] + p[0], s[1] + p[1]]
                });
                [sum[0] / n as f64, sum[1] / n as f64]
            });
            let wall = truth
                .zip(self.walls.as_ref())
                .map_or((f64::INFINITY, [0.0; 2]), |(p, w)| w.room(p));
            let measured = self.corrupt(truth, 1.0 / m.fps, Some((surface, wall)));
            webcam
                .in_flight
                .push_back((measured, webcam.next_end_s + m.latency_s));
            webcam.next_end_s += 1.0 / m.fps;
        }
        let mut latest = None;
        while let Some((_, arrives)) = webcam.in_flight.front() {
            if *arrives > webcam.clock_s + 1e-9 {
                break;
            }
            latest = webcam.in_flight.pop_front().map(|(z, _)| z);
        }
        self.webcam = Some(webcam);
        latest.flatten()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latency_noise_and_dropouts() {
        let mut s = SimSensor::new(SensingConfig {
            noise_sigma: 0.0,
            delay_ticks: 2,
            dropout: 0.0,
            seed: 3,
            ..SensingConfig::default()
        });
        assert_eq!(s.measure(Some([1.0, 0.0])), None);
        assert_eq!(s.measure(Some([2.0, 0.0])), None);
        assert_eq!(s.measure(Some([3.0, 0.0])), Some([1.0, 0.0]));
        let mut s = SimSensor::new(SensingConfig {
            noise_sigma: 0.001,
            delay_ticks: 0,
            dropout: 0.3,
            seed: 3,
            ..SensingConfig::default()
        });
        let got: Vec<_> = (0..10_000).map(|_| s.measure(Some([0.0, 0.0]))).collect();
        let seen: Vec<[f64; 2]> = got.iter().flatten().copied().collect();
        let rate = seen.len() as f64 / got.len() as f64;
        assert!((rate - 0.7).abs() < 0.02, "{rate}");
        let sd = (seen.iter().map(|p| p[0] * p[0]).sum::<f64>() / seen.len() as f64).sqrt();
        assert!((sd - 0.001).abs() < 0.00005, "{sd}");
    }

    #[test]
    fn the_correlated_error_has_its_size_and_correlation_time() {
        let config = SensingConfig {
            noise_sigma: 0.0,
            correlated_sigma: 0.001,
            correlation_s: 0.4,
            delay_ticks: 0,
            ..SensingConfig::default()
        };
        let mut s = SimSensor::new(config);
        let e: Vec<f64> = (0..200_000)
            .map(|_| s.measure(Some([0.0, 0.0])).unwrap()[0])
            .collect();
        let var = e.iter().map(|x| x * x).sum::<f64>() / e.len() as f64;
        assert!((var.sqrt() - 0.001).abs() < 0.0001, "sd {}", var.sqrt());
        // 20 frames of 20 ms are 0.4 s, one correlation time: e^-1.
        let lag = 20;
        let cov = e.iter().zip(&e[lag..]).map(|(a, b)| a * b).sum::<f64>() / (e.len() - lag) as f64;
        let rho = cov / var;
        assert!(
            (rho - (-1.0f64).exp()).abs() < 0.05,
            "autocorrelation {rho}"
        );
    }

    #[test]
    fn the_constant_error_shifts_every_measurement() {
        let mut s = SimSensor::new(SensingConfig {
            noise_sigma: 0.0,
            delay_ticks: 0,
            offset: [-0.001, 0.002],
            ..SensingConfig::default()
        });
        assert_eq!(s.measure(Some([0.1, 0.2])), Some([0.099, 0.202]));
        assert_eq!(s.measure(None), None);
    }

    #[test]
    fn measurements_in_flight_are_dropped_when_the_ball_is_put_elsewhere() {
        let level = crate::level::find_level("flat-sine").unwrap();
        let mut board =
            crate::sim::BoardSim::new(&level, crate::sim::SimConfig::default()).unwrap();
        let mut s = SimSensor::new(SensingConfig {
            noise_sigma: 0.0,
            delay_ticks: 2,
            dropout: 0.0,
            seed: 3,
            ..SensingConfig::default()
        });
        board.place_ball([0.05, 0.05], [0.0, 0.0]);
        for _ in 0..3 {
            s.observe(&board);
        }
        let seen = s.observe(&board).expect("a measurement after the latency");
        assert!((seen[0] - 0.05).abs() < 1e-3, "{seen:?}");
        board.place_ball([0.2, 0.15], [0.0, 0.0]);
        // The two in flight showed the old place: the first two after the move show nothing.
        assert_eq!(s.observe(&board), None);
        assert_eq!(s.observe(&board), None);
        let seen = s.observe(&board).expect("a measurement after the latency");
        assert!((seen[0] - 0.2).abs() < 1e-3, "{seen:?}");
    }
}

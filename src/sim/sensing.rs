//! Simulated sensing for runs without vision: the true ball position with Gaussian noise (white,
//! plus on the realistic board a constant and a part correlated over about a second, as the
//! vision pipeline's error is), a latency of whole ticks and random dropouts, deterministic per
//! seed.

use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

use crate::rng::SplitMix64;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SensingConfig {
    /// Standard deviation of the position noise per axis, metres.
    pub noise_sigma: f64,
    /// Ticks between a position and its measurement.
    pub latency_ticks: usize,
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
            latency_ticks: 1,
            dropout: 0.0,
            seed: 1,
            exposure_s: 0.0,
            correlated_sigma: 0.0,
            correlation_s: default_correlation_s(),
            frame_s: default_frame_s(),
            offset: [0.0; 2],
        }
    }
}

impl SensingConfig {
    /// A USB webcam at 50 fps: 40 ms from exposure to the application (two ticks at 50 Hz; USB
    /// webcams measure 36–128 ms), a 10 ms exposure over which the ball's position is averaged, and
    /// the error of this project's vision pipeline measured in the loop it stands in for
    /// (docs/simulation.md; docs/tuning.md#sensingconfigrealistic).
    pub fn realistic(seed: u64) -> SensingConfig {
        SensingConfig {
            noise_sigma: 0.000057,
            correlated_sigma: 0.000036,
            correlation_s: 1.2,
            offset: [-0.000017, 0.000057],
            latency_ticks: 2,
            exposure_s: 0.01,
            seed,
            ..SensingConfig::default()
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
        SimSensor {
            rng,
            pipeline: VecDeque::new(),
            correlated,
            placement: 0,
            config,
        }
    }

    pub fn config(&self) -> &SensingConfig {
        &self.config
    }

    /// Feeds this tick's truth (`None`: no ball to see) and returns this tick's measurement.
    pub fn measure(&mut self, truth: Option<[f64; 2]>) -> Option<[f64; 2]> {
        // Draw every tick's random numbers whatever happens, so runs stay comparable.
        let (nx, ny, drop) = (self.rng.gauss(), self.rng.gauss(), self.rng.u01());
        let sigma = self.config.noise_sigma;
        if self.config.correlated_sigma > 0.0 {
            // First order, stationary at correlated_sigma.
            let phi = (-self.config.frame_s / self.config.correlation_s.max(1e-9)).exp();
            let drive = self.config.correlated_sigma * (1.0 - phi * phi).sqrt();
            for c in &mut self.correlated {
                *c = phi * *c + drive * self.rng.gauss();
            }
        }
        let [cx, cy] = self.correlated;
        let [ox, oy] = self.config.offset;
        let seen = truth
            .filter(|_| drop >= self.config.dropout)
            .map(|p| [p[0] + ox + sigma * nx + cx, p[1] + oy + sigma * ny + cy]);
        self.pipeline.push_back(seen);
        if self.pipeline.len() > self.config.latency_ticks {
            self.pipeline.pop_front().flatten()
        } else {
            None
        }
    }

    /// Looks at `board` this tick: the ball (its mean over the exposure) unless it fell, and
    /// returns this tick's measurement. Measurements in flight from before the ball was last
    /// put somewhere are dropped ([`BoardSim::placement`](crate::sim::BoardSim::placement)).
    pub fn observe(&mut self, board: &crate::sim::BoardSim) -> Option<[f64; 2]> {
        if board.placement() != self.placement {
            self.placement = board.placement();
            self.pipeline.clear();
        }
        let exposure = self.config.exposure_s;
        let truth = (board.status() != crate::sim::RunStatus::Lost).then(|| {
            if exposure > 0.0 {
                board.mean_position(exposure)
            } else {
                board.ball().position
            }
        });
        self.measure(truth)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn latency_noise_and_dropouts() {
        let mut s = SimSensor::new(SensingConfig {
            noise_sigma: 0.0,
            latency_ticks: 2,
            dropout: 0.0,
            seed: 3,
            ..SensingConfig::default()
        });
        assert_eq!(s.measure(Some([1.0, 0.0])), None);
        assert_eq!(s.measure(Some([2.0, 0.0])), None);
        assert_eq!(s.measure(Some([3.0, 0.0])), Some([1.0, 0.0]));
        let mut s = SimSensor::new(SensingConfig {
            noise_sigma: 0.001,
            latency_ticks: 0,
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
            latency_ticks: 0,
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
            latency_ticks: 0,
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
            latency_ticks: 2,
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

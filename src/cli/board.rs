//! The flags every simulating command shares: which board (`--board`), and the estimator's
//! model (identified on that board unless `--model FILE` names one).

use std::path::PathBuf;

use clap::Args;
use labyrinth::estimation::EstimatorModel;
use labyrinth::estimation::excitation::{Excitation, describe, plate_of};
use labyrinth::eval::protocol::LoadedProtocol;
use labyrinth::level::Level;
use labyrinth::runs::SensingMode;
use labyrinth::sim::excitation::{BoardSensor, identify_board_through};
use labyrinth::sim::{BoardKind, CameraSensor, SensingConfig, SimConfig, SimSensor};

#[derive(Args, Debug, Clone)]
pub struct BoardArgs {
    /// The simulated board: `realistic` (servo deadband, backlash and pulse frame, a tilt
    /// offset, an uneven surface with dusty patches, lively walls, a webcam's latency and
    /// exposure; drawn from the seed) or `ideal` (the exact model).
    #[arg(long, value_enum, default_value_t = BoardKind::Realistic)]
    pub board: BoardKind,
}

impl BoardArgs {
    pub fn sim(&self, seed: u64, level: &Level) -> SimConfig {
        self.board.sim(seed, level)
    }

    pub fn sensing(&self, seed: u64) -> SensingConfig {
        self.board.sensing(seed)
    }
}

#[derive(Args, Debug, Clone)]
pub struct ModelArgs {
    /// Estimator model written by `labyrinth sysid` (default: identified on the board first,
    /// from an excitation run of its own).
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
}

impl ModelArgs {
    /// The estimator's model and the line that says where it came from, from the built-in
    /// protocol's excitation. Identified through the sensing the session will run with: with
    /// vision, the measurement noise is the pipeline's own, whatever the simulated sensor assumes.
    pub fn estimator(
        &self,
        board: &BoardArgs,
        level: &Level,
        seed: u64,
        sensing: SensingMode,
    ) -> anyhow::Result<(EstimatorModel, String)> {
        let seconds = LoadedProtocol::built_in().protocol.identification_s;
        self.estimator_for(board, level, seed, sensing, seconds)
    }

    /// [`ModelArgs::estimator`] from an excitation of `seconds`.
    pub fn estimator_for(
        &self,
        board: &BoardArgs,
        level: &Level,
        seed: u64,
        sensing: SensingMode,
        seconds: f64,
    ) -> anyhow::Result<(EstimatorModel, String)> {
        if let Some(path) = &self.model {
            let model = EstimatorModel::load(path)?;
            return Ok((model, format!("estimator: from {}", path.display())));
        }
        // Its own seed: the excitation's noise is not the session's.
        let id_seed = seed.wrapping_add(0x1d_0000);
        // On the board as it is without the level's perturbations: they are the change the
        // controller must meet, not part of the servos a person would identify.
        let sim = SimConfig {
            perturbations: Some(Vec::new()),
            ..board.sim(seed, level)
        };
        let sensing_config = board.sensing(id_seed);
        let mut sensor: Box<dyn BoardSensor> = match sensing {
            SensingMode::Sim => Box::new(SimSensor::new(sensing_config)),
            SensingMode::Vision => {
                Box::new(CameraSensor::calibrated(&plate_of(level), &sensing_config)?)
            }
        };
        let excitation = Excitation {
            loop_hz: 50.0,
            seconds,
            seed: id_seed,
        };
        let model = identify_board_through(level, sim, sensor.as_mut(), excitation)?;
        let line = describe(&model);
        Ok((model, line))
    }
}

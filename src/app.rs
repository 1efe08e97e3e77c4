//! Every app of the loop is built here, from where it runs (stepped headless, real time
//! headless, or a window) × the board it drives (the simulated board with simulated or vision
//! sensing, or the real board) × what plays. A board adds only its Sense and Actuate (and the
//! real board its safety); the stages between are the same on every board.

use std::time::Duration;

use bevy::app::PluginsState;
use bevy::ecs::schedule::{ScheduleLabel, SingleThreadedExecutor};
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;

use crate::control::exploration::LEARNER_EXPLORATION;
use crate::control::{
    ControlPlugin, ControlSetup, HoleHandover, LearnerConfig, LqrError, PidGains, Policy, Teacher,
    Traditional,
};
use crate::estimation::identify::ExcitePlugin;
use crate::estimation::{EstimatePlugin, EstimatorModel};
use crate::learning::LearningPlugin;
use crate::level::{ActiveLevel, Level};
use crate::planning::{PlannerConfig, PlanningPlugin};
use crate::runs::{RunRules, RunsPlugin, SensingMode};
use crate::schedule::{LoopConfig, LoopPlugin, LoopSystems};
use crate::sim::{
    BoardSim, SensingConfig, SimConfig, SimError, SimPlugin, SimSensor, VisionPlugin,
};

/// Where the loop runs.
pub enum Shell {
    /// Headless, stepped with [`StepTicks::step_ticks`] as fast as the CPU allows (wall time is
    /// never consulted).
    Stepped(LoopConfig),
    /// Headless in real time, until Ctrl-C or `AppExit`.
    RealTime,
    /// A window with egui (feature `render`), in real time.
    #[cfg(feature = "render")]
    Window { title: String, size: (u32, u32) },
}

/// The board the loop drives: only its Sense and Actuate differ.
pub enum BoardSetup {
    /// The simulated board, measured by its sensor or seen by the synthetic camera.
    Simulated {
        sim: SimConfig,
        sensing: SensingConfig,
        mode: SensingMode,
    },
    /// The real board: webcam in, servos out (`servos: None`: a dry run).
    #[cfg(feature = "servo")]
    Real {
        config: crate::hardware::HardwareConfig,
        capture: crate::camera::Capture,
        servos: Option<crate::hardware::ServoLink>,
    },
}

/// What plays and how, the same on every board: the planner, the traditional controller and
/// its gains, who plays beside it, a teacher for the first runs, the learner's exploration, and
/// the run protocol's rules.
#[derive(Debug, Clone)]
pub struct PlayConfig {
    pub planner: PlannerConfig,
    pub gains: PidGains,
    pub traditional: Traditional,
    pub policy: Policy,
    /// A scripted teacher that plays the first runs instead of the PID and the learner.
    pub teacher: Option<Teacher>,
    /// Exploration added to the learner's commands, radians (see `control::exploration`).
    pub exploration: f64,
    pub rules: RunRules,
    /// Where near a hole the traditional controller takes over from the learner.
    pub hole: HoleHandover,
}

impl Default for PlayConfig {
    fn default() -> Self {
        PlayConfig {
            planner: PlannerConfig::default(),
            gains: PidGains::default(),
            traditional: Traditional::Pid,
            policy: Policy::default(),
            teacher: None,
            exploration: LEARNER_EXPLORATION,
            rules: RunRules::default(),
            hole: HoleHandover::default(),
        }
    }
}

/// Why a loop could not be built.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    #[error(transparent)]
    Board(#[from] SimError),
    #[error("calibrating the synthetic camera: {0}")]
    Camera(#[from] crate::vision::calibration::CalibrationError),
    #[error("designing the LQR on the estimator's model: {0}")]
    Lqr(#[from] LqrError),
}

/// The loop on `level`: `board` sensed and actuated, estimated with `model`, played as `play`
/// says, in `shell`. Stepped apps are stepped with [`StepTicks`]; the others run with `run()`.
pub fn build_loop(
    shell: Shell,
    level: &Level,
    board: BoardSetup,
    model: EstimatorModel,
    play: PlayConfig,
) -> Result<App, BuildError> {
    let mut app = board_app(shell, level, board)?;
    let period_s = app.world().resource::<LoopConfig>().period_s();
    let lqr = play
        .traditional
        .design(&model.outer, &model.inner, period_s)?;
    app.add_plugins(EstimatePlugin { model })
        .add_plugins(PlanningPlugin {
            config: play.planner,
        })
        .add_plugins(ControlPlugin(ControlSetup {
            gains: play.gains,
            lqr,
            paper_pid: match play.traditional {
                Traditional::PaperPid(gains) => Some(gains),
                _ => None,
            },
            signs: play.policy.signs(),
            teacher: play.teacher,
            exploration: play.exploration,
            exploration_hold_ticks: play
                .policy
                .learner()
                .map_or(LearnerConfig::default(), |l| l.config)
                .horizon_ticks as u32,
            hole: play.hole,
        }))
        .add_plugins(LearningPlugin {
            learner: play.policy.into_learner(),
        })
        .add_plugins(RunsPlugin { rules: play.rules });
    Ok(app)
}

/// The loop on `level` with the excitation playing `board` in the controllers' place and no
/// run protocol: what `labyrinth sysid` runs, stepped on the simulated board (where the ball
/// that left the plate is put back at its centre, as a person would) or in real time on the
/// real one.
pub fn build_excitation(
    shell: Shell,
    level: &Level,
    board: BoardSetup,
    excite: ExcitePlugin,
) -> Result<App, BuildError> {
    let simulated = matches!(board, BoardSetup::Simulated { .. });
    let mut app = board_app(shell, level, board)?;
    app.add_plugins(EstimatePlugin {
        model: EstimatorModel::nominal_hobby_servo(),
    })
    .add_plugins(excite);
    if simulated {
        app.add_systems(
            FixedUpdate,
            crate::sim::put_back_at_centre.in_set(LoopSystems::Score),
        );
    }
    Ok(app)
}

/// The loop's stages in `shell` on `level`, with only `board`'s Sense and Actuate on them:
/// what every app of the loop starts from.
pub fn board_app(shell: Shell, level: &Level, board: BoardSetup) -> Result<App, BuildError> {
    let mut app = shell_app(shell);
    app.insert_resource(ActiveLevel(level.clone()));
    add_board(&mut app, level, board)?;
    Ok(app)
}

/// The board's Sense and Actuate.
fn add_board(app: &mut App, level: &Level, board: BoardSetup) -> Result<(), BuildError> {
    match board {
        BoardSetup::Simulated { sim, sensing, mode } => {
            let board = BoardSim::new(level, sim)?;
            match mode {
                SensingMode::Sim => {
                    app.add_plugins(SimPlugin::new(board, Some(SimSensor::new(sensing))));
                }
                SensingMode::Vision => {
                    app.add_plugins(SimPlugin::new(board, None))
                        .add_plugins(VisionPlugin::calibrated(&sensing)?);
                }
            }
        }
        #[cfg(feature = "servo")]
        BoardSetup::Real {
            config,
            capture,
            servos,
        } => {
            app.add_plugins(crate::hardware::HardwarePlugin::new(
                capture,
                servos,
                config.clone(),
            ))
            .add_plugins(crate::vision::PerceivePlugin {
                vision: config.vision,
                surface: level.surface,
                markers: level.markers.clone(),
            });
        }
    }
    Ok(())
}

/// An app with the loop's stages and nothing on them yet, in `shell` (the one place the loop's
/// schedule is set up).
pub fn shell_app(shell: Shell) -> App {
    let config = match &shell {
        Shell::Stepped(config) => *config,
        _ => LoopConfig::default(),
    };
    let mut app = match shell {
        Shell::Stepped(_) => {
            let mut app = App::new();
            app.add_plugins((MinimalPlugins, TransformPlugin, LoopPlugin { config }))
                .insert_resource(TimeUpdateStrategy::FixedTimesteps(0));
            app
        }
        Shell::RealTime => {
            let mut app = App::new();
            // The runner wakes twice a loop period; Time<Fixed> decides when a tick is due.
            let wake = Duration::from_secs_f64(config.period_s() / 2.0);
            app.add_plugins((
                MinimalPlugins.set(bevy::app::ScheduleRunnerPlugin::run_loop(wake)),
                bevy::app::TerminalCtrlCHandlerPlugin,
                LoopPlugin { config },
            ));
            app
        }
        #[cfg(feature = "render")]
        Shell::Window { title, size } => {
            let mut app = crate::game::window_app(title, size);
            app.add_plugins(LoopPlugin { config });
            app
        }
    };
    single_threaded_fixed_schedules(&mut app);
    app
}

/// An app without window or renderer, with the loop's stages, ready to be stepped with
/// [`StepTicks::step_ticks`] as fast as the CPU allows (wall time is never consulted).
pub fn headless_app(config: LoopConfig) -> App {
    shell_app(Shell::Stepped(config))
}

/// The loop's systems run one after another anyway; a single-threaded executor for the fixed
/// schedules saves the cost of waking worker threads every tick and keeps runs deterministic.
fn single_threaded_fixed_schedules(app: &mut App) {
    for label in [
        FixedFirst.intern(),
        FixedPreUpdate.intern(),
        FixedUpdate.intern(),
        FixedPostUpdate.intern(),
        FixedLast.intern(),
    ] {
        app.edit_schedule(label, |schedule| {
            schedule.set_executor(SingleThreadedExecutor::new());
        });
    }
}

/// Runs the fixed loop a given number of ticks.
pub trait StepTicks {
    /// Runs exactly `n` ticks of the loop (and one pass of the frame schedules).
    fn step_ticks(&mut self, n: u32);
}

impl StepTicks for App {
    fn step_ticks(&mut self, n: u32) {
        match self.plugins_state() {
            PluginsState::Ready => {
                self.finish();
                self.cleanup();
            }
            PluginsState::Finished => self.cleanup(),
            PluginsState::Adding | PluginsState::Cleaned => {}
        }
        // Bevy's time starts with a zero delta: the first update advances no fixed ticks.
        if self
            .world()
            .resource::<Time<Real>>()
            .first_update()
            .is_none()
        {
            self.insert_resource(TimeUpdateStrategy::FixedTimesteps(0));
            self.update();
        }
        let timestep = self.world().resource::<Time<Fixed>>().timestep();
        let span = (timestep * n).max(Duration::from_millis(250));
        self.world_mut()
            .resource_mut::<Time<Virtual>>()
            .set_max_delta(span);
        self.insert_resource(TimeUpdateStrategy::FixedTimesteps(n));
        self.update();
    }
}

//! Estimation: the paper's Kalman filter on a linear ball + servo model per axis, and the
//! system identification that gives it its parameters. `model`, `kalman`, `sysid` and
//! `optimize` are plain Rust, and so are `sign_bank`, `sign_map` and `excitation` (the signal
//! identification data are recorded under); `plugin` is the Estimate stage; `identify` plays the excitation through the loop on whatever
//! board it drives.

pub mod delay;
pub mod excitation;
pub mod identify;
pub mod kalman;
pub mod model;
pub mod optimize;
pub mod plugin;
pub mod prediction;
pub mod sign_bank;
pub mod sign_map;
pub mod stray;
pub mod sysid;
pub mod sysid_csv;

pub use kalman::{AxisFilter, FilterTuning, MeasurementOutcome};
pub use model::{AxisModel, DiscreteModel, Discretisation, ROLLING_GAIN, State};
pub use plugin::{EstimatePlugin, EstimatorModel, EstimatorSettings};
pub use sign_bank::SignTuning;
pub use sysid::{
    AxisLog, Identified, IdentifiedBoard, SysidError, SysidLog, estimator_from, identify_axis,
    identify_both, prediction_cost,
};

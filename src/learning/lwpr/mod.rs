//! LWPR — Locally Weighted Projection Regression (Vijayakumar, D'Souza & Schaal, 2005).
//!
//! An incremental, local, nonlinear regressor: receptive fields with Gaussian (or bisquare)
//! kernels, each a linear model fitted by incremental partial least squares, with distance
//! metrics learned by penalised leave-one-out gradient descent. This is a port of the reference
//! C library (Klanke & Vijayakumar, v1.2) that reproduces its updates and predictions to 1e-9
//! (tests/lwpr_conformance.rs), with two additions: inputs are checked (a NaN or a wrong length
//! is an error that leaves the model unchanged) and far receptive fields are skipped by exact
//! bounding boxes, so large models stay fast with identical results.
//!
//! ```
//! use labyrinth::learning::lwpr::Lwpr;
//! let mut model = Lwpr::new(1, 1).unwrap();
//! model.params_mut().set("init_D", "20").unwrap();
//! for i in 0..2000 {
//!     let x = (i % 100) as f64 / 100.0;
//!     model.update(&[x], &[(6.0 * x).sin()]).unwrap();
//! }
//! let y = model.predict(&[0.25], 0.001).unwrap()[0];
//! assert!((y - 1.5f64.sin()).abs() < 0.1);
//! ```
//!
//! No Bevy types here: the module can be used (and published) on its own.

// Index loops mirror the reference's algebra (and its order of operations) one to one.
#![allow(clippy::needless_range_loop)]

mod error;
mod io;
mod math;
mod metric;
mod model;
mod params;
mod predict;
mod reach;
mod rf;
pub mod tasks;

pub use error::LwprError;
pub use io::{FORMAT_VERSION, ModelFile};
pub use model::{Lwpr, SubModel};
pub use params::{Kernel, Params};
pub use predict::Prediction;
pub use rf::ReceptiveField;

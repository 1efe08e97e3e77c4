//! Learning: the LWPR regression library (`lwpr`, no Bevy types) and the Learn stage that
//! trains the learners on every tick (`plugin`).

pub mod lwpr;
pub mod plugin;

pub use plugin::{Learning, LearningPlugin};

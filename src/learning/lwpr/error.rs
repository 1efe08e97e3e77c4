//! What can go wrong with an LWPR model.

/// An LWPR error. A failed call leaves the model as it was.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LwprError {
    #[error("{what} has {got} values, the model takes {expected}")]
    WrongLength {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("{what}[{index}] is {value}: inputs and outputs must be finite")]
    NonFinite {
        what: &'static str,
        index: usize,
        value: f64,
    },
    #[error("parameter {name}: {reason}")]
    InvalidParameter { name: String, reason: String },
    #[error("model file: {0}")]
    Format(String),
}

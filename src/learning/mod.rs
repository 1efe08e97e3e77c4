//! Learning: the LWPR regression library and the learners built on it.

pub mod lwpr;

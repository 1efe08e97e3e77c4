//! Control: the controllers of the Control stage. `pid` is the paper's dual PID; the learning
//! controllers (LWPR-2, LWPR-4) come with issue 7's remaining work.

pub mod pid;

pub use pid::{Pid, PidGains};

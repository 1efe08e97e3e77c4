//! Control: the controllers of the Control stage. `pid` is our dual PID, `paper_pid` the paper's; the learning
//! controllers LWPR-2 and LWPR-4 (`learner`) learn from every tick and fall back on the PID;
//! `lqr` is a model-based baseline on the identified model; `decide` picks who acts and the
//! command, `plugin` is its stage; `policy` says who plays.

pub mod decide;
pub mod exploration;
pub mod learner;
pub mod lqr;
pub mod paper_pid;
pub mod pid;
pub mod plugin;
pub mod policy;
pub mod teacher;

pub use decide::{ControlSetup, Controllers, HoleHandover, Tick};
pub use exploration::Exploration;
pub use learner::{Learner, LearnerConfig, Mapping, Support};
pub use lqr::{LqrAxis, LqrError, LqrWeights};
pub use paper_pid::{PaperPid, PaperPidGains};
pub use pid::{Pid, PidGains};
pub use plugin::{ChooseControl, ControlPlugin};
pub use policy::{ControllerKind, Policy, PolicyError, Signs, Traditional};
pub use teacher::{Teacher, TeacherKind, TeacherRun};

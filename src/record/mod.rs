//! Recordings: every tick of a session — measurement, estimate, target, command, who acted,
//! and run events — in a checksummed CSV (`format`), written off the loop's hot path (`write`),
//! read back tolerating cut and corrupted rows (`read`), summarised per run (`summary`), and
//! used to teach a learner (`pretrain`). `plugin` is the recorder stage.

pub mod format;
pub mod plugin;
pub mod pretrain;
pub mod read;
pub mod summary;
mod sysid;
pub mod write;

pub use format::{Event, Header, Record, VERSION, level_hash};
pub use plugin::{RecordPlugin, Recorder, add_recorder_system};
pub use pretrain::{Transition, check_compatible, pretrain, transitions};
pub use read::{ReadError, Recording, parse_recording, read_recording};
pub use summary::{RunSummary, summarise};
pub use write::{RecordError, RecordingWriter};

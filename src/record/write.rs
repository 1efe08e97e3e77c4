//! Writing a recording off the loop's hot path: the loop sends encoded rows to a writer thread,
//! which flushes at least once a second, so a crash loses at most the last second.

use std::fs::OpenOptions;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, RecvTimeoutError, Sender, channel};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::format::{Header, Record};

const FLUSH_EVERY: Duration = Duration::from_millis(500);

/// A recording that could not be started or finished.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{}: already exists; not overwriting a recording (use --force to replace it)", .0.display())]
    Exists(PathBuf),
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("the recording thread panicked")]
    Panicked,
}

/// A recording being written.
pub struct RecordingWriter {
    path: PathBuf,
    rows: Option<Sender<String>>,
    thread: Option<JoinHandle<std::io::Result<u64>>>,
}

impl RecordingWriter {
    /// Starts a recording at `path`. An existing file is never replaced unless `force`.
    pub fn create(
        path: &Path,
        header: &Header,
        force: bool,
    ) -> Result<RecordingWriter, RecordError> {
        let io = |source| RecordError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut options = OpenOptions::new();
        options.write(true);
        if force {
            options.create(true).truncate(true);
        } else {
            options.create_new(true);
        }
        let file = options.open(path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                RecordError::Exists(path.to_path_buf())
            } else {
                io(e)
            }
        })?;
        let mut out = BufWriter::new(file);
        out.write_all(header.encode().as_bytes()).map_err(io)?;
        out.flush().map_err(io)?;
        let (tx, rx) = channel::<String>();
        let thread = std::thread::Builder::new()
            .name("recording".into())
            .spawn(move || write_rows(out, rx))
            .map_err(io)?;
        Ok(RecordingWriter {
            path: path.to_path_buf(),
            rows: Some(tx),
            thread: Some(thread),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Queues one tick's row (encoding here is cheap; the file is written by the thread).
    pub fn write(&self, record: &Record) {
        if let Some(tx) = &self.rows {
            // A writer thread that died has reported its error through `finish`.
            let _ = tx.send(record.encode());
        }
    }

    /// Writes what is queued, closes the file, and says how many rows it holds.
    pub fn finish(mut self) -> Result<u64, RecordError> {
        self.close()
    }

    fn close(&mut self) -> Result<u64, RecordError> {
        self.rows = None;
        match self.thread.take() {
            Some(t) => t
                .join()
                .map_err(|_| RecordError::Panicked)?
                .map_err(|source| RecordError::Io {
                    path: self.path.clone(),
                    source,
                }),
            None => Ok(0),
        }
    }
}

impl Drop for RecordingWriter {
    fn drop(&mut self) {
        let _ = self.close();
    }
}

fn write_rows(mut out: BufWriter<std::fs::File>, rx: Receiver<String>) -> std::io::Result<u64> {
    let mut rows = 0u64;
    let mut last_flush = Instant::now();
    loop {
        match rx.recv_timeout(FLUSH_EVERY) {
            Ok(row) => {
                out.write_all(row.as_bytes())?;
                rows += 1;
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        if last_flush.elapsed() >= FLUSH_EVERY {
            out.flush()?;
            last_flush = Instant::now();
        }
    }
    out.flush()?;
    Ok(rows)
}

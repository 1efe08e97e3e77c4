//! Serves JPEG frames as an MJPEG stream over HTTP (`multipart/x-mixed-replace`), as an IP
//! camera would: the simulated board's camera for `labyrinth board-sim`, and a camera for tests.
//! Every client gets each frame published after it connected; a client that cannot keep up
//! skips frames, as a real camera's viewer does. A frame may carry the time its exposure ended in
//! an `X-Timestamp` part header (seconds since the Unix epoch), the header mjpg-streamer uses.

use std::io::{BufRead, BufReader, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, SystemTime};

use crate::sync::lock;

const BOUNDARY: &str = "labyrinthframe";

#[derive(Default)]
struct Slot {
    sequence: u64,
    jpeg: Arc<Vec<u8>>,
    exposed_at: Option<SystemTime>,
    closed: bool,
}

#[derive(Default)]
struct Shared {
    slot: Mutex<Slot>,
    fresh: Condvar,
    stop: AtomicBool,
}

/// An MJPEG server on a TCP port; dropping it closes the port and every stream.
pub struct MjpegServer {
    shared: Arc<Shared>,
    address: SocketAddr,
}

impl MjpegServer {
    /// Listens on `address` (port 0: any free port).
    pub fn bind(address: &str) -> std::io::Result<MjpegServer> {
        let listener = TcpListener::bind(address)?;
        let address = listener.local_addr()?;
        listener.set_nonblocking(true)?;
        let shared = Arc::new(Shared::default());
        let for_thread = shared.clone();
        std::thread::Builder::new()
            .name("mjpeg-server".into())
            .spawn(move || accept(&listener, &for_thread))?;
        Ok(MjpegServer { shared, address })
    }

    pub fn address(&self) -> SocketAddr {
        self.address
    }

    /// The stream's address (any path serves it; this is the one printed).
    pub fn url(&self) -> String {
        format!("http://{}/video", self.address)
    }

    /// Sends `jpeg` to every connected client as the next frame.
    pub fn publish(&self, jpeg: Vec<u8>) {
        self.publish_frame(jpeg, None);
    }

    /// Sends `jpeg`, stamped with the time its exposure ended.
    pub fn publish_exposed_at(&self, jpeg: Vec<u8>, exposed_at: SystemTime) {
        self.publish_frame(jpeg, Some(exposed_at));
    }

    fn publish_frame(&self, jpeg: Vec<u8>, exposed_at: Option<SystemTime>) {
        let mut slot = lock(&self.shared.slot);
        slot.sequence += 1;
        slot.jpeg = Arc::new(jpeg);
        slot.exposed_at = exposed_at;
        self.shared.fresh.notify_all();
    }
}

impl Drop for MjpegServer {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        lock(&self.shared.slot).closed = true;
        self.shared.fresh.notify_all();
    }
}

fn accept(listener: &TcpListener, shared: &Arc<Shared>) {
    while !shared.stop.load(Ordering::SeqCst) {
        match listener.accept() {
            Ok((stream, _)) => {
                let shared = shared.clone();
                let _ = std::thread::Builder::new()
                    .name("mjpeg-client".into())
                    .spawn(move || {
                        let _ = serve(stream, &shared);
                    });
            }
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                std::thread::sleep(Duration::from_millis(10));
            }
            Err(_) => std::thread::sleep(Duration::from_millis(50)),
        }
    }
}

/// One client: its request read (whatever it asks for), then frames until it or the server goes.
fn serve(stream: TcpStream, shared: &Shared) -> std::io::Result<()> {
    stream.set_nonblocking(false)?;
    stream.set_read_timeout(Some(Duration::from_secs(2)))?;
    let mut request = BufReader::new(stream.try_clone()?);
    let mut line = String::new();
    loop {
        line.clear();
        if request.read_line(&mut line)? == 0 || line.trim().is_empty() {
            break;
        }
    }
    let mut out = stream;
    write!(
        out,
        "HTTP/1.0 200 OK\r\nCache-Control: no-cache\r\nConnection: close\r\n\
         Content-Type: multipart/x-mixed-replace; boundary={BOUNDARY}\r\n\r\n"
    )?;
    let mut seen = lock(&shared.slot).sequence;
    loop {
        let (jpeg, exposed_at) = {
            let mut slot = lock(&shared.slot);
            while slot.sequence == seen && !slot.closed {
                slot = shared
                    .fresh
                    .wait(slot)
                    .unwrap_or_else(std::sync::PoisonError::into_inner);
            }
            if slot.closed {
                return Ok(());
            }
            seen = slot.sequence;
            (slot.jpeg.clone(), slot.exposed_at)
        };
        write!(
            out,
            "--{BOUNDARY}\r\nContent-Type: image/jpeg\r\nContent-Length: {}\r\n",
            jpeg.len()
        )?;
        if let Some(t) = exposed_at.and_then(|t| t.duration_since(SystemTime::UNIX_EPOCH).ok()) {
            write!(
                out,
                "X-Timestamp: {}.{:06}\r\n",
                t.as_secs(),
                t.subsec_micros()
            )?;
        }
        out.write_all(b"\r\n")?;
        out.write_all(&jpeg)?;
        out.write_all(b"\r\n")?;
        out.flush()?;
    }
}

//! A camera served over HTTP as MJPEG (`multipart/x-mixed-replace`), the way IP-webcam apps,
//! phones used as webcams and many network cameras serve their frames.
//!
//! The stream is read on a thread of its own: a camera that stops sending without closing the
//! connection (frozen, or a dead link) is noticed after `stall` and reopened by the capture
//! thread, rather than waited on forever.
//!
//! A part's `X-Timestamp` header, when the camera sends one in Unix-epoch seconds, tells when
//! the frame was exposed; the loop then knows each frame's age instead of assuming it.

use std::io::{BufRead, BufReader, Read};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, sync_channel};
use std::time::{Duration, Instant, SystemTime};

use super::capture::{Grab, GrabError};
use super::raw::{PixelFormat, RawFrame};

/// The largest frame accepted, bytes (a 1080p JPEG is well under 1 MB).
const MAX_FRAME_BYTES: usize = 8 << 20;

/// A timestamp further than this from the clock is not Unix-epoch time (some cameras count
/// from their boot): ignored.
const PLAUSIBLE_CLOCK_S: f64 = 10.0;

/// One part of the stream: a JPEG and when it was exposed, if the camera said.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    pub jpeg: Vec<u8>,
    /// `X-Timestamp`, seconds (as sent; not yet checked against the clock).
    pub timestamp_s: Option<f64>,
}

/// An MJPEG stream over HTTP, as a camera.
pub struct HttpCamera {
    frames: Receiver<Result<Part, String>>,
    stall: Duration,
    opened: Instant,
    exposed_at: Option<SystemTime>,
}

impl HttpCamera {
    /// Connects to `url` (an `http://…` address of an MJPEG stream); frames that stop for longer
    /// than `stall` count as a lost camera.
    pub fn open(url: &str, stall: Duration) -> Result<HttpCamera, String> {
        let agent: ureq::Agent = ureq::Agent::config_builder()
            .timeout_connect(Some(Duration::from_secs(3)))
            .timeout_recv_response(Some(Duration::from_secs(3)))
            .build()
            .into();
        let response = agent.get(url).call().map_err(|e| format!("{url}: {e}"))?;
        let content_type = response
            .headers()
            .get("content-type")
            .and_then(|v| v.to_str().ok())
            .unwrap_or("")
            .to_string();
        let boundary = multipart_boundary(&content_type)
            .ok_or_else(|| format!("{url}: not an MJPEG stream (Content-Type {content_type:?})"))?;
        let reader = response.into_body().into_reader();
        let (sender, frames) = sync_channel(2);
        std::thread::Builder::new()
            .name("camera-http".into())
            .spawn(move || read_parts(BufReader::new(reader), &boundary, &sender))
            .map_err(|e| format!("starting the stream's thread: {e}"))?;
        Ok(HttpCamera {
            frames,
            stall,
            opened: Instant::now(),
            exposed_at: None,
        })
    }
}

/// The exposure time a timestamp stands for, if it is Unix-epoch time near `now`.
fn plausible_exposure(timestamp_s: Option<f64>, now: SystemTime) -> Option<SystemTime> {
    let t = timestamp_s.filter(|t| t.is_finite() && *t > 0.0)?;
    let at = SystemTime::UNIX_EPOCH + Duration::from_secs_f64(t);
    let off = match now.duration_since(at) {
        Ok(d) => d,
        Err(e) => e.duration(),
    };
    (off.as_secs_f64() < PLAUSIBLE_CLOCK_S).then_some(at)
}

impl Grab for HttpCamera {
    fn grab(&mut self) -> Result<RawFrame, GrabError> {
        match self.frames.recv_timeout(self.stall) {
            Ok(Ok(part)) => {
                self.exposed_at = plausible_exposure(part.timestamp_s, SystemTime::now());
                Ok(RawFrame {
                    width: 0,
                    height: 0,
                    format: PixelFormat::Mjpeg,
                    bytes: part.jpeg,
                    time_s: self.opened.elapsed().as_secs_f64(),
                })
            }
            Ok(Err(e)) => Err(GrabError::Lost(e)),
            Err(RecvTimeoutError::Timeout) => Err(GrabError::Lost(format!(
                "no frame for {:.1} s",
                self.stall.as_secs_f64()
            ))),
            Err(RecvTimeoutError::Disconnected) => Err(GrabError::Lost("the stream ended".into())),
        }
    }

    fn exposed_at(&self) -> Option<SystemTime> {
        self.exposed_at
    }
}

/// The boundary of a `multipart/x-mixed-replace; boundary=…` content type.
pub fn multipart_boundary(content_type: &str) -> Option<String> {
    let (kind, params) = content_type.split_once(';')?;
    if !kind
        .trim()
        .eq_ignore_ascii_case("multipart/x-mixed-replace")
    {
        return None;
    }
    params.split(';').find_map(|p| {
        let (key, value) = p.split_once('=')?;
        key.trim()
            .eq_ignore_ascii_case("boundary")
            .then(|| value.trim().trim_matches('"').to_string())
            .filter(|b| !b.is_empty())
    })
}

/// Reads parts until the stream fails or the camera is dropped (the receiver hangs up).
fn read_parts(mut reader: impl BufRead, boundary: &str, sender: &SyncSender<Result<Part, String>>) {
    loop {
        let part = next_part(&mut reader, boundary);
        let failed = part.is_err();
        if sender.send(part).is_err() || failed {
            return;
        }
    }
}

/// The next part. Servers write the boundary as `--B` (some declare it with the dashes already
/// in); a part carries its length in `Content-Length` or, without it, is a JPEG read to its
/// end-of-image marker.
pub fn next_part(reader: &mut impl BufRead, boundary: &str) -> Result<Part, String> {
    let bare = boundary.trim_start_matches("--");
    let mut line = String::new();
    // Up to the boundary line.
    loop {
        line.clear();
        if read_line(reader, &mut line)? == 0 {
            return Err("the stream ended".into());
        }
        let l = line.trim();
        if l.trim_start_matches('-') == bare && l.starts_with("--") {
            break;
        }
        if !l.is_empty() {
            return Err(format!("expected the part boundary, got {l:?}"));
        }
    }
    let (mut length, mut timestamp_s) = (None, None);
    loop {
        line.clear();
        if read_line(reader, &mut line)? == 0 {
            return Err("the stream ended in a part's headers".into());
        }
        let l = line.trim();
        if l.is_empty() {
            break;
        }
        let Some((key, value)) = l.split_once(':') else {
            continue;
        };
        if key.trim().eq_ignore_ascii_case("x-timestamp") {
            // A stamp that does not parse is no stamp: the frame is still good.
            timestamp_s = value.trim().parse().ok();
        } else if key.trim().eq_ignore_ascii_case("content-length") {
            let n: usize = value
                .trim()
                .parse()
                .map_err(|_| format!("bad Content-Length {:?}", value.trim()))?;
            if n > MAX_FRAME_BYTES {
                return Err(format!("a part of {n} bytes is not a camera frame"));
            }
            length = Some(n);
        }
    }
    let jpeg = match length {
        Some(n) => {
            let mut body = vec![0; n];
            reader
                .read_exact(&mut body)
                .map_err(|e| format!("reading a frame: {e}"))?;
            body
        }
        None => read_jpeg(reader)?,
    };
    Ok(Part { jpeg, timestamp_s })
}

/// A line of at most a few kilobytes (a stream that is not multipart must not fill memory).
fn read_line(reader: &mut impl BufRead, line: &mut String) -> Result<usize, String> {
    reader
        .take(4096)
        .read_line(line)
        .map_err(|e| format!("reading the stream: {e}"))
}

/// A JPEG from its start-of-image to its end-of-image marker.
fn read_jpeg(reader: &mut impl BufRead) -> Result<Vec<u8>, String> {
    let mut body = Vec::new();
    let mut byte = [0u8; 1];
    loop {
        reader
            .read_exact(&mut byte)
            .map_err(|e| format!("reading a frame: {e}"))?;
        body.push(byte[0]);
        if body.len() >= 4 && body.ends_with(&[0xFF, 0xD9]) && body.starts_with(&[0xFF, 0xD8]) {
            return Ok(body);
        }
        if body.len() > MAX_FRAME_BYTES {
            return Err("a part without Content-Length that is not a JPEG".into());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn boundaries_of_content_types() {
        assert_eq!(
            multipart_boundary("multipart/x-mixed-replace; boundary=frame").as_deref(),
            Some("frame")
        );
        assert_eq!(
            multipart_boundary("multipart/x-mixed-replace;boundary=\"--b1\"").as_deref(),
            Some("--b1")
        );
        assert_eq!(multipart_boundary("image/jpeg"), None);
        assert_eq!(multipart_boundary("multipart/x-mixed-replace"), None);
        assert_eq!(multipart_boundary("text/html; boundary=x"), None);
    }

    #[test]
    fn parts_with_and_without_their_length() {
        let jpeg = [0xFF, 0xD8, 1, 2, 0xFF, 0xD9];
        let mut stream = Vec::new();
        stream
            .extend_from_slice(b"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: 6\r\n\r\n");
        stream.extend_from_slice(&jpeg);
        stream.extend_from_slice(b"\r\n--frame\r\nContent-Type: image/jpeg\r\n\r\n");
        stream.extend_from_slice(&jpeg);
        stream.extend_from_slice(b"\r\n");
        let mut reader = &stream[..];
        assert_eq!(next_part(&mut reader, "frame").unwrap().jpeg, jpeg);
        assert_eq!(next_part(&mut reader, "--frame").unwrap().jpeg, jpeg);
        assert!(
            next_part(&mut reader, "frame")
                .unwrap_err()
                .contains("ended")
        );
        let mut html = &b"<html>not a camera</html>\r\n"[..];
        assert!(next_part(&mut html, "frame").is_err());
        let mut stamped =
            &b"--f\r\nX-Timestamp: 1765000000.250000\r\nContent-Length: 2\r\n\r\nab"[..];
        let part = next_part(&mut stamped, "f").unwrap();
        assert_eq!(part.jpeg, b"ab");
        assert_eq!(part.timestamp_s, Some(1_765_000_000.25));
        let mut huge = &b"--frame\r\nContent-Length: 999999999\r\n\r\n"[..];
        assert!(
            next_part(&mut huge, "frame")
                .unwrap_err()
                .contains("not a camera")
        );
    }

    #[test]
    fn only_a_timestamp_near_the_clock_is_an_exposure_time() {
        let now = SystemTime::UNIX_EPOCH + Duration::from_secs(1_765_000_000);
        let before = now - Duration::from_millis(40);
        let secs = |t: SystemTime| {
            t.duration_since(SystemTime::UNIX_EPOCH)
                .unwrap()
                .as_secs_f64()
        };
        let seen = plausible_exposure(Some(secs(before)), now).unwrap();
        let error = now.duration_since(seen).unwrap().as_secs_f64() - 0.040;
        assert!(error.abs() < 1e-6, "{error}");
        // Seconds since the camera booted, not the epoch.
        assert_eq!(plausible_exposure(Some(5321.5), now), None);
        assert_eq!(plausible_exposure(Some(f64::NAN), now), None);
        assert_eq!(plausible_exposure(None, now), None);
    }
}

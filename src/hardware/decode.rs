//! The servo controller's side of each protocol: bytes as the controller receives them, decoded
//! into servo targets. The inverse of `protocol`'s encoders, for the simulated board behind a
//! pseudo-terminal (`labyrinth board-sim`) and for tests. Unknown or malformed input is skipped,
//! as a controller skips line noise.

use super::protocol::Protocol;

/// A servo target: channel and pulse width, microseconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    pub channel: u8,
    pub pulse_us: f64,
}

/// Decodes a byte stream of one protocol, however it is split into reads.
#[derive(Debug, Clone)]
pub struct Decoder {
    protocol: Protocol,
    pending: Vec<u8>,
}

/// A text line longer than this is noise.
const MAX_LINE: usize = 256;

impl Decoder {
    pub fn new(protocol: Protocol) -> Decoder {
        Decoder {
            protocol,
            pending: Vec::new(),
        }
    }

    /// The targets the bytes complete (a command split across reads waits for its rest).
    pub fn feed(&mut self, bytes: &[u8]) -> Vec<Target> {
        self.pending.extend_from_slice(bytes);
        match self.protocol {
            Protocol::Maestro => self.maestro(),
            Protocol::Ssc32 => self.lines(b'\r', ssc32_line),
            Protocol::Arduino => self.lines(b'\n', arduino_line),
        }
    }

    /// Maestro compact protocol: a command byte (high bit set), then 7-bit data bytes.
    fn maestro(&mut self) -> Vec<Target> {
        let mut out = Vec::new();
        let mut at = 0;
        let p = &self.pending;
        while at < p.len() {
            let length = match p[at] {
                0x84 | 0x87 | 0x89 => 4,
                0x90 => 2,
                0xA1 => 1,
                _ => {
                    // A data byte without its command, or one we do not know: skip it.
                    at += 1;
                    continue;
                }
            };
            if at + length > p.len() {
                break;
            }
            let command = &p[at..at + length];
            if command[1..].iter().any(|b| b & 0x80 != 0) {
                // A new command began inside this one: resynchronise on it.
                at += 1;
                continue;
            }
            if command[0] == 0x84 {
                let quarter = command[2] as u16 | (command[3] as u16) << 7;
                out.push(Target {
                    channel: command[1],
                    pulse_us: quarter as f64 / 4.0,
                });
            }
            at += length;
        }
        self.pending.drain(..at);
        out
    }

    fn lines(&mut self, end: u8, parse: fn(&str) -> Vec<Target>) -> Vec<Target> {
        let mut out = Vec::new();
        while let Some(k) = self.pending.iter().position(|&b| b == end) {
            let line: Vec<u8> = self.pending.drain(..=k).collect();
            if let Ok(text) = std::str::from_utf8(&line) {
                out.extend(parse(text.trim()));
            }
        }
        if self.pending.len() > MAX_LINE {
            self.pending.clear();
        }
        out
    }
}

/// `#0P1500 #1P1520 T20`: a pulse per `#channel P pulse` group.
fn ssc32_line(line: &str) -> Vec<Target> {
    line.split('#')
        .filter_map(|group| {
            let (channel, rest) = group.split_once(['P', 'p'])?;
            let digits: String = rest
                .trim_start()
                .chars()
                .take_while(char::is_ascii_digit)
                .collect();
            Some(Target {
                channel: channel.trim().parse().ok()?,
                pulse_us: digits.parse::<u32>().ok()? as f64,
            })
        })
        .collect()
}

/// `S 0 1500`: the sketch's set-servo line.
fn arduino_line(line: &str) -> Vec<Target> {
    let mut words = line.split_ascii_whitespace();
    match (words.next(), words.next(), words.next(), words.next()) {
        (Some("S"), Some(channel), Some(pulse), None) => {
            match (channel.parse(), pulse.parse::<u32>()) {
                (Ok(channel), Ok(pulse)) => vec![Target {
                    channel,
                    pulse_us: pulse as f64,
                }],
                _ => Vec::new(),
            }
        }
        _ => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::hardware::protocol::maestro_limits;

    /// What each encoder writes decodes to the pulses it was given, split anywhere.
    #[test]
    fn every_encoder_round_trips_through_its_decoder() {
        for protocol in [Protocol::Maestro, Protocol::Ssc32, Protocol::Arduino] {
            let encoder = protocol.encoder();
            let mut bytes = encoder.on_open([0, 1], 2000.0);
            bytes.extend(encoder.set_targets([0, 1], [1500.0, 1623.25]));
            bytes.extend(encoder.set_targets([3, 5], [1100.0, 1900.0]));
            for split in [1, 3, bytes.len()] {
                let mut decoder = Decoder::new(protocol);
                let targets: Vec<Target> =
                    bytes.chunks(split).flat_map(|c| decoder.feed(c)).collect();
                let rounded = if protocol == Protocol::Maestro {
                    1623.25
                } else {
                    1623.0
                };
                let want = [(0, 1500.0), (1, rounded), (3, 1100.0), (5, 1900.0)];
                let got: Vec<(u8, f64)> = targets.iter().map(|t| (t.channel, t.pulse_us)).collect();
                assert_eq!(got, want, "{protocol:?} split by {split}");
            }
        }
    }

    #[test]
    fn noise_is_skipped() {
        let mut maestro = Decoder::new(Protocol::Maestro);
        let mut bytes = vec![0x12, 0x84, 0x00, 0x84];
        bytes.extend(maestro_limits(0, 80, 0));
        bytes.extend([0x84, 0x01, 0x70, 0x2E]);
        let t = maestro.feed(&bytes);
        assert_eq!(
            t,
            vec![Target {
                channel: 1,
                pulse_us: 1500.0
            }]
        );
        let mut ssc = Decoder::new(Protocol::Ssc32);
        assert!(ssc.feed(b"VER\r#xP12\r").is_empty());
        assert_eq!(ssc.feed(&[b'#'; 300]).len(), 0);
        assert_eq!(ssc.feed(b"\r#2 P1400 T10\r").len(), 1);
        let mut arduino = Decoder::new(Protocol::Arduino);
        assert!(arduino.feed(b"S 0\nS a 1\nX 1 2\n").is_empty());
        assert_eq!(arduino.feed(b"S 1 1450\n")[0].pulse_us, 1450.0);
    }
}

//! Whether a window can be opened here. The window is an X11 one (winit's `x11` backend, which
//! XWayland serves too), so it needs the display `DISPLAY` names to answer; without one winit
//! would panic deep inside Bevy, so the commands that open a window ask first.

use std::net::{TcpStream, ToSocketAddrs};
use std::os::unix::net::UnixStream;
use std::time::Duration;

/// Why no window can be opened.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NoDisplay {
    #[error("DISPLAY is not set")]
    Unset,
    #[error("DISPLAY={0} does not answer")]
    NotAnswering(String),
    #[error("DISPLAY={0} is not [HOST]:NUMBER[.SCREEN]")]
    Malformed(String),
}

/// Where an X display listens, from the value of `DISPLAY`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum XAddress {
    /// This machine's display `n`: the socket `/tmp/.X11-unix/Xn` (or its abstract twin).
    Local(u32),
    /// Display `n` on `host`: TCP port 6000 + n.
    Remote(String, u32),
    /// A form this check does not know (a socket path, as macOS's launchd gives): not checked.
    Other,
}

/// Parses `DISPLAY`: `:0`, `:99.0`, `unix:1`, `localhost:10.0`.
pub fn parse_display(value: &str) -> Result<XAddress, NoDisplay> {
    let malformed = || NoDisplay::Malformed(value.to_string());
    if value.starts_with('/') {
        return Ok(XAddress::Other);
    }
    let (host, rest) = value.rsplit_once(':').ok_or_else(malformed)?;
    let number = rest.split('.').next().unwrap_or("");
    let n: u32 = number.parse().map_err(|_| malformed())?;
    Ok(match host {
        "" | "unix" => XAddress::Local(n),
        host => XAddress::Remote(host.to_string(), n),
    })
}

/// Whether the display `DISPLAY` names answers (a connection is opened and closed; nothing is
/// sent).
pub fn check_display() -> Result<(), NoDisplay> {
    let value = match std::env::var("DISPLAY") {
        Ok(v) if !v.trim().is_empty() => v,
        _ => return Err(NoDisplay::Unset),
    };
    let answers = match parse_display(&value)? {
        XAddress::Local(n) => local_answers(n),
        XAddress::Remote(host, n) => remote_answers(&host, n),
        XAddress::Other => true,
    };
    if answers {
        Ok(())
    } else {
        Err(NoDisplay::NotAnswering(value))
    }
}

fn local_answers(n: u32) -> bool {
    let path = format!("/tmp/.X11-unix/X{n}");
    if UnixStream::connect(&path).is_ok() {
        return true;
    }
    // X servers on Linux also listen on the abstract name, which needs no file in /tmp.
    #[cfg(target_os = "linux")]
    {
        use std::os::linux::net::SocketAddrExt;
        if let Ok(addr) = std::os::unix::net::SocketAddr::from_abstract_name(path.as_bytes()) {
            return UnixStream::connect_addr(&addr).is_ok();
        }
    }
    false
}

fn remote_answers(host: &str, n: u32) -> bool {
    let Some(port) = u16::try_from(6000 + u64::from(n)).ok() else {
        return false;
    };
    let Ok(addrs) = (host, port).to_socket_addrs() else {
        return false;
    };
    addrs
        .into_iter()
        .any(|a| TcpStream::connect_timeout(&a, Duration::from_secs(1)).is_ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_values_parse_to_where_the_server_listens() {
        assert_eq!(parse_display(":0"), Ok(XAddress::Local(0)));
        assert_eq!(parse_display(":99.0"), Ok(XAddress::Local(99)));
        assert_eq!(parse_display("unix:1"), Ok(XAddress::Local(1)));
        assert_eq!(
            parse_display("localhost:10.0"),
            Ok(XAddress::Remote("localhost".into(), 10))
        );
        assert_eq!(
            parse_display("/private/tmp/launchd/org.xquartz:0"),
            Ok(XAddress::Other)
        );
    }

    #[test]
    fn a_display_value_without_a_number_is_malformed() {
        for bad in ["0", "host", ":", ":x", "host:"] {
            assert_eq!(
                parse_display(bad),
                Err(NoDisplay::Malformed(bad.into())),
                "{bad}"
            );
        }
    }

    #[test]
    fn a_local_display_nobody_serves_does_not_answer() {
        // A display number far above any a test machine runs.
        assert!(!local_answers(64_999));
    }
}

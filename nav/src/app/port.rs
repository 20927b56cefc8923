//! A device link used without blocking from one poll(2) loop: a serial port (or pty), or a
//! network link to an Ethernet scanner or an autopilot's MAVLink port.
//!
//! `Port::open` takes the link as one string:
//! - a path: a serial device; `serialport` opens and configures the line (raw, 8N1, baud);
//! - `tcp:HOST:PORT`: a TCP connection (an Ethernet Hokuyo on port 10940, PX4's MAVLink TCP);
//! - `udp:HOST:PORT` (also `udpin:`): bind there and answer whoever sends first (as MAVSDK's
//!   `udpin://`; PX4 sends to the companion's port);
//! - `udpout:HOST:PORT`: send to HOST:PORT from a local port, and hear its answers there.
//!
//! Every descriptor is switched to non-blocking so that one thread can poll the three devices
//! and never stall on one. Output goes through a bounded queue flushed whenever the descriptor
//! is writable.

use serialport::TTYPort;
use std::io;
use std::net::{SocketAddr, TcpStream, ToSocketAddrs, UdpSocket};
use std::os::unix::io::{AsRawFd, RawFd};
use std::time::Duration;

/// Most bytes queued for one device; beyond, the oldest output is the least useful and a stalled
/// device must not grow memory, so new output is refused and counted.
const MAX_QUEUED: usize = 256 * 1024;
/// A TCP connect that takes longer is given up (and retried by the caller's reopen period).
const CONNECT_TIMEOUT: Duration = Duration::from_millis(500);
/// The most one UDP datagram carries.
const MAX_DATAGRAM: usize = 60_000;

/// What owns the descriptor (closed on drop).
enum Link {
    Tty(TTYPort),
    Tcp(TcpStream),
    /// `peer_known`: connected to its peer (udpout from the start; udp/udpin once heard from).
    Udp {
        sock: UdpSocket,
        peer_known: bool,
    },
}

pub struct Port {
    link: Link,
    out: Vec<u8>,
    /// Bytes refused because the queue was full.
    pub overflowed: u64,
}

fn address(text: &str, rest: &str) -> io::Result<SocketAddr> {
    rest.to_socket_addrs()?.next().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{text}: expected HOST:PORT"),
        )
    })
}

fn set_nonblocking(fd: RawFd) -> io::Result<()> {
    // SAFETY: fcntl on a descriptor we own; no memory is passed.
    let flags = unsafe { libc::fcntl(fd, libc::F_GETFL) };
    if flags < 0 || unsafe { libc::fcntl(fd, libc::F_SETFL, flags | libc::O_NONBLOCK) } < 0 {
        return Err(io::Error::last_os_error());
    }
    Ok(())
}

/// Whether `text` names a network link rather than a device path.
pub fn is_network(text: &str) -> bool {
    ["tcp:", "udp:", "udpin:", "udpout:"]
        .iter()
        .any(|s| text.starts_with(s))
}

impl Port {
    /// Open `link` (see the module comment); the error says why. `baud` is for serial lines.
    pub fn open(text: &str, baud: u32) -> io::Result<Port> {
        let link = if let Some(rest) = text.strip_prefix("tcp:") {
            let tcp = TcpStream::connect_timeout(&address(text, rest)?, CONNECT_TIMEOUT)?;
            tcp.set_nodelay(true)?;
            tcp.set_nonblocking(true)?;
            Link::Tcp(tcp)
        } else if let Some(rest) = text.strip_prefix("udpout:") {
            let to = address(text, rest)?;
            let local = if to.ip().is_loopback() {
                "127.0.0.1:0"
            } else {
                "0.0.0.0:0"
            };
            let sock = UdpSocket::bind(local)?;
            sock.connect(to)?;
            sock.set_nonblocking(true)?;
            Link::Udp {
                sock,
                peer_known: true,
            }
        } else if let Some(rest) = text
            .strip_prefix("udp:")
            .or_else(|| text.strip_prefix("udpin:"))
        {
            let sock = UdpSocket::bind(address(text, rest)?)?;
            sock.set_nonblocking(true)?;
            Link::Udp {
                sock,
                peer_known: false,
            }
        } else {
            let tty = serialport::new(text, baud)
                .open_native()
                .map_err(|e| io::Error::other(e.to_string()))?;
            set_nonblocking(tty.as_raw_fd())?;
            Link::Tty(tty)
        };
        Ok(Port {
            link,
            out: Vec::new(),
            overflowed: 0,
        })
    }

    pub fn fd(&self) -> RawFd {
        match &self.link {
            Link::Tty(t) => t.as_raw_fd(),
            Link::Tcp(s) => s.as_raw_fd(),
            Link::Udp { sock, .. } => sock.as_raw_fd(),
        }
    }

    fn is_udp(&self) -> bool {
        matches!(self.link, Link::Udp { .. })
    }

    /// A UDP link bound for whoever speaks first: connect to the first sender, so that reads
    /// and writes are plain from then on. False while nobody has spoken.
    fn learn_peer(&mut self) -> io::Result<bool> {
        let Link::Udp { sock, peer_known } = &mut self.link else {
            return Ok(true);
        };
        if *peer_known {
            return Ok(true);
        }
        let mut one = [0u8; 1];
        match sock.peek_from(&mut one) {
            Ok((_, from)) => {
                sock.connect(from)?;
                *peer_known = true;
                Ok(true)
            }
            Err(e) if e.kind() == io::ErrorKind::WouldBlock => Ok(false),
            Err(e) => Err(e),
        }
    }

    /// Read everything available now into `buf`. `Err` means the device is gone (EIO, end of
    /// file), which the caller answers by reopening; bytes read before it are still in `buf`.
    pub fn read_available(&mut self, buf: &mut Vec<u8>) -> io::Result<usize> {
        if !self.learn_peer()? {
            return Ok(0);
        }
        let udp = self.is_udp();
        let mut total = 0;
        let mut chunk = [0u8; 65536];
        loop {
            // SAFETY: reading into a stack buffer of the given length.
            let n = unsafe {
                libc::read(
                    self.fd(),
                    chunk.as_mut_ptr().cast::<libc::c_void>(),
                    chunk.len(),
                )
            };
            if n > 0 {
                let n = n as usize;
                buf.extend_from_slice(&chunk[..n]);
                total += n;
                // Bound one call so a flooding device cannot starve the others.
                if total >= 1 << 20 {
                    return Ok(total);
                }
                continue;
            }
            if n == 0 && udp {
                continue; // an empty datagram
            }
            if n == 0 {
                // The line is raw with VMIN 1, so a non-blocking read of a live device says
                // EAGAIN; 0 is end of file: the device hung up (a pty's master closed, a USB
                // device unplugged, the TCP peer closed). The bytes read are in `buf`.
                return Err(io::Error::new(io::ErrorKind::UnexpectedEof, "hang-up"));
            }
            let e = io::Error::last_os_error();
            return match e.kind() {
                io::ErrorKind::WouldBlock => Ok(total),
                io::ErrorKind::Interrupted => continue,
                // A datagram we sent was refused (nobody listening yet): not a lost link.
                io::ErrorKind::ConnectionRefused if udp => Ok(total),
                _ => Err(e),
            };
        }
    }

    /// Queue bytes and try to send them now.
    pub fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        if self.out.len() + bytes.len() > MAX_QUEUED {
            self.overflowed += bytes.len() as u64;
        } else {
            self.out.extend_from_slice(bytes);
        }
        self.flush()
    }

    /// Write as much of the queue as the device takes without blocking.
    pub fn flush(&mut self) -> io::Result<()> {
        let udp = self.is_udp();
        if udp && !self.learn_peer()? {
            self.out.clear(); // nobody to send to yet: what was said is lost, as on the air
            return Ok(());
        }
        while !self.out.is_empty() {
            let len = if udp {
                self.out.len().min(MAX_DATAGRAM)
            } else {
                self.out.len()
            };
            // SAFETY: writing from our own buffer of the given length.
            let n =
                unsafe { libc::write(self.fd(), self.out.as_ptr().cast::<libc::c_void>(), len) };
            if n > 0 {
                self.out.drain(..n as usize);
                continue;
            }
            let e = io::Error::last_os_error();
            return match e.kind() {
                io::ErrorKind::WouldBlock => Ok(()),
                io::ErrorKind::Interrupted => continue,
                io::ErrorKind::ConnectionRefused if udp => {
                    self.out.drain(..len); // the datagram is lost; the link is not
                    continue;
                }
                _ if n == 0 => Ok(()),
                _ => Err(e),
            };
        }
        Ok(())
    }

    /// Whether output is waiting for the device.
    pub fn wants_write(&self) -> bool {
        !self.out.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn network_links_are_told_from_paths() {
        assert!(is_network("tcp:127.0.0.1:10940"));
        assert!(is_network("udp:127.0.0.1:14540"));
        assert!(is_network("udpout:127.0.0.1:14540"));
        assert!(!is_network("/dev/ttyACM0"));
    }

    #[test]
    fn udp_in_answers_the_first_sender() {
        let mut port = Port::open("udp:127.0.0.1:0", 0).expect("bind");
        let Link::Udp { sock, .. } = &port.link else {
            panic!("udp")
        };
        let here = sock.local_addr().expect("addr");
        let peer = UdpSocket::bind("127.0.0.1:0").expect("peer");
        peer.send_to(b"hello", here).expect("send");
        std::thread::sleep(Duration::from_millis(20));
        let mut buf = Vec::new();
        assert_eq!(port.read_available(&mut buf).expect("read"), 5);
        port.send(b"back").expect("send back");
        let mut got = [0u8; 16];
        peer.set_read_timeout(Some(Duration::from_secs(1))).ok();
        let (n, _) = peer.recv_from(&mut got).expect("answer");
        assert_eq!(&got[..n], b"back");
    }

    #[test]
    fn tcp_end_of_stream_is_a_hang_up() {
        let server = std::net::TcpListener::bind("127.0.0.1:0").expect("listen");
        let at = server.local_addr().expect("addr");
        let mut port = Port::open(&format!("tcp:{at}"), 0).expect("connect");
        let (conn, _) = server.accept().expect("accept");
        drop(conn);
        std::thread::sleep(Duration::from_millis(20));
        let mut buf = Vec::new();
        assert!(port.read_available(&mut buf).is_err());
    }
}

//! A serial port (or pty) used without blocking from one poll(2) loop.
//!
//! `serialport` opens and configures the line (raw, 8N1, baud); its descriptor is then switched
//! to non-blocking so that one thread can poll the three devices and never stall on one. Output
//! goes through a bounded queue flushed whenever the descriptor is writable.

use serialport::TTYPort;
use std::io;
use std::os::unix::io::{AsRawFd, RawFd};

/// Most bytes queued for one device; beyond, the oldest output is the least useful and a stalled
/// device must not grow memory, so new output is refused and counted.
const MAX_QUEUED: usize = 256 * 1024;

pub struct Port {
    // Owns the descriptor (closed on drop).
    tty: TTYPort,
    out: Vec<u8>,
    /// Bytes refused because the queue was full.
    pub overflowed: u64,
}

impl Port {
    /// Open and configure `path`; the error says why.
    pub fn open(path: &str, baud: u32) -> io::Result<Port> {
        let tty = serialport::new(path, baud)
            .open_native()
            .map_err(|e| io::Error::other(e.to_string()))?;
        let fd = tty.as_raw_fd();
        // SAFETY: fcntl on a descriptor we own; no memory is passed.
        let flags = unsafe { libc::fcntl(fd, libc::F_GETFL) };
        if flags < 0 || unsafe { libc::fcntl(fd, libc::F_SETFL, flags | libc::O_NONBLOCK) } < 0 {
            return Err(io::Error::last_os_error());
        }
        Ok(Port {
            tty,
            out: Vec::new(),
            overflowed: 0,
        })
    }

    pub fn fd(&self) -> RawFd {
        self.tty.as_raw_fd()
    }

    /// Read everything available now into `buf`. `Err` means the device is gone (EIO, end of
    /// file), which the caller answers by reopening; bytes read before it are still in `buf`.
    pub fn read_available(&mut self, buf: &mut Vec<u8>) -> io::Result<usize> {
        let mut total = 0;
        let mut chunk = [0u8; 4096];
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
            if n == 0 {
                // The line is raw with VMIN 1, so a non-blocking read of a live device says
                // EAGAIN; 0 is end of file: the device hung up (a pty's master closed, a USB
                // device unplugged). The bytes read before it are in `buf` for the caller.
                return Err(io::Error::new(io::ErrorKind::UnexpectedEof, "hang-up"));
            }
            let e = io::Error::last_os_error();
            return match e.kind() {
                io::ErrorKind::WouldBlock => Ok(total),
                io::ErrorKind::Interrupted => continue,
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
        while !self.out.is_empty() {
            // SAFETY: writing from our own buffer of the given length.
            let n = unsafe {
                libc::write(
                    self.fd(),
                    self.out.as_ptr().cast::<libc::c_void>(),
                    self.out.len(),
                )
            };
            if n > 0 {
                self.out.drain(..n as usize);
                continue;
            }
            let e = io::Error::last_os_error();
            return match e.kind() {
                io::ErrorKind::WouldBlock => Ok(()),
                io::ErrorKind::Interrupted => continue,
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

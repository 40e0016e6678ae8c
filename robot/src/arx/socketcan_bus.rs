//! [`SocketCanBus`]: a Linux SocketCAN interface as a [`CanBus`] on the real-time clock
//! (feature `socketcan`, through the `socketcan` crate).

use std::time::{Duration, Instant};

use socketcan::{CanSocket, EmbeddedFrame, Frame, Socket, StandardId};

use super::{CanBus, CanFrame};
use crate::{Error, Result};

/// A SocketCAN interface (classic CAN, standard ids).
pub struct SocketCanBus {
    socket: CanSocket,
    name: String,
    start: Instant,
}

impl std::fmt::Debug for SocketCanBus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SocketCanBus")
            .field("interface", &self.name)
            .finish_non_exhaustive()
    }
}

impl SocketCanBus {
    /// Opens the interface `name`.
    ///
    /// # Errors
    /// [`Error::Can`] naming the interface when the socket cannot be opened.
    pub fn open(name: &str) -> Result<Self> {
        let socket = CanSocket::open(name).map_err(|e| Error::Can {
            interface: name.to_string(),
            message: format!("cannot open the SocketCAN socket: {e}"),
        })?;
        Ok(Self {
            socket,
            name: name.to_string(),
            start: Instant::now(),
        })
    }

    fn err(&self, what: &str, e: impl std::fmt::Display) -> Error {
        Error::Can {
            interface: self.name.clone(),
            message: format!("{what}: {e}"),
        }
    }
}

impl CanBus for SocketCanBus {
    fn interface(&self) -> &str {
        &self.name
    }

    fn send(&mut self, frame: &CanFrame) -> Result<()> {
        let id = StandardId::new(frame.id).ok_or_else(|| self.err("bad id", frame.id))?;
        let f = socketcan::CanFrame::new(id, frame.payload())
            .ok_or_else(|| self.err("bad frame", frame.len))?;
        self.socket.write_frame(&f).map_err(|e| self.err("send", e))
    }

    fn recv(&mut self, timeout_secs: f64) -> Result<Option<CanFrame>> {
        let timeout = Duration::from_secs_f64(timeout_secs.max(1e-6));
        match self.socket.read_frame_timeout(timeout) {
            Ok(f) if !f.is_extended() && f.is_data_frame() => {
                let id = u16::try_from(f.raw_id()).unwrap_or(0x7FF);
                Ok(Some(CanFrame::new(id, f.data())))
            }
            Ok(_) => Ok(None),
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                Ok(None)
            }
            Err(e) => Err(self.err("receive", e)),
        }
    }

    fn now_secs(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    fn sleep_until(&mut self, t_secs: f64) -> Result<()> {
        let now = self.now_secs();
        if t_secs > now {
            std::thread::sleep(Duration::from_secs_f64(t_secs - now));
        }
        Ok(())
    }
}

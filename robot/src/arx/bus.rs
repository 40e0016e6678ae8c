//! [`CanBus`]: the transport under the ARX driver, with its clock.
//!
//! The bus owns the clock the control loop runs on, so that the same loop runs in real time over
//! SocketCAN and in simulated time over a virtual bus (deterministic, as fast as the machine
//! allows): [`CanBus::now_secs`] reads it, [`CanBus::sleep_until`] waits on it, and
//! [`CanBus::recv`] waits on it for at most its timeout.

use super::CanFrame;
use crate::Result;

/// A CAN transport with its clock.
pub trait CanBus {
    /// The interface's name (`can0`, `virtual`), for messages.
    fn interface(&self) -> &str;

    /// Sends one frame.
    ///
    /// # Errors
    /// [`crate::Error::Can`] if the interface is down or the frame cannot be queued.
    fn send(&mut self, frame: &CanFrame) -> Result<()>;

    /// The next received frame, waiting at most `timeout_secs` on the bus's clock (0: only a
    /// frame already there). `Ok(None)` when none arrived in time.
    ///
    /// # Errors
    /// [`crate::Error::Can`] if the interface fails.
    fn recv(&mut self, timeout_secs: f64) -> Result<Option<CanFrame>>;

    /// The bus clock, seconds since the bus was opened (monotonic).
    fn now_secs(&self) -> f64;

    /// Waits until the bus clock reads `t_secs` (returns at once if it already does).
    ///
    /// # Errors
    /// [`crate::Error::Can`] if a simulated bus fails to advance.
    fn sleep_until(&mut self, t_secs: f64) -> Result<()>;
}

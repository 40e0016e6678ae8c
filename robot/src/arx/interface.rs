//! Opening a CAN interface: the checks that turn a missing or down interface into an error a
//! user can act on, and [`open_socketcan`].

use std::path::Path;

use super::CanBus;
use crate::{Error, Result};

/// What to run to bring an ARX adapter up (arx5-sdk README).
const BRING_UP: &str = "sudo ip link set up can0 type can bitrate 1000000 (an SLCAN adapter: \
                        sudo slcand -o -f -s8 /dev/ttyACM0 can0 first)";

/// Checks that the network interface `name` exists and is up (Linux: `/sys/class/net/NAME`
/// and its `IFF_UP` flag).
///
/// # Errors
/// [`Error::Can`] naming the interface and what to run when it is missing or down.
pub fn check_interface(name: &str) -> Result<()> {
    check_interface_in(Path::new("/sys/class/net"), name)
}

fn check_interface_in(sys_class_net: &Path, name: &str) -> Result<()> {
    let err = |message: String| Error::Can {
        interface: name.to_string(),
        message,
    };
    if name.is_empty() || name.contains('/') || name == "." || name == ".." {
        return Err(err("not an interface name".into()));
    }
    let dir = sys_class_net.join(name);
    if !dir.exists() {
        return Err(err(format!(
            "no such network interface (is the USB-CAN adapter plugged in?); bring it up with \
             {BRING_UP}"
        )));
    }
    if let Ok(text) = std::fs::read_to_string(dir.join("flags")) {
        let flags = u32::from_str_radix(text.trim().trim_start_matches("0x"), 16).unwrap_or(1);
        if flags & 1 == 0 {
            return Err(err(format!(
                "the interface is down; bring it up with {BRING_UP}"
            )));
        }
    }
    Ok(())
}

/// Opens the SocketCAN interface `name` (for example `can0`) as a [`CanBus`] on the real-time
/// clock.
///
/// # Errors
/// [`Error::Can`]: the interface is missing or down ([`check_interface`]), the socket cannot be
/// opened, or copre was built without the `socketcan` feature (or not for Linux).
pub fn open_socketcan(name: &str) -> Result<Box<dyn CanBus + Send>> {
    check_interface(name)?;
    #[cfg(all(feature = "socketcan", target_os = "linux"))]
    {
        Ok(Box::new(super::SocketCanBus::open(name)?))
    }
    #[cfg(not(all(feature = "socketcan", target_os = "linux")))]
    {
        Err(Error::Can {
            interface: name.to_string(),
            message: "this copre was built without SocketCAN support; rebuild with \
                      `--features copre_robot/socketcan` on Linux"
                .into(),
        })
    }
}

impl<B: CanBus + ?Sized> CanBus for Box<B> {
    fn interface(&self) -> &str {
        (**self).interface()
    }
    fn send(&mut self, frame: &super::CanFrame) -> Result<()> {
        (**self).send(frame)
    }
    fn recv(&mut self, timeout_secs: f64) -> Result<Option<super::CanFrame>> {
        (**self).recv(timeout_secs)
    }
    fn now_secs(&self) -> f64 {
        (**self).now_secs()
    }
    fn sleep_until(&mut self, t_secs: f64) -> Result<()> {
        (**self).sleep_until(t_secs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_or_down_interface_is_a_clear_error() {
        let dir = tempfile::tempdir().unwrap();
        let e = check_interface_in(dir.path(), "can7")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`can7`") && e.contains("no such network interface"),
            "{e}"
        );
        assert!(e.contains("bitrate 1000000"), "{e}");
        std::fs::create_dir(dir.path().join("can0")).unwrap();
        std::fs::write(dir.path().join("can0/flags"), "0x80\n").unwrap();
        let e = check_interface_in(dir.path(), "can0")
            .unwrap_err()
            .to_string();
        assert!(e.contains("down"), "{e}");
        std::fs::write(dir.path().join("can0/flags"), "0x81\n").unwrap();
        check_interface_in(dir.path(), "can0").unwrap();
        assert!(check_interface_in(dir.path(), "../etc").is_err());
    }
}

//! Reading a user's file whole, with a bound on its size. Every file copre reads is read into
//! memory; a bound turns a file of absurd size (or a pipe or device that never ends) into an
//! error that names the file and the limit, instead of an allocation failure.

use std::io::Read as _;
use std::path::Path;

use crate::error::{Error, Result};

/// The largest text file copre reads: a URDF, a model's `config.json`, a data manifest, an
/// import map. Robot descriptions are kilobytes to a few megabytes (meshes live in their own
/// files, which copre does not read).
pub const MAX_TEXT_BYTES: u64 = 64 << 20;

/// The largest recording (MCAP) or weights file copre reads. A recording is read whole: 4 GiB
/// is hours of a 7-joint arm at 500 Hz, and leaves room for the decoded samples on a machine
/// of 16 GiB.
pub const MAX_RECORDING_BYTES: u64 = 4 << 30;

/// Reads `path` whole, refusing with [`Error::TooLarge`] a file of more than `limit` bytes.
/// `what` says what the file is (`"URDF"`, `"recording"`) in the error.
///
/// # Errors
/// [`Error::Io`] if it cannot be read, [`Error::TooLarge`] past `limit`.
pub fn read_bounded(path: &Path, limit: u64, what: &'static str) -> Result<Vec<u8>> {
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let too_large = || Error::TooLarge {
        path: path.to_path_buf(),
        what,
        limit,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    // A regular file says its length up front; a pipe or device is bounded while it is read.
    let known = file.metadata().map_err(io)?.len();
    if known > limit {
        return Err(too_large());
    }
    let mut bytes = Vec::with_capacity(usize::try_from(known).unwrap_or(0));
    file.take(limit + 1).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > limit {
        return Err(too_large());
    }
    Ok(bytes)
}

/// [`read_bounded`] with [`MAX_TEXT_BYTES`], as UTF-8 text.
///
/// # Errors
/// As [`read_bounded`]; [`Error::Io`] of kind `InvalidData` if the text is not UTF-8.
pub fn read_text(path: &Path, what: &'static str) -> Result<String> {
    let bytes = read_bounded(path, MAX_TEXT_BYTES, what)?;
    String::from_utf8(bytes).map_err(|e| Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not UTF-8 text ({e})"),
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_the_size_and_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.urdf");
        std::fs::write(&path, vec![b'x'; 1001]).unwrap();
        assert_eq!(read_bounded(&path, 1001, "URDF").unwrap().len(), 1001);
        let e = read_bounded(&path, 1000, "URDF").unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("big.urdf") && text.contains("URDF") && text.contains("1000 bytes"),
            "{text}"
        );
        std::fs::write(&path, [0xff, 0xfe]).unwrap();
        let e = read_text(&path, "URDF").unwrap_err();
        let source = std::error::Error::source(&e).map(ToString::to_string);
        assert!(
            e.to_string().contains("big.urdf")
                && source.as_deref().is_some_and(|s| s.contains("not UTF-8")),
            "{e}: {source:?}"
        );
    }

    #[cfg(unix)]
    #[test]
    fn a_device_without_end_is_bounded_while_read() {
        // /dev/zero reports length 0 and never ends.
        let e = read_bounded(Path::new("/dev/zero"), 4096, "manifest").unwrap_err();
        assert!(matches!(e, Error::TooLarge { limit: 4096, .. }), "{e}");
    }
}

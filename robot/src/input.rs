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
    refuse_pipe(path)?;
    let file = std::fs::File::open(path).map_err(io)?;
    // A regular file says its length up front; a device is bounded while it is read.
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

/// Refuses a named pipe or a socket: opening one blocks until another process writes to it, so
/// a command given one by mistake would wait forever.
fn refuse_pipe(path: &Path) -> Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt as _;
        if let Ok(m) = std::fs::metadata(path) {
            let t = m.file_type();
            if t.is_fifo() || t.is_socket() {
                return Err(Error::Io {
                    path: path.to_path_buf(),
                    source: std::io::Error::new(
                        std::io::ErrorKind::InvalidInput,
                        "is a named pipe or a socket; expected a file (copre reads its input \
                         whole, it does not wait for a writer)",
                    ),
                });
            }
        }
    }
    #[cfg(not(unix))]
    let _ = path;
    Ok(())
}

/// A text file opened for streaming (a CSV log, read row by row): refused if it is a pipe or
/// larger than `limit` bytes, and failing with `InvalidData` while it is read past `limit`
/// bytes or past `max_line` bytes without a line break (a device without end, or a binary
/// file, would otherwise be held in memory as one row).
///
/// # Errors
/// [`Error::Io`] if it cannot be opened or is a pipe, [`Error::TooLarge`] past `limit`.
pub fn open_text_stream(
    path: &Path,
    limit: u64,
    max_line: u64,
    what: &'static str,
) -> Result<BoundedText<std::fs::File>> {
    refuse_pipe(path)?;
    let file = std::fs::File::open(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if file.metadata().map(|m| m.len()).unwrap_or(0) > limit {
        return Err(Error::TooLarge {
            path: path.to_path_buf(),
            what,
            limit,
        });
    }
    Ok(BoundedText {
        inner: file,
        left: limit,
        max_line,
        line: 0,
    })
}

/// A reader that fails past a total size or a line length; see [`open_text_stream`].
#[derive(Debug)]
pub struct BoundedText<R> {
    inner: R,
    left: u64,
    max_line: u64,
    line: u64,
}

impl<R: std::io::Read> std::io::Read for BoundedText<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        if n as u64 > self.left {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                "the file is larger than copre reads",
            ));
        }
        self.left -= n as u64;
        for &b in &buf[..n] {
            self.line = if b == b'\n' { 0 } else { self.line + 1 };
            if self.line > self.max_line {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::InvalidData,
                    format!(
                        "a line longer than {} bytes: not a text log (a binary file or a device?)",
                        self.max_line
                    ),
                ));
            }
        }
        Ok(n)
    }
}

/// [`read_bounded`] with [`MAX_TEXT_BYTES`], as UTF-8 text (a leading byte-order mark dropped).
///
/// # Errors
/// As [`read_bounded`]; [`Error::Io`] of kind `InvalidData` if the text is not UTF-8.
pub fn read_text(path: &Path, what: &'static str) -> Result<String> {
    let mut bytes = read_bounded(path, MAX_TEXT_BYTES, what)?;
    // A byte-order mark (editors on Windows write one) is not part of the text.
    if bytes.starts_with(b"\xef\xbb\xbf") {
        bytes.drain(..3);
    }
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
        std::fs::write(&path, b"\xef\xbb\xbf{}").unwrap();
        assert_eq!(
            read_text(&path, "manifest").unwrap(),
            "{}",
            "the BOM is dropped"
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
    fn a_pipe_is_refused_and_a_stream_is_bounded_by_its_lines() {
        use std::io::Read as _;
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            let e = read_text(&fifo, "URDF").unwrap_err();
            let source = std::error::Error::source(&e).map(ToString::to_string);
            assert!(
                e.to_string().contains("pipe")
                    && source.as_deref().is_some_and(|s| s.contains("named pipe")),
                "{e}: {source:?}"
            );
            assert!(open_text_stream(&fifo, 100, 10, "CSV").is_err());
        }
        let mut r = open_text_stream(Path::new("/dev/zero"), 1 << 20, 1000, "CSV").unwrap();
        let e = std::io::copy(&mut r, &mut std::io::sink()).unwrap_err();
        assert!(e.to_string().contains("longer than 1000 bytes"), "{e}");
        let path = dir.path().join("rows.csv");
        std::fs::write(&path, "a,b\n1,2\n").unwrap();
        let mut text = String::new();
        open_text_stream(&path, 100, 10, "CSV")
            .unwrap()
            .read_to_string(&mut text)
            .unwrap();
        assert_eq!(text, "a,b\n1,2\n");
        assert!(matches!(
            open_text_stream(&path, 4, 10, "CSV"),
            Err(Error::TooLarge { .. })
        ));
    }

    #[cfg(unix)]
    #[test]
    fn a_device_without_end_is_bounded_while_read() {
        // /dev/zero reports length 0 and never ends.
        let e = read_bounded(Path::new("/dev/zero"), 4096, "manifest").unwrap_err();
        assert!(matches!(e, Error::TooLarge { limit: 4096, .. }), "{e}");
    }
}

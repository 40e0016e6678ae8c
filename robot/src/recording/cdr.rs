//! The OMG CDR encoding that ROS 2 uses for messages (`message_encoding = "cdr"` in MCAP).
//!
//! A message starts with a 4-byte encapsulation header (`00 01 00 00` for little-endian CDR,
//! `00 00 00 00` for big-endian), then each primitive is aligned to its own size, counted from
//! the end of that header. Strings are a `u32` byte count that includes a terminating NUL, the
//! bytes, and the NUL; sequences are a `u32` element count followed by the elements.
//!
//! [`CdrWriter`] always writes little-endian; [`CdrReader`] reads both byte orders, so files
//! from big-endian hosts import too. Decoding never panics: every read checks the bytes left.

use std::fmt;

/// The encapsulation header of a little-endian plain CDR message.
const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why a CDR message could not be decoded.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct CdrError(pub(crate) String);

impl fmt::Display for CdrError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// Builds one little-endian CDR message.
#[derive(Debug)]
pub(crate) struct CdrWriter {
    buf: Vec<u8>,
}

impl CdrWriter {
    /// Starts a message with the little-endian encapsulation header.
    pub(crate) fn new() -> Self {
        Self {
            buf: CDR_LE_HEADER.to_vec(),
        }
    }

    /// Pads with zeros so that the next write starts at a multiple of `n` past the header.
    fn align(&mut self, n: usize) {
        while !(self.buf.len() - CDR_LE_HEADER.len()).is_multiple_of(n) {
            self.buf.push(0);
        }
    }

    /// Writes an `int32`.
    pub(crate) fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// Writes a `uint32`.
    pub(crate) fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// Writes a `float64`.
    pub(crate) fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }

    /// Writes a sequence or string length. Lengths past `u32::MAX` cannot occur for messages
    /// copre writes (they would not fit an MCAP record either), so they saturate.
    fn len(&mut self, n: usize) {
        self.u32(u32::try_from(n).unwrap_or(u32::MAX));
    }

    /// Writes a `string`.
    pub(crate) fn string(&mut self, s: &str) {
        self.len(s.len() + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }

    /// Writes a `float64[]`.
    pub(crate) fn f64_seq(&mut self, v: &[f64]) {
        self.len(v.len());
        for &x in v {
            self.f64(x);
        }
    }

    /// Writes a `string[]`.
    pub(crate) fn string_seq<S: AsRef<str>>(&mut self, v: &[S]) {
        self.len(v.len());
        for s in v {
            self.string(s.as_ref());
        }
    }

    /// Writes the length of a sequence of structures; the caller then writes each element.
    pub(crate) fn seq_len(&mut self, n: usize) {
        self.len(n);
    }

    /// The finished message.
    pub(crate) fn into_bytes(self) -> Vec<u8> {
        self.buf
    }
}

/// Reads one CDR message, checking every length against the bytes that are left.
#[derive(Debug)]
pub(crate) struct CdrReader<'a> {
    data: &'a [u8],
    pos: usize,
    little_endian: bool,
}

impl<'a> CdrReader<'a> {
    /// Reads the encapsulation header.
    ///
    /// # Errors
    /// The message is shorter than the header or its representation is not plain CDR
    /// (`00 00` big-endian or `00 01` little-endian).
    pub(crate) fn new(data: &'a [u8]) -> Result<Self, CdrError> {
        if data.len() < 4 {
            return Err(CdrError(format!(
                "CDR message of {} bytes is shorter than its 4-byte header",
                data.len()
            )));
        }
        let little_endian = match (data[0], data[1]) {
            (0x00, 0x00) => false,
            (0x00, 0x01) => true,
            (a, b) => {
                return Err(CdrError(format!(
                    "CDR representation {a:02x} {b:02x} is not plain CDR (00 00 or 00 01)"
                )));
            }
        };
        Ok(Self {
            data,
            pos: 4,
            little_endian,
        })
    }

    fn align(&mut self, n: usize) {
        let rel = self.pos - 4;
        let rem = rel % n;
        if rem != 0 {
            self.pos += n - rem;
        }
    }

    fn take<const N: usize>(&mut self, what: &str) -> Result<[u8; N], CdrError> {
        self.align(N);
        let end = self.pos.checked_add(N).filter(|&e| e <= self.data.len());
        let Some(end) = end else {
            return Err(CdrError(format!(
                "CDR message ends at byte {} while reading {what} at byte {}",
                self.data.len(),
                self.pos
            )));
        };
        let mut out = [0u8; N];
        out.copy_from_slice(&self.data[self.pos..end]);
        self.pos = end;
        Ok(out)
    }

    /// Reads an `int32`.
    pub(crate) fn i32(&mut self, what: &str) -> Result<i32, CdrError> {
        let b = self.take::<4>(what)?;
        Ok(if self.little_endian {
            i32::from_le_bytes(b)
        } else {
            i32::from_be_bytes(b)
        })
    }

    /// Reads a `uint32`.
    pub(crate) fn u32(&mut self, what: &str) -> Result<u32, CdrError> {
        let b = self.take::<4>(what)?;
        Ok(if self.little_endian {
            u32::from_le_bytes(b)
        } else {
            u32::from_be_bytes(b)
        })
    }

    /// Reads a `float64`.
    pub(crate) fn f64(&mut self, what: &str) -> Result<f64, CdrError> {
        let b = self.take::<8>(what)?;
        Ok(if self.little_endian {
            f64::from_le_bytes(b)
        } else {
            f64::from_be_bytes(b)
        })
    }

    /// Reads a sequence length and checks that `len` elements of at least `min_elem_bytes`
    /// each can still follow, so that a corrupted length cannot ask for a huge allocation.
    pub(crate) fn seq_len(&mut self, what: &str, min_elem_bytes: usize) -> Result<usize, CdrError> {
        let n = self.u32(what)? as usize;
        let left = self.data.len() - self.pos;
        if n.saturating_mul(min_elem_bytes) > left {
            return Err(CdrError(format!(
                "{what} claims {n} elements but only {left} bytes are left in the message"
            )));
        }
        Ok(n)
    }

    /// Reads a `string` (UTF-8).
    pub(crate) fn string(&mut self, what: &str) -> Result<String, CdrError> {
        let n = self.seq_len(what, 1)?;
        if n == 0 {
            // Not valid CDR strictly (the NUL is counted), but some writers emit it for "".
            return Ok(String::new());
        }
        let bytes = &self.data[self.pos..self.pos + n];
        self.pos += n;
        let (&last, body) = bytes.split_last().unwrap_or((&0, &[]));
        if last != 0 {
            return Err(CdrError(format!("{what} is not NUL-terminated")));
        }
        String::from_utf8(body.to_vec()).map_err(|_| CdrError(format!("{what} is not valid UTF-8")))
    }

    /// Reads a `float64[]`.
    pub(crate) fn f64_seq(&mut self, what: &str) -> Result<Vec<f64>, CdrError> {
        let n = self.seq_len(what, 8)?;
        (0..n).map(|_| self.f64(what)).collect()
    }

    /// Reads a `string[]`.
    pub(crate) fn string_seq(&mut self, what: &str) -> Result<Vec<String>, CdrError> {
        let n = self.seq_len(what, 4)?;
        (0..n).map(|_| self.string(what)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aligns_relative_to_the_end_of_the_header() {
        let mut w = CdrWriter::new();
        w.string("ab"); // 4 (len) + 3 bytes → offset 7
        w.f64(1.5); // padded to offset 8
        let b = w.into_bytes();
        assert_eq!(&b[..4], &CDR_LE_HEADER);
        assert_eq!(&b[4..8], &3u32.to_le_bytes());
        assert_eq!(&b[8..11], b"ab\0");
        assert_eq!(b[11], 0, "one byte of padding");
        assert_eq!(&b[12..20], &1.5f64.to_le_bytes());
        assert_eq!(b.len(), 20);
    }

    #[test]
    fn round_trips_every_primitive() {
        let mut w = CdrWriter::new();
        w.i32(-7);
        w.u32(42);
        w.string("joint1");
        w.f64_seq(&[1.0, -2.5, f64::MAX]);
        w.string_seq(&["a", "", "ccc"]);
        w.f64(f64::MIN_POSITIVE);
        let b = w.into_bytes();
        let mut r = CdrReader::new(&b).unwrap();
        assert_eq!(r.i32("i").unwrap(), -7);
        assert_eq!(r.u32("u").unwrap(), 42);
        assert_eq!(r.string("s").unwrap(), "joint1");
        assert_eq!(r.f64_seq("v").unwrap(), vec![1.0, -2.5, f64::MAX]);
        assert_eq!(r.string_seq("n").unwrap(), vec!["a", "", "ccc"]);
        assert_eq!(r.f64("f").unwrap(), f64::MIN_POSITIVE);
    }

    #[test]
    fn reads_big_endian() {
        // int32 -2, then float64 0.25, big-endian with the 4 padding bytes before the double.
        let mut b = vec![0x00, 0x00, 0x00, 0x00];
        b.extend_from_slice(&(-2i32).to_be_bytes());
        b.extend_from_slice(&[0; 4]);
        b.extend_from_slice(&0.25f64.to_be_bytes());
        let mut r = CdrReader::new(&b).unwrap();
        assert_eq!(r.i32("i").unwrap(), -2);
        assert_eq!(r.f64("f").unwrap(), 0.25);
    }

    #[test]
    fn refuses_bad_headers_truncation_and_huge_lengths() {
        assert!(CdrReader::new(&[0, 1]).is_err());
        assert!(CdrReader::new(&[0, 7, 0, 0]).is_err());
        let mut w = CdrWriter::new();
        w.f64_seq(&[1.0, 2.0]);
        let b = w.into_bytes();
        let e = CdrReader::new(&b[..b.len() - 1])
            .unwrap()
            .f64_seq("position")
            .unwrap_err();
        assert!(e.0.contains("position"), "{e}");
        let mut huge = CDR_LE_HEADER.to_vec();
        huge.extend_from_slice(&u32::MAX.to_le_bytes());
        let e = CdrReader::new(&huge)
            .unwrap()
            .string_seq("name")
            .unwrap_err();
        assert!(e.0.contains("claims"), "{e}");
    }

    #[test]
    fn refuses_unterminated_and_non_utf8_strings() {
        let mut b = CDR_LE_HEADER.to_vec();
        b.extend_from_slice(&2u32.to_le_bytes());
        b.extend_from_slice(b"ab");
        assert!(CdrReader::new(&b).unwrap().string("s").is_err());
        let mut b = CDR_LE_HEADER.to_vec();
        b.extend_from_slice(&2u32.to_le_bytes());
        b.extend_from_slice(&[0xff, 0]);
        assert!(
            CdrReader::new(&b)
                .unwrap()
                .string("s")
                .unwrap_err()
                .0
                .contains("UTF-8")
        );
    }
}

//! FMU state as plain bytes: a versioned, checksummed envelope around what the layer and the
//! model write. The same bytes serve `fmi*GetFMUState` (kept in memory) and serialization, in
//! FMI 2.0 and FMI 3.0 alike, so a state works in any instance of the same FMU (the envelope
//! carries the GUID, which is the FMI 3.0 instantiationToken too).

/// The envelope's magic (it predates FMI 3.0 support; the format is version-neutral).
const MAGIC: &[u8; 8] = b"RSFMI2ST";
const FORMAT_VERSION: u32 = 1;

#[derive(Default)]
pub struct StateWriter {
    buf: Vec<u8>,
}

impl StateWriter {
    /// The bytes written (without the envelope).
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }
    pub fn f64(&mut self, v: f64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u64(&mut self, v: u64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn i32(&mut self, v: i32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    pub fn bool(&mut self, v: bool) {
        self.buf.push(v as u8);
    }
    pub fn str(&mut self, v: &str) {
        self.u64(v.len() as u64);
        self.buf.extend_from_slice(v.as_bytes());
    }
    pub fn f64s(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        v.iter().for_each(|x| self.f64(*x));
    }
}

#[derive(Debug)]
pub struct StateReader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> StateReader<'a> {
    /// A reader of bytes a [`StateWriter`] wrote (without the envelope).
    pub fn new(buf: &'a [u8]) -> StateReader<'a> {
        StateReader { buf, pos: 0 }
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        if self.buf.len() - self.pos < n {
            return Err("FMU state truncated".into());
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    pub fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    pub fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    pub fn i32(&mut self) -> Result<i32, String> {
        Ok(i32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    pub fn bool(&mut self) -> Result<bool, String> {
        match self.take(1)?[0] {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(format!("FMU state corrupt: boolean byte {b}")),
        }
    }
    fn len(&mut self, item_size: usize) -> Result<usize, String> {
        let n = self.u64()?;
        if n > ((self.buf.len() - self.pos) / item_size.max(1)) as u64 {
            return Err("FMU state corrupt: length beyond the buffer".into());
        }
        Ok(n as usize)
    }
    pub fn str(&mut self) -> Result<String, String> {
        let n = self.len(1)?;
        String::from_utf8(self.take(n)?.to_vec())
            .map_err(|_| "FMU state corrupt: invalid UTF-8".into())
    }
    pub fn f64s(&mut self) -> Result<Vec<f64>, String> {
        let n = self.len(8)?;
        (0..n).map(|_| self.f64()).collect()
    }
    pub fn is_at_end(&self) -> bool {
        self.pos == self.buf.len()
    }
}

fn fnv1a64(data: &[u8]) -> u64 {
    data.iter().fold(0xcbf29ce484222325u64, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x100000001b3)
    })
}

/// Wraps a payload: magic, format version, GUID of the FMU, payload, FNV-1a checksum.
pub(crate) fn seal(guid: &str, payload: StateWriter) -> Vec<u8> {
    let mut w = StateWriter::default();
    w.buf.extend_from_slice(MAGIC);
    w.buf.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    w.str(guid);
    w.u64(payload.buf.len() as u64);
    w.buf.extend_from_slice(&payload.buf);
    let sum = fnv1a64(&w.buf);
    w.u64(sum);
    w.buf
}

/// Checks the envelope and returns a reader positioned on the payload.
pub(crate) fn open<'a>(guid: &str, bytes: &'a [u8]) -> Result<StateReader<'a>, String> {
    if bytes.len() < MAGIC.len() + 4 + 8 || &bytes[..8] != MAGIC {
        return Err("not an FMU state of this FMU (bad magic or too short)".into());
    }
    let (body, sum) = bytes.split_at(bytes.len() - 8);
    if fnv1a64(body) != u64::from_le_bytes(sum.try_into().unwrap()) {
        return Err("FMU state corrupt (checksum mismatch)".into());
    }
    let mut r = StateReader { buf: body, pos: 8 };
    let version = u32::from_le_bytes(r.take(4)?.try_into().unwrap());
    if version != FORMAT_VERSION {
        return Err(format!(
            "FMU state format version {version}, expected {FORMAT_VERSION}"
        ));
    }
    let g = r.str()?;
    if g != guid {
        return Err(format!("FMU state belongs to another FMU (GUID {g})"));
    }
    let n = r.u64()? as usize;
    if n != body.len() - r.pos {
        return Err("FMU state corrupt: payload length".into());
    }
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Vec<u8> {
        let mut w = StateWriter::default();
        w.f64(1.5);
        w.str("x%sy");
        w.f64s(&[1.0, -2.0]);
        w.bool(true);
        seal("{guid}", w)
    }

    #[test]
    fn round_trip() {
        let bytes = sample();
        let mut r = open("{guid}", &bytes).unwrap();
        assert_eq!(r.f64().unwrap(), 1.5);
        assert_eq!(r.str().unwrap(), "x%sy");
        assert_eq!(r.f64s().unwrap(), vec![1.0, -2.0]);
        assert!(r.bool().unwrap());
        assert!(r.is_at_end());
        assert!(r.f64().is_err());
    }

    #[test]
    fn the_writers_bytes_are_little_endian_with_length_prefixes() {
        let mut w = StateWriter::default();
        w.f64(1.5);
        w.str("ab");
        w.bool(false);
        let bytes = w.into_bytes();
        let mut expected = 1.5f64.to_le_bytes().to_vec();
        expected.extend_from_slice(&2u64.to_le_bytes());
        expected.extend_from_slice(b"ab\0");
        assert_eq!(bytes, expected);
        let mut r = StateReader::new(&bytes);
        assert_eq!(r.f64().unwrap(), 1.5);
        assert!(!r.is_at_end(), "a string and a boolean are left");
        assert_eq!(r.str().unwrap(), "ab");
        assert!(!r.bool().unwrap());
        assert!(r.is_at_end());
    }

    #[test]
    fn a_length_beyond_the_buffer_is_refused_before_reading() {
        // Three f64 announced, two present (16 bytes left after the length); a string of 17
        // bytes announced, 16 present.
        let mut w = StateWriter::default();
        w.u64(3);
        w.f64(1.0);
        w.f64(2.0);
        let bytes = w.into_bytes();
        let beyond = "FMU state corrupt: length beyond the buffer";
        assert_eq!(StateReader::new(&bytes).f64s().unwrap_err(), beyond);
        let mut w = StateWriter::default();
        w.u64(17);
        w.f64s(&[1.0]);
        let bytes = w.into_bytes();
        assert_eq!(StateReader::new(&bytes).str().unwrap_err(), beyond);
        // Exactly what is left is fine.
        let mut w = StateWriter::default();
        w.f64s(&[1.0, 2.0]);
        let bytes = w.into_bytes();
        assert_eq!(StateReader::new(&bytes).f64s().unwrap(), [1.0, 2.0]);
    }

    #[test]
    fn a_buffer_too_short_for_magic_version_and_checksum_is_refused_as_such() {
        // 8 + 4 + 8 = 20 bytes is the shortest envelope that can be checked at all.
        let mut b = MAGIC.to_vec();
        b.resize(19, 0);
        let short = "not an FMU state of this FMU (bad magic or too short)";
        assert_eq!(open("{guid}", &b).unwrap_err(), short);
        b.push(0);
        assert_eq!(
            open("{guid}", &b).unwrap_err(),
            "FMU state corrupt (checksum mismatch)"
        );
    }

    #[test]
    fn truncated_corrupt_and_foreign_buffers_are_rejected() {
        let bytes = sample();
        for n in 0..bytes.len() {
            assert!(open("{guid}", &bytes[..n]).is_err(), "truncated to {n}");
        }
        for i in 0..bytes.len() {
            let mut b = bytes.clone();
            b[i] ^= 0x40;
            assert!(open("{guid}", &b).is_err(), "flipped byte {i}");
        }
        assert!(open("{other}", &bytes).unwrap_err().contains("another FMU"));
    }
}

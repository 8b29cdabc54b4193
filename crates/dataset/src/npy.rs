//! NumPy `.npy` files (format version 1.0, little endian, C order): what `np.load` reads with
//! its default `allow_pickle=False`. Written here and read back by the tests.

use std::io::Write;
use std::path::Path;

/// An element type of an `.npy` array.
pub trait Element: Copy {
    /// NumPy's type string (`<f4`, `|u1`, `<i4`).
    const DESCR: &'static str;
    /// Size in bytes.
    const SIZE: usize;
    /// Appends the little-endian bytes.
    fn put(self, out: &mut Vec<u8>);
}

macro_rules! element {
    ($t:ty, $d:literal) => {
        impl Element for $t {
            const DESCR: &'static str = $d;
            const SIZE: usize = std::mem::size_of::<$t>();
            fn put(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
        }
    };
}
element!(f32, "<f4");
element!(i32, "<i4");
element!(u8, "|u1");

/// The header of an array of `rows` × `cols` (padded so the data starts at a multiple of 64).
fn header<T: Element>(rows: usize, cols: usize) -> Vec<u8> {
    let dict = format!(
        "{{'descr': '{}', 'fortran_order': False, 'shape': ({rows}, {cols}), }}",
        T::DESCR
    );
    let unpadded = 10 + dict.len() + 1;
    let pad = (64 - unpadded % 64) % 64;
    let len = (dict.len() + pad + 1) as u16;
    let mut h = b"\x93NUMPY\x01\x00".to_vec();
    h.extend_from_slice(&len.to_le_bytes());
    h.extend_from_slice(dict.as_bytes());
    h.extend(std::iter::repeat_n(b' ', pad));
    h.push(b'\n');
    h
}

/// Writes `values` (row-major, `cols` per row) as a 2-D array to `path`.
pub fn write<T: Element>(path: &Path, values: &[T], cols: usize) -> std::io::Result<()> {
    debug_assert_eq!(values.len() % cols, 0);
    let f = std::fs::File::create(path)?;
    let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
    w.write_all(&header::<T>(values.len() / cols, cols))?;
    let mut buf = Vec::with_capacity(T::SIZE * 65536);
    for chunk in values.chunks(65536) {
        buf.clear();
        for v in chunk {
            v.put(&mut buf);
        }
        w.write_all(&buf)?;
    }
    w.flush()
}

/// A 2-D array read back: shape, type string and raw little-endian data.
#[derive(Debug, Clone, PartialEq)]
pub struct Array {
    /// NumPy type string.
    pub descr: String,
    /// Rows, columns.
    pub shape: (usize, usize),
    /// The data.
    pub data: Vec<u8>,
}

impl Array {
    /// The data as `i32` (for `<i4` arrays).
    pub fn i32s(&self) -> Vec<i32> {
        self.data
            .chunks_exact(4)
            .map(|c| i32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    }
    /// The data as `f32` (for `<f4` arrays).
    pub fn f32s(&self) -> Vec<f32> {
        self.data
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect()
    }
}

/// Reads a 2-D `.npy` file written by [`write()`].
pub fn read(path: &Path) -> Result<Array, String> {
    let b = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    if b.len() < 10 || &b[..6] != b"\x93NUMPY" {
        return Err(format!("{}: not an .npy file", path.display()));
    }
    let len = u16::from_le_bytes([b[8], b[9]]) as usize;
    let dict = std::str::from_utf8(&b[10..10 + len]).map_err(|e| e.to_string())?;
    let field = |key: &str| -> Option<&str> {
        let start = dict.find(key)? + key.len();
        let rest = &dict[start..];
        Some(rest.trim_start_matches([':', ' ', '\'']))
    };
    let descr = field("'descr'")
        .and_then(|s| s.split('\'').next())
        .ok_or("no descr")?
        .to_string();
    let shape = field("'shape'").ok_or("no shape")?;
    let inside = shape
        .trim_start_matches('(')
        .split(')')
        .next()
        .unwrap_or_default();
    let dims: Vec<usize> = inside
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse().map_err(|e| format!("shape: {e}")))
        .collect::<Result<_, _>>()?;
    let shape = match dims[..] {
        [r, c] => (r, c),
        [r] => (r, 1),
        _ => return Err(format!("{}: not a 2-D array", path.display())),
    };
    Ok(Array {
        descr,
        shape,
        data: b[10 + len..].to_vec(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_aligned_and_round_trips() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("a.npy");
        write(&p, &[1i32, -1, 7, 8, 9, 10], 2).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + len) % 64, 0);
        assert_eq!(bytes[10 + len - 1], b'\n');
        let a = read(&p).unwrap();
        assert_eq!(a.descr, "<i4");
        assert_eq!(a.shape, (3, 2));
        assert_eq!(a.i32s(), vec![1, -1, 7, 8, 9, 10]);
        let q = d.path().join("b.npy");
        write(&q, &[0.5f32, 2.0], 1).unwrap();
        assert_eq!(read(&q).unwrap().f32s(), vec![0.5, 2.0]);
    }
}

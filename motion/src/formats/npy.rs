//! The parts of the `.npy` format that ndarray-npy leaves out: numpy unicode arrays (`'<U{n}'`, which the
//! bout file uses for names and its JSON metadata), and reading an array whose dtype is only known once its
//! header has been read (numpy users save float32 or float64, int32 or int64 at will).
//!
//! Numeric arrays themselves are read and written by ndarray-npy; only the dispatch on the dtype is here.

use std::io::Write;

use ndarray::{ArrayD, IxDyn, ShapeBuilder};
use ndarray_npy::npy::header::{Header, Layout};
use ndarray_npy::ReadNpyExt;
use py_literal::Value as PyValue;

/// An array read from a `.npy` file, in the element types the bout file accepts.
#[derive(Clone, Debug, PartialEq)]
pub enum NpyArray {
    /// 32-bit floats.
    F32(ArrayD<f32>),
    /// 64-bit floats.
    F64(ArrayD<f64>),
    /// 32-bit signed integers.
    I32(ArrayD<i32>),
    /// 64-bit signed integers.
    I64(ArrayD<i64>),
    /// Booleans.
    Bool(ArrayD<bool>),
    /// Fixed-width unicode strings (numpy `U`).
    Unicode(ArrayD<String>),
}

impl NpyArray {
    /// The array's shape, whatever its element type.
    pub fn shape(&self) -> &[usize] {
        match self {
            NpyArray::F32(a) => a.shape(),
            NpyArray::F64(a) => a.shape(),
            NpyArray::I32(a) => a.shape(),
            NpyArray::I64(a) => a.shape(),
            NpyArray::Bool(a) => a.shape(),
            NpyArray::Unicode(a) => a.shape(),
        }
    }

    /// numpy's name of the element type, for error messages.
    pub fn dtype_name(&self) -> &'static str {
        match self {
            NpyArray::F32(_) => "float32",
            NpyArray::F64(_) => "float64",
            NpyArray::I32(_) => "int32",
            NpyArray::I64(_) => "int64",
            NpyArray::Bool(_) => "bool",
            NpyArray::Unicode(_) => "unicode string",
        }
    }

    /// The values as float64, for the float and integer arrays; `None` for strings and booleans.
    pub fn to_f64(&self) -> Option<ArrayD<f64>> {
        match self {
            NpyArray::F32(a) => Some(a.mapv(f64::from)),
            NpyArray::F64(a) => Some(a.clone()),
            NpyArray::I32(a) => Some(a.mapv(f64::from)),
            NpyArray::I64(a) => Some(a.mapv(|v| v as f64)),
            NpyArray::Bool(_) | NpyArray::Unicode(_) => None,
        }
    }
}

/// Reads the header at the start of `bytes` (versions 1 to 3) and advances `bytes` to the data.
/// Returns the header and its dtype descriptor string (`'<f4'`, `'|O'`, ...).
pub fn read_header(bytes: &mut &[u8]) -> Result<(Header, String), String> {
    let header = Header::from_reader(bytes).map_err(|e| format!("bad .npy header: {e}"))?;
    let descr = match &header.type_descriptor {
        PyValue::String(s) => s.clone(),
        other => return Err(format!("structured dtype {other} is not supported")),
    };
    Ok((header, descr))
}

/// Reads a whole `.npy` file held in memory, whatever its (supported) dtype. The header's shape must account
/// for exactly the data bytes present, which is checked before anything is allocated for the array.
pub fn read_any(bytes: &[u8]) -> Result<NpyArray, String> {
    let mut data = bytes;
    let (header, descr) = read_header(&mut data)?;
    check_data_length(&header, &descr, data.len())?;
    let numeric = |e: ndarray_npy::ReadNpyError| format!("bad .npy data: {e}");
    Ok(match descr.as_str() {
        "<f4" | ">f4" => NpyArray::F32(ArrayD::read_npy(bytes).map_err(numeric)?),
        "<f8" | ">f8" => NpyArray::F64(ArrayD::read_npy(bytes).map_err(numeric)?),
        "<i4" | ">i4" => NpyArray::I32(ArrayD::read_npy(bytes).map_err(numeric)?),
        "<i8" | ">i8" => NpyArray::I64(ArrayD::read_npy(bytes).map_err(numeric)?),
        "|b1" => NpyArray::Bool(ArrayD::read_npy(bytes).map_err(numeric)?),
        d if d.as_bytes().get(1) == Some(&b'U') => {
            let mut data = bytes;
            read_header(&mut data)?;
            NpyArray::Unicode(read_unicode_data(&header, &descr, data)?)
        }
        d => return Err(format!("unsupported dtype '{d}' (expected float32, float64, int32, int64, bool or unicode)")),
    })
}

/// Bytes per element of the dtypes [`read_any`] reads (unicode: 4 per code point); `None` for the others.
fn item_size(descr: &str) -> Option<usize> {
    match descr.get(1..)? {
        "f4" | "i4" => Some(4),
        "f8" | "i8" => Some(8),
        "b1" => Some(1),
        d if d.starts_with('U') => d[1..].parse::<usize>().ok()?.checked_mul(4),
        _ => None,
    }
}

/// Refuses a header whose shape does not account for exactly `present` data bytes: a header that claims
/// (2, 10^12, 21, 3) over a few bytes must not make the reader allocate for it.
fn check_data_length(header: &Header, descr: &str, present: usize) -> Result<(), String> {
    let Some(item) = item_size(descr) else { return Ok(()) };
    let needed = header.shape.iter().try_fold(item, |n, &d| n.checked_mul(d));
    match needed {
        Some(n) if n == present => Ok(()),
        Some(n) => Err(format!(
            "the header's shape {} of '{descr}' needs {n} data bytes, the file holds {present}",
            super::bout::py_shape(&header.shape)
        )),
        None => Err(format!(
            "the header's shape {} of '{descr}' overflows the address space",
            super::bout::py_shape(&header.shape)
        )),
    }
}

/// Decodes UCS-4 data: each element holds `n` code points, padded with NULs that numpy strips on reading.
fn read_unicode_data(header: &Header, descr: &str, data: &[u8]) -> Result<ArrayD<String>, String> {
    let big_endian = match descr.as_bytes()[0] {
        b'<' | b'=' | b'|' => false,
        b'>' => true,
        _ => return Err(format!("bad dtype '{descr}'")),
    };
    let chars: usize = match descr[2..].parse() {
        Ok(n) if n > 0 => n,
        _ => return Err(format!("bad dtype '{descr}'")),
    };
    let count = header.shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d));
    if count.and_then(|n| n.checked_mul(chars)?.checked_mul(4)) != Some(data.len()) {
        return Err(format!("{} data bytes do not fill shape {:?} of '{descr}'", data.len(), header.shape));
    }
    let strings =
        data.chunks_exact(chars * 4).map(|item| decode_ucs4(item, big_endian)).collect::<Result<Vec<_>, _>>()?;
    let shape = IxDyn(&header.shape);
    let shape = if header.layout == Layout::Fortran { shape.f() } else { shape.into() };
    ArrayD::from_shape_vec(shape, strings).map_err(|e| format!("bad shape: {e}"))
}

fn decode_ucs4(item: &[u8], big_endian: bool) -> Result<String, String> {
    let mut s = String::with_capacity(item.len() / 4);
    for unit in item.chunks_exact(4) {
        let unit = [unit[0], unit[1], unit[2], unit[3]];
        let code = if big_endian { u32::from_be_bytes(unit) } else { u32::from_le_bytes(unit) };
        s.push(char::from_u32(code).ok_or_else(|| format!("invalid code point {code:#x}"))?);
    }
    s.truncate(s.trim_end_matches('\0').len());
    Ok(s)
}

/// Writes `array` as a numpy unicode array `'<U{n}'`, `n` the longest string in code points (at least 1,
/// like numpy). Trailing NULs of a string do not survive: numpy strips them.
pub fn write_unicode<W: Write>(mut writer: W, array: &ArrayD<String>) -> Result<(), String> {
    let chars = array.iter().map(|s| s.chars().count()).max().unwrap_or(0).max(1);
    let header = Header {
        type_descriptor: PyValue::String(format!("<U{chars}")),
        layout: Layout::Standard,
        shape: array.shape().to_vec(),
    };
    let mut out = header.to_bytes().map_err(|e| e.to_string())?;
    out.reserve(array.len() * chars * 4);
    for s in array.iter() {
        let used = s.chars().count();
        out.extend(s.chars().flat_map(|c| u32::from(c).to_le_bytes()));
        out.resize(out.len() + (chars - used) * 4, 0);
    }
    writer.write_all(&out).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{arr0, Array1};

    #[test]
    fn unicode_round_trip_keeps_non_ascii_and_shape() {
        let names = Array1::from(vec!["red".to_string(), "blau\u{e9}\u{1F94A}".to_string(), String::new()]).into_dyn();
        let mut bytes = Vec::new();
        write_unicode(&mut bytes, &names).unwrap();
        assert!(bytes.windows(5).any(|w| w == b"'<U6'"), "descr is the longest name in code points");
        assert_eq!(read_any(&bytes).unwrap(), NpyArray::Unicode(names));

        let meta = arr0("{\"seed\": 3}".to_string()).into_dyn();
        let mut bytes = Vec::new();
        write_unicode(&mut bytes, &meta).unwrap();
        assert_eq!(read_any(&bytes).unwrap(), NpyArray::Unicode(meta));
    }

    #[test]
    fn a_shape_that_the_data_cannot_fill_is_refused_before_allocating() {
        let header = |shape: Vec<usize>, descr: &str| {
            Header { type_descriptor: PyValue::String(descr.into()), layout: Layout::Standard, shape }.to_bytes().unwrap()
        };
        // The report's reproducer: (2, 10^12, 21, 3) float32 over 16 bytes would be 504 TB.
        let mut bytes = header(vec![2, 1_000_000_000_000, 21, 3], "<f4");
        bytes.extend([0u8; 16]);
        let err = read_any(&bytes).unwrap_err();
        assert!(err.contains("(2, 1000000000000, 21, 3)") && err.contains("holds 16"), "{err}");
        // A product past usize.
        let mut bytes = header(vec![usize::MAX, usize::MAX], "<f8");
        bytes.extend([0u8; 8]);
        assert!(read_any(&bytes).unwrap_err().contains("overflows"));
        // One byte short, one byte over, for each dtype.
        for descr in ["<f4", "<f8", "<i4", "<i8", "|b1", "<U3"] {
            let size = item_size(descr).unwrap();
            for extra in [-1i64, 1] {
                let mut bytes = header(vec![2, 3], descr);
                bytes.resize(bytes.len() + (6 * size as i64 + extra) as usize, 0);
                assert!(read_any(&bytes).unwrap_err().contains("needs"), "{descr} {extra}");
            }
        }
    }

    #[test]
    fn unsupported_dtype_is_named() {
        let mut bytes =
            Header { type_descriptor: PyValue::String("<c16".into()), layout: Layout::Standard, shape: vec![1] }
                .to_bytes()
                .unwrap();
        bytes.extend([0u8; 16]);
        let err = read_any(&bytes).unwrap_err();
        assert!(err.contains("'<c16'"), "{err}");
    }
}

//! `.npy` encoding of voxel arrays (shape (nz, ny, nx), C order) and decoding of raw cost
//! grids, in memory (the caller does file I/O).

use crate::grid::{GridError, GridSpec};
use npyz::WriterBuilder;
use std::io::Read;
use thiserror::Error;

/// Errors reading a cost grid.
#[derive(Debug, Error)]
pub enum NpyError {
    /// Not a readable `.npy`.
    #[error("not a valid .npy file: {0}")]
    Format(String),
    /// Wrong dimensionality.
    #[error("expected a 3-D array of shape (nz, ny, nx), got shape {0:?}")]
    Shape(Vec<u64>),
    /// Unsupported element type.
    #[error("unsupported dtype {0} (use float64 or float32)")]
    DType(String),
    /// Fortran order.
    #[error(
        "Fortran-ordered arrays are not supported: save with numpy.ascontiguousarray (C order)"
    )]
    Order,
    /// The header's shape is over the memory budget (refused before reading the data).
    #[error("{error}")]
    TooLarge {
        /// The shape in the header.
        shape: Vec<u64>,
        /// The budget error (names the shape, the bytes needed and the budget).
        error: GridError,
    },
}

/// The `.npy` header (magic, version, header dict padded as numpy pads it) of an array of `T`
/// of shape `shape`, C order, as npyz writes it.
fn header<T: npyz::AutoSerialize + Copy>(shape: &[u64], capacity: usize) -> Vec<u8> {
    let mut out = Vec::with_capacity(capacity);
    let w = npyz::WriteOptions::<T>::new()
        .default_dtype()
        .shape(shape)
        .writer(&mut out)
        .begin_nd()
        .expect("in-memory write");
    // npyz writes the header when the writer begins; no item is written, and dropping the
    // writer only checks the item count (the error is ignored).
    drop(w);
    out
}

/// Encode f64 values of shape `shape` (C order) as `.npy` bytes (`<f8`), in memory: npyz's
/// header, then the values' little-endian bytes (what npyz writes item by item, as one copy).
pub fn encode_f64(shape: &[u64], data: &[f64]) -> Vec<u8> {
    let mut out = Vec::with_capacity(f64_npy_len(shape, data));
    write_f64(shape, data, &mut out).expect("in-memory write");
    out
}

/// Length in bytes of [`encode_f64`]`(shape, data)`.
pub fn f64_npy_len(shape: &[u64], data: &[f64]) -> usize {
    header::<f64>(shape, 128).len() + std::mem::size_of_val(data)
}

/// Write the bytes of [`encode_f64`]`(shape, data)` to `w`, 32 KiB at a time, without holding
/// the encoded array (so a file or a hash can take a large array straight from its values).
pub fn write_f64(shape: &[u64], data: &[f64], w: &mut impl std::io::Write) -> std::io::Result<()> {
    w.write_all(&header::<f64>(shape, 128))?;
    let mut bytes = [0u8; 8 * 4096];
    for chunk in data.chunks(4096) {
        for (b, v) in bytes.chunks_exact_mut(8).zip(chunk) {
            b.copy_from_slice(&v.to_le_bytes());
        }
        w.write_all(&bytes[..8 * chunk.len()])?;
    }
    Ok(())
}

/// Encode u8 values of shape `shape` as `.npy` bytes (`|u1`).
pub fn encode_u8(shape: &[u64], data: &[u8]) -> Vec<u8> {
    let mut out = header::<u8>(shape, data.len() + 128);
    out.extend_from_slice(data);
    out
}

/// Decode a cost grid: a 3-D float64 or float32 array in C order. Returns (nz, ny, nx) and the
/// values as f64 (NaN and ±inf kept as they are). No memory budget: see [`read_cost_grid`].
pub fn decode_cost_grid(bytes: &[u8]) -> Result<([usize; 3], Vec<f64>), NpyError> {
    read_cost_grid(bytes, u64::MAX)
}

/// Read a cost grid from `reader`, checking the header's shape against `budget_mib`
/// ([`GridSpec::check_budget`]) before reading (or allocating for) any data, so a huge or lying
/// header is refused up front.
pub fn read_cost_grid<R: std::io::Read>(
    reader: R,
    budget_mib: u64,
) -> Result<([usize; 3], Vec<f64>), NpyError> {
    let (prelude, reader) = screen_header(reader)?;
    let npy = npyz::NpyFile::new(std::io::Cursor::new(prelude).chain(reader))
        .map_err(|e| NpyError::Format(one_line(&e)))?;
    let shape = npy.shape().to_vec();
    if shape.len() != 3 || shape.contains(&0) {
        return Err(NpyError::Shape(shape));
    }
    let too_large = |error| NpyError::TooLarge {
        shape: shape.clone(),
        error,
    };
    // u64 → usize saturates (32-bit targets); check_budget then refuses it.
    let d = |n: usize| usize::try_from(shape[n]).unwrap_or(usize::MAX);
    let dims = [d(0), d(1), d(2)];
    GridSpec {
        nx: dims[2],
        ny: dims[1],
        nz: dims[0],
        l_xy_m: 1.0,
        l_z_m: 1.0,
    }
    .check_budget(budget_mib)
    .map_err(too_large)?;
    if npy.order() != npyz::Order::C {
        return Err(NpyError::Order);
    }
    let dtype = npy.dtype();
    let descr = dtype.descr();
    let n = dims[0] * dims[1] * dims[2];
    let data = npy.into_inner();
    let values = match descr.trim_matches(|c| c == '\'' || c == '"') {
        "<f8" | "f8" | "=f8" => read_values(data, n, READ_CHUNK_BYTES, f64::from_le_bytes),
        "<f4" | "f4" | "=f4" => read_values(data, n, READ_CHUNK_BYTES, |b: [u8; 4]| {
            f64::from(f32::from_le_bytes(b))
        }),
        other => return Err(NpyError::DType(other.to_string())),
    }
    .map_err(|e| NpyError::Format(one_line(&e)))?;
    Ok((dims, values))
}

/// Bytes read per call by [`read_values`].
const READ_CHUNK_BYTES: usize = 1 << 20;

/// Read `n` little-endian items of `W` bytes each from `r`, `chunk` bytes per read (rounded
/// down to whole items), converted by `f`. npyz's `into_vec` reads item by item (one
/// `read_exact` per value, about 5 ns each: 2 s for a city's 48 M-voxel array); this reads the
/// same values in large blocks. Bytes after the `n` items are left unread, as npyz leaves them;
/// fewer than `n` items is an error.
fn read_values<const W: usize>(
    mut r: impl Read,
    n: usize,
    chunk: usize,
    f: impl Fn([u8; W]) -> f64,
) -> std::io::Result<Vec<f64>> {
    let per_read = (chunk / W).max(1);
    let mut buf = vec![0u8; per_read.min(n) * W];
    // Grown as the data arrives (`extend` reserves each block), not sized from the header: a
    // header may claim more than the reader holds (without a budget nothing else bounds it).
    // Large blocks grow by `mremap`, without copying.
    let mut out = Vec::new();
    while out.len() < n {
        let items = per_read.min(n - out.len());
        let bytes = &mut buf[..items * W];
        r.read_exact(bytes)?;
        out.extend(
            bytes
                .chunks_exact(W)
                .map(|b| f(b.try_into().expect("chunks of W bytes"))),
        );
    }
    out.shrink_to_fit();
    Ok(out)
}

/// numpy's own limit on a header's length (`max_header_size`, numpy ≥ 1.24).
pub const MAX_HEADER_BYTES: usize = 10_000;

/// Read and screen the magic, version and header before npyz parses them: the header must be
/// at most [`MAX_HEADER_BYTES`] and a flat Python dict (one `{`, one `}`, no `[`), as numpy
/// writes it for plain float arrays. npyz's parser takes exponential time on nested braces
/// (fuzz finding, see docs/FUZZING.md), and a v2/v3 header may claim a 4 GiB length. Returns the
/// bytes read, to be replayed to npyz, and the rest of the reader.
fn screen_header<R: std::io::Read>(mut reader: R) -> Result<(Vec<u8>, R), NpyError> {
    let bad = |m: &str| NpyError::Format(m.to_string());
    let mut pre = vec![0u8; 8];
    reader
        .read_exact(&mut pre)
        .map_err(|_| bad("too short for an .npy header"))?;
    if &pre[..6] != b"\x93NUMPY" {
        return Err(bad("no \\x93NUMPY magic"));
    }
    let len_bytes = match pre[6] {
        1 => 2,
        2 | 3 => 4,
        v => return Err(NpyError::Format(format!("unsupported .npy version {v}"))),
    };
    let mut lb = vec![0u8; len_bytes];
    reader
        .read_exact(&mut lb)
        .map_err(|_| bad("truncated .npy header"))?;
    let len = lb.iter().rev().fold(0usize, |a, &b| (a << 8) | b as usize);
    if len > MAX_HEADER_BYTES {
        return Err(NpyError::Format(format!(
            "header of {len} bytes is longer than numpy's {MAX_HEADER_BYTES}-byte limit"
        )));
    }
    let mut header = vec![0u8; len];
    reader
        .read_exact(&mut header)
        .map_err(|_| bad("truncated .npy header"))?;
    let count = |c: u8| header.iter().filter(|&&b| b == c).count();
    if count(b'{') != 1 || count(b'}') != 1 || count(b'[') != 0 {
        return Err(bad(
            "the header is not a plain {'descr': …, 'fortran_order': …, 'shape': (…)} dict",
        ));
    }
    // npyz multiplies the shape out (left to right) and overflows on e.g. (1e5, 1e5, 1e11, 0)
    // (fuzz finding): refuse a shape whose running product does not fit in 64 bits.
    let text = String::from_utf8_lossy(&header);
    if let Some(dims) = text.find("'shape'").and_then(|at| {
        let rest = &text[at..];
        let open = rest.find('(')? + 1;
        let close = open + rest[open..].find(')')?;
        Some(&rest[open..close])
    }) {
        let mut product: Option<u64> = Some(1);
        for d in dims.split(',').map(str::trim).filter(|d| !d.is_empty()) {
            if let Ok(n) = d.parse::<u64>() {
                product = product.and_then(|p| p.checked_mul(n));
            }
        }
        if product.is_none() {
            // Escaped: the header is the file's text and may hold line breaks (fuzz finding);
            // an error is one line.
            return Err(NpyError::Format(format!(
                "shape ({}) has more elements than fit in 64 bits",
                dims.escape_debug()
            )));
        }
    }
    pre.extend_from_slice(&lb);
    pre.extend_from_slice(&header);
    Ok((pre, reader))
}

fn one_line(e: &std::io::Error) -> String {
    e.to_string().replace('\n', " ")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// npyz writing item by item, as the encoder did before it copied the bytes itself.
    fn npyz_items<T: npyz::AutoSerialize + Copy>(shape: &[u64], data: &[T]) -> Vec<u8> {
        let mut out = Vec::new();
        let mut w = npyz::WriteOptions::new()
            .default_dtype()
            .shape(shape)
            .writer(&mut out)
            .begin_nd()
            .unwrap();
        w.extend(data.iter().copied()).unwrap();
        w.finish().unwrap();
        out
    }

    #[test]
    fn encoding_is_npyz_byte_for_byte() {
        for shape in [[1u64, 1, 1], [4, 60, 60], [3, 7, 5000], [12, 1, 9]] {
            let n = shape.iter().product::<u64>() as usize;
            let f: Vec<f64> = (0..n)
                .map(|i| match i % 5 {
                    0 => f64::INFINITY,
                    1 => -0.0,
                    2 => f64::NAN,
                    _ => i as f64 * 1.37e-9,
                })
                .collect();
            let bytes = npyz_items(&shape, &f);
            assert_eq!(encode_f64(&shape, &f), bytes, "{shape:?}");
            assert_eq!(f64_npy_len(&shape, &f), bytes.len(), "{shape:?}");
            let u: Vec<u8> = (0..n).map(|i| (i % 3) as u8).collect();
            assert_eq!(encode_u8(&shape, &u), npyz_items(&shape, &u), "{shape:?}");
        }
    }

    /// The block reader returns what npyz's item-by-item `into_vec` returns (f8 and f4, every
    /// bit pattern kind, arrays spanning several blocks and ending inside one), and refuses
    /// missing data as npyz does.
    #[test]
    fn block_reads_equal_npyz() {
        for (n, chunk) in [
            (1usize, 8usize),
            (7, 8),
            (1000, 24),
            (1000, 1 << 20),
            (4099, 64),
        ] {
            let f: Vec<f64> = (0..n)
                .map(|i| match i % 6 {
                    0 => f64::INFINITY,
                    1 => -0.0,
                    2 => f64::NAN,
                    3 => f64::MIN_POSITIVE / 3.0,
                    _ => i as f64 * 1.37e-9 - 2.0,
                })
                .collect();
            let shape = [1u64, 1, n as u64];
            let bytes = npyz_items(&shape, &f);
            let want: Vec<f64> = npyz::NpyFile::new(&bytes[..]).unwrap().into_vec().unwrap();
            let data = npyz::NpyFile::new(&bytes[..]).unwrap().into_inner();
            let got = read_values(data, n, chunk, f64::from_le_bytes).unwrap();
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&got), bits(&want), "f8, n {n}, chunk {chunk}");
            assert_eq!(bits(&decode_cost_grid(&bytes).unwrap().1), bits(&want));
            let f4: Vec<f32> = f.iter().map(|&x| x as f32).collect();
            let bytes = npyz_items(&shape, &f4);
            let want: Vec<f32> = npyz::NpyFile::new(&bytes[..]).unwrap().into_vec().unwrap();
            let want: Vec<f64> = want.into_iter().map(f64::from).collect();
            let data = npyz::NpyFile::new(&bytes[..]).unwrap().into_inner();
            let got = read_values(data, n, chunk, |b: [u8; 4]| {
                f64::from(f32::from_le_bytes(b))
            });
            assert_eq!(bits(&got.unwrap()), bits(&want), "f4, n {n}, chunk {chunk}");
            assert_eq!(bits(&decode_cost_grid(&bytes).unwrap().1), bits(&want));
            // One byte short: refused, as npyz refuses it.
            let short = &bytes[..bytes.len() - 1];
            assert!(npyz::NpyFile::new(short)
                .unwrap()
                .into_vec::<f32>()
                .is_err());
            assert!(matches!(decode_cost_grid(short), Err(NpyError::Format(_))));
        }
        // A header claiming far more data than follows: an error, not a huge allocation.
        let mut lying = header_only("100000, 100000, 1000");
        lying.extend_from_slice(&[0u8; 64]);
        assert!(matches!(decode_cost_grid(&lying), Err(NpyError::Format(_))));
    }

    #[test]
    fn roundtrip_f64() {
        let data: Vec<f64> = (0..24)
            .map(|v| v as f64 * 0.5)
            .chain([f64::INFINITY])
            .take(24)
            .collect();
        let bytes = encode_f64(&[2, 3, 4], &data);
        assert_eq!(&bytes[..6], b"\x93NUMPY");
        let (dims, back) = decode_cost_grid(&bytes).unwrap();
        assert_eq!(dims, [2, 3, 4]);
        assert_eq!(back, data);
    }

    /// An `.npy` v1 header for float64 data of `shape`, and no data.
    pub(crate) fn header_only(shape: &str) -> Vec<u8> {
        header_raw(&format!(
            "{{'descr': '<f8', 'fortran_order': False, 'shape': ({shape}), }}"
        ))
    }

    /// An `.npy` v1 file holding only the header text `dict`.
    fn header_raw(dict: &str) -> Vec<u8> {
        let mut h = dict.to_string();
        while !(10 + h.len() + 1).is_multiple_of(64) {
            h.push(' ');
        }
        h.push('\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend_from_slice(&(h.len() as u16).to_le_bytes());
        out.extend_from_slice(h.as_bytes());
        out
    }

    /// A header claiming a huge shape is refused from the header, before any data is read or
    /// allocated (the file has no data at all).
    #[test]
    fn huge_header_is_refused_before_reading() {
        let bytes = header_only("100000, 100000, 100000");
        let e = read_cost_grid(&bytes[..], 1024).unwrap_err();
        assert!(matches!(e, NpyError::TooLarge { .. }), "{e:?}");
        let m = e.to_string();
        assert!(
            m.contains("100000×100000×100000") && m.contains("bytes"),
            "{m}"
        );
        // Within the budget but with the data missing: a format error, not a panic.
        let mut short = encode_f64(&[1, 2, 2], &[1.0; 4]);
        short.truncate(short.len() - 8);
        assert!(matches!(
            read_cost_grid(&short[..], 1024),
            Err(NpyError::Format(_))
        ));
    }

    /// Regression (fuzzing the .npy reader): nested braces in the header made npyz's parser
    /// run for seconds per byte; a v2 header may claim 4 GiB. Both are refused up front.
    #[test]
    fn pathological_headers_are_refused_quickly() {
        let mut h = "{'descr': '<f8', ".to_string() + &"{".repeat(60) + "'shape': (1, 1, 1), }";
        while !(10 + h.len() + 1).is_multiple_of(64) {
            h.push(' ');
        }
        h.push('\n');
        let mut b = b"\x93NUMPY\x01\x00".to_vec();
        b.extend_from_slice(&(h.len() as u16).to_le_bytes());
        b.extend_from_slice(h.as_bytes());
        let t = std::time::Instant::now();
        assert!(matches!(decode_cost_grid(&b), Err(NpyError::Format(_))));
        assert!(t.elapsed().as_secs_f64() < 1.0);
        let mut v2 = b"\x93NUMPY\x02\x00".to_vec();
        v2.extend_from_slice(&u32::MAX.to_le_bytes());
        let e = decode_cost_grid(&v2).unwrap_err().to_string();
        assert!(e.contains("longer than numpy's"), "{e}");
        // A shape whose running product overflows u64 before reaching the 0 (fuzz finding).
        let b = header_only("100000, 100000, 100000100000, 0");
        let e = decode_cost_grid(&b).unwrap_err().to_string();
        assert!(e.contains("more elements than fit in 64 bits"), "{e}");
        // The same with line breaks inside the shape: still one line (fuzz finding).
        let b = header_only("100000, 100000,\r\n100000100000, 0");
        let e = decode_cost_grid(&b).unwrap_err().to_string();
        assert!(e.contains("more elements") && !e.contains('\n'), "{e}");
        // ')' before '(' (fuzz finding against the screen itself): an error, not a panic.
        let b = header_raw("{'descr': '<f8', 'fortran_order': False, 'shape':  2), ( }");
        assert!(decode_cost_grid(&b).is_err());
        // The ordinary files still read.
        let ok = encode_f64(&[1, 1, 2], &[1.0, 2.0]);
        assert_eq!(decode_cost_grid(&ok).unwrap().1, [1.0, 2.0]);
    }

    #[test]
    fn rejects_bad_input() {
        assert!(matches!(
            decode_cost_grid(b"not numpy"),
            Err(NpyError::Format(_))
        ));
        let two_d = encode_f64(&[2, 2], &[1.0; 4]);
        assert!(matches!(decode_cost_grid(&two_d), Err(NpyError::Shape(_))));
        let ints = encode_u8(&[1, 1, 2], &[1, 2]);
        assert!(matches!(decode_cost_grid(&ints), Err(NpyError::DType(_))));
    }
}

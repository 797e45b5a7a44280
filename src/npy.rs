//! `.npy` encoding of voxel arrays (shape (nz, ny, nx), C order) and decoding of raw cost
//! grids, in memory (the caller does file I/O).

use crate::grid::{GridError, GridSpec};
use npyz::WriterBuilder;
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

/// Encode f64 values of shape `shape` as `.npy` bytes.
pub fn encode_f64(shape: &[u64], data: &[f64]) -> Vec<u8> {
    let mut out = Vec::with_capacity(data.len() * 8 + 128);
    {
        let mut w = npyz::WriteOptions::new()
            .default_dtype()
            .shape(shape)
            .writer(&mut out)
            .begin_nd()
            .expect("in-memory write");
        w.extend(data.iter().copied()).expect("in-memory write");
        w.finish().expect("in-memory write");
    }
    out
}

/// Encode u8 values of shape `shape` as `.npy` bytes.
pub fn encode_u8(shape: &[u64], data: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(data.len() + 128);
    {
        let mut w = npyz::WriteOptions::new()
            .default_dtype()
            .shape(shape)
            .writer(&mut out)
            .begin_nd()
            .expect("in-memory write");
        w.extend(data.iter().copied()).expect("in-memory write");
        w.finish().expect("in-memory write");
    }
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
    let npy = npyz::NpyFile::new(reader).map_err(|e| NpyError::Format(one_line(&e)))?;
    let shape = npy.shape().to_vec();
    if shape.len() != 3 || shape.iter().any(|&d| d == 0) {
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
    let values = match descr.trim_matches(|c| c == '\'' || c == '"') {
        "<f8" | "f8" | "=f8" => npy
            .into_vec::<f64>()
            .map_err(|e| NpyError::Format(one_line(&e)))?,
        "<f4" | "f4" | "=f4" => npy
            .into_vec::<f32>()
            .map_err(|e| NpyError::Format(one_line(&e)))?
            .into_iter()
            .map(f64::from)
            .collect(),
        other => return Err(NpyError::DType(other.to_string())),
    };
    Ok((dims, values))
}

fn one_line(e: &std::io::Error) -> String {
    e.to_string().replace('\n', " ")
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let mut h = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': ({shape}), }}");
        while (10 + h.len() + 1) % 64 != 0 {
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

//! `.npy` encoding of voxel arrays (shape (nz, ny, nx), C order) and decoding of raw cost
//! grids, in memory (the caller does file I/O).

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
/// values as f64 (NaN and ±inf kept as they are).
pub fn decode_cost_grid(bytes: &[u8]) -> Result<([usize; 3], Vec<f64>), NpyError> {
    let npy = npyz::NpyFile::new(bytes).map_err(|e| NpyError::Format(e.to_string()))?;
    let shape = npy.shape().to_vec();
    if shape.len() != 3 || shape.iter().any(|&d| d == 0) {
        return Err(NpyError::Shape(shape));
    }
    if npy.order() != npyz::Order::C {
        return Err(NpyError::Order);
    }
    let dims = [shape[0] as usize, shape[1] as usize, shape[2] as usize];
    let dtype = npy.dtype();
    let descr = dtype.descr();
    let values = match descr.trim_matches(|c| c == '\'' || c == '"') {
        "<f8" | "f8" | "=f8" => npy
            .into_vec::<f64>()
            .map_err(|e| NpyError::Format(e.to_string()))?,
        "<f4" | "f4" | "=f4" => npy
            .into_vec::<f32>()
            .map_err(|e| NpyError::Format(e.to_string()))?
            .into_iter()
            .map(f64::from)
            .collect(),
        other => return Err(NpyError::DType(other.to_string())),
    };
    Ok((dims, values))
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

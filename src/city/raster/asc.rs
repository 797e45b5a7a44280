//! The ESRI ASCII grid (`.asc`) reader, streamed.

use super::Raster;
use crate::city::error::ImportError;

/// Whitespace-separated tokens of a byte stream with their 1-based line numbers, read through a
/// `BufRead` so that a file of any size is never held whole (the ESRI grid can be gigabytes on
/// one line). A token longer than [`MAX_TOKEN`] bytes is an error, so memory stays bounded.
struct Tokens<R> {
    r: R,
    line: usize,
    buf: Vec<u8>,
    peeked: Option<(String, usize)>,
}

/// Longest accepted token (a number or a header key), bytes.
const MAX_TOKEN: usize = 64;

impl<R: std::io::BufRead> Tokens<R> {
    fn new(r: R) -> Self {
        Tokens {
            r,
            line: 1,
            buf: Vec::new(),
            peeked: None,
        }
    }

    fn next(&mut self, file: &str) -> Result<Option<(String, usize)>, ImportError> {
        if let Some(t) = self.peeked.take() {
            return Ok(Some(t));
        }
        self.buf.clear();
        let mut start_line = self.line;
        loop {
            let chunk = self.r.fill_buf().map_err(|e| ImportError::read(file, e))?;
            if chunk.is_empty() {
                break;
            }
            let mut used = 0;
            let mut done = false;
            for &b in chunk {
                used += 1;
                if b.is_ascii_whitespace() {
                    if b == b'\n' {
                        self.line += 1;
                    }
                    if !self.buf.is_empty() {
                        done = true;
                        break;
                    }
                    start_line = self.line;
                } else {
                    if self.buf.len() == MAX_TOKEN {
                        return Err(ImportError::file(
                            file,
                            format!(
                                "line {start_line}: a value longer than {MAX_TOKEN} characters"
                            ),
                        ));
                    }
                    self.buf.push(b);
                }
            }
            self.r.consume(used);
            if done {
                break;
            }
        }
        if self.buf.is_empty() {
            return Ok(None);
        }
        let text = String::from_utf8(std::mem::take(&mut self.buf))
            .map_err(|_| ImportError::file(file, format!("line {start_line}: not UTF-8 text")))?;
        Ok(Some((text, start_line)))
    }

    fn peek(&mut self, file: &str) -> Result<Option<&(String, usize)>, ImportError> {
        if self.peeked.is_none() {
            self.peeked = self.next(file)?;
        }
        Ok(self.peeked.as_ref())
    }
}

/// Parse an ESRI ASCII grid held in memory (see [`read_asc`]).
pub fn parse_asc(text: &str, source_name: &str) -> Result<Raster, ImportError> {
    read_asc(text.as_bytes(), source_name)
}

/// Read an ESRI ASCII grid (`ncols`, `nrows`, `xllcorner`|`xllcenter`, `yllcorner`|`yllcenter`,
/// `cellsize` (or `dx` and `dy`), optional `NODATA_value`, one per line; then the values, rows
/// north to south), streamed: memory is the raster itself (grown as values arrive, never
/// reserved from the header alone) plus one token.
pub fn read_asc<R: std::io::BufRead>(reader: R, source_name: &str) -> Result<Raster, ImportError> {
    let file = source_name;
    let mut ncols = None;
    let mut nrows = None;
    let mut xll: Option<(f64, bool)> = None; // (value, is_center)
    let mut yll: Option<(f64, bool)> = None;
    let mut cellsize = None;
    let mut dx = None;
    let mut dy = None;
    let mut nodata = None;
    let mut tokens = Tokens::new(reader);
    while let Some((key, _)) = tokens.peek(file)? {
        if key.parse::<f64>().is_ok() || key.eq_ignore_ascii_case("nan") {
            break; // first data value
        }
        let (key, lineno) = tokens.next(file)?.expect("peeked");
        let val = match tokens.peek(file)? {
            Some((v, l)) if *l == lineno => v.clone(),
            _ => {
                return Err(ImportError::file(
                    file,
                    format!("line {lineno}: header \"{key}\" has no value"),
                ))
            }
        };
        tokens.next(file)?;
        let num = val.parse::<f64>().map_err(|_| {
            ImportError::file(
                file,
                format!("line {lineno}: header {key} value \"{val}\" is not a number"),
            )
        })?;
        let int = |v: f64| -> Result<usize, ImportError> {
            if v >= 1.0 && v.fract() == 0.0 && v < 1e9 {
                Ok(v as usize)
            } else {
                Err(ImportError::file(
                    file,
                    format!("line {lineno}: {key} {val} must be a positive integer"),
                ))
            }
        };
        match key.to_ascii_lowercase().as_str() {
            "ncols" => ncols = Some(int(num)?),
            "nrows" => nrows = Some(int(num)?),
            "xllcorner" => xll = Some((num, false)),
            "xllcenter" => xll = Some((num, true)),
            "yllcorner" => yll = Some((num, false)),
            "yllcenter" => yll = Some((num, true)),
            "cellsize" => cellsize = Some(num),
            "dx" => dx = Some(num),
            "dy" => dy = Some(num),
            "nodata_value" => nodata = Some(num),
            _ => {
                return Err(ImportError::file(
                    file,
                    format!("line {lineno}: unknown header \"{key}\""),
                ))
            }
        }
        // The rest of a header line must be empty.
        if let Some((extra, l)) = tokens.peek(file)? {
            if *l == lineno {
                return Err(ImportError::file(
                    file,
                    format!("line {lineno}: unexpected \"{extra}\" after header {key}"),
                ));
            }
        }
    }
    let need = |v: Option<usize>, k: &str| {
        v.ok_or_else(|| ImportError::file(file, format!("header has no {k}")))
    };
    let ncols = need(ncols, "ncols")?;
    let nrows = need(nrows, "nrows")?;
    let (dlon, dlat) = match (cellsize, dx, dy) {
        (Some(c), _, _) => (c, c),
        (None, Some(x), Some(y)) => (x, y),
        _ => {
            return Err(ImportError::file(
                file,
                "header has no cellsize (or dx and dy)",
            ))
        }
    };
    let (x, xc) =
        xll.ok_or_else(|| ImportError::file(file, "header has no xllcorner or xllcenter"))?;
    let (y, yc) =
        yll.ok_or_else(|| ImportError::file(file, "header has no yllcorner or yllcenter"))?;
    let west = if xc { x - dlon / 2.0 } else { x };
    let south = if yc { y - dlat / 2.0 } else { y };
    let total = ncols
        .checked_mul(nrows)
        .filter(|&t| t <= 500_000_000)
        .ok_or_else(|| {
            ImportError::file(
                file,
                format!("{ncols} × {nrows} pixels is too large a raster; crop it to the grid"),
            )
        })?;
    // Grown as values arrive: a header alone never reserves the raster.
    let mut data = Vec::with_capacity(total.min(1 << 16));
    while let Some((t, line)) = tokens.next(file)? {
        let v = t.parse::<f64>().map_err(|_| {
            ImportError::file(file, format!("line {line}: value \"{t}\" is not a number"))
        })?;
        if data.len() == total {
            return Err(ImportError::file(
                file,
                format!("line {line}: more than ncols × nrows = {total} values"),
            ));
        }
        data.push(v);
    }
    if data.len() != total {
        return Err(ImportError::file(
            file,
            format!(
                "expected ncols × nrows = {ncols} × {nrows} = {total} values, found {}",
                data.len()
            ),
        ));
    }
    Raster {
        ncols,
        nrows,
        west_deg: west,
        north_deg: south + nrows as f64 * dlat,
        dlon_deg: dlon,
        dlat_deg: dlat,
        data,
        nodata,
    }
    .checked(file)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn asc_is_streamed_with_bounded_memory() {
        let head = "ncols 20000\nnrows 20000\nxllcorner 103.8\nyllcorner 1.27\ncellsize 0.0001\n";
        // A header promising 400 M values reserves nothing: the error comes at once.
        let e = parse_asc(&format!("{head}1 2 3\n"), "dem.asc").unwrap_err();
        assert!(e.to_string().contains("found 3"), "{e}");
        // One endless token is refused after MAX_TOKEN bytes, not buffered.
        let long = format!("{head}{}", "7".repeat(10_000));
        let e = parse_asc(&long, "dem.asc").unwrap_err();
        assert_eq!(
            e.to_string(),
            "dem.asc: line 6: a value longer than 64 characters"
        );
        // All values on one line, CRLF line ends, a tiny BufReader buffer: same raster.
        let text = "ncols 2\r\nnrows 2\r\nxllcorner 103.8\r\nyllcorner 1.27\r\ncellsize 0.1\r\n1 2 3 4\r\n";
        let r = read_asc(
            std::io::BufReader::with_capacity(3, text.as_bytes()),
            "dem.asc",
        )
        .unwrap();
        assert_eq!(r.data, vec![1.0, 2.0, 3.0, 4.0]);
        // A header value on the next line is missing, extra tokens on a header line are refused.
        let e = parse_asc("ncols\n2\n", "dem.asc").unwrap_err();
        assert_eq!(
            e.to_string(),
            "dem.asc: line 1: header \"ncols\" has no value"
        );
        let e = parse_asc("ncols 2 3\n", "dem.asc").unwrap_err();
        assert_eq!(
            e.to_string(),
            "dem.asc: line 1: unexpected \"3\" after header ncols"
        );
    }

    #[test]
    fn asc_errors_name_file_and_line() {
        let e = parse_asc(
            "ncols 2\nnrows 2\nxllcorner 103.8\nyllcorner 1.27\ncellsize x\n1 2\n3 4\n",
            "dem.asc",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "dem.asc: line 5: header cellsize value \"x\" is not a number"
        );
        let e = parse_asc(
            "ncols 2\nnrows 2\nxllcorner 103.8\nyllcorner 1.27\ncellsize 0.1\n1 2\n3 q\n",
            "dem.asc",
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "dem.asc: line 7: value \"q\" is not a number"
        );
        let e = parse_asc(
            "ncols 2\nnrows 2\nxllcorner 103.8\nyllcorner 1.27\ncellsize 0.1\n1 2\n3\n",
            "dem.asc",
        )
        .unwrap_err();
        assert!(e.to_string().contains("found 3"), "{e}");
        let e = parse_asc(
            "ncols 2\nnrows 2\nxllcorner 350000\nyllcorner 140000\ncellsize 30\n1 2\n3 4\n",
            "dem.asc",
        )
        .unwrap_err();
        assert!(e.to_string().contains("EPSG:4326"), "{e}");
        let e = parse_asc(
            "ncols 2\nxllcorner 103.8\nyllcorner 1.27\ncellsize 0.1\n1 2\n3 4\n",
            "dem.asc",
        )
        .unwrap_err();
        assert!(e.to_string().contains("no nrows"), "{e}");
    }
}

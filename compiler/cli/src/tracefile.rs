//! Trace files for `stlc eval`: CSV with a header row (vector components as `v[0]`,
//! `v[1]`, …) and NumPy `.npz` archives (one array per signal: shape `(N,)` for a scalar
//! or a boolean, `(N, k)` for a vector).

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use stlc_compiler::types::{Ty, MAX_VECTOR_WIDTH};

/// One column of samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// `x` or `v[1]`.
    pub name: String,
    pub values: Vec<f64>,
    pub is_bool: bool,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct TraceData {
    pub columns: Vec<Column>,
    /// `.npz` only: each array's name and shape, for messages about shapes.
    pub arrays: Vec<(String, Vec<usize>)>,
}

#[derive(Debug)]
pub enum TraceFileError {
    Io(PathBuf, std::io::Error),
    Format(PathBuf, String),
}

impl fmt::Display for TraceFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TraceFileError::Io(p, e) => write!(f, "cannot read `{}`: {e}", p.display()),
            TraceFileError::Format(p, m) => write!(f, "`{}`: {m}", p.display()),
        }
    }
}

impl std::error::Error for TraceFileError {}

impl TraceData {
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns
            .iter()
            .find(|c| c.name == name)
            .map(|c| c.values.as_slice())
    }

    /// The component indices of each vector among the columns (`v[0]`, `v[2]` → `v: [0, 2]`),
    /// sorted.
    fn components(&self) -> BTreeMap<&str, Vec<usize>> {
        let mut vectors: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
        for (base, i) in self.columns.iter().filter_map(|c| split_component(&c.name)) {
            vectors.entry(base).or_default().push(i);
        }
        for idx in vectors.values_mut() {
            idx.sort_unstable();
        }
        vectors
    }

    /// The signals the columns make up: `v[0]`, `v[1]`, … form a `vec2` named `v`.
    pub fn signals(&self) -> Vec<(String, Ty)> {
        let mut out: Vec<(String, Ty)> = self
            .columns
            .iter()
            .filter(|c| split_component(&c.name).is_none())
            .map(|c| {
                (
                    c.name.clone(),
                    if c.is_bool { Ty::Bool } else { Ty::Scalar },
                )
            })
            .collect();
        for (base, idx) in self.components() {
            // Only a complete run v[0..k] is a vector; anything else stays scalar columns.
            if idx.iter().enumerate().all(|(i, &k)| i == k) {
                out.push((base.to_string(), Ty::Vec(idx.len())));
            }
        }
        out
    }
}

impl TraceData {
    /// For ad-hoc formulas, whose signals are whatever the trace holds: every vector is a
    /// complete run of components `v[0]` … `v[k-1]`, each once, and no name is both a
    /// column and a vector. Anything else would silently drop or shadow columns.
    pub fn check_vectors(&self) -> Result<(), String> {
        for (base, idx) in self.components() {
            if self.columns.iter().any(|c| c.name == base) {
                return Err(format!(
                    "`{base}` is both a column and a vector (`{base}[i]` columns): rename one"
                ));
            }
            if idx.len() > MAX_VECTOR_WIDTH {
                return Err(format!(
                    "vector `{base}` has {} components; a vector signal has 1 to {MAX_VECTOR_WIDTH}",
                    idx.len()
                ));
            }
            if let Some(w) = idx.windows(2).find(|w| w[0] == w[1]) {
                return Err(format!("component `{base}[{}]` appears twice", w[0]));
            }
            if let Some((i, _)) = idx.iter().enumerate().find(|(i, &k)| *i != k) {
                return Err(format!(
                    "vector `{base}` has components {} but no `{base}[{i}]`: a vector's columns are `{base}[0]` … `{base}[k-1]`",
                    idx.iter().map(|k| format!("`{base}[{k}]`")).collect::<Vec<_>>().join(", ")
                ));
            }
        }
        Ok(())
    }

    /// Checks that every declared signal in `declared` is in the trace with its declared
    /// shape: a scalar or boolean as one column (an `(N,)` array), a `vecK` as exactly the
    /// columns `v[0]` … `v[K-1]` (an `(N, K)` array). A wider vector is an error, not
    /// truncated; a signal with no columns at all is left to the caller ("missing").
    pub fn check_shapes(&self, declared: &[(String, Ty)]) -> Result<(), String> {
        let vectors = self.components();
        for (name, ty) in declared {
            let plain = self.columns.iter().any(|c| &c.name == name);
            let comps = vectors.get(name.as_str()).cloned().unwrap_or_default();
            if !plain && comps.is_empty() {
                continue;
            }
            let expected = match ty {
                Ty::Vec(k) => format!(
                    "a {ty}: shape (N, {k}), columns `{name}[0]` … `{name}[{}]`",
                    k.saturating_sub(1)
                ),
                _ => format!("a {ty}: shape (N,), one column `{name}`"),
            };
            let given = match self.arrays.iter().find(|(n, _)| n == name) {
                Some((_, shape)) => format!(
                    "the array `{name}` has shape ({})",
                    shape
                        .iter()
                        .map(|d| d.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                        + if shape.len() == 1 { "," } else { "" }
                ),
                None if plain && !comps.is_empty() => {
                    format!("the trace has both a column `{name}` and components `{name}[i]`")
                }
                None if plain => format!("the trace has one column `{name}`"),
                None => format!(
                    "the trace has {} component column{} ({})",
                    comps.len(),
                    if comps.len() == 1 { "" } else { "s" },
                    comps
                        .iter()
                        .map(|i| format!("`{name}[{i}]`"))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            };
            let fits = match ty {
                Ty::Vec(k) => !plain && comps.iter().copied().eq(0..*k),
                _ => {
                    plain
                        && comps.is_empty()
                        && self.arrays.iter().all(|(n, s)| n != name || s.len() == 1)
                }
            };
            if !fits {
                return Err(format!(
                    "signal `{name}`: {given}, but `{name}` is {expected}"
                ));
            }
        }
        Ok(())
    }
}

fn split_component(name: &str) -> Option<(&str, usize)> {
    let open = name.find('[')?;
    let inner = name[open + 1..].strip_suffix(']')?;
    Some((&name[..open], inner.trim().parse().ok()?))
}

/// Largest trace file read (and largest array inside an `.npz`, after decompression):
/// a million samples of 60 float64 columns is under 500 MB. Reading stops there, so
/// `/dev/zero` or a zip bomb is an error, not an exhausted machine.
pub const MAX_TRACE_BYTES: usize = 1 << 30;

/// Reads a `.csv` or `.npz` trace.
pub fn read(path: &Path) -> Result<TraceData, TraceFileError> {
    let io = |e| TraceFileError::Io(path.to_path_buf(), e);
    let fail = |m: String| TraceFileError::Format(path.to_path_buf(), m);
    let file = std::fs::File::open(path).map_err(io)?;
    let too_large = || {
        fail(format!(
            "larger than {} MiB, the limit for a trace file",
            MAX_TRACE_BYTES >> 20
        ))
    };
    if file.metadata().map_err(io)?.len() > MAX_TRACE_BYTES as u64 {
        return Err(too_large());
    }
    let bytes = stlc_compiler::read_bounded(file, MAX_TRACE_BYTES)
        .map_err(io)?
        .ok_or_else(too_large)?;
    match path.extension().and_then(|e| e.to_str()) {
        Some("npz") => read_npz(&bytes).map_err(fail),
        _ => {
            let text = String::from_utf8(bytes)
                .map_err(|_| fail("not UTF-8 text; traces are CSV or .npz".into()))?;
            read_csv(&text).map_err(fail)
        }
    }
}

/// CSV: a header row of names, then one row of numbers per sample.
pub fn read_csv(text: &str) -> Result<TraceData, String> {
    // Spreadsheet programs often start a UTF-8 CSV with a byte-order mark.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
    let Some((_, header)) = lines.next() else {
        return Err("empty file: expected a header row of signal names".into());
    };
    let names: Vec<String> = header
        .split(',')
        .map(|h| h.trim().trim_matches('"').to_string())
        .collect();
    for (i, n) in names.iter().enumerate() {
        if n.is_empty() {
            return Err(format!("column {} of the header has no name", i + 1));
        }
        if names[..i].contains(n) {
            return Err(format!("column `{n}` appears twice in the header"));
        }
    }
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    for (lineno, line) in lines {
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != names.len() {
            return Err(format!(
                "line {}: {} fields, but the header has {}",
                lineno + 1,
                fields.len(),
                names.len()
            ));
        }
        for ((f, col), name) in fields.iter().zip(&mut cols).zip(&names) {
            let v: f64 = f.trim().parse().map_err(|_| {
                format!(
                    "line {}: `{}` in column `{name}` is not a number",
                    lineno + 1,
                    f.trim()
                )
            })?;
            col.push(v);
        }
    }
    Ok(TraceData {
        columns: names
            .into_iter()
            .zip(cols)
            .map(|(name, values)| Column {
                name,
                values,
                is_bool: false,
            })
            .collect(),
        arrays: Vec::new(),
    })
}

/// NumPy `.npz`: a zip of `.npy` arrays (stored or deflated, as `np.savez` and
/// `np.savez_compressed` write them).
pub fn read_npz(bytes: &[u8]) -> Result<TraceData, String> {
    let mut archive = zip::ZipArchive::new(std::io::Cursor::new(bytes))
        .map_err(|e| format!("not an .npz archive: {e}"))?;
    let mut columns = Vec::new();
    let mut arrays = Vec::new();
    for i in 0..archive.len() {
        let mut entry = archive
            .by_index(i)
            .map_err(|e| format!("bad archive entry: {e}"))?;
        let name = entry
            .name()
            .map_err(|e| format!("bad entry name: {e}"))?
            .trim_end_matches(".npy")
            .to_string();
        let data = stlc_compiler::read_bounded(&mut entry, MAX_TRACE_BYTES)
            .map_err(|e| format!("array `{name}`: {e}"))?
            .ok_or_else(|| {
                format!(
                    "array `{name}` is larger than {} MiB uncompressed",
                    MAX_TRACE_BYTES >> 20
                )
            })?;
        if arrays.iter().any(|(n, _)| *n == name) {
            return Err(format!("array `{name}` appears twice in the archive"));
        }
        let array = parse_npy(&data).map_err(|e| format!("array `{name}`: {e}"))?;
        arrays.push((name.clone(), array.shape.clone()));
        match array.shape.as_slice() {
            [_] => columns.push(Column {
                name,
                values: array.data,
                is_bool: array.is_bool,
            }),
            [n, k] => {
                for j in 0..*k {
                    let values = (0..*n).map(|r| array.data[r * k + j]).collect();
                    columns.push(Column {
                        name: format!("{name}[{j}]"),
                        values,
                        is_bool: array.is_bool,
                    });
                }
            }
            s => {
                return Err(format!(
                    "array `{name}` has shape {s:?}; expected (N,) or (N, k)"
                ))
            }
        }
    }
    Ok(TraceData { columns, arrays })
}

#[derive(Debug)]
struct Npy {
    shape: Vec<usize>,
    /// Row-major.
    data: Vec<f64>,
    is_bool: bool,
}

/// One `.npy` array, read with `ndarray-npy` and widened to f64 in row-major order.
///
/// The header is read first, and its shape checked against the bytes that follow, so that
/// a hostile header (`shape: (10**15,)` over a few bytes) is an error here instead of an
/// allocation that aborts the process inside the reader.
fn parse_npy(b: &[u8]) -> Result<Npy, String> {
    use ndarray_npy::npy::header::Header;
    use py_literal::Value;

    check_header_length(b)?;
    let mut rest = b;
    let header = Header::from_reader(&mut rest).map_err(|e| format!("not a .npy array: {e}"))?;
    let descr = match &header.type_descriptor {
        Value::String(d) => d.clone(),
        other => {
            return Err(format!(
                "unsupported dtype `{other}`; use float64, float32, integers or bool"
            ))
        }
    };
    let unsupported =
        || format!("unsupported dtype `{descr}`; use float64, float32, integers or bool");
    let elem = Elem::parse(&descr).ok_or_else(unsupported)?;
    let shape = header.shape.clone();
    let shape_text = || {
        let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
        dims.join(", ")
    };
    // ndarray refuses (with a panic inside ndarray-npy) a shape whose non-zero axes
    // multiply past isize::MAX bytes, even when another axis is 0: check that first.
    let too_large = || format!("shape ({}) is too large", shape_text());
    let nonzero = shape
        .iter()
        .filter(|&&d| d != 0)
        .try_fold(elem.size(), |a, &d| a.checked_mul(d))
        .filter(|&n| n <= isize::MAX as usize)
        .ok_or_else(too_large)?;
    let bytes = if shape.contains(&0) { 0 } else { nonzero };
    if rest.len() < bytes {
        return Err(format!(
            "truncated data: {} bytes for shape ({})",
            rest.len(),
            shape_text()
        ));
    }
    // Trailing bytes after the data are ignored, as NumPy's own reader does.
    let exact = &b[..b.len() - rest.len() + bytes];
    let data = elem.read(exact).map_err(|e| format!("bad data: {e}"))?;
    Ok(Npy {
        shape,
        data,
        is_bool: elem == Elem::Bool,
    })
}

/// The header's declared length against the bytes there are: the reader allocates what
/// the preamble says (up to 4 GiB in format 2 and 3) before it reads a byte of it.
fn check_header_length(b: &[u8]) -> Result<(), String> {
    const MAGIC: &[u8] = b"\x93NUMPY";
    if b.len() < MAGIC.len() + 2 || &b[..MAGIC.len()] != MAGIC {
        return Err("not a .npy array: no NumPy magic string".into());
    }
    let (len, start) = match b[MAGIC.len()] {
        1 if b.len() >= 10 => (u64::from(u16::from_le_bytes([b[8], b[9]])), 10),
        2 | 3 if b.len() >= 12 => (
            u64::from(u32::from_le_bytes([b[8], b[9], b[10], b[11]])),
            12,
        ),
        1..=3 => return Err("not a .npy array: the file ends inside its preamble".into()),
        v => return Err(format!("not a .npy array: unknown format version {v}")),
    };
    let have = (b.len() - start) as u64;
    if len > have {
        return Err(format!(
            "not a .npy array: the header says it is {len} bytes long, but only {have} follow"
        ));
    }
    Ok(())
}

/// The element types a trace array may have, by NumPy's type code (`descr` without the
/// byte-order character).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Elem {
    F8,
    F4,
    I8,
    I4,
    I2,
    I1,
    U8,
    U4,
    U2,
    U1,
    Bool,
}

impl Elem {
    /// `<f8`, `>i4`, `|b1`, …: the byte order first (`|` only for single bytes).
    fn parse(descr: &str) -> Option<Elem> {
        let (order, code) = descr.split_at_checked(1)?;
        let elem = match code {
            "f8" => Elem::F8,
            "f4" => Elem::F4,
            "i8" => Elem::I8,
            "i4" => Elem::I4,
            "i2" => Elem::I2,
            "i1" => Elem::I1,
            "u8" => Elem::U8,
            "u4" => Elem::U4,
            "u2" => Elem::U2,
            "u1" => Elem::U1,
            "b1" => Elem::Bool,
            _ => return None,
        };
        match order {
            "<" | ">" => Some(elem),
            "|" if elem.size() == 1 => Some(elem),
            _ => None,
        }
    }

    fn size(self) -> usize {
        match self {
            Elem::F8 | Elem::I8 | Elem::U8 => 8,
            Elem::F4 | Elem::I4 | Elem::U4 => 4,
            Elem::I2 | Elem::U2 => 2,
            Elem::I1 | Elem::U1 | Elem::Bool => 1,
        }
    }

    /// The whole array (header and exactly its data), in logical row-major order whatever
    /// the file's layout, as f64.
    fn read(self, npy: &[u8]) -> Result<Vec<f64>, ndarray_npy::ReadNpyError> {
        use ndarray::ArrayD;
        use ndarray_npy::ReadNpyExt;

        fn widen<T: ndarray_npy::ReadableElement + Copy>(
            npy: &[u8],
            f: impl Fn(T) -> f64,
        ) -> Result<Vec<f64>, ndarray_npy::ReadNpyError> {
            Ok(ArrayD::<T>::read_npy(npy)?.iter().map(|&x| f(x)).collect())
        }
        match self {
            Elem::F8 => widen(npy, |x: f64| x),
            Elem::F4 => widen(npy, |x: f32| x as f64),
            Elem::I8 => widen(npy, |x: i64| x as f64),
            Elem::I4 => widen(npy, |x: i32| x as f64),
            Elem::I2 => widen(npy, |x: i16| x as f64),
            Elem::I1 => widen(npy, |x: i8| x as f64),
            Elem::U8 => widen(npy, |x: u64| x as f64),
            Elem::U4 => widen(npy, |x: u32| x as f64),
            Elem::U2 => widen(npy, |x: u16| x as f64),
            Elem::U1 => widen(npy, |x: u8| x as f64),
            Elem::Bool => widen(npy, |x: bool| if x { 1.0 } else { 0.0 }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_with_vectors() {
        let t = read_csv("x, v[0], v[1]\n1, 2, 3\n4,5,6\n").unwrap();
        assert_eq!(t.column("v[1]"), Some(&[3.0, 6.0][..]));
        let sig = t.signals();
        assert!(sig.contains(&("v".into(), Ty::Vec(2))));
        assert!(sig.contains(&("x".into(), Ty::Scalar)));
        assert!(read_csv("x,y\n1\n").unwrap_err().contains("line 2"));
        assert!(read_csv("x\nabc\n").unwrap_err().contains("`abc`"));
    }

    #[test]
    fn npy_header() {
        let header = "{'descr': '<f8', 'fortran_order': False, 'shape': (2, 2), }\n";
        let mut b = b"\x93NUMPY\x01\x00".to_vec();
        b.extend_from_slice(&(header.len() as u16).to_le_bytes());
        b.extend_from_slice(header.as_bytes());
        for v in [1.0f64, 2.0, 3.0, 4.0] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        let a = parse_npy(&b).unwrap();
        assert_eq!(a.shape, vec![2, 2]);
        assert_eq!(a.data, vec![1.0, 2.0, 3.0, 4.0]);
        assert!(parse_npy(b"garbage").is_err());
    }

    #[test]
    fn a_header_longer_than_the_file_is_refused_before_it_is_read() {
        // Format 2 declares a 4 GiB header over a few bytes: the reader would allocate it.
        let mut b = b"\x93NUMPY\x02\x00".to_vec();
        b.extend_from_slice(&u32::MAX.to_le_bytes());
        b.extend_from_slice(b"{'descr': '<f8'");
        let e = parse_npy(&b).unwrap_err();
        assert!(
            e.contains("4294967295 bytes long, but only 15 follow"),
            "{e}"
        );
        let mut v1 = b"\x93NUMPY\x01\x00".to_vec();
        v1.extend_from_slice(&u16::MAX.to_le_bytes());
        assert!(parse_npy(&v1).unwrap_err().contains("65535 bytes long"));
        assert!(parse_npy(b"\x93NUMPY\x02\x00\x01")
            .unwrap_err()
            .contains("preamble"));
        assert!(parse_npy(b"\x93NUMPY\x09\x00\x01\x00")
            .unwrap_err()
            .contains("version 9"));
    }

    fn npy(descr: &str, shape: &str, body: &[u8]) -> Vec<u8> {
        let header =
            format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}\n");
        let mut b = b"\x93NUMPY\x01\x00".to_vec();
        b.extend_from_slice(&(header.len() as u16).to_le_bytes());
        b.extend_from_slice(header.as_bytes());
        b.extend_from_slice(body);
        b
    }

    /// `arr.astype('>f8')` (or data from a big-endian machine) reads as the same numbers;
    /// it used to be refused as an "unsupported dtype" although it is a float64.
    #[test]
    fn big_endian_arrays() {
        let mut body = Vec::new();
        for v in [1.5f64, -2.0] {
            body.extend_from_slice(&v.to_be_bytes());
        }
        assert_eq!(
            parse_npy(&npy(">f8", "(2,)", &body)).unwrap().data,
            vec![1.5, -2.0]
        );
        let body: Vec<u8> = [-3i32, 70000]
            .iter()
            .flat_map(|v| v.to_be_bytes())
            .collect();
        assert_eq!(
            parse_npy(&npy(">i4", "(2,)", &body)).unwrap().data,
            vec![-3.0, 70000.0]
        );
        let body: Vec<u8> = [0.25f32].iter().flat_map(|v| v.to_be_bytes()).collect();
        assert_eq!(
            parse_npy(&npy(">f4", "(1,)", &body)).unwrap().data,
            vec![0.25]
        );
        let body: Vec<u8> = [65000u16].iter().flat_map(|v| v.to_be_bytes()).collect();
        assert_eq!(
            parse_npy(&npy(">u2", "(1,)", &body)).unwrap().data,
            vec![65000.0]
        );
    }

    /// Every type code, little-endian, and the ones that are not numbers.
    #[test]
    fn dtypes() {
        let cases: &[(&str, Vec<u8>, f64)] = &[
            ("<f8", (-0.5f64).to_le_bytes().to_vec(), -0.5),
            ("<f4", 0.5f32.to_le_bytes().to_vec(), 0.5),
            ("<i8", (-7i64).to_le_bytes().to_vec(), -7.0),
            ("<i4", (-7i32).to_le_bytes().to_vec(), -7.0),
            ("<i2", (-7i16).to_le_bytes().to_vec(), -7.0),
            ("|i1", vec![0xf9], -7.0),
            ("<u8", 7u64.to_le_bytes().to_vec(), 7.0),
            ("<u4", 7u32.to_le_bytes().to_vec(), 7.0),
            ("<u2", 7u16.to_le_bytes().to_vec(), 7.0),
            ("|u1", vec![0xf9], 249.0),
            ("|b1", vec![1], 1.0),
        ];
        for (descr, body, want) in cases {
            let a = parse_npy(&npy(descr, "(1,)", body)).unwrap();
            assert_eq!(a.data, vec![*want], "{descr}");
            assert_eq!(a.is_bool, *descr == "|b1");
        }
        // A non-ASCII header is not .npy at all (versions 1 and 2 are ASCII).
        assert!(parse_npy(&npy("é8", "(1,)", &[0; 16])).is_err());
        for bad in ["<c16", "<U3", "|f8", "=f8", "", "<"] {
            let e = parse_npy(&npy(bad, "(1,)", &[0; 16])).unwrap_err();
            assert!(e.contains("unsupported dtype"), "{bad}: {e}");
        }
    }

    /// `np.asfortranarray` writes columns first; rows come back in row-major order.
    #[test]
    fn fortran_order() {
        let header = "{'descr': '<f8', 'fortran_order': True, 'shape': (2, 3), }\n";
        let mut b = b"\x93NUMPY\x01\x00".to_vec();
        b.extend_from_slice(&(header.len() as u16).to_le_bytes());
        b.extend_from_slice(header.as_bytes());
        // [[1, 2, 3], [4, 5, 6]] stored column by column.
        for v in [1.0f64, 4.0, 2.0, 5.0, 3.0, 6.0] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        let a = parse_npy(&b).unwrap();
        assert_eq!(a.data, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    }

    /// A header may claim any shape; the bytes decide, before anything is allocated.
    #[test]
    fn hostile_shapes() {
        let e = parse_npy(&npy("<f8", "(1000000000000000,)", &[0; 16])).unwrap_err();
        assert!(e.contains("truncated data: 16 bytes"), "{e}");
        let e = parse_npy(&npy("<f8", "(4294967296, 4294967296)", &[0; 16])).unwrap_err();
        assert!(e.contains("too large"), "{e}");
        let e = parse_npy(&npy("<f8", "(3,)", &[0; 16])).unwrap_err();
        assert!(e.contains("truncated"), "{e}");
        // Extra bytes after the data are ignored.
        assert_eq!(
            parse_npy(&npy("<f8", "(1,)", &[0; 16])).unwrap().data,
            vec![0.0]
        );
    }

    mod never_panic {
        use super::*;
        use proptest::prelude::*;

        fn npy_bytes() -> impl Strategy<Value = Vec<u8>> {
            // A real magic and version, then a header and body of any bytes, or a
            // well-formed header with an arbitrary shape and dtype over random data.
            let raw = (
                prop_oneof![Just(1u8), Just(2u8), any::<u8>()],
                proptest::collection::vec(any::<u8>(), 0..300),
            )
                .prop_map(|(v, rest)| {
                    let mut b = b"\x93NUMPY".to_vec();
                    b.push(v);
                    b.push(0);
                    b.extend(rest);
                    b
                });
            let shaped = (
                prop_oneof![
                    Just("<f8"),
                    Just("<f4"),
                    Just("|b1"),
                    Just("<i8"),
                    Just("|u1"),
                    Just(">f8")
                ],
                proptest::collection::vec(
                    prop_oneof![0usize..5, Just(usize::MAX), Just(1usize << 40)],
                    0..4,
                ),
                any::<bool>(),
                proptest::collection::vec(any::<u8>(), 0..200),
            )
                .prop_map(|(descr, shape, fortran, body)| {
                    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
                    let header = format!(
                        "{{'descr': '{descr}', 'fortran_order': {}, 'shape': ({}{}), }}\n",
                        if fortran { "True" } else { "False" },
                        dims.join(", "),
                        if dims.len() == 1 { "," } else { "" }
                    );
                    let mut b = b"\x93NUMPY\x01\x00".to_vec();
                    b.extend_from_slice(&(header.len() as u16).to_le_bytes());
                    b.extend_from_slice(header.as_bytes());
                    b.extend(body);
                    b
                });
            prop_oneof![raw, shaped]
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(512))]

            #[test]
            fn csv(text in "(\\PC|[,\\[\\]#\r\n\u{feff}]){0,200}") {
                if let Ok(t) = read_csv(&text) {
                    let n = t.columns.first().map_or(0, |c| c.values.len());
                    prop_assert!(t.columns.iter().all(|c| c.values.len() == n));
                    let _ = t.signals();
                    let _ = t.check_shapes(&[("x".into(), Ty::Vec(3)), ("v".into(), Ty::Scalar)]);
                }
            }

            #[test]
            fn npy(b in npy_bytes()) {
                if let Ok(a) = parse_npy(&b) {
                    prop_assert_eq!(a.data.len(), a.shape.iter().product::<usize>());
                }
            }

            #[test]
            fn npz(b in proptest::collection::vec(any::<u8>(), 0..400)) {
                let _ = read_npz(&b);
            }
        }
    }
}

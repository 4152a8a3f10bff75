//! CSV recordings: one row per pose, read as a stream of rows in SI units.
//!
//! The format (also in `docs/recordings.md`):
//! - One header row naming the columns (default), or none (`header: false`,
//!   columns by zero-based index). Fields separated by `delimiter` (default
//!   `,`); lines starting with `#` are comments; `\n` or `\r\n` line ends.
//! - Columns: time, x, y and optionally z. Default names `t`, `x`, `y` and
//!   `z` (used when the header has it); without a header indices 0, 1, 2.
//!   Other columns are ignored.
//! - Time in s, ms or ns ([`TimeUnit`]), strictly increasing.
//! - Lengths in m, mm or px ([`LengthUnit`]); px need the pixel size in m.
//!
//! Every error names the line (1-based, as an editor shows it) and, where
//! there is one, the column. Nothing is returned for a file with an error:
//! callers that write outputs do so only after a whole file was read.

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

/// Longest line accepted, bytes (a pose row is well under 200 bytes; the
/// limit stops a file without line ends from being read into memory).
pub const MAX_LINE_BYTES: usize = 4096;

/// Largest coordinate accepted after the unit conversion, m. A hand
/// controller's or a screen's workspace is well under a metre; a value
/// past 10 m almost always means the wrong `units` (millimetres read as
/// metres, pixels without their size).
pub const MAX_COORDINATE_M: f64 = 10.0;

/// Unit of the time column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeUnit {
    /// Seconds (the default).
    #[default]
    S,
    /// Milliseconds.
    Ms,
    /// Nanoseconds (integers, e.g. ROS stamps).
    Ns,
}

impl TimeUnit {
    /// Nanoseconds per unit.
    pub fn ns(self) -> f64 {
        match self {
            Self::S => 1e9,
            Self::Ms => 1e6,
            Self::Ns => 1.0,
        }
    }
}

/// Unit of the position columns.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LengthUnit {
    /// Metres (the default).
    #[default]
    M,
    /// Millimetres.
    Mm,
    /// Pixels of the given size, m per pixel.
    Px(f64),
}

impl LengthUnit {
    /// Metres per unit.
    pub fn scale(self) -> f64 {
        match self {
            Self::M => 1.0,
            Self::Mm => 1e-3,
            Self::Px(s) => s,
        }
    }
}

/// A column, by header name or by zero-based index.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub enum Column {
    /// Matched against the header (exact, after trimming spaces).
    Name(String),
    /// Zero-based field index.
    Index(usize),
}

impl Column {
    /// `"3"` is an index, anything else a name.
    pub fn parse(text: &str) -> Self {
        match text.trim().parse::<usize>() {
            Ok(i) => Self::Index(i),
            Err(_) => Self::Name(text.trim().to_string()),
        }
    }
}

/// How to read a CSV recording.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CsvOptions {
    /// Whether the first non-comment line names the columns.
    pub header: bool,
    /// Field separator (one byte).
    pub delimiter: u8,
    /// Time, x, y columns; `None` takes the defaults (module docs).
    pub columns: Option<[Column; 3]>,
    /// The z column: `None` uses a `z` header column if there is one.
    pub z: Option<Column>,
    /// Unit of the time column.
    pub time: TimeUnit,
    /// Unit of the position columns.
    pub length: LengthUnit,
}

impl Default for CsvOptions {
    fn default() -> Self {
        Self {
            header: true,
            delimiter: b',',
            columns: None,
            z: None,
            time: TimeUnit::S,
            length: LengthUnit::M,
        }
    }
}

/// What is wrong with a CSV file, and where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CsvProblem {
    /// The file cannot be read.
    #[error("cannot be read: {0}")]
    Io(String),
    /// No data row (empty, only a header, or only comments).
    #[error("no data row (the file is empty or has only a header)")]
    Empty,
    /// A named column is not in the header.
    #[error("no column `{name}`; the header has: {header}")]
    NoSuchColumn {
        /// The column asked for.
        name: String,
        /// The header's fields, comma-separated.
        header: String,
    },
    /// A row has too few fields for a column.
    #[error("missing field {index} (the row has {fields} fields)")]
    MissingField {
        /// Zero-based index of the field.
        index: usize,
        /// Fields in the row.
        fields: usize,
    },
    /// A field is not a number.
    #[error("`{text}` is not a number")]
    NotANumber {
        /// The field, as in the file (cut to 40 bytes).
        text: String,
    },
    /// A field is NaN or infinite.
    #[error("`{text}` is not finite")]
    NonFinite {
        /// The field.
        text: String,
    },
    /// Time does not increase from the previous row.
    #[error("time {this} does not increase (the previous row has {previous}); rows must be in strictly increasing time")]
    TimeNotIncreasing {
        /// The previous row's time, in the file's unit.
        previous: f64,
        /// This row's time, in the file's unit.
        this: f64,
    },
    /// A time past ±292 years in ns.
    #[error("time {value} is out of range for nanoseconds")]
    TimeOutOfRange {
        /// The value, in the file's unit.
        value: f64,
    },
    /// A coordinate beyond [`MAX_COORDINATE_M`] after conversion.
    #[error("{value_m} m is beyond {MAX_COORDINATE_M} m: wrong units? (set the length unit: m, mm, or px with the pixel size)")]
    WrongUnits {
        /// The value in metres.
        value_m: f64,
    },
    /// A line longer than [`MAX_LINE_BYTES`].
    #[error("the line is longer than {MAX_LINE_BYTES} bytes")]
    LineTooLong,
    /// A field that is not UTF-8 or a malformed quoted field.
    #[error("malformed field: {0}")]
    Malformed(String),
    /// Options that cannot work (pixel size not positive, one column twice).
    #[error("{0}")]
    Options(String),
}

/// A CSV error naming the file, the line and the column.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}:{line}{}: {problem}", path.display(), column.as_ref().map_or(String::new(), |c| format!(", column `{c}`")))]
pub struct CsvError {
    /// The file.
    pub path: PathBuf,
    /// Line, 1-based (0: the options, before any line).
    pub line: u64,
    /// The column, by its header name or index, where one is concerned.
    pub column: Option<String>,
    /// What is wrong.
    pub problem: CsvProblem,
}

/// One pose row, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// Line in the file, 1-based.
    pub line: u64,
    /// Time, ns on the file's clock.
    pub t_ns: i64,
    /// Position, m (z = 0 without a z column).
    pub p: [f64; 3],
}

/// What reading a file found.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CsvSummary {
    /// Data rows read.
    pub rows: u64,
    /// Whether a z column was read.
    pub has_z: bool,
    /// Names of the time, x, y (and z) columns as used.
    pub columns: Vec<String>,
    /// Time of the first row, ns.
    pub first_ns: i64,
    /// Time of the last row, ns.
    pub last_ns: i64,
}

/// Counts lines and refuses one longer than [`MAX_LINE_BYTES`] before the
/// CSV parser buffers it.
struct LineLimit<R> {
    inner: R,
    since_newline: usize,
    newlines: u64,
}

/// The marker error of [`LineLimit`], with the 1-based line.
#[derive(Debug)]
struct TooLong(u64);

impl std::fmt::Display for TooLong {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "line {} too long", self.0)
    }
}

impl std::error::Error for TooLong {}

impl<R: Read> Read for LineLimit<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        let chunk = &buf[..n];
        let mut start = 0;
        for i in memchr::memchr_iter(b'\n', chunk) {
            if self.since_newline + (i - start) > MAX_LINE_BYTES {
                return Err(std::io::Error::other(TooLong(self.newlines + 1)));
            }
            self.since_newline = 0;
            self.newlines += 1;
            start = i + 1;
        }
        self.since_newline += n - start;
        if self.since_newline > MAX_LINE_BYTES {
            return Err(std::io::Error::other(TooLong(self.newlines + 1)));
        }
        Ok(n)
    }
}

/// Field indices of time, x, y, z and their names for messages.
struct Layout {
    index: [usize; 4],
    names: [String; 4],
    has_z: bool,
}

impl Layout {
    /// The columns a row gives.
    fn columns(&self) -> usize {
        if self.has_z {
            4
        } else {
            3
        }
    }

    /// One row: its time (ns, and the value as written) and its position
    /// (m, scaled by `scale`; z zero without one); an error names the
    /// column (by its index into `names`) when it is one column's.
    #[allow(clippy::type_complexity)]
    fn parse(
        &self,
        record: &csv::ByteRecord,
        time: TimeUnit,
        scale: f64,
    ) -> Result<(i64, f64, [f64; 3]), (Option<usize>, CsvProblem)> {
        let field = |k: usize| {
            record.get(self.index[k]).ok_or((
                Some(k),
                CsvProblem::MissingField {
                    index: self.index[k],
                    fields: record.len(),
                },
            ))
        };
        let (t_ns, t_value) = time_ns(field(0)?, time).map_err(|p| (Some(0), p))?;
        let mut p = [0.0; 3];
        for k in 1..self.columns() {
            let v = number(field(k)?).map_err(|pr| (Some(k), pr))? * scale;
            if v.abs() > MAX_COORDINATE_M {
                return Err((Some(k), CsvProblem::WrongUnits { value_m: v }));
            }
            p[k - 1] = v;
        }
        Ok((t_ns, t_value, p))
    }

    fn resolve(opts: &CsvOptions, header: Option<&csv::ByteRecord>) -> Result<Self, CsvProblem> {
        let fields: Vec<String> = header
            .map(|h| {
                h.iter()
                    .map(|f| String::from_utf8_lossy(f).trim().to_string())
                    .collect()
            })
            .unwrap_or_default();
        let find = |c: &Column| -> Result<(usize, String), CsvProblem> {
            match c {
                Column::Index(i) => Ok((*i, fields.get(*i).cloned().unwrap_or(i.to_string()))),
                Column::Name(n) if header.is_some() => fields
                    .iter()
                    .position(|f| f == n)
                    .map(|i| (i, n.clone()))
                    .ok_or_else(|| CsvProblem::NoSuchColumn {
                        name: n.clone(),
                        header: fields.join(", "),
                    }),
                Column::Name(n) => Err(CsvProblem::Options(format!(
                    "column `{n}` is a name but the file has no header: give indices (0, 1, ...)"
                ))),
            }
        };
        let defaults = |name: &str, index: usize| {
            if header.is_some() {
                Column::Name(name.into())
            } else {
                Column::Index(index)
            }
        };
        let cols = opts
            .columns
            .clone()
            .unwrap_or_else(|| [defaults("t", 0), defaults("x", 1), defaults("y", 2)]);
        let (t, x, y) = (find(&cols[0])?, find(&cols[1])?, find(&cols[2])?);
        let z = match &opts.z {
            Some(c) => Some(find(c)?),
            None if header.is_some() => fields
                .iter()
                .position(|f| f == "z")
                .map(|i| (i, "z".to_string())),
            None => None,
        };
        let has_z = z.is_some();
        let z = z.unwrap_or((usize::MAX, String::new()));
        let index = [t.0, x.0, y.0, z.0];
        for a in 0..4 {
            for b in a + 1..4 {
                if index[a] == index[b] && index[a] != usize::MAX {
                    return Err(CsvProblem::Options(format!(
                        "columns `{}` and `{}` are the same field",
                        [&t.1, &x.1, &y.1, &z.1][a],
                        [&t.1, &x.1, &y.1, &z.1][b]
                    )));
                }
            }
        }
        Ok(Self {
            index,
            names: [t.1, x.1, y.1, z.1],
            has_z,
        })
    }
}

fn trim(b: &[u8]) -> &[u8] {
    let start = b
        .iter()
        .position(|c| !c.is_ascii_whitespace())
        .unwrap_or(b.len());
    let end = b
        .iter()
        .rposition(|c| !c.is_ascii_whitespace())
        .map_or(start, |e| e + 1);
    &b[start..end]
}

fn shown(b: &[u8]) -> String {
    String::from_utf8_lossy(&b[..b.len().min(40)]).into_owned()
}

/// Powers of ten exact in f64.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// A plain decimal (`-12.345`: sign, digits, point, digits) whose digits
/// fit in 2^53, with at most 22 after the point: the digits as an integer
/// over a power of ten, both exact in f64, so one correctly rounded
/// division gives the value `str::parse` gives (the same fast path it
/// takes). `None` for anything else, which `str::parse` then reads.
fn plain_decimal(f: &[u8]) -> Option<f64> {
    let (negative, digits) = match f.split_first()? {
        (b'-', rest) => (true, rest),
        (b'+', rest) => (false, rest),
        _ => (false, f),
    };
    let (mut m, mut n, mut frac, mut point) = (0u64, 0usize, 0usize, false);
    for &c in digits {
        match c {
            b'0'..=b'9' if n < 19 => {
                m = m * 10 + u64::from(c - b'0');
                n += 1;
                frac += usize::from(point);
            }
            b'.' if !point => point = true,
            _ => return None,
        }
    }
    if n == 0 || m > 1 << 53 || frac >= POW10.len() {
        return None;
    }
    let v = m as f64 / POW10[frac];
    Some(if negative { -v } else { v })
}

fn number(field: &[u8]) -> Result<f64, CsvProblem> {
    let f = trim(field);
    let v: f64 = plain_decimal(f)
        .or_else(|| std::str::from_utf8(f).ok().and_then(|s| s.parse().ok()))
        .ok_or_else(|| CsvProblem::NotANumber { text: shown(f) })?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(CsvProblem::NonFinite { text: shown(f) })
    }
}

/// The time field in ns: integers exactly for ns files, else rounded.
fn time_ns(field: &[u8], unit: TimeUnit) -> Result<(i64, f64), CsvProblem> {
    if unit == TimeUnit::Ns {
        if let Some(v) = std::str::from_utf8(trim(field))
            .ok()
            .and_then(|s| s.parse::<i64>().ok())
        {
            return Ok((v, v as f64));
        }
    }
    let v = number(field)?;
    let ns = v * unit.ns();
    if ns.abs() >= 9.2e18 {
        return Err(CsvProblem::TimeOutOfRange { value: v });
    }
    Ok((ns.round() as i64, v))
}

/// A CSV reader of `file` (fields split by `delimiter`, `#` comments, rows
/// of any length) whose lines are limited in length ([`LineLimit`]).
fn reader_of(file: File, delimiter: u8) -> csv::Reader<LineLimit<BufReader<File>>> {
    let limited = LineLimit {
        inner: BufReader::with_capacity(1 << 16, file),
        since_newline: 0,
        newlines: 0,
    };
    csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .comment(Some(b'#'))
        .delimiter(delimiter)
        .buffer_capacity(1 << 16)
        .from_reader(limited)
}

/// Reads the CSV file at `path`, calling `each` for every row in order.
///
/// # Errors
/// A [`CsvError`] naming the line and column of the first problem; `each`'s
/// own error is passed through as `E`. Rows before the problem have already
/// been handed to `each`: callers must not write outputs until this returns
/// `Ok`.
pub fn for_each_row<E: From<CsvError>>(
    path: &Path,
    opts: &CsvOptions,
    mut each: impl FnMut(&Row) -> Result<(), E>,
) -> Result<CsvSummary, E> {
    let err = |line: u64, column: Option<&str>, problem: CsvProblem| CsvError {
        path: path.to_path_buf(),
        line,
        column: column.map(str::to_string),
        problem,
    };
    let scale = opts.length.scale();
    if !(scale.is_finite() && scale > 0.0) {
        let problem = CsvProblem::Options(format!("pixel size {scale} m must be positive"));
        return Err(err(0, None, problem).into());
    }
    let file = File::open(path).map_err(|e| err(0, None, CsvProblem::Io(e.to_string())))?;
    let mut reader = reader_of(file, opts.delimiter);
    let mut record = csv::ByteRecord::new();
    let read_err = |e: csv::Error, line: u64| match e.kind() {
        csv::ErrorKind::Io(io) => match io.get_ref().and_then(|i| i.downcast_ref::<TooLong>()) {
            Some(TooLong(l)) => err(*l, None, CsvProblem::LineTooLong),
            None => err(line, None, CsvProblem::Io(io.to_string())),
        },
        _ => err(line, None, CsvProblem::Malformed(e.to_string())),
    };
    let line_of = |r: &csv::ByteRecord| r.position().map_or(0, |p| p.line());
    let header = if opts.header {
        match reader.read_byte_record(&mut record) {
            Ok(true) => Some(record.clone()),
            Ok(false) => return Err(err(1, None, CsvProblem::Empty).into()),
            Err(e) => return Err(read_err(e, 1).into()),
        }
    } else {
        None
    };
    let header_line = header.as_ref().map_or(0, line_of);
    let layout =
        Layout::resolve(opts, header.as_ref()).map_err(|p| err(header_line.max(1), None, p))?;
    let n_cols = layout.columns();
    let (mut rows, mut first_ns, mut last) = (0u64, 0i64, None::<(i64, f64)>);
    loop {
        match reader.read_byte_record(&mut record) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => return Err(read_err(e, header_line + rows + 1).into()),
        }
        let line = line_of(&record);
        let (t_ns, t_value, p) = layout
            .parse(&record, opts.time, scale)
            .map_err(|(k, problem)| err(line, k.map(|k| layout.names[k].as_str()), problem))?;
        if let Some((prev_ns, prev)) = last {
            if t_ns <= prev_ns {
                let problem = CsvProblem::TimeNotIncreasing {
                    previous: prev,
                    this: t_value,
                };
                return Err(err(line, Some(&layout.names[0]), problem).into());
            }
        } else {
            first_ns = t_ns;
        }
        last = Some((t_ns, t_value));
        rows += 1;
        each(&Row { line, t_ns, p })?;
    }
    if rows == 0 {
        return Err(err(header_line + 1, None, CsvProblem::Empty).into());
    }
    Ok(CsvSummary {
        rows,
        has_z: layout.has_z,
        columns: layout.names[..n_cols].to_vec(),
        first_ns,
        last_ns: last.map_or(first_ns, |l| l.0),
    })
}

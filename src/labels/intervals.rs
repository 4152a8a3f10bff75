//! Labels from an interval file: one row `start_s,end_s,label` per
//! labelled stretch, the form annotation tools (ELAN, Audacity label
//! tracks, spreadsheet exports) give.
//!
//! - Times in seconds since the recording's first sample (its first CSV
//!   row, or an MCAP log's first sample on the stream's time base).
//! - A sample at time t gets the label of the interval with
//!   `start_s <= t < end_s`; samples outside every interval are unlabelled
//!   (left out of training and scoring).
//! - `label` is a class name of the model (`following`, `aligning`,
//!   `avoiding`, `stopping` for the paper's four).
//! - An optional fourth field `goal` names the target of the scene the
//!   recording went to (its truth for goal inference, docs/goals.md); the
//!   rows that give it must agree.
//! - An optional header row (its first field not a number), `#` comments,
//!   blank lines ignored. Intervals may come in any order; overlapping
//!   ones, `end_s <= start_s`, NaN and unknown labels are errors naming the
//!   line.

use std::path::{Path, PathBuf};

/// What is wrong with an interval file, and where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}:{line}: {problem}", path.display())]
pub struct IntervalError {
    /// The file.
    pub path: PathBuf,
    /// Line, 1-based (0: the file as a whole).
    pub line: u64,
    /// What is wrong.
    pub problem: String,
}

/// Labelled intervals, sorted by start.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Intervals {
    /// (start ns, end ns, class), since the recording's first sample.
    spans: Vec<(i64, i64, u8)>,
    /// The target the recording went to, by name (the optional `goal` field).
    goal: Option<String>,
}

/// A forward-only lookup into [`Intervals`] for times in increasing order.
#[derive(Debug, Clone)]
pub struct IntervalCursor<'a> {
    spans: &'a [(i64, i64, u8)],
    next: usize,
}

impl Intervals {
    /// From (start s, end s, class) triples, checked as a file's are.
    ///
    /// # Errors
    /// An [`IntervalError`] (line = 1-based index of the triple) for a bad
    /// or overlapping interval.
    pub fn from_triples(
        path: &Path,
        triples: &[(f64, f64, u8)],
        lines: &[u64],
    ) -> Result<Self, IntervalError> {
        let err = |line: u64, problem: String| IntervalError {
            path: path.to_path_buf(),
            line,
            problem,
        };
        let mut spans: Vec<(i64, i64, u8, u64)> = Vec::with_capacity(triples.len());
        for (i, &(a, b, c)) in triples.iter().enumerate() {
            let line = lines.get(i).copied().unwrap_or(i as u64 + 1);
            if !(a.is_finite() && b.is_finite()) {
                return Err(err(line, format!("times {a}, {b} must be finite")));
            }
            if b <= a {
                return Err(err(line, format!("end {b} s is not after start {a} s")));
            }
            if a.abs() > 9e9 || b.abs() > 9e9 {
                return Err(err(line, format!("times {a}, {b} s are out of range")));
            }
            spans.push(((a * 1e9).round() as i64, (b * 1e9).round() as i64, c, line));
        }
        spans.sort_by_key(|s| s.0);
        for w in spans.windows(2) {
            if w[1].0 < w[0].1 {
                let (first, second) = if w[0].3 < w[1].3 {
                    (w[0], w[1])
                } else {
                    (w[1], w[0])
                };
                return Err(err(
                    second.3,
                    format!("overlaps the interval of line {}", first.3),
                ));
            }
        }
        Ok(Self {
            spans: spans.into_iter().map(|s| (s.0, s.1, s.2)).collect(),
            goal: None,
        })
    }

    /// Reads an interval file; `classes` are the model's class names.
    ///
    /// # Errors
    /// An [`IntervalError`] naming the line: unreadable file, missing
    /// field, not a number, unknown label, bad or overlapping interval,
    /// no interval at all.
    pub fn load(path: &Path, classes: &[String]) -> Result<Self, IntervalError> {
        let err = |line: u64, problem: String| IntervalError {
            path: path.to_path_buf(),
            line,
            problem,
        };
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .comment(Some(b'#'))
            .trim(csv::Trim::All)
            .from_path(path)
            .map_err(|e| err(0, format!("cannot be read: {e}")))?;
        let (mut triples, mut lines) = (Vec::new(), Vec::new());
        let mut goal: Option<(String, u64)> = None;
        for (i, record) in reader.records().enumerate() {
            let record = record.map_err(|e| {
                let line = e.position().map_or(0, |p| p.line());
                err(line, format!("malformed row: {e}"))
            })?;
            let line = record.position().map_or(0, |p| p.line());
            let field = |k: usize, what: &str| {
                record
                    .get(k)
                    .filter(|f| !f.is_empty())
                    .ok_or_else(|| err(line, format!("missing field {} ({what})", k + 1)))
            };
            let start = field(0, "start_s")?;
            if i == 0 && start.parse::<f64>().is_err() {
                continue; // a header row
            }
            let time = |k: usize, what: &str| -> Result<f64, IntervalError> {
                let f = field(k, what)?;
                f.parse::<f64>()
                    .map_err(|_| err(line, format!("{what} `{f}` is not a number")))
            };
            let (a, b) = (time(0, "start_s")?, time(1, "end_s")?);
            let name = field(2, "label")?;
            let class = classes
                .iter()
                .position(|c| c == name)
                .and_then(|c| u8::try_from(c).ok())
                .ok_or_else(|| {
                    err(
                        line,
                        format!(
                            "unknown label `{name}`; the model's classes are {}",
                            classes.join(", ")
                        ),
                    )
                })?;
            if let Some(name) = record.get(3).filter(|f| !f.is_empty()) {
                match &goal {
                    Some((g, at)) if g != name => {
                        return Err(err(
                            line,
                            format!("goal `{name}` differs from line {at}'s `{g}`"),
                        ))
                    }
                    Some(_) => {}
                    None => goal = Some((name.to_string(), line)),
                }
            }
            triples.push((a, b, class));
            lines.push(line);
        }
        if triples.is_empty() {
            return Err(err(0, "holds no interval".into()));
        }
        let mut intervals = Self::from_triples(path, &triples, &lines)?;
        intervals.goal = goal.map(|(g, _)| g);
        Ok(intervals)
    }

    /// The target the recording went to, by name, when the file says.
    pub fn goal(&self) -> Option<&str> {
        self.goal.as_deref()
    }

    /// Number of intervals.
    pub fn len(&self) -> usize {
        self.spans.len()
    }

    /// Whether there is no interval.
    pub fn is_empty(&self) -> bool {
        self.spans.is_empty()
    }

    /// A lookup for increasing times.
    pub fn cursor(&self) -> IntervalCursor<'_> {
        IntervalCursor {
            spans: &self.spans,
            next: 0,
        }
    }
}

impl IntervalCursor<'_> {
    /// The label at `t_ns` since the recording's first sample; times must
    /// not decrease between calls.
    pub fn at(&mut self, t_ns: i64) -> Option<u8> {
        while self.spans.get(self.next).is_some_and(|s| s.1 <= t_ns) {
            self.next += 1;
        }
        self.spans
            .get(self.next)
            .filter(|s| s.0 <= t_ns)
            .map(|s| s.2)
    }
}

/// Writes `labels` (one per sample at `rate_hz`, from the recording's
/// first sample) as an interval file of maximal runs, with a header.
pub fn runs_as_intervals(labels: &[Option<u8>], rate_hz: f64, classes: &[String]) -> String {
    let mut out = String::from("start_s,end_s,label\n");
    let mut i = 0;
    while i < labels.len() {
        let Some(c) = labels[i] else {
            i += 1;
            continue;
        };
        let end = (i..labels.len())
            .find(|&j| labels[j] != Some(c))
            .unwrap_or(labels.len());
        let name = classes.get(usize::from(c)).map_or("?", String::as_str);
        // Half a sample either side keeps every sample inside its interval
        // whatever the rounding of the grid times.
        let t = |k: f64| (k / rate_hz).max(0.0);
        out.push_str(&format!(
            "{},{},{name}\n",
            t(i as f64 - 0.5),
            t(end as f64 - 0.5)
        ));
        i = end;
    }
    out
}

//! Helpers shared by `sim`, `train`, `demo` and `replay`: the model and the
//! population to use, progress bars, warnings.

use std::io::IsTerminal;
use std::path::Path;
use std::time::Duration;

use anyhow::{anyhow, bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use intent::sim::builtin;
use intent::sim::model::IntentModel;
use intent::sim::population::{Population, PopulationError};

/// The model from `path`, or the built-in one; with a short description.
pub fn load_model(path: Option<&Path>) -> Result<(IntentModel, String)> {
    match path {
        // The errors' messages already include their sources: keep one copy.
        Some(p) => Ok((
            IntentModel::load(p).map_err(|e| anyhow!("{e}"))?,
            p.display().to_string(),
        )),
        None => Ok((
            builtin::builtin_model().context("the built-in model")?,
            "built-in (the deployed system of `intent demo`, seed 0)".to_string(),
        )),
    }
}

/// A population by name ([`Population::named`]), or from a population file.
pub fn population_arg(arg: &str) -> Result<Population> {
    match Population::named(arg) {
        Ok(p) => Ok(p),
        Err(PopulationError::Name(_)) if Path::new(arg).is_file() => {
            let text = std::fs::read_to_string(arg)
                .with_context(|| format!("cannot read population {arg}"))?;
            Population::from_json_str(&text).with_context(|| format!("population {arg}"))
        }
        Err(e) => Err(e.into()),
    }
}

fn on_terminal() -> bool {
    std::io::stderr().is_terminal()
}

/// A progress bar of `len` steps on stderr (hidden when stderr is not a terminal).
pub fn bar(len: u64, message: &str) -> ProgressBar {
    if !on_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template("{msg:>12} {bar:40} {pos}/{len} {eta}") {
        bar.set_style(style);
    }
    bar.set_message(message.to_string());
    bar
}

/// A progress bar over bytes.
pub fn byte_bar(len: u64, message: &str) -> ProgressBar {
    if !on_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    if let Ok(style) =
        ProgressStyle::with_template("{msg:>12} {bar:40} {bytes}/{total_bytes} {eta}")
    {
        bar.set_style(style);
    }
    bar.set_message(message.to_string());
    bar
}

/// A spinner on stderr for work of unknown length.
pub fn spinner(message: &str) -> ProgressBar {
    if !on_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new_spinner();
    bar.set_message(message.to_string());
    bar.enable_steady_tick(Duration::from_millis(100));
    bar
}

/// Prints a warning about `file` on stderr, in the format `inspect` uses.
pub fn warn(file: &Path, message: &str) {
    eprintln!("intent: warning: {}: {message}", file.display());
}

/// The scene file at `path`; every error names the file once (the scene's
/// own read error already does; its parse and validation errors name only
/// the field).
pub fn load_scene(path: &Path) -> Result<intent::sim::scene::Scene> {
    use intent::sim::scene::{Scene, SceneError};
    Scene::from_json_file(path).map_err(|e| match e {
        SceneError::Io { .. } => anyhow!("{e}"),
        other => anyhow!("{}: {other}", path.display()),
    })
}

/// `path` with links and `.`/`..` resolved as far as it exists (its folder
/// when the file does not exist yet).
fn resolved(path: &Path) -> std::path::PathBuf {
    if let Ok(p) = std::fs::canonicalize(path) {
        return p;
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    match (std::fs::canonicalize(parent), path.file_name()) {
        (Ok(dir), Some(name)) => dir.join(name),
        _ => path.to_path_buf(),
    }
}

/// Refuses outputs that would overwrite a file the command reads, or each
/// other. `outputs` and `inputs` are (what, path) pairs, `what` naming the
/// flag or argument for the message. Checked before any work, so nothing is
/// read, computed or written; an input that cannot be resolved (missing) is
/// left for its reader to report.
pub fn refuse_overwriting(outputs: &[(&str, &Path)], inputs: &[(&str, &Path)]) -> Result<()> {
    use intent::log::same_file;
    for (i, (flag, out)) in outputs.iter().enumerate() {
        for (what, input) in inputs {
            if matches!(same_file(input, out), Ok(true)) {
                bail!(
                    "{}: the output is the input file ({flag} names {what}); choose another output path",
                    out.display()
                );
            }
        }
        for (other_flag, other) in &outputs[..i] {
            if resolved(out) == resolved(other) || matches!(same_file(other, out), Ok(true)) {
                bail!(
                    "{}: {other_flag} and {flag} name the same file; choose two output paths",
                    out.display()
                );
            }
        }
    }
    Ok(())
}

/// Writes `text` to stdout; a closed pipe (`intent ... | head`) is not an error.
pub fn emit(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(e.into()),
        _ => Ok(()),
    }
}

/// `writeln!` into a `String` (cannot fail).
macro_rules! say {
    ($out:expr, $($arg:tt)*) => {{
        use std::fmt::Write as _;
        let _ = writeln!($out, $($arg)*);
    }};
}
pub(crate) use say;

/// How CSV (and 3-D) recordings are read: the flags `replay`, `train` and
/// `eval` share. A header row `t,x,y` in seconds and metres needs none.
#[derive(Debug, Clone, clap::Args)]
pub struct RecordingArgs {
    /// CSV: the time, x, y (and z) columns, by header name or zero-based
    /// index; default t,x,y (and z when the header has it; 0,1,2 without a
    /// header).
    #[arg(long, value_name = "T,X,Y[,Z]", value_delimiter = ',', num_args = 3..=4)]
    pub columns: Option<Vec<String>>,
    /// CSV: the file has no header row (columns are then indices).
    #[arg(long)]
    pub no_header: bool,
    /// CSV: field separator (one character).
    #[arg(long, value_name = "C", default_value_t = ',')]
    pub delimiter: char,
    /// CSV: unit of the time column.
    #[arg(long, value_enum, default_value_t = TimeArg::S)]
    pub time: TimeArg,
    /// Length unit of the positions (px: CSV only, with --px-size).
    #[arg(long, value_enum, default_value_t = LengthArg::M)]
    pub units: LengthArg,
    /// Size of a pixel, m (with --units px).
    #[arg(long, value_name = "M")]
    pub px_size: Option<f64>,
    /// Working plane of 3-D poses (CSV with z, ROS 2 PoseStamped):
    /// xy, yz, xz, or fit (the least-squares plane, reported).
    #[arg(long, value_enum, default_value_t = PlaneArg::Xy)]
    pub plane: PlaneArg,
    /// 2: map to the working plane; 3: score the 3-D velocity against the
    /// 3-D heading (CSV and ROS 2 poses; train and eval only; no scene).
    #[arg(long, value_name = "2|3", default_value_t = 2,
          value_parser = clap::value_parser!(u8).range(2..=3))]
    pub dims: u8,
    /// Longest time between samples inside one segment, s; longer gaps
    /// reset the recogniser and are reported as warnings.
    #[arg(long, value_name = "S", default_value_t = 0.1)]
    pub max_gap: f64,
}

/// Unit of a CSV time column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TimeArg {
    /// Seconds.
    S,
    /// Milliseconds.
    Ms,
    /// Nanoseconds.
    Ns,
}

/// Length unit of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LengthArg {
    /// Metres.
    M,
    /// Millimetres.
    Mm,
    /// Pixels (CSV; needs --px-size).
    Px,
}

/// Working plane of 3-D poses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlaneArg {
    /// x and y.
    Xy,
    /// y and z.
    Yz,
    /// x and z.
    Xz,
    /// The least-squares plane of the recording.
    Fit,
}

impl RecordingArgs {
    /// The reading options at `rate_hz`.
    pub fn options(&self, rate_hz: f64) -> Result<intent::log::RecordingOptions> {
        use intent::log::csv::{Column, CsvOptions, LengthUnit, TimeUnit};
        use intent::log::plane::Plane;
        let length = match (self.units, self.px_size) {
            (LengthArg::M, _) => LengthUnit::M,
            (LengthArg::Mm, _) => LengthUnit::Mm,
            (LengthArg::Px, Some(s)) => LengthUnit::Px(s),
            (LengthArg::Px, None) => bail!("--units px needs --px-size M (metres per pixel)"),
        };
        let delimiter = u8::try_from(u32::from(self.delimiter))
            .ok()
            .filter(|d| d.is_ascii())
            .ok_or_else(|| anyhow!("--delimiter must be one ASCII character"))?;
        let columns = self.columns.as_ref().map(|c| {
            let col = |i: usize| Column::parse(&c[i]);
            ([col(0), col(1), col(2)], c.get(3).map(|z| Column::parse(z)))
        });
        Ok(intent::log::RecordingOptions {
            csv: CsvOptions {
                header: !self.no_header,
                delimiter,
                z: columns.as_ref().and_then(|c| c.1.clone()),
                columns: columns.map(|c| c.0),
                time: match self.time {
                    TimeArg::S => TimeUnit::S,
                    TimeArg::Ms => TimeUnit::Ms,
                    TimeArg::Ns => TimeUnit::Ns,
                },
                length,
            },
            plane: match self.plane {
                PlaneArg::Xy => Plane::Xy,
                PlaneArg::Yz => Plane::Yz,
                PlaneArg::Xz => Plane::Xz,
                PlaneArg::Fit => Plane::Fit,
            },
            dims: if self.dims == 3 {
                intent::log::Dims::Three
            } else {
                intent::log::Dims::Two
            },
            rate_hz,
            max_gap_s: self.max_gap,
        })
    }

    /// Metres per unit of an MCAP log's lengths.
    pub fn mcap_scale(&self) -> Result<f64> {
        match self.units {
            LengthArg::M => Ok(1.0),
            LengthArg::Mm => Ok(1e-3),
            LengthArg::Px => bail!("--units px is for CSV recordings; MCAP logs are in m or mm"),
        }
    }
}

/// Where labels come from: the flags `replay`, `train` and `eval` share.
#[derive(Debug, Clone, clap::Args)]
pub struct LabelArgs {
    /// Interval file `start_s,end_s,label` (s since the recording's first
    /// sample; docs/recordings.md); `{stem}` stands for each recording's
    /// file stem, e.g. labels/{stem}.csv.
    #[arg(long, value_name = "FILE", conflicts_with = "label_from_scene")]
    pub labels: Option<String>,
    /// Label by the scene's geometry (docs/recordings.md): stopping, then
    /// aligning in the pending goal's field, avoiding in an obstacle's,
    /// following otherwise.
    #[arg(long)]
    pub label_from_scene: bool,
    /// With --label-from-scene: speed below which the hand rests, m/s.
    #[arg(long, value_name = "M/S", default_value_t = intent::labels::rule::DEFAULT_V_REST)]
    pub v_rest: f64,
    /// With --label-from-scene: shortest rest labelled stopping, s.
    #[arg(long, value_name = "S", default_value_t = intent::labels::rule::DEFAULT_T_REST)]
    pub t_rest: f64,
    /// With --label-from-scene: a goal's field radius beyond its own, m.
    #[arg(long, value_name = "M", default_value_t = intent::labels::LabelRules::default().target_margin)]
    pub label_target_margin: f64,
    /// With --label-from-scene: an obstacle's field radius beyond its own, m.
    #[arg(long, value_name = "M", default_value_t = intent::labels::LabelRules::default().obstacle_margin)]
    pub label_obstacle_margin: f64,
}

impl LabelArgs {
    /// The label source of `recording` (`classes`: the model's class names);
    /// without a flag, an MCAP log's own label channel (CSV: none).
    pub fn source(
        &self,
        recording: &Path,
        classes: &[String],
    ) -> Result<intent::labels::LabelSource> {
        use intent::labels::{Intervals, LabelRules, LabelSource};
        if let Some(pattern) = &self.labels {
            let file = intent::recordings::per_recording(pattern, recording);
            return Ok(LabelSource::Intervals(
                Intervals::load(&file, classes).map_err(|e| anyhow!("{e}"))?,
            ));
        }
        if self.label_from_scene {
            return Ok(LabelSource::Scene(LabelRules {
                v_rest: self.v_rest,
                t_rest: self.t_rest,
                target_margin: self.label_target_margin,
                obstacle_margin: self.label_obstacle_margin,
            }));
        }
        Ok(match intent::recordings::Format::of(recording) {
            intent::recordings::Format::Csv => LabelSource::None,
            intent::recordings::Format::Mcap => LabelSource::Log,
        })
    }
}

/// The recordings named by `args`: each argument is a path or a glob
/// pattern (`'data/*.csv'`, for shells that do not expand it); in order,
/// a pattern's matches sorted.
pub fn expand_globs(args: &[std::path::PathBuf]) -> Result<Vec<std::path::PathBuf>> {
    let mut out = Vec::new();
    for a in args {
        let text = a.to_string_lossy();
        if a.exists() || !text.contains(['*', '?', '[']) {
            out.push(a.clone());
            continue;
        }
        let mut matched: Vec<_> = glob::glob(&text)
            .map_err(|e| anyhow!("{text}: not a valid pattern: {e}"))?
            .filter_map(std::result::Result::ok)
            .collect();
        if matched.is_empty() {
            bail!("{text}: no file matches the pattern");
        }
        matched.sort();
        out.extend(matched);
    }
    Ok(out)
}

/// The scene of `recording`: `pattern` with `{stem}` replaced, if given.
pub fn scene_for(
    pattern: Option<&str>,
    recording: &Path,
) -> Result<Option<intent::sim::scene::Scene>> {
    pattern
        .map(|p| load_scene(&intent::recordings::per_recording(p, recording)))
        .transpose()
}

/// Writes `text` to `path` atomically (temporary file in the same folder, rename).
pub fn write_atomic(path: &Path, text: &str) -> Result<()> {
    use std::io::Write;
    use std::path::PathBuf;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut tmp = tempfile::Builder::new()
        .prefix(".intent-summary-")
        .tempfile_in(&dir)
        .with_context(|| format!("{}: cannot create a temporary file", path.display()))?;
    tmp.write_all(text.as_bytes())
        .and_then(|()| tmp.as_file().sync_all())
        .with_context(|| format!("{}: writing failed", path.display()))?;
    tmp.persist(path)
        .map_err(|e| e.error)
        .with_context(|| format!("{}: cannot rename the temporary file", path.display()))?;
    Ok(())
}

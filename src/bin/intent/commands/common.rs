//! Helpers shared by `sim`, `train` and `replay`: the model to use, progress
//! bars, warnings.

use std::io::IsTerminal;
use std::path::Path;
use std::time::Duration;

use anyhow::{anyhow, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use intent::sim::builtin;
use intent::sim::model::IntentModel;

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
            "built-in (trained on the default simulation)".to_string(),
        )),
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

/// The scene file at `path` (its error message names the file once).
pub fn load_scene(path: &Path) -> Result<intent::sim::scene::Scene> {
    intent::sim::scene::Scene::from_json_file(path).map_err(|e| anyhow!("{e}"))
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

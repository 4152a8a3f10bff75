//! `intent train`: codebooks and class models from labelled MCAP logs (the
//! project's `intent.Label` channel) or from simulated unassisted trials;
//! writes a versioned model file (JSON, `intent_sim::model`) atomically.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use intent::core::decompose::decompose_planar;
use intent::core::recognizer::RecognizerConfig;
use intent::core::Vec2;
use intent::log::{self, resample, StreamOptions, Units};
use intent::replay::{self, ReferenceMode, References};
use intent::sim::builtin::{self, DEFAULT_SIM_TRIALS};
use intent::sim::model::TrainSettings;
use intent::sim::scene::Scene;
use intent::sim::windows::{cut_windows, LabelledWindow};

use super::common::{self, say};
use super::Outcome;

/// Length unit of the logs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum UnitArg {
    /// Metres.
    M,
    /// Millimetres.
    Mm,
}

impl From<UnitArg> for Units {
    fn from(u: UnitArg) -> Self {
        match u {
            UnitArg::M => Units::Metres,
            UnitArg::Mm => Units::Millimetres,
        }
    }
}

/// Arguments of `intent train`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Labelled MCAP logs (with the intent.Label channel, e.g. from `intent sim`).
    #[arg(
        value_name = "LOG.mcap",
        required_unless_present = "sim",
        conflicts_with = "sim"
    )]
    pub logs: Vec<PathBuf>,
    /// Train on simulated unassisted trials instead of logs.
    #[arg(long)]
    pub sim: bool,
    /// Codewords per codebook (paper: 32 or 256).
    #[arg(long, value_name = "M", default_value_t = 32,
          value_parser = clap::value_parser!(u16).range(1..))]
    pub codebook: u16,
    /// Hidden states per class model (left-right, paper: 5).
    #[arg(long, value_name = "N", default_value_t = 5,
          value_parser = clap::value_parser!(u16).range(1..=64))]
    pub states: u16,
    /// W: PSD frames per scored window (16 + (W-1)·8 samples at 100 Hz).
    #[arg(long, value_name = "W", default_value_t = RecognizerConfig::default().window as u16,
          value_parser = clap::value_parser!(u16).range(1..))]
    pub window: u16,
    /// Seed of the training (codebook refills, HMM initialisation) and, with
    /// --sim, of the simulated trials (trial i uses seed + i).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub seed: u64,
    /// With --sim: number of simulated trials (subjects 1-4 in turn).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_SIM_TRIALS, conflicts_with = "logs")]
    pub trials: usize,
    /// Keep at most N training windows per class (spread evenly); default all.
    #[arg(long, value_name = "N")]
    pub windows_per_class: Option<usize>,
    /// Scene file: the scene simulated with --sim, and the reference scene
    /// for logs (default: the paper's scene with --sim; the log's own scene).
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Topic of the logs to read (default: chosen as `replay` does).
    #[arg(long, value_name = "T", conflicts_with = "sim")]
    pub topic: Option<String>,
    /// Length unit of the logs.
    #[arg(long, value_enum, default_value_t = UnitArg::M, conflicts_with = "sim")]
    pub units: UnitArg,
    /// Where to write the model (JSON; written atomically; not one of the
    /// logs or the --scene file).
    #[arg(long, value_name = "MODEL.json")]
    pub out: PathBuf,
}

/// The training settings the arguments ask for.
pub fn settings(args: &Args) -> TrainSettings {
    let window = usize::from(args.window);
    TrainSettings {
        recognizer: RecognizerConfig {
            window,
            min_frames: window,
            ..RecognizerConfig::default()
        },
        codebook_size: usize::from(args.codebook),
        n_states: usize::from(args.states),
        seed: args.seed,
        ..TrainSettings::default()
    }
}

/// Labelled, non-straddling windows of one log; `warned` is set when the
/// log is damaged or had to be approximated.
fn log_windows(
    path: &std::path::Path,
    args: &Args,
    settings: &TrainSettings,
    file_scene: Option<&Scene>,
    warned: &mut bool,
) -> Result<Vec<LabelledWindow>> {
    let options = StreamOptions {
        topic: args.topic.clone(),
        rate_hz: settings.recognizer.sample_rate_hz,
        scale: Units::from(args.units).scale(),
        ..StreamOptions::default()
    };
    let stream = log::read_stream(path, &options)?;
    for w in &stream.warnings {
        common::warn(path, w);
        *warned = true;
    }
    if !stream.has_labels() {
        bail!(
            "{}: no labels (the log has no intent.Label channel): cannot train from it",
            path.display()
        );
    }
    let scene = replay::scene_for_log(path, &stream.report, file_scene.cloned())?;
    let mode = if scene.is_some() {
        ReferenceMode::Scene
    } else {
        common::warn(
            path,
            "no scene: velocity components taken against the heading (an approximation)",
        );
        *warned = true;
        ReferenceMode::Heading
    };
    let has_positions = stream.segments.iter().all(|s| s.position.is_some());
    let mut refs = References::new(
        mode,
        scene.as_ref().map(|s| &s.0),
        has_positions,
        stream.rate_hz,
        replay::DEFAULT_HEADING_WINDOW_S,
    )?;
    let spec = builtin::window_spec(settings);
    let mut out = Vec::new();
    for seg in &stream.segments {
        refs.segment_start();
        let (mut p, mut o, mut labels) = (Vec::new(), Vec::new(), Vec::new());
        let mut flush = |p: &mut Vec<f64>, o: &mut Vec<f64>, l: &mut Vec<usize>| -> Result<()> {
            let w = cut_windows(p, o, l, &spec)?;
            out.extend(w.into_iter().filter(|w| !w.straddles));
            p.clear();
            o.clear();
            l.clear();
            Ok(())
        };
        for (k, v) in seg.velocity.iter().enumerate() {
            let t_ns = resample::grid_point(seg.start_ns, k as u64, stream.rate_hz);
            let t_s = (t_ns - stream.origin_ns) as f64 * 1e-9;
            let velocity = Vec2::new(v[0], v[1]);
            let position = seg
                .position
                .as_ref()
                .and_then(|q| q.get(k))
                .map(|q| Vec2::new(q[0], q[1]));
            let reference = refs.next(t_ns, t_s, position, velocity);
            let label = seg
                .labels
                .as_ref()
                .and_then(|l| l.get(k).copied().flatten());
            match label {
                Some(l) => {
                    let c = decompose_planar(velocity, reference);
                    p.push(c.parallel);
                    o.push(c.orthogonal);
                    labels.push(usize::from(l));
                }
                None => flush(&mut p, &mut o, &mut labels)?,
            }
        }
        flush(&mut p, &mut o, &mut labels)?;
    }
    Ok(out)
}

/// Runs `intent train`.
pub fn run(args: &Args) -> Result<Outcome> {
    let mut inputs: Vec<(&str, &std::path::Path)> = args
        .logs
        .iter()
        .map(|p| ("a training log", p.as_path()))
        .collect();
    if let Some(p) = &args.scene {
        inputs.push(("the --scene file", p.as_path()));
    }
    common::refuse_overwriting(&[("--out", &args.out)], &inputs)?;
    let settings = settings(args);
    let file_scene = args
        .scene
        .as_ref()
        .map(|p| common::load_scene(p))
        .transpose()?;
    let mut warned = false;
    let windows = if args.sim {
        let scene = file_scene.unwrap_or_else(Scene::paper_default);
        let bar = common::bar(args.trials as u64, "simulating");
        let w = builtin::simulated_windows(
            &scene,
            args.trials,
            args.seed,
            &builtin::window_spec(&settings),
            &mut |i| bar.set_position(i as u64 + 1),
        )?;
        bar.finish_and_clear();
        w
    } else {
        let bar = common::bar(args.logs.len() as u64, "reading");
        let mut all = Vec::new();
        for (i, path) in args.logs.iter().enumerate() {
            all.extend(log_windows(
                path,
                args,
                &settings,
                file_scene.as_ref(),
                &mut warned,
            )?);
            bar.set_position(i as u64 + 1);
        }
        bar.finish_and_clear();
        all
    };
    let windows = builtin::cap_per_class(windows, args.windows_per_class);
    let spinner = common::spinner("training");
    let model = builtin::train_on_windows(&windows, &settings)?;
    spinner.finish_and_clear();
    // The error names the file (atomic write: nothing is left behind).
    model.save(&args.out).context("cannot write the model")?;
    let info = model.training.as_ref();
    let mut o = String::new();
    say!(
        o,
        "trained on {} windows of {} samples ({} frames) from {}",
        windows.len(),
        settings.recognizer.window_samples(),
        settings.recognizer.window,
        if args.sim {
            format!("{} simulated trials (seed {})", args.trials, args.seed)
        } else {
            format!("{} logs", args.logs.len())
        }
    );
    if let Some(info) = info {
        for (c, name) in model.classes.iter().enumerate() {
            say!(
                o,
                "  {name:<10} {:>5} windows, Baum-Welch {} iterations{}",
                info.windows_per_class.get(c).copied().unwrap_or(0),
                info.iterations.get(c).copied().unwrap_or(0),
                if info.converged.get(c).copied().unwrap_or(false) {
                    " (converged)"
                } else {
                    " (stopped at the iteration limit)"
                }
            );
        }
        say!(
            o,
            "  codebooks: {} codewords of {} bins, distortion {:?}",
            settings.codebook_size,
            settings.recognizer.framing.n_bins(),
            info.codebook_distortion
        );
    }
    say!(
        o,
        "model:  {} (format {} version {})",
        args.out.display(),
        model.format,
        model.version
    );
    common::emit(&o)?;
    Ok(Outcome::from_warnings(warned))
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;
    use crate::cli::{Cli, Command};

    /// The built-in model is made by `intent train --sim` with the defaults
    /// (tests/replay.rs regenerates it with `TrainSettings::default()`).
    #[test]
    fn default_arguments_are_the_default_training_settings() {
        let cli = Cli::try_parse_from(["intent", "train", "--sim", "--out", "m.json"]).unwrap();
        let Command::Train(args) = cli.command else {
            panic!("not train");
        };
        assert_eq!(settings(&args), TrainSettings::default());
        assert_eq!(args.trials, DEFAULT_SIM_TRIALS);
        assert_eq!(args.seed, 0);
        assert_eq!(args.windows_per_class, None);
        assert!(args.scene.is_none());
    }
}

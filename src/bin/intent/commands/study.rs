//! `intent study`: a thin launcher of the Python study runner
//! (`python -m intent_assist.study`, docs/study.md). The grid, the Dask
//! cluster and the table are the module's; this command finds the
//! interpreter (`$INTENT_PYTHON`, else `python3`), checks that it has the
//! module and its `[study]` extra, runs it with the same arguments on the
//! same stdout and stderr, and exits with its code.

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::Command;

use anyhow::Result;

use super::{Outcome, UsageError};

/// The modules the study runner imports (the package and its `[study]` extra).
const MODULES: [&str; 4] = [
    "intent_assist.study",
    "dask.distributed",
    "pandas",
    "pyarrow",
];

/// What to install when a module is missing.
const INSTALL: &str = "pip install 'intent-assist[study]'";

/// Arguments of `intent study`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Grid file (JSON, or YAML with PyYAML): the axes seeds, scenes,
    /// subjects, quick and settings (deploy settings by field path), whose
    /// cross product is run (docs/study.md).
    #[arg(value_name = "GRID")]
    pub grid: PathBuf,
    /// Parquet table of the runs, one row per run; a re-run skips the rows
    /// already in it with status ok. The figures go beside it.
    #[arg(long, value_name = "FILE.parquet")]
    pub out: PathBuf,
    /// Dask scheduler address (e.g. tcp://host:8786) instead of a local
    /// cluster on 127.0.0.1.
    #[arg(long, value_name = "ADDR")]
    pub scheduler: Option<String>,
    /// Workers of the local cluster (default: one per core); each runs one
    /// experiment at a time with cores / N rayon threads.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    pub workers: Option<u16>,
    /// Do not write the per-axis figures.
    #[arg(long)]
    pub no_figures: bool,
    /// Do not retry the runs recorded as failed.
    #[arg(long)]
    pub keep_failed: bool,
}

/// The interpreter: `$INTENT_PYTHON`, else `python3`.
pub(super) fn interpreter() -> OsString {
    std::env::var_os("INTENT_PYTHON")
        .filter(|p| !p.is_empty())
        .unwrap_or_else(|| "python3".into())
}

/// The module's command line for `args`.
pub fn module_args(args: &Args) -> Vec<OsString> {
    let mut v: Vec<OsString> = vec![
        "-m".into(),
        "intent_assist.study".into(),
        args.grid.clone().into(),
        "--out".into(),
        args.out.clone().into(),
    ];
    if let Some(s) = &args.scheduler {
        v.extend(["--scheduler".into(), s.into()]);
    }
    if let Some(n) = args.workers {
        v.extend(["--workers".into(), n.to_string().into()]);
    }
    if args.no_figures {
        v.push("--no-figures".into());
    }
    if args.keep_failed {
        v.push("--keep-failed".into());
    }
    v
}

/// Checks that `python` runs and finds every module of [`MODULES`]
/// (`importlib.util.find_spec`: nothing is imported beyond the parent
/// packages, so the check costs one interpreter start).
fn check_modules(python: &OsString) -> Result<()> {
    let probe = format!(
        "import importlib.util as u, sys\n\
         def found(m):\n    \
             try:\n        return u.find_spec(m) is not None\n    \
             except ImportError:\n        return False\n\
         missing = [m for m in {MODULES:?} if not found(m)]\n\
         print(' '.join(missing))\n\
         sys.exit(3 if missing else 0)\n"
    );
    let shown = PathBuf::from(python).display().to_string();
    let out = Command::new(python)
        .args(["-c", &probe])
        .output()
        .map_err(|e| {
            UsageError(format!(
                "cannot run the Python interpreter {shown:?} ({e}); set INTENT_PYTHON to a \
                 Python with the study runner: {INSTALL}"
            ))
        })?;
    match out.status.code() {
        Some(0) => Ok(()),
        Some(3) => {
            let missing = String::from_utf8_lossy(&out.stdout).trim().to_string();
            Err(UsageError(format!(
                "{shown} has no {missing} (the study runner and its [study] extra): {INSTALL}, \
                 or set INTENT_PYTHON to a Python that has them"
            ))
            .into())
        }
        _ => Err(UsageError(format!(
            "{shown} could not check for the study runner ({}): {INSTALL}, or set \
             INTENT_PYTHON to a Python that has it",
            String::from_utf8_lossy(&out.stderr).trim()
        ))
        .into()),
    }
}

/// Runs the study: the module's own output, and its exit code (0 every
/// run ok, 1 some failed or did not finish, 2 a bad grid).
///
/// # Errors
/// [`UsageError`] when the interpreter cannot run or lacks a module;
/// an error when the module is killed by a signal.
pub fn run(args: &Args) -> Result<Outcome> {
    let python = interpreter();
    check_modules(&python)?;
    let status = Command::new(&python)
        .args(module_args(args))
        .status()
        .map_err(|e| UsageError(format!("cannot run {:?}: {e}", PathBuf::from(&python))))?;
    match status.code() {
        Some(0) => Ok(Outcome::Success),
        Some(code) => Ok(Outcome::Exit(u8::try_from(code).unwrap_or(1))),
        None => anyhow::bail!("the study runner was killed ({status})"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[test]
    fn the_flags_become_the_modules_flags() {
        let cli = crate::cli::Cli::try_parse_from([
            "intent",
            "study",
            "g.json",
            "--out",
            "r.parquet",
            "--workers",
            "3",
            "--keep-failed",
        ])
        .expect("parses");
        let crate::cli::Command::Study(args) = cli.command else {
            panic!("not study");
        };
        let v: Vec<String> = module_args(&args)
            .into_iter()
            .map(|s| s.to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            v,
            [
                "-m",
                "intent_assist.study",
                "g.json",
                "--out",
                "r.parquet",
                "--workers",
                "3",
                "--keep-failed"
            ]
        );
    }
}

//! The applications of copre, as a library both binaries share: `tasks` (the contact-guided
//! manipulation application, [`app`]) and `copre` (the detector toolkit, whose subcommands live
//! in its own binary), and the exit-code convention they share ([`usage`]).
//!
//! Exit codes: 0 success, 1 the task ran and failed, 2 bad usage or bad input.

pub mod app;
pub mod cli;

use std::process::ExitCode;

/// An error that is the user's to fix (bad arguments or a bad input file): exit code 2.
#[derive(Debug)]
pub struct UsageError(pub anyhow::Error);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:#}", self.0)
    }
}

impl std::error::Error for UsageError {}

/// Wraps an error as a [`UsageError`] so that `main` exits with code 2.
pub fn usage(e: impl Into<anyhow::Error>) -> anyhow::Error {
    anyhow::Error::new(UsageError(e.into()))
}

/// Refuses (a usage error, exit 2) to write `out`, given by `flag`, when it is one of the
/// command's `inputs` or not a regular file ([`copre_robot::output::check_output_file`]), or
/// when its folder takes no files ([`copre_robot::output::check_folder_writable`]): checked
/// before the command's work, where the writers themselves only learn it at the end.
///
/// # Errors
/// The usage error naming the flag, the path and the input.
pub fn check_output(
    flag: &str,
    out: &std::path::Path,
    inputs: &[&std::path::Path],
) -> anyhow::Result<()> {
    copre_robot::output::check_output_file(out, inputs)
        .and_then(|()| copre_robot::output::check_folder_writable(out))
        .map_err(|m| usage(anyhow::anyhow!("{flag} {}: {m}", out.display())))
}

/// Refuses (a usage error, exit 2) two output flags that name the same file.
///
/// # Errors
/// The usage error naming both flags.
pub fn check_distinct_outputs(outputs: &[(&str, &std::path::Path)]) -> anyhow::Result<()> {
    for (i, (fa, a)) in outputs.iter().enumerate() {
        for (fb, b) in &outputs[i + 1..] {
            if a == b || copre_robot::output::same_file(a, b) {
                return Err(usage(anyhow::anyhow!(
                    "{fa} and {fb} name the same file {}; give each output its own",
                    a.display()
                )));
            }
        }
    }
    Ok(())
}

/// Refuses (a usage error, exit 2) a recording given twice, by the same or another path, or
/// a byte-identical copy of another: each would be counted twice
/// ([`copre_detector::dataset::resolve_inputs`]).
///
/// # Errors
/// The usage error naming the file.
pub fn check_distinct_inputs(files: &[std::path::PathBuf]) -> anyhow::Result<()> {
    let plain: Vec<std::path::PathBuf> = files
        .iter()
        .filter(|f| f.is_file() && f.extension().is_none_or(|x| x != "json"))
        .cloned()
        .collect();
    copre_detector::dataset::resolve_inputs(&plain)
        .map(|_| ())
        .map_err(usage)
}

/// A model folder's files, as inputs that no output may replace.
pub fn model_files(dir: &std::path::Path) -> [std::path::PathBuf; 2] {
    [
        dir.join(copre_detector::artifact::CONFIG_FILE),
        dir.join(copre_detector::artifact::WEIGHTS_FILE),
    ]
}

/// The exit code after an interrupt (128 + SIGINT, as shells report it).
pub const INTERRUPTED_EXIT_CODE: i32 = 130;

/// The exit code when standard output closed under us (`copre log info F | head`): 128 + 13
/// (SIGPIPE), what a shell reports for a process that a closed pipe ended.
pub const BROKEN_PIPE_EXIT_CODE: i32 = 141;

/// Ends the process quietly when standard output is a closed pipe. Rust ignores SIGPIPE, so the
/// print that finds the reader gone panics ("failed printing to stdout: Broken pipe") with a
/// backtrace; this hook turns exactly that panic into a silent exit with
/// [`BROKEN_PIPE_EXIT_CODE`], after removing unfinished files as Ctrl-C does. Every other panic
/// reaches the default hook unchanged.
pub fn quiet_on_broken_pipe() {
    let default = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let msg = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied())
            .unwrap_or_default();
        if msg.starts_with("failed printing to stdout") && msg.contains("Broken pipe") {
            copre_robot::staging::remove_staged();
            std::process::exit(BROKEN_PIPE_EXIT_CODE);
        }
        default(info);
    }));
}

/// Installs the binaries' interrupt handler: on Ctrl-C (SIGINT), SIGTERM or SIGHUP it removes
/// the unfinished recordings and model folders this process is writing
/// ([`copre_robot::staging::remove_staged`]) and exits with [`INTERRUPTED_EXIT_CODE`].
/// Without it the default action would end the process and leave them behind. A failure to
/// install it (a handler already set) is reported and the command runs on.
pub fn install_interrupt_handler() {
    let installed = ctrlc::set_handler(|| {
        let n = copre_robot::staging::remove_staged();
        eprintln!("interrupted: removed {n} unfinished file(s)");
        std::process::exit(INTERRUPTED_EXIT_CODE);
    });
    if let Err(e) = installed {
        eprintln!("warning: no interrupt handler ({e}); Ctrl-C may leave .partial files");
    }
}

/// Parses the process's arguments as `P` with negative numbers allowed as values
/// ([`cli::with_negative_numbers`]); exits as clap does (code 2) on a usage error, printing it.
pub fn parse_args<P: clap::Parser>() -> P {
    let matches = cli::with_negative_numbers(<P as clap::CommandFactory>::command()).get_matches();
    <P as clap::FromArgMatches>::from_arg_matches(&matches).unwrap_or_else(|e| e.exit())
}

/// `text` with its control characters other than newlines and tabs escaped (`\u{1b}`): an
/// error names the user's files and values, and a file name holding a terminal escape would
/// otherwise act on the terminal.
#[must_use]
pub fn printable(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_control() && c != '\n' && c != '\t' {
                c.escape_default().to_string()
            } else {
                c.to_string()
            }
        })
        .collect()
}

/// A command's result as the process's exit code, printing the error (code 2 for a
/// [`UsageError`], 1 otherwise).
pub fn exit_code(result: anyhow::Result<ExitCode>) -> ExitCode {
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {}", printable(&format!("{e:#}")));
            if e.downcast_ref::<UsageError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}

//! The CLI's error type and exit codes: input/usage errors exit 2 (like clap's own parse
//! errors), a physical blow-up caught by a guard exits 3, a run stopped by SIGINT/SIGTERM (after
//! writing its checkpoint) exits 130/143 (128 + the signal), other failures exit 1. Errors print
//! as one line `error: ...` on stderr.

use std::fmt;
use std::process::ExitCode;

use granbub_model::{ModelError, Param};
use granbub_plot::PlotError;

/// A CLI failure.
#[derive(Debug)]
pub enum CliError {
    /// Bad input from the user (a flag value, an input file's content): exit code 2.
    Usage(String),
    /// Anything else (I/O on output, drawing): exit code 1.
    Failure(String),
    /// A physical blow-up stopped a run (NaN, runaway overlap, ...): exit code 3.
    BlowUp(String),
    /// A run stopped by a signal after its checkpoint: exit code 128 + signal (130, 143).
    Interrupted { message: String, signal: i32 },
}

/// Result of a subcommand.
pub type CliResult<T = ()> = Result<T, CliError>;

impl CliError {
    /// A usage error with a message.
    pub fn usage(msg: impl Into<String>) -> Self {
        CliError::Usage(msg.into())
    }

    /// A non-usage failure with a message.
    pub fn failure(msg: impl Into<String>) -> Self {
        CliError::Failure(msg.into())
    }

    /// The process exit code of this error.
    pub fn exit_code(&self) -> ExitCode {
        match self {
            CliError::Usage(_) => ExitCode::from(2),
            CliError::Failure(_) => ExitCode::from(1),
            CliError::BlowUp(_) => ExitCode::from(3),
            CliError::Interrupted { signal, .. } => {
                ExitCode::from((128 + signal).clamp(0, 255) as u8)
            }
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Usage(m) | CliError::Failure(m) | CliError::BlowUp(m) => f.write_str(m),
            CliError::Interrupted { message, .. } => f.write_str(message),
        }
    }
}

impl std::error::Error for CliError {}

/// The command-line flag that sets a model parameter.
pub fn flag_for(param: Param) -> &'static str {
    match param {
        Param::DStar => "--d-star",
        Param::WStar => "--w-star",
        Param::DeltaRho => "--drho",
        Param::Eps => "--eps",
        Param::ReB => "--re-b",
        Param::ArB => "--ar-b",
        Param::U => "--u",
        Param::DB => "--d-b",
        Param::RhoB => "--rho-b",
        Param::RhoG => "--rho-g",
        Param::Nu => "--nu",
        Param::G => "--g",
        Param::ConeBand => "--cone",
        // no flag sets it: a measured gas shift comes from a run's summary
        Param::UcStar => "U_c* (measured)",
        Param::EpsB => "--eps-b",
        Param::EpsC => "--eps-c",
        Param::BedAspect => "--bed-aspect",
        Param::ClusterAspect => "--cluster-aspect",
        Param::ClusterBottom => "--cluster-bottom",
        Param::Cells => "--cells-across",
    }
}

impl From<ModelError> for CliError {
    fn from(e: ModelError) -> Self {
        let flag = match &e {
            ModelError::BulkNotDenserThanGas { .. } => "--rho-b/--rho-g",
            other => flag_for(other.param()),
        };
        CliError::Usage(format!("invalid {flag}: {e}"))
    }
}

impl From<PlotError> for CliError {
    fn from(e: PlotError) -> Self {
        match e {
            PlotError::Model(m) => m.into(),
            e if e.is_input_error() => CliError::Usage(format!("invalid --out: {e}")),
            e => CliError::Failure(e.to_string()),
        }
    }
}

/// Most characters of an error line; longer ones (a huge value echoed back) keep their start
/// and end with the middle cut out.
pub const MAX_MESSAGE: usize = 1000;

/// A number written out with more than this many digits is shown in exponent form.
const MAX_DIGITS: usize = 17;

/// Long digit runs (`1e308` printed in full: 309 digits) in exponent form (`1e308`).
pub fn tidy_numbers(msg: &str) -> String {
    let b = msg.as_bytes();
    let mut out = String::with_capacity(msg.len());
    let mut i = 0;
    let mut last = 0;
    while i < b.len() {
        // a number, not part of a name or path (`run_123...`, `/tmp/123.../x`)
        let starts = b[i].is_ascii_digit()
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b"._/\\".contains(&b[i - 1])));
        if !starts {
            i += 1;
            continue;
        }
        let mut j = i;
        while j < b.len() && b[j].is_ascii_digit() {
            j += 1;
        }
        if j + 1 < b.len() && b[j] == b'.' && b[j + 1].is_ascii_digit() {
            j += 1;
            while j < b.len() && b[j].is_ascii_digit() {
                j += 1;
            }
        }
        let digits = b[i..j].iter().filter(|c| c.is_ascii_digit()).count();
        let in_name = j < b.len() && (b[j].is_ascii_alphanumeric() || b"_/\\".contains(&b[j]));
        if digits > MAX_DIGITS && !in_name {
            if let Ok(v) = msg[i..j].parse::<f64>() {
                out.push_str(&msg[last..i]);
                out.push_str(&format!("{v:e}"));
                last = j;
            }
        }
        i = j;
    }
    out.push_str(&msg[last..]);
    out
}

/// The error line as printed: numbers tidied, at most [`MAX_MESSAGE`] characters.
pub fn shorten(msg: &str) -> String {
    let msg = tidy_numbers(msg);
    let n = msg.chars().count();
    if n <= MAX_MESSAGE {
        return msg;
    }
    let head: String = msg.chars().take(MAX_MESSAGE * 2 / 3).collect();
    let tail: String = msg.chars().skip(n - MAX_MESSAGE / 4).collect();
    format!(
        "{head} [... {} characters left out ...] {tail}",
        n - head.chars().count() - tail.chars().count()
    )
}

/// Checks an output image path given with `--out` before drawing: its folder exists and is
/// writable, and it is not itself a folder (a usage error naming `--out`).
pub fn check_out_file(path: &std::path::Path) -> CliResult {
    let bad = |why: String| CliError::usage(format!("--out {}: {why}", path.display()));
    if path.is_dir() {
        return Err(bad(
            "is a folder; give the file to write, e.g. DIR/map.png".into()
        ));
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => std::path::PathBuf::from("."),
    };
    if !parent.is_dir() {
        return Err(bad(format!(
            "the folder {} does not exist (create it first)",
            parent.display()
        )));
    }
    let probe = parent.join(format!(".granbub-write-test-{}", std::process::id()));
    match std::fs::File::create(&probe) {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
        }
        Err(e) => return Err(bad(format!("cannot write in {}: {e}", parent.display()))),
    }
    if path.exists() {
        if let Err(e) = std::fs::OpenOptions::new().append(true).open(path) {
            return Err(bad(format!("cannot be replaced: {e}")));
        }
    }
    Ok(())
}

/// Largest input text file (case and sweep files are a few kB).
pub const MAX_INPUT_BYTES: u64 = 1 << 20;

/// Reads a text input file of at most [`MAX_INPUT_BYTES`] (`/dev/zero` or a huge file is refused
/// after that many bytes, not read to the end); errors name `what` and the path (exit 2).
pub fn read_capped(what: &str, path: &std::path::Path) -> CliResult<String> {
    use std::io::Read;
    let bad = |why: String| CliError::usage(format!("{what} {}: {why}", path.display()));
    let f = std::fs::File::open(path).map_err(|e| bad(e.to_string()))?;
    let mut b = Vec::new();
    f.take(MAX_INPUT_BYTES + 1)
        .read_to_end(&mut b)
        .map_err(|e| bad(e.to_string()))?;
    if b.len() as u64 > MAX_INPUT_BYTES {
        return Err(bad(format!(
            "larger than {} MiB (a {what} is a few kB): is it the right file?",
            MAX_INPUT_BYTES >> 20
        )));
    }
    String::from_utf8(b).map_err(|e| bad(format!("not UTF-8 text ({e})")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_numbers_and_long_lines_are_shortened() {
        let big = format!("{}", 1e308f64);
        assert_eq!(big.len(), 309);
        assert_eq!(
            tidy_numbers(&format!("time.end_time = {big}: too long")),
            "time.end_time = 1e308: too long"
        );
        let small = format!("{}", 1.5e-300f64);
        assert_eq!(tidy_numbers(&format!("x = {small}")), "x = 1.5e-300");
        assert_eq!(
            tidy_numbers("d* = 1.75, step 12345"),
            "d* = 1.75, step 12345"
        );
        assert_eq!(
            tidy_numbers("hash 2465f35ba230bb47"),
            "hash 2465f35ba230bb47"
        );
        let path = "/tmp/123456789012345678901234/x_123456789012345678901234.toml";
        assert_eq!(tidy_numbers(path), path);
        let s = shorten(&format!("name = \"{}\": bad", "x".repeat(100_000)));
        assert!(s.chars().count() < MAX_MESSAGE + 60, "{}", s.len());
        assert!(
            s.starts_with("name = \"xxx") && s.ends_with("\": bad"),
            "{s}"
        );
    }
}

//! What every example's command line shares: parsing with `clap` (help and version, a
//! one-line error and exit status 2 for a bad argument) and a study's progress bar (a
//! module of the examples, not an example of its own).

#![allow(dead_code)] // each example uses what it needs

use std::io::IsTerminal;

use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};

/// The arguments of the running program as `T` parses them; `--help` and `--version` print
/// to stdout and exit 0; a bad argument prints one line to stderr and exits with status 2.
pub fn parse<T: Parser>() -> T {
    match T::try_parse() {
        Ok(args) => args,
        // help and version
        Err(e) if !e.use_stderr() => e.exit(),
        Err(e) => {
            // clap's message and its tip (a similar flag), on one line
            let text = e.render().to_string();
            let mut parts = text.lines().take(1).map(str::to_string).collect::<Vec<_>>();
            parts.extend(
                text.lines()
                    .map(str::trim)
                    .filter(|l| l.starts_with("tip: a similar"))
                    .map(str::to_string),
            );
            let name = T::command().get_name().to_string();
            eprintln!("{name}: {} (see {name} --help)", parts.join("; "));
            std::process::exit(2);
        }
    }
}

/// A progress bar of `len` steps labelled `what`, drawn on stderr while stderr is a
/// terminal and hidden otherwise (so piped output is the same with or without it).
pub fn progress(len: u64, what: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let style = ProgressStyle::with_template(
        "{msg} [{bar:40.cyan/blue}] {pos}/{len} {elapsed} (eta {eta})",
    )
    .map(|s| s.progress_chars("=> "))
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    ProgressBar::new(len)
        .with_style(style)
        .with_message(what.to_string())
}

/// `text` as one CSV field: quoted (with its quotes doubled) where it holds a comma, a
/// quote or a line break.
pub fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// A finite number ≥ 0 (a value parser for clap).
pub fn non_negative(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(x) if x.is_finite() && x >= 0.0 => Ok(x),
        Ok(_) => Err("not a finite number >= 0".to_string()),
        Err(e) => Err(e.to_string()),
    }
}

//! The `aaubot` command-line tool. Each subcommand is a file of [`cmd`] (its options table and
//! `exec`, a function from arguments to output), so the tests call them in-process exactly as
//! the binary does; this file is the dispatcher and the generated help.

pub mod args;
pub mod bench;
pub mod buses;
pub mod busload;
pub mod cmd;
pub mod codecs;
pub mod export;
pub mod figures;
pub mod files;
pub mod matrix;
pub mod params;
pub mod patterns;
pub mod pool;
pub mod push;
pub mod render;
pub mod report;
pub mod run;
pub mod search;
pub mod sketch;
pub mod view;
pub mod walk_search;

// The gait lab lives in the viewer crate, which the page shares; its paths stay here.
pub use aaubot_viewer::lab::{c3d, gait_lab, gait_report, plot};

use std::io::Write;

/// `aaubot help`: the commands of [`cmd::COMMANDS`] with their one-line summaries.
pub fn help_text() -> String {
    let mut s = String::from(
        "aaubot: simulator and control workbench for the biped AAU-BOT1\n\n\
         usage: aaubot COMMAND [OPTIONS]   (aaubot COMMAND --help lists its options)\n\n\
         commands:\n",
    );
    for c in cmd::COMMANDS {
        s.push_str(&format!("  {:<18} {}\n", c.name, c.summary));
    }
    s.push_str(&format!("  {:<18} this text\n", "help"));
    s.push_str(
        "\nUnits are SI (m, kg, rad). Joint numbers and names follow the thesis (Table 7.2).\n",
    );
    s
}

/// Runs `aaubot ARGS...`; returns the process exit code (0 ok, 1 failure, 2 usage error).
pub fn run(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> i32 {
    let Some(name) = argv.first() else {
        let _ = write!(err, "{}", help_text());
        return 2;
    };
    let rest = &argv[1..];
    let result = match cmd::COMMANDS.iter().find(|c| c.name == name.as_str()) {
        Some(c) => (c.exec)(rest, out, err),
        None if matches!(name.as_str(), "help" | "--help" | "-h") => {
            let _ = write!(out, "{}", help_text());
            Ok(())
        }
        None => Err(CliError::Usage(format!(
            "unknown command {}\n\n{}",
            aaubot_core::limits::echo_quoted(name),
            help_text()
        ))),
    };
    match result {
        Ok(()) => 0,
        Err(CliError::Usage(m)) => {
            let _ = writeln!(err, "error: {m}");
            2
        }
        Err(CliError::Failed(m)) => {
            let _ = writeln!(err, "error: {m}");
            1
        }
        Err(CliError::Help(text)) => {
            let _ = write!(out, "{text}");
            0
        }
    }
}

/// How a command failed.
#[derive(Debug)]
pub enum CliError {
    /// Bad arguments (exit code 2).
    Usage(String),
    /// The command could not do its work (exit code 1).
    Failed(String),
    /// `--help`: the command's options, printed to standard output (exit code 0).
    Help(String),
}

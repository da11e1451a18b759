//! `aaubot decode`: device frames to JSON (EPOS/CANopen, Lorenz, Xsens).

use super::{PARAMS, load, parse_opts};
use crate::CliError;
use crate::args::{OptSpec, usage};
use crate::codecs;
use std::io::Write;

/// The options of `aaubot decode`.
pub const OPTS: &[OptSpec] = &[
    OptSpec {
        name: "sosm",
        short: None,
        takes_value: false,
        help: "fts: start in streaming mode (SOSM) instead of telegram mode",
    },
    OptSpec {
        name: "mode",
        short: None,
        takes_value: true,
        help: "imu: output mode MTData was configured with (default 0x0004, orientation)",
    },
    OptSpec {
        name: "settings",
        short: None,
        takes_value: true,
        help: "imu: output settings (default 0x00000005, Euler + sample counter)",
    },
    PARAMS,
];

/// Runs `aaubot decode` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("decode", argv, OPTS)?;
    let (kind, file) = match a.positional.as_slice() {
        [k] => (k.as_str(), None),
        [k, f] => (k.as_str(), Some(f.as_str())),
        _ => {
            return Err(CliError::Usage(format!(
                "`aaubot decode` needs can, fts or imu and an optional FILE (- for stdin)\n{}",
                usage(OPTS)
            )));
        }
    };
    let int = |name: &str, default: i64| -> Result<i64, CliError> {
        a.value(name).map_or(Ok(default), |s| {
            codecs::parse_int(s).map_err(CliError::Usage)
        })
    };
    let summary = match kind {
        "can" => {
            let model = load(&a)?;
            let map = aaubot_core::io::canopen::EposMap::new(&model);
            codecs::decode_can(&mut *open_input(file)?, &map, out).map_err(decode_io)?
        }
        "fts" => {
            codecs::decode_fts(&mut *open_input(file)?, a.has("sosm"), out).map_err(decode_io)?
        }
        "imu" => {
            let mode = u16::try_from(int("mode", 0x0004)?)
                .map_err(|_| CliError::Usage("--mode is 16 bits".into()))?;
            let settings = u32::try_from(int("settings", 0x0000_0005)?)
                .map_err(|_| CliError::Usage("--settings is 32 bits".into()))?;
            codecs::decode_imu(&mut *open_input(file)?, mode, settings, out).map_err(decode_io)?
        }
        other => {
            return Err(CliError::Usage(format!(
                "unknown device {other:?}: can, fts or imu"
            )));
        }
    };
    let _ = writeln!(err, "{}", summary.json());
    Ok(())
}

/// The input of `decode`: a file, or standard input for none or `-`, read as a stream.
fn open_input(path: Option<&str>) -> Result<Box<dyn std::io::Read>, CliError> {
    match path {
        None | Some("-") => Ok(Box::new(std::io::stdin())),
        Some("") => Err(CliError::Usage("an empty input file name".into())),
        Some(p) => std::fs::File::open(p)
            .map(|f| Box::new(f) as Box<dyn std::io::Read>)
            .map_err(|e| CliError::Failed(format!("{p}: cannot read: {e}"))),
    }
}

/// A decode's I/O error: a closed standard output (`| head`) ends it quietly, at once.
fn decode_io(e: std::io::Error) -> CliError {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        CliError::Failed("standard output closed".into())
    } else {
        CliError::Failed(format!("decode: {e}"))
    }
}

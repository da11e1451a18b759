//! `aaubot encode`: device frames from JSON.

use super::{PARAMS, io, load, parse_opts};
use crate::CliError;
use crate::args::{OptSpec, usage};
use crate::{codecs, files};
use std::io::Write;

/// The options of `aaubot encode`.
pub const OPTS: &[OptSpec] = &[
    OptSpec {
        name: "out",
        short: Some("o"),
        takes_value: true,
        help: "fts/imu: write the raw bytes to FILE (default: hex on stdout)",
    },
    OptSpec {
        name: "node",
        short: None,
        takes_value: true,
        help: "can: EPOS node id",
    },
    OptSpec {
        name: "joints",
        short: None,
        takes_value: true,
        help: "can velocity|position|current: JOINT=VALUE,... in rad/s, rad or A (joint total)",
    },
    OptSpec {
        name: "value",
        short: None,
        takes_value: true,
        help: "controlword, sdo-write, set-output-mode, set-output-settings: the value",
    },
    OptSpec {
        name: "index",
        short: None,
        takes_value: true,
        help: "can sdo-*: object index",
    },
    OptSpec {
        name: "sub",
        short: None,
        takes_value: true,
        help: "can sdo-*: sub-index (default 0)",
    },
    OptSpec {
        name: "size",
        short: None,
        takes_value: true,
        help: "can sdo-write: bytes 1-4 (default 4)",
    },
    OptSpec {
        name: "rx",
        short: None,
        takes_value: true,
        help: "fts: receiver address (default 1)",
    },
    OptSpec {
        name: "tx",
        short: None,
        takes_value: true,
        help: "fts: transmitter address (default 0xFF, the host)",
    },
    OptSpec {
        name: "cmd",
        short: None,
        takes_value: true,
        help: "fts telegram: command byte",
    },
    OptSpec {
        name: "data",
        short: None,
        takes_value: true,
        help: "fts telegram: data bytes as hex",
    },
    OptSpec {
        name: "rate",
        short: None,
        takes_value: true,
        help: "fts start-sosm: Hz (default 1250); imu set-period: Hz (100-512)",
    },
    OptSpec {
        name: "sync",
        short: None,
        takes_value: true,
        help: "fts sosm: sync byte",
    },
    OptSpec {
        name: "a",
        short: None,
        takes_value: true,
        help: "fts sosm: channel A",
    },
    OptSpec {
        name: "b",
        short: None,
        takes_value: true,
        help: "fts sosm: channel B",
    },
    OptSpec {
        name: "roll",
        short: None,
        takes_value: true,
        help: "imu mtdata: roll [deg]",
    },
    OptSpec {
        name: "pitch",
        short: None,
        takes_value: true,
        help: "imu mtdata: pitch [deg]",
    },
    OptSpec {
        name: "yaw",
        short: None,
        takes_value: true,
        help: "imu mtdata: yaw [deg]",
    },
    OptSpec {
        name: "counter",
        short: None,
        takes_value: true,
        help: "imu mtdata: sample counter",
    },
    PARAMS,
];

/// Runs `aaubot encode` with `argv`, the arguments after its name.
pub fn exec(argv: &[String], out: &mut dyn Write, err: &mut dyn Write) -> Result<(), CliError> {
    let a = parse_opts("encode", argv, OPTS)?;
    let (kind, what) = match a.positional.as_slice() {
        [k, w] => (k.as_str(), w.as_str()),
        _ => {
            return Err(CliError::Usage(format!(
                "`aaubot encode` needs a device (can, fts, imu) and a frame name\n{}",
                usage(OPTS)
            )));
        }
    };
    let opt = |name: &str| a.value(name).map(str::to_string);
    let bytes = match kind {
        "can" => {
            let model = load(&a)?;
            let map = aaubot_core::io::canopen::EposMap::new(&model);
            for line in codecs::encode_can(what, &opt, &map).map_err(CliError::Usage)? {
                writeln!(out, "{line}").map_err(io)?;
            }
            return Ok(());
        }
        "fts" => codecs::encode_fts(what, &opt).map_err(CliError::Usage)?,
        "imu" => codecs::encode_imu(what, &opt).map_err(CliError::Usage)?,
        other => {
            return Err(CliError::Usage(format!(
                "unknown device {other:?}: can, fts or imu"
            )));
        }
    };
    match a.value("out") {
        Some(p) => {
            files::write_atomic(p, &bytes).map_err(CliError::Failed)?;
            let _ = writeln!(err, "wrote {} bytes to {p}", bytes.len());
            Ok(())
        }
        None => writeln!(out, "{}", codecs::hex(&bytes)).map_err(io),
    }
}

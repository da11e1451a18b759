//! A small, strict argument parser: every command declares its options, and anything else is
//! an error that names the option and lists the valid ones.

use std::collections::BTreeMap;

/// An option a command accepts.
#[derive(Clone, Copy, Debug)]
pub struct OptSpec {
    /// Long name without dashes (`params`).
    pub name: &'static str,
    /// Short alias without the dash (`o`), if any.
    pub short: Option<&'static str>,
    /// Whether the option takes a value.
    pub takes_value: bool,
    /// One-line help.
    pub help: &'static str,
}

/// Parsed arguments: positionals in order, options by long name.
#[derive(Clone, Debug, Default)]
pub struct Args {
    /// Positional arguments.
    pub positional: Vec<String>,
    /// Options with their values (`""` for flags); the last one of a repeated option.
    pub options: BTreeMap<&'static str, String>,
    /// Every option in the order given, repeated ones each time (`--set A=1 --set B=2`).
    pub given: Vec<(&'static str, String)>,
}

impl Args {
    /// Whether a flag or option was given.
    pub fn has(&self, name: &str) -> bool {
        self.options.contains_key(name)
    }

    /// The value of an option (the last, when repeated).
    pub fn value(&self, name: &str) -> Option<&str> {
        self.options.get(name).map(String::as_str)
    }

    /// Every value of a repeatable option, in the order given.
    pub fn values<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a str> + 'a {
        self.given
            .iter()
            .filter(move |(n, _)| *n == name)
            .map(|(_, v)| v.as_str())
    }
}

/// Parses `argv` (after the command name) against `specs`.
pub fn parse(command: &str, argv: &[String], specs: &[OptSpec]) -> Result<Args, String> {
    let mut out = Args::default();
    let mut i = 0;
    while i < argv.len() {
        let a = &argv[i];
        let (key, inline) = if let Some(long) = a.strip_prefix("--") {
            match long.split_once('=') {
                Some((k, v)) => (k, Some(v.to_string())),
                None => (long, None),
            }
        } else if let Some(short) = a
            .strip_prefix('-')
            .filter(|s| !s.is_empty() && s.parse::<f64>().is_err())
        {
            (short, None)
        } else {
            out.positional.push(a.clone());
            i += 1;
            continue;
        };
        let spec = specs
            .iter()
            .find(|s| s.name == key || s.short == Some(key))
            .ok_or_else(|| {
                format!(
                    "unknown option {} for `aaubot {command}`\n{}",
                    aaubot_core::limits::echo(a),
                    usage(specs)
                )
            })?;
        let value = if spec.takes_value {
            match inline {
                Some(v) => v,
                None => {
                    i += 1;
                    argv.get(i).cloned().ok_or_else(|| {
                        format!("option --{} of `aaubot {command}` needs a value", spec.name)
                    })?
                }
            }
        } else if inline.is_some() {
            return Err(format!(
                "option --{} of `aaubot {command}` takes no value",
                spec.name
            ));
        } else {
            String::new()
        };
        out.given.push((spec.name, value.clone()));
        out.options.insert(spec.name, value);
        i += 1;
    }
    Ok(out)
}

/// The options of a command, one per line.
pub fn usage(specs: &[OptSpec]) -> String {
    let mut s = String::from("options:\n");
    for o in specs {
        let short = o.short.map(|c| format!("-{c}, ")).unwrap_or_default();
        let val = if o.takes_value { " VALUE" } else { "" };
        s.push_str(&format!("  {short}--{}{val}\n      {}\n", o.name, o.help));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPECS: &[OptSpec] = &[
        OptSpec {
            name: "json",
            short: None,
            takes_value: false,
            help: "",
        },
        OptSpec {
            name: "out",
            short: Some("o"),
            takes_value: true,
            help: "",
        },
        OptSpec {
            name: "q",
            short: None,
            takes_value: true,
            help: "",
        },
    ];

    fn v(s: &[&str]) -> Vec<String> {
        s.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn parses_flags_values_and_positionals() {
        let a = parse(
            "t",
            &v(&["urdf", "--json", "-o", "x.urdf", "--q=1,2"]),
            SPECS,
        )
        .unwrap();
        assert_eq!(a.positional, ["urdf"]);
        assert!(a.has("json"));
        assert_eq!(a.value("out"), Some("x.urdf"));
        assert_eq!(a.value("q"), Some("1,2"));
    }

    #[test]
    fn repeated_options_keep_every_value_in_order() {
        let a = parse("t", &v(&["--q", "1", "--json", "--q=2"]), SPECS).unwrap();
        assert_eq!(a.values("q").collect::<Vec<_>>(), ["1", "2"]);
        assert_eq!(a.value("q"), Some("2"));
    }

    #[test]
    fn negative_numbers_are_values_and_unknown_options_are_named() {
        let a = parse("t", &v(&["--q", "-0.5,1"]), SPECS).unwrap();
        assert_eq!(a.value("q"), Some("-0.5,1"));
        let e = parse("t", &v(&["--frobnicate"]), SPECS).unwrap_err();
        assert!(e.contains("--frobnicate") && e.contains("--json"), "{e}");
        assert!(
            parse("t", &v(&["--out"]), SPECS)
                .unwrap_err()
                .contains("needs a value")
        );
        assert!(
            parse("t", &v(&["--json=1"]), SPECS)
                .unwrap_err()
                .contains("takes no value")
        );
    }
}

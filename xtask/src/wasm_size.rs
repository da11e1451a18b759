//! What each part of the page's wasm costs: the module's sections, and its code by the crate
//! each function comes from, read from the name section of cargo's output (the `web` profile
//! keeps it; wasm-bindgen drops it from the site's copy). `cargo xtask web` prints the table and
//! writes it to `target/wasm-size.json`; docs/web.md keeps one.
//!
//! Generic code is counted where it was instantiated from: `core`, `alloc` and `hashbrown`
//! rows hold the standard collections and iterators every crate instantiates.

use std::collections::BTreeMap;

/// The sizes of one module.
#[derive(Debug, Default, PartialEq)]
pub struct Breakdown {
    /// Bytes of the whole file.
    pub total: usize,
    /// Bytes of each section, by its name (`code`, `data`, custom sections by their own name).
    pub sections: BTreeMap<String, usize>,
    /// Bytes of function bodies by crate (`?` for functions the name section does not name).
    pub code_by_crate: BTreeMap<String, usize>,
}

impl Breakdown {
    /// The crates, largest first, at most `n`, the rest summed as `(other)`.
    pub fn largest_crates(&self, n: usize) -> Vec<(String, usize)> {
        let mut rows: Vec<(String, usize)> = self
            .code_by_crate
            .iter()
            .map(|(k, v)| (k.clone(), *v))
            .collect();
        rows.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
        if rows.len() > n {
            let rest: usize = rows[n..].iter().map(|r| r.1).sum();
            rows.truncate(n);
            rows.push(("(other)".to_string(), rest));
        }
        rows
    }

    /// The breakdown as one JSON object (no serde in xtask: the keys are crate and section
    /// names), `extra` fields first (`null` where `None`).
    pub fn to_json(&self, extra: &[(&str, Option<u64>)]) -> String {
        let map = |m: &BTreeMap<String, usize>| {
            m.iter()
                .map(|(k, v)| format!("\"{}\": {v}", k.replace(['"', '\\'], "_")))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let extra: String = extra
            .iter()
            .map(|(k, v)| {
                format!(
                    "\"{k}\": {}, ",
                    v.map_or("null".to_string(), |v| v.to_string())
                )
            })
            .collect();
        format!(
            "{{{extra}\"total_bytes\": {}, \"sections\": {{{}}}, \"code_by_crate\": {{{}}}}}",
            self.total,
            map(&self.sections),
            map(&self.code_by_crate)
        )
    }
}

/// A byte reader over a module, every read bounds-checked.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn byte(&mut self) -> Result<u8, String> {
        let b = *self
            .bytes
            .get(self.at)
            .ok_or_else(|| format!("wasm ends at byte {}", self.at))?;
        self.at += 1;
        Ok(b)
    }

    /// An unsigned LEB128 of at most 32 bits.
    fn leb(&mut self) -> Result<usize, String> {
        let mut value = 0usize;
        for shift in (0..35).step_by(7) {
            let b = self.byte()?;
            value |= usize::from(b & 0x7f) << shift;
            if b < 0x80 {
                return Ok(value);
            }
        }
        Err(format!("LEB128 longer than 5 bytes at {}", self.at))
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self
            .at
            .checked_add(n)
            .filter(|e| *e <= self.bytes.len())
            .ok_or_else(|| format!("{n} bytes at {} run past the end", self.at))?;
        let s = &self.bytes[self.at..end];
        self.at = end;
        Ok(s)
    }

    fn name(&mut self) -> Result<&'a str, String> {
        let n = self.leb()?;
        std::str::from_utf8(self.take(n)?).map_err(|e| format!("a name is not UTF-8: {e}"))
    }
}

const SECTION_NAMES: [&str; 13] = [
    "custom",
    "type",
    "import",
    "function",
    "table",
    "memory",
    "global",
    "export",
    "start",
    "element",
    "code",
    "data",
    "datacount",
];

/// Reads `bytes`, a wasm module.
pub fn breakdown(bytes: &[u8]) -> Result<Breakdown, String> {
    let mut r = Reader { bytes, at: 0 };
    if r.take(8)? != b"\0asm\x01\0\0\0" {
        return Err("not a wasm module (version 1)".to_string());
    }
    let mut out = Breakdown {
        total: bytes.len(),
        ..Default::default()
    };
    let mut imported_functions = 0;
    let mut bodies = Vec::new();
    let mut names = BTreeMap::new();
    while r.at < bytes.len() {
        let id = r.byte()?;
        let len = r.leb()?;
        let mut s = Reader {
            bytes: r.take(len)?,
            at: 0,
        };
        let mut key = SECTION_NAMES
            .get(usize::from(id))
            .map_or_else(|| format!("section {id}"), |n| n.to_string());
        match id {
            0 => {
                let custom = s.name()?;
                if custom == "name" {
                    names = function_names(&mut s)?;
                }
                key = custom.to_string();
            }
            2 => imported_functions = count_imported_functions(&mut s)?,
            10 => {
                for _ in 0..s.leb()? {
                    let n = s.leb()?;
                    s.take(n)?;
                    bodies.push(n);
                }
            }
            _ => {}
        }
        *out.sections.entry(key).or_default() += len;
    }
    for (k, n) in bodies.iter().enumerate() {
        let krate = names
            .get(&(k + imported_functions))
            .map_or("?".to_string(), |n: &String| crate_of(n));
        *out.code_by_crate.entry(krate).or_default() += n;
    }
    Ok(out)
}

/// The function names (subsection 1) of a name section.
fn function_names(s: &mut Reader) -> Result<BTreeMap<usize, String>, String> {
    let mut names = BTreeMap::new();
    while s.at < s.bytes.len() {
        let kind = s.byte()?;
        let n = s.leb()?;
        let mut sub = Reader {
            bytes: s.take(n)?,
            at: 0,
        };
        if kind == 1 {
            for _ in 0..sub.leb()? {
                let index = sub.leb()?;
                names.insert(index, sub.name()?.to_string());
            }
        }
    }
    Ok(names)
}

/// How many functions the module imports: they come first in the function index space.
fn count_imported_functions(s: &mut Reader) -> Result<usize, String> {
    let mut functions = 0;
    for _ in 0..s.leb()? {
        s.name()?;
        s.name()?;
        match s.byte()? {
            0 => {
                s.leb()?;
                functions += 1;
            }
            1 => {
                s.byte()?;
                limits(s)?;
            }
            2 => limits(s)?,
            3 => {
                s.take(2)?;
            }
            k => return Err(format!("import kind {k} unknown")),
        }
    }
    Ok(functions)
}

fn limits(s: &mut Reader) -> Result<(), String> {
    let flags = s.byte()?;
    s.leb()?;
    if flags & 1 == 1 {
        s.leb()?;
    }
    Ok(())
}

/// The crate a Rust symbol comes from: the first path segment of a legacy mangled name
/// (`_ZN4naga5valid...`, `_ZN106_$LT$fearless_simd..x..Y$u20$as...`), the first crate of a v0
/// one (`_RNvNtCs1a_4core3fmt...`), or the text before `::` of a plain name.
pub fn crate_of(symbol: &str) -> String {
    if let Some(rest) = symbol.strip_prefix("_ZN") {
        let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
        let n: usize = digits.parse().unwrap_or(0);
        let after = &rest[digits.len()..];
        let first = after
            .get(..n)
            .unwrap_or(after)
            .trim_start_matches('_')
            .trim_start_matches("$LT$");
        let krate = first.split("..").next().unwrap_or(first);
        let krate = krate.split('$').next().unwrap_or(krate);
        // `<&T as ...>`, `<[T] as ...>`, `<(A, B) as ...>`: the type names no crate.
        return if krate.is_empty() {
            "(impls on &T, [T], tuples)".to_string()
        } else {
            krate.to_string()
        };
    }
    if symbol.starts_with("_R") {
        // v0: the crate root is `C`, an optional `s<hash>_` disambiguator, then <len><name>.
        if let Some(c) = symbol.find("Cs") {
            let after = &symbol[c + 2..];
            if let Some(u) = after.find('_') {
                let rest = &after[u + 1..];
                let digits: String = rest.chars().take_while(char::is_ascii_digit).collect();
                let n: usize = digits.parse().unwrap_or(0);
                if let Some(name) = rest.get(digits.len()..digits.len() + n) {
                    return name.to_string();
                }
            }
        }
        return "?".to_string();
    }
    // wasm-bindgen's generated shims and plain (unmangled) exports.
    if symbol.starts_with("__wbindgen") || symbol.starts_with("__wbg") {
        return "wasm-bindgen glue".to_string();
    }
    symbol.split("::").next().unwrap_or(symbol).to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leb(mut v: usize, out: &mut Vec<u8>) {
        loop {
            let b = (v & 0x7f) as u8;
            v >>= 7;
            if v == 0 {
                out.push(b);
                return;
            }
            out.push(b | 0x80);
        }
    }

    fn section(id: u8, body: &[u8], out: &mut Vec<u8>) {
        out.push(id);
        leb(body.len(), out);
        out.extend_from_slice(body);
    }

    /// A module with one imported function, two bodies (2 and 4 bytes) and a name section
    /// naming them in two crates.
    fn module() -> Vec<u8> {
        let mut m = b"\0asm\x01\0\0\0".to_vec();
        let mut import = vec![1, 3];
        import.extend_from_slice(b"env");
        import.push(1);
        import.extend_from_slice(b"f");
        import.extend_from_slice(&[0, 0]);
        section(2, &import, &mut m);
        section(10, &[2, 2, 0, 0x0b, 4, 0, 1, 1, 0x0b], &mut m);
        let mut sub = vec![2];
        for (i, n) in [
            (1usize, "_ZN4naga5valid3run17h0E"),
            (2, "_ZN4core3fmt5write17h1E"),
        ] {
            leb(i, &mut sub);
            leb(n.len(), &mut sub);
            sub.extend_from_slice(n.as_bytes());
        }
        let mut name = vec![4];
        name.extend_from_slice(b"name");
        name.push(1);
        leb(sub.len(), &mut name);
        name.extend_from_slice(&sub);
        section(0, &name, &mut m);
        m
    }

    #[test]
    fn a_small_module_is_broken_down_by_section_and_crate() {
        let m = module();
        let b = breakdown(&m).expect("parses");
        assert_eq!(b.total, m.len());
        assert_eq!(b.code_by_crate.get("naga"), Some(&2));
        assert_eq!(b.code_by_crate.get("core"), Some(&4));
        assert_eq!(b.sections.get("code"), Some(&9));
        assert!(b.sections.contains_key("name") && b.sections.contains_key("import"));
        // The 8-byte header, and each section's id and one-byte length.
        assert_eq!(8 + b.sections.values().sum::<usize>() + 3 * 2, m.len());
    }

    #[test]
    fn truncated_or_foreign_bytes_are_errors() {
        let m = module();
        for cut in [0, 4, 9, 20, m.len() - 1] {
            assert!(breakdown(&m[..cut]).is_err(), "cut at {cut}");
        }
        assert!(breakdown(b"\x7fELF\x02\x01\x01\0").is_err());
    }

    #[test]
    fn crate_names_from_mangled_symbols() {
        assert_eq!(crate_of("_ZN4naga5front4wgsl5lower17h4eE"), "naga");
        assert_eq!(
            crate_of(
                "_ZN106_$LT$fearless_simd..generated..wasm..WasmSimd128$u20$as$u20$x$GT$9vectorize17h5eE"
            ),
            "fearless_simd"
        );
        assert_eq!(
            crate_of("_ZN11aaubot_core5model10RobotModel3new17h26E"),
            "aaubot_core"
        );
        assert_eq!(crate_of("_RNvNtNtCs5zM4GgcuceN_4core3fmt5write"), "core");
        assert_eq!(crate_of("__wbindgen_malloc"), "wasm-bindgen glue");
        assert_eq!(
            crate_of("_ZN50_$LT$$RF$T$u20$as$u20$core..fmt..Debug$GT$3fmt17h0E"),
            "(impls on &T, [T], tuples)"
        );
    }

    #[test]
    fn the_json_has_the_extra_fields_first_and_null_for_none() {
        let b = Breakdown {
            total: 10,
            sections: [("code".to_string(), 7)].into(),
            code_by_crate: [("naga".to_string(), 7)].into(),
        };
        assert_eq!(
            b.to_json(&[("raw", Some(3)), ("gzip", None)]),
            "{\"raw\": 3, \"gzip\": null, \"total_bytes\": 10, \"sections\": {\"code\": 7}, \
             \"code_by_crate\": {\"naga\": 7}}"
        );
    }

    #[test]
    fn the_largest_crates_sum_to_the_code() {
        let b = Breakdown {
            code_by_crate: [("a", 5), ("b", 9), ("c", 1)]
                .map(|(k, v)| (k.to_string(), v))
                .into(),
            ..Default::default()
        };
        let rows = b.largest_crates(1);
        assert_eq!(rows, [("b".to_string(), 9), ("(other)".to_string(), 6)]);
    }
}

//! `docs/equations.md` stays true (issue 14): every row's file cites its equation and defines
//! its items, and every equation the core cites (`Eq. X.Y` in a comment, test code aside) has a
//! row for each file that cites it. The table is generated from the code by this test:
//! `AAUBOT_BLESS=1 cargo test -p aaubot-tests --test equations` rewrites it.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The text of a core file before its test module.
fn code_of(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    match text.find("\n#[cfg(test)]") {
        Some(end) => text[..end].to_string(),
        None => text,
    }
}

/// The equation numbers cited on comment lines of `code`: `Eq. 6.15`, `Eq. (6.15)`, `Eqs. 5.2`,
/// the first of a range `Eq. 5.40-5.58`.
fn cited(code: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in code.lines().filter(|l| l.contains("//")) {
        let mut rest = line;
        while let Some(at) = rest.find("Eq") {
            rest = &rest[at + 2..];
            let after = rest.trim_start_matches('s');
            let Some(after) = after.strip_prefix('.') else {
                continue;
            };
            let after = after.trim_start().trim_start_matches('(').trim_start();
            let number: String = after
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '.')
                .collect();
            let number = number.trim_end_matches('.');
            if let Some((chapter, eq)) = number.split_once('.')
                && !eq.is_empty()
                && eq.chars().all(|c| c.is_ascii_digit())
                && (chapter.chars().all(|c| c.is_ascii_digit())
                    || matches!(chapter, "A" | "B" | "C" | "D" | "E"))
                && !chapter.is_empty()
            {
                out.insert(number.to_string());
            }
        }
    }
    out
}

/// The name of the item a line defines (`pub fn name`, `struct Name`, `impl Trait for Type`).
fn item_name(line: &str) -> Option<String> {
    let t = line.trim_start();
    if t.starts_with("//") {
        return None;
    }
    let mut words = t.split_whitespace().peekable();
    while let Some(w) = words.peek() {
        if *w == "pub" || w.starts_with("pub(") || *w == "const" && t.contains("const fn") {
            words.next();
        } else {
            break;
        }
    }
    let kind = words.next()?;
    if !matches!(
        kind,
        "fn" | "struct" | "enum" | "const" | "type" | "impl" | "mod" | "trait" | "static"
    ) {
        return None;
    }
    let ident = |w: &str| -> String {
        w.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    let mut name = ident(words.next()?.trim_start_matches('<'));
    if kind == "impl"
        && let (Some("for"), Some(ty)) = (words.next(), words.next())
    {
        name = format!("{name} for {}", ident(ty));
    }
    (!name.is_empty()).then_some(name)
}

/// The rows the code implies: (equation, file, items), in chapter order.
fn table_of_code(root: &Path) -> Vec<(String, String, Vec<String>)> {
    let mut files = Vec::new();
    core_files(&root.join("core/src"), &mut files);
    files.sort();
    let mut rows: Vec<(String, String, Vec<String>)> = Vec::new();
    for path in files {
        let rel = path
            .strip_prefix(root)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        let code = code_of(&path);
        let lines: Vec<&str> = code.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            for eq in cited(line) {
                let item = if line.trim_start().starts_with("//!") {
                    Some("(module)".to_string())
                } else {
                    lines[i..lines.len().min(i + 40)]
                        .iter()
                        .find_map(|l| item_name(l))
                };
                let at = match rows.iter().position(|r| r.0 == eq && r.1 == rel) {
                    Some(at) => at,
                    None => {
                        rows.push((eq.clone(), rel.clone(), Vec::new()));
                        rows.len() - 1
                    }
                };
                if let Some(item) = item
                    && !rows[at].2.contains(&item)
                    && rows[at].2.len() < 4
                {
                    rows[at].2.push(item);
                }
            }
        }
    }
    let order = |eq: &str| {
        let (chapter, n) = eq.split_once('.').unwrap();
        let chapter = chapter
            .parse::<u32>()
            .unwrap_or_else(|_| 100 + chapter.as_bytes()[0] as u32);
        (chapter, n.parse::<u32>().unwrap_or(0))
    };
    rows.sort_by(|a, b| order(&a.0).cmp(&order(&b.0)).then(a.1.cmp(&b.1)));
    rows
}

fn core_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            core_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs")
            && path.file_name().is_some_and(|n| n != "tests.rs")
        {
            out.push(path);
        }
    }
}

const HEADER: &str = "# Thesis equations and where they are computed

Every equation number the core cites (`Eq. X.Y` in a comment of `core/src`, test code aside),
with the file and the items that compute or use it. Generated from the code; the test
`tests/tests/equations.rs` keeps it true both ways: every row names a file that cites the
equation, and every equation a file cites has its row (`AAUBOT_BLESS=1 cargo test -p
aaubot-tests --test equations` writes it anew).

| Eq. | file | items |
|---|---|---|
";

#[test]
fn the_equation_table_matches_the_code_both_ways() {
    let root = root();
    if std::env::var_os("AAUBOT_BLESS").is_some() {
        let mut text = HEADER.to_string();
        for (eq, file, items) in table_of_code(&root) {
            let items: Vec<String> = items
                .iter()
                .map(|i| {
                    if i.starts_with('(') {
                        i.clone()
                    } else {
                        format!("`{i}`")
                    }
                })
                .collect();
            let items = if items.is_empty() {
                "(comment)".to_string()
            } else {
                items.join(", ")
            };
            text.push_str(&format!("| {eq} | `{file}` | {items} |\n"));
        }
        std::fs::write(root.join("docs/equations.md"), text).unwrap();
    }
    let table = std::fs::read_to_string(root.join("docs/equations.md")).unwrap();
    let mut rows = BTreeSet::new();
    for line in table
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| Eq."))
    {
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        let [eq, file, items] = cells[..] else {
            panic!("a row of three cells: {line}");
        };
        let file = file.trim_matches('`');
        let code = code_of(&root.join(file));
        assert!(
            cited(&code).contains(eq),
            "docs/equations.md: {file} does not cite Eq. {eq} (AAUBOT_BLESS=1 rewrites the table)"
        );
        for item in items.split(", ").map(|i| i.trim_matches('`')) {
            if item.starts_with('(') {
                continue;
            }
            let name = item.rsplit(' ').next().unwrap_or(item);
            assert!(
                code.contains(name),
                "docs/equations.md: {file} has no item {item} (Eq. {eq})"
            );
        }
        rows.insert((eq.to_string(), file.to_string()));
    }
    let mut files = Vec::new();
    core_files(&root.join("core/src"), &mut files);
    let mut missing = Vec::new();
    for path in files {
        let rel = path
            .strip_prefix(&root)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        for eq in cited(&code_of(&path)) {
            if !rows.contains(&(eq.clone(), rel.clone())) {
                missing.push(format!("Eq. {eq} in {rel}"));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "cited in the core but not in docs/equations.md: {missing:?} (AAUBOT_BLESS=1 rewrites it)"
    );
    assert!(rows.len() > 80, "{} rows", rows.len());
}

//! `docs/equations.md` stays true (issue 14): every row's file cites its equation and defines
//! its items, and every equation the core cites (`Eq. X.Y` in a comment, test code aside) has a
//! row for each file that cites it.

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

#[test]
fn the_equation_table_matches_the_code_both_ways() {
    let root = root();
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
            "docs/equations.md: {file} does not cite Eq. {eq}"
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
        "cited in the core but not in docs/equations.md: {missing:?}"
    );
    assert!(rows.len() > 80, "{} rows", rows.len());
}

//! The code's shape, read from the sources: no function of the product over
//! [`LONGEST_FUNCTION`] lines, and no import cycle between sibling modules of
//! one crate. Tests are left out: a test of a table of bad inputs reads best
//! as one list.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// The longest function the product may hold, in lines from its `fn` line to
/// its closing brace.
const LONGEST_FUNCTION: usize = 80;

/// Source trees of the product (relative to the package root); each `src` is
/// one crate's module tree.
const CRATE_SOURCES: &[&str] = &[
    "src",
    "crates/intent-core/src",
    "crates/intent-system/src",
    "crates/intent-sim/src",
    "crates/intent-capi/src",
    "crates/intent-ros2/src",
    "crates/intent-py/src",
];

/// Further product code whose functions are held to the same length.
const OTHER_SOURCES: &[&str] = &[
    "benches",
    "crates/intent-capi/benches",
    "crates/intent-ros2/benches",
    "fuzz/fuzz_targets",
    "examples",
    "python/intent_assist",
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn files_under(dir: &Path, extension: &str, found: &mut Vec<PathBuf>) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.is_dir() {
            files_under(&path, extension, found);
        } else if path.extension().is_some_and(|e| e == extension) {
            found.push(path);
        }
    }
}

/// The source with its inline test module removed: such modules sit at the
/// end of a file here (a `#[cfg(test)] mod name;` declaration stays).
fn without_tests(source: &str) -> &str {
    let inline_test_module = |&(at, _): &(usize, &str)| {
        let next = source[at..].lines().nth(1).unwrap_or_default().trim();
        next.starts_with("mod ") && next.ends_with('{')
    };
    let found = source
        .match_indices("#[cfg(test)]")
        .find(inline_test_module);
    found.map_or(source, |(at, _)| &source[..at])
}

/// A line with its `//` comment, string and character literals blanked, so
/// braces inside them are not counted.
fn code_of(line: &str) -> String {
    let mut code = String::new();
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '/' if chars.peek() == Some(&'/') => break,
            '"' => {
                while let Some(s) = chars.next() {
                    match s {
                        '\\' => {
                            chars.next();
                        }
                        '"' => break,
                        _ => {}
                    }
                }
                code.push_str("\"\"");
            }
            '\'' => {
                // A char literal ('{', '\n'), or else a lifetime: keep it.
                let rest: String = chars.clone().take(3).collect();
                let literal = if rest.starts_with('\\') {
                    rest.find('\'').filter(|&at| at > 1)
                } else {
                    (rest.chars().nth(1) == Some('\'')).then_some(1)
                };
                match literal {
                    Some(end) => {
                        for _ in 0..=end {
                            chars.next();
                        }
                        code.push_str("' '");
                    }
                    None => code.push(c),
                }
            }
            _ => code.push(c),
        }
    }
    code
}

fn is_fn_line(code: &str) -> Option<String> {
    let mut words = code.split_whitespace().peekable();
    let qualifiers = ["pub", "const", "async", "unsafe", "extern", "\"\""];
    while let Some(word) = words.next() {
        let word = if word.starts_with("pub(") {
            "pub"
        } else {
            word
        };
        if word == "fn" {
            let name = words.next()?;
            return Some(name.split(['(', '<']).next().unwrap_or(name).to_owned());
        }
        if !qualifiers.contains(&word) {
            return None;
        }
    }
    None
}

/// Every Rust function in `source` longer than the limit: (name, first line, lines).
fn long_rust_functions(source: &str) -> Vec<(String, usize, usize)> {
    let lines: Vec<String> = without_tests(source).lines().map(code_of).collect();
    let mut long = Vec::new();
    for (start, line) in lines.iter().enumerate() {
        let Some(name) = is_fn_line(line) else {
            continue;
        };
        if start > 0 && lines[start - 1].trim() == "#[test]" {
            continue;
        }
        let mut depth = 0i64;
        let mut opened = false;
        for (end, body) in lines.iter().enumerate().skip(start) {
            // A declaration without a body (a trait's) ends its line with `;`;
            // a `;` inside a signature (`[f64; 4]`) does not.
            if !opened && body.trim_end().ends_with(';') {
                break;
            }
            for c in body.chars() {
                match c {
                    '{' => {
                        depth += 1;
                        opened = true;
                    }
                    '}' => depth -= 1,
                    _ => {}
                }
            }
            if opened && depth <= 0 {
                let length = end - start + 1;
                if length > LONGEST_FUNCTION {
                    long.push((name.clone(), start + 1, length));
                }
                break;
            }
        }
    }
    long
}

/// Every Python function in `source` longer than the limit, by indentation.
fn long_python_functions(source: &str) -> Vec<(String, usize, usize)> {
    let lines: Vec<&str> = source.lines().collect();
    let indent = |line: &str| line.len() - line.trim_start().len();
    let mut long = Vec::new();
    for (start, line) in lines.iter().enumerate() {
        let Some(name) = line.trim_start().strip_prefix("def ") else {
            continue;
        };
        let mut last = start;
        for (at, body) in lines.iter().enumerate().skip(start + 1) {
            if body.trim().is_empty() {
                continue;
            }
            if indent(body) <= indent(line) {
                break;
            }
            last = at;
        }
        if last - start + 1 > LONGEST_FUNCTION {
            let name = name.split('(').next().unwrap_or(name).to_owned();
            long.push((name, start + 1, last - start + 1));
        }
    }
    long
}

#[test]
fn no_function_of_the_product_is_over_80_lines() {
    let mut files = Vec::new();
    for dir in CRATE_SOURCES.iter().chain(OTHER_SOURCES) {
        files_under(&root().join(dir), "rs", &mut files);
        files_under(&root().join(dir), "py", &mut files);
    }
    assert!(files.len() > 100, "found only {} source files", files.len());
    let mut long = Vec::new();
    for file in &files {
        let source = fs::read_to_string(file).unwrap();
        let found = if file.extension().is_some_and(|e| e == "py") {
            long_python_functions(&source)
        } else {
            long_rust_functions(&source)
        };
        let shown = file.strip_prefix(root()).unwrap().display().to_string();
        long.extend(
            found
                .into_iter()
                .map(|(name, line, n)| format!("{shown}:{line} {name}: {n} lines")),
        );
    }
    assert!(
        long.is_empty(),
        "functions over {LONGEST_FUNCTION} lines:\n{}",
        long.join("\n")
    );
}

#[test]
fn the_length_counter_sees_braces_in_code_only() {
    let body = "    let x = '{';\n    let s = \"}}}\"; // {\n".repeat(41);
    let source = format!("pub(crate) fn long<'a>(a: &'a str) {{\n{body}}}\nfn short() {{}}\n");
    assert_eq!(
        long_rust_functions(&source),
        vec![("long".to_owned(), 1, 84)]
    );
    let arrays = format!("fn table(\n    a: [[f64; 4]; 4],\n) -> f64 {{\n{body}}}\n");
    assert_eq!(
        long_rust_functions(&arrays),
        vec![("table".to_owned(), 1, 86)]
    );
    let declared = format!("trait T {{\n    fn f(&self) -> [u8; 2];\n}}\nfn g() {{}}\n{body}");
    assert!(long_rust_functions(&declared).is_empty());
    let test = format!("#[test]\nfn long() {{\n{body}}}\n");
    assert!(long_rust_functions(&test).is_empty());
    let python = format!(
        "def f(x):\n{}\n    return x\ndef g():\n    pass\n",
        "    x += 1\n".repeat(80)
    );
    assert_eq!(
        long_python_functions(&python),
        vec![("f".to_owned(), 1, 83)]
    );
}

/// A crate's modules by path (`["experiment", "seeds"]`), from its files.
fn modules_of(src: &Path) -> BTreeMap<Vec<String>, String> {
    let mut files = Vec::new();
    files_under(src, "rs", &mut files);
    let mut modules = BTreeMap::new();
    for file in files {
        let relative = file.strip_prefix(src).unwrap();
        if relative.starts_with("bin") {
            continue;
        }
        let mut path: Vec<String> = relative
            .iter()
            .map(|p| p.to_string_lossy().into_owned())
            .collect();
        let last = path.pop().unwrap();
        let stem = last.trim_end_matches(".rs");
        if !matches!(stem, "mod" | "lib" | "main") {
            path.push(stem.to_owned());
        }
        let source = fs::read_to_string(&file).unwrap();
        modules
            .entry(path)
            .or_insert_with(String::new)
            .push_str(without_tests(&source));
    }
    modules
}

/// The paths a source names after `crate::` or `super::`, resolved from
/// module `here`, with `use` groups (`crate::{a, b::c}`) expanded.
fn referenced_paths(source: &str, here: &[String]) -> Vec<Vec<String>> {
    let code: String = source.lines().map(|l| code_of(l) + "\n").collect();
    let mut found = Vec::new();
    for (at, _) in code
        .match_indices("crate::")
        .chain(code.match_indices("super::"))
    {
        let preceded = code[..at].chars().next_back();
        if preceded.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
            continue;
        }
        let mut base: Vec<String> = Vec::new();
        let mut rest = &code[at..];
        if let Some(after) = rest.strip_prefix("crate::") {
            rest = after;
        } else {
            base = here.to_vec();
            while let Some(after) = rest.strip_prefix("super::") {
                base.pop();
                rest = after;
            }
        }
        for tail in paths_in(rest) {
            let mut path = base.clone();
            path.extend(tail);
            found.push(path);
        }
    }
    found
}

/// The paths at the start of `text`: `a::b::C` or a group `{a::b, c::{d, e}}`.
fn paths_in(text: &str) -> Vec<Vec<String>> {
    let mut prefix = Vec::new();
    let mut rest = text;
    loop {
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if name.is_empty() {
            break;
        }
        rest = &rest[name.len()..];
        prefix.push(name);
        match rest.strip_prefix("::") {
            Some(after) => rest = after,
            None => return vec![prefix],
        }
    }
    let Some(group) = rest.strip_prefix('{') else {
        return vec![prefix];
    };
    let mut items = Vec::new();
    let (mut depth, mut start) = (0, 0);
    for (at, c) in group.char_indices() {
        match c {
            '{' => depth += 1,
            '}' if depth == 0 => {
                items.push(&group[start..at]);
                break;
            }
            '}' => depth -= 1,
            ',' if depth == 0 => {
                items.push(&group[start..at]);
                start = at + 1;
            }
            _ => {}
        }
    }
    let mut paths = Vec::new();
    for item in items {
        for tail in paths_in(item.trim_start()) {
            let mut path = prefix.clone();
            path.extend(tail);
            paths.push(path);
        }
    }
    paths
}

/// The edges between sibling modules: module `from` (or one inside it)
/// names something in sibling `to` (or inside it).
fn sibling_edges(modules: &BTreeMap<Vec<String>, String>) -> BTreeSet<(Vec<String>, Vec<String>)> {
    let mut edges = BTreeSet::new();
    for (here, source) in modules {
        for path in referenced_paths(source, here) {
            let target = (0..=path.len())
                .rev()
                .map(|n| path[..n].to_vec())
                .find(|p| modules.contains_key(p))
                .unwrap_or_default();
            let shared = here.iter().zip(&target).take_while(|(a, b)| a == b).count();
            if shared < here.len() && shared < target.len() {
                edges.insert((here[..=shared].to_vec(), target[..=shared].to_vec()));
            }
        }
    }
    edges
}

/// One cycle among the edges, if any, as the modules along it.
fn a_cycle(edges: &BTreeSet<(Vec<String>, Vec<String>)>) -> Option<Vec<Vec<String>>> {
    let nodes: BTreeSet<&Vec<String>> = edges.iter().flat_map(|(a, b)| [a, b]).collect();
    for start in nodes {
        let mut stack = vec![vec![start]];
        let mut seen = BTreeSet::new();
        while let Some(trail) = stack.pop() {
            let last = *trail.last().unwrap();
            for (_, next) in edges.iter().filter(|(from, _)| from == last) {
                if next == start {
                    return Some(
                        trail
                            .iter()
                            .map(|m| m.to_vec())
                            .chain([start.clone()])
                            .collect(),
                    );
                }
                if seen.insert(next) {
                    let mut longer = trail.clone();
                    longer.push(next);
                    stack.push(longer);
                }
            }
        }
    }
    None
}

#[test]
fn no_import_cycle_between_sibling_modules_of_a_crate() {
    let mut cycles = Vec::new();
    for src in CRATE_SOURCES {
        let modules = modules_of(&root().join(src));
        assert!(modules.len() > 1, "{src}: no modules found");
        if let Some(cycle) = a_cycle(&sibling_edges(&modules)) {
            let names: Vec<String> = cycle.iter().map(|m| m.join("::")).collect();
            cycles.push(format!("{src}: {}", names.join(" -> ")));
        }
    }
    assert!(cycles.is_empty(), "import cycles:\n{}", cycles.join("\n"));
}

#[test]
fn the_cycle_finder_reads_groups_and_super() {
    let modules: BTreeMap<Vec<String>, String> = [
        (vec![], String::new()),
        (
            vec!["a".to_owned()],
            "use crate::{b::{x, y}, c};".to_owned(),
        ),
        (vec!["b".to_owned()], String::new()),
        (
            vec!["b".to_owned(), "inner".to_owned()],
            "use super::super::a::f;".to_owned(),
        ),
        (vec!["c".to_owned()], String::new()),
    ]
    .into();
    let edges = sibling_edges(&modules);
    let a = vec!["a".to_owned()];
    let b = vec!["b".to_owned()];
    assert!(edges.contains(&(a.clone(), b.clone())) && edges.contains(&(b.clone(), a.clone())));
    assert_eq!(a_cycle(&edges).map(|c| c.len()), Some(3));
    let acyclic: BTreeSet<_> = edges.into_iter().filter(|(from, _)| *from != b).collect();
    assert_eq!(a_cycle(&acyclic), None);
}

//! The crate's layering, read from its source: every module uses only modules declared above it
//! in `src/lib.rs`, and no modules, at any depth of the tree, import each other in a circle.
//! Imports are the `crate::` and `super::` paths of non-test code (a file's inline `mod tests`
//! and the files of `#[cfg(test)] mod` declarations are left out).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// The top-level modules in the order `lib.rs` declares them (test-only ones left out).
fn declared_order() -> Vec<String> {
    let lib = std::fs::read_to_string(src().join("lib.rs")).unwrap();
    let mut order = Vec::new();
    let mut test_only = false;
    for line in lib.lines().map(str::trim) {
        if line == "#[cfg(test)]" {
            test_only = true;
            continue;
        }
        let name =
            line.strip_prefix("pub mod ").or_else(|| line.strip_prefix("mod ")).and_then(|r| r.strip_suffix(';'));
        if let (Some(name), false) = (name, test_only) {
            order.push(name.to_string());
        }
        test_only = false;
    }
    order
}

/// Each non-test source file of the library (not the CLI) with its module path.
fn files() -> Vec<(Vec<String>, String)> {
    let mut out = Vec::new();
    let mut stack = vec![src()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                if path.file_name().unwrap() != "bin" {
                    stack.push(path);
                }
            } else if path.extension().is_some_and(|e| e == "rs") {
                let rel = path.strip_prefix(src()).unwrap().with_extension("");
                let mut module: Vec<String> = rel.iter().map(|c| c.to_string_lossy().into_owned()).collect();
                if matches!(module.last().map(String::as_str), Some("mod" | "lib")) {
                    module.pop();
                }
                out.push((module, std::fs::read_to_string(&path).unwrap()));
            }
        }
    }
    // Files declared `#[cfg(test)] mod name;` are test code.
    let test_files: BTreeSet<Vec<String>> = out
        .iter()
        .flat_map(|(module, text)| {
            let lines: Vec<&str> = text.lines().map(str::trim).collect();
            lines
                .windows(2)
                .filter(|w| w[0] == "#[cfg(test)]")
                .filter_map(|w| w[1].strip_prefix("mod ").and_then(|r| r.strip_suffix(';')))
                .map(|name| [module.clone(), vec![name.to_string()]].concat())
                .collect::<Vec<_>>()
        })
        .collect();
    out.retain(|(module, _)| !test_files.contains(module));
    out
}

/// The text without comments and without the inline test module (by convention the file's last item).
fn code(text: &str) -> String {
    let end = text.find("#[cfg(test)]\nmod tests").unwrap_or(text.len());
    text[..end].lines().map(|l| l.split("//").next().unwrap_or_default()).collect::<Vec<_>>().join("\n")
}

fn is_ident(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// The module paths a file imports: `crate::a::b`, `crate::{a, b::c}`, `super::a`.
fn imports(module: &[String], text: &str) -> Vec<Vec<String>> {
    let code = code(text);
    let mut out = Vec::new();
    let bytes: Vec<char> = code.chars().collect();
    let mut i = 0;
    while i < bytes.len() {
        let rest: String = bytes[i..bytes.len().min(i + 7)].iter().collect();
        let preceded = i > 0 && (is_ident(bytes[i - 1]) || bytes[i - 1] == ':');
        let base: Option<(Vec<String>, usize)> = if preceded {
            None
        } else if rest.starts_with("crate::") {
            Some((Vec::new(), 7))
        } else if rest.starts_with("super::") {
            // each `super` is the module's parent (a mod.rs file's module is its folder)
            let mut parent = module.to_vec();
            let mut j = i;
            while bytes[j..].iter().take(7).collect::<String>() == "super::" {
                parent.pop();
                j += 7;
            }
            Some((parent, j - i))
        } else {
            None
        };
        let Some((prefix, skip)) = base else {
            i += 1;
            continue;
        };
        i += skip;
        if bytes.get(i) == Some(&'{') {
            // a group: its first-level names
            let close = bytes[i..].iter().position(|&c| c == '}').map_or(bytes.len(), |p| i + p);
            let group: String = bytes[i + 1..close].iter().collect();
            for item in group.split(',') {
                let first: String = item.trim().chars().take_while(|&c| is_ident(c)).collect();
                if first.starts_with(|c: char| c.is_ascii_lowercase()) && first != "self" {
                    out.push([prefix.clone(), vec![first]].concat());
                }
            }
            i = close;
            continue;
        }
        let mut path = prefix.clone();
        loop {
            let name: String = bytes[i..].iter().take_while(|&&c| is_ident(c)).collect();
            if name.is_empty() || !name.starts_with(|c: char| c.is_ascii_lowercase()) {
                break;
            }
            i += name.len();
            path.push(name);
            if bytes[i..].iter().take(2).collect::<String>() != "::" {
                break;
            }
            i += 2;
        }
        if path.len() > prefix.len() {
            out.push(path);
        }
    }
    out
}

/// Import edges between modules cut to their first `depth` path components.
fn edges(depth: usize) -> BTreeMap<String, BTreeSet<String>> {
    let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (module, text) in files() {
        let from = module.iter().take(depth).cloned().collect::<Vec<_>>().join("::");
        for target in imports(&module, &text) {
            let to = target.iter().take(depth).cloned().collect::<Vec<_>>().join("::");
            if to != from && !from.is_empty() && !to.is_empty() {
                edges.entry(from.clone()).or_default().insert(to);
            }
        }
    }
    edges
}

/// The strongly connected components with more than one module (Tarjan's algorithm).
fn circles(edges: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct State<'a> {
        edges: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        found: Vec<Vec<String>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a str) {
        let n = s.index.len();
        s.index.insert(v, n);
        s.low.insert(v, n);
        s.stack.push(v);
        for w in s.edges.get(v).into_iter().flatten() {
            if !s.index.contains_key(w.as_str()) {
                visit(s, w);
                let lw = s.low[w.as_str()];
                s.low.insert(v, s.low[v].min(lw));
            } else if s.stack.contains(&w.as_str()) {
                let iw = s.index[w.as_str()];
                s.low.insert(v, s.low[v].min(iw));
            }
        }
        if s.low[v] == s.index[v] {
            let mut component = Vec::new();
            while let Some(w) = s.stack.pop() {
                component.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if component.len() > 1 {
                s.found.push(component);
            }
        }
    }
    let mut s = State { edges, index: BTreeMap::new(), low: BTreeMap::new(), stack: Vec::new(), found: Vec::new() };
    for v in edges.keys() {
        if !s.index.contains_key(v.as_str()) {
            visit(&mut s, v);
        }
    }
    s.found
}

#[test]
fn every_module_uses_only_modules_declared_above_it() {
    let order = declared_order();
    assert!(order.len() > 10 && order[0] == "geometry", "{order:?}");
    let rank = |m: &str| order.iter().position(|o| o == m).unwrap_or_else(|| panic!("{m} is not declared in lib.rs"));
    let mut upward = Vec::new();
    for (from, targets) in edges(1) {
        for to in targets {
            if rank(&to) > rank(&from) {
                upward.push(format!("{from} -> {to}"));
            }
        }
    }
    assert!(upward.is_empty(), "imports of modules declared below the importer: {upward:?}");
}

#[test]
fn no_modules_import_each_other_in_a_circle() {
    for depth in 1..=4 {
        let found = circles(&edges(depth));
        assert!(found.is_empty(), "import circles at depth {depth}: {found:?}");
    }
}

#[test]
fn the_reader_sees_imports_of_every_form() {
    let module = vec!["nets".to_string(), "io".to_string(), "model_file".to_string()];
    let text =
        "use crate::{limits, Error};\nuse super::prior_tensors;\nlet x = crate::orient::prior::X; // crate::eval\n\
                #[cfg(test)]\nmod tests { use crate::train; }";
    let found = imports(&module, text);
    let names: Vec<String> = found.iter().map(|p| p.join("::")).collect();
    assert_eq!(names, ["limits", "nets::io::prior_tensors", "orient::prior"]);
    let dir = imports(&["nets".to_string(), "io".to_string()], "use super::model::layers;");
    assert_eq!(dir, [vec!["nets".to_string(), "model".to_string(), "layers".to_string()]]);
}

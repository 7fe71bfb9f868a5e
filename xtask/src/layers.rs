//! The import graph of a crate's modules, read from its sources: every `crate::`, `super::` and child-module
//! path outside comments and test modules is an edge from the file that writes it to the module it names.
//! `cargo xtask layers` (and a test) refuses a circle of modules, and, for the core, an edge that points up
//! its stack of layers.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Module path (`analysis::trim`; the crate root is the empty path) to the modules it imports.
pub type Graph = BTreeMap<String, BTreeSet<String>>;

/// The core's layers, lowest first: a module may import from its own layer (without a circle) and below.
/// `error`, `cancel`, `checksum`, `names` and `parallel` are the crate's plumbing, under every layer.
pub const CORE_LAYERS: [&[&str]; 8] = [
    &["", "error", "cancel", "checksum", "names", "parallel"],
    &["model"],
    &["integrate"],
    &["analysis"],
    &["control"],
    &["flight"],
    &["vehicle"],
    &["studies"],
];

/// The module graph of the crate whose root file is `root` (`src/lib.rs` or `src/main.rs`).
pub fn graph(root: &Path) -> Graph {
    let src = root.parent().expect("src dir");
    let mut files: Vec<(String, PathBuf)> = Vec::new();
    collect(src, src, root, &mut files);
    let modules: BTreeSet<String> = files.iter().map(|(m, _)| m.clone()).collect();
    let mut g = Graph::new();
    for (m, path) in &files {
        let text = std::fs::read_to_string(path).unwrap_or_default();
        let code = strip(&text);
        let deps = g.entry(m.clone()).or_default();
        for target in references(&code, m, &modules) {
            if &target != m {
                deps.insert(target);
            }
        }
    }
    g
}

fn collect(src: &Path, dir: &Path, root: &Path, out: &mut Vec<(String, PathBuf)>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            if p.file_name().is_some_and(|n| n != "bin") {
                collect(src, &p, root, out);
            }
        } else if p.extension().is_some_and(|x| x == "rs") {
            let rel = p.strip_prefix(src).expect("under src").with_extension("");
            let mut parts: Vec<String> = rel.iter().map(|s| s.to_string_lossy().into_owned()).collect();
            if p == root || matches!(parts.last().map(String::as_str), Some("mod")) {
                parts.pop();
            } else if parts.len() == 1 && matches!(parts[0].as_str(), "lib" | "main") {
                continue; // the other crate root of a package with both
            }
            out.push((parts.join("::"), p));
        }
    }
}

/// The source without comments, string literals and the `#[cfg(test)]` module at the end of a file.
fn strip(text: &str) -> String {
    let text = match text.find("#[cfg(test)]") {
        Some(i) => &text[..i],
        None => text,
    };
    let (mut out, b) = (String::with_capacity(text.len()), text.as_bytes());
    let mut i = 0;
    while i < b.len() {
        if b[i..].starts_with(b"//") {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i..].starts_with(b"/*") {
            i += 2;
            while i < b.len() && !b[i..].starts_with(b"*/") {
                i += 1;
            }
            i += 2;
        } else if b[i] == b'"' && !(i > 0 && b[i - 1] == b'\'') {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += if b[i] == b'\\' { 2 } else { 1 };
            }
            i += 1;
        } else {
            out.push(b[i] as char);
            i += 1;
        }
    }
    out
}

/// The modules `code` (of module `me`) names: the longest module prefix of every path that starts with
/// `crate::`, `super::` or one of `me`'s child modules, `use` groups expanded.
fn references(code: &str, me: &str, modules: &BTreeSet<String>) -> Vec<String> {
    let me_parts: Vec<&str> = if me.is_empty() { vec![] } else { me.split("::").collect() };
    let children: BTreeSet<String> = modules
        .iter()
        .filter_map(|m| m.strip_prefix(&format!("{me}{}", if me.is_empty() { "" } else { "::" })).map(str::to_owned))
        .filter(|rest| !rest.is_empty() && !rest.contains("::"))
        .collect();
    let chars: Vec<char> = code.chars().collect();
    let mut found = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let start_ok = i == 0 || !(chars[i - 1].is_alphanumeric() || chars[i - 1] == '_' || chars[i - 1] == ':');
        if start_ok && (chars[i].is_alphabetic() || chars[i] == '_') {
            let (word, end) = ident(&chars, i);
            let base: Option<Vec<String>> = match word.as_str() {
                "crate" => Some(vec![]),
                "super" => {
                    let mut p: Vec<String> = me_parts.iter().map(|s| s.to_string()).collect();
                    p.pop();
                    Some(p)
                }
                w if children.contains(w) && is_path(&chars, end) => {
                    let mut p: Vec<String> = me_parts.iter().map(|s| s.to_string()).collect();
                    p.push(w.to_owned());
                    found.push(p.join("::"));
                    Some(p)
                }
                _ => None,
            };
            if let Some(base) = base {
                if is_path(&chars, end) {
                    let (trees, next) = tree(&chars, end + 2);
                    for t in trees {
                        let mut full = base.clone();
                        full.extend(t);
                        found.push(longest_module(&full, modules));
                    }
                    i = next;
                    continue;
                }
            }
            i = end;
            continue;
        }
        i += 1;
    }
    found
}

fn ident(c: &[char], mut i: usize) -> (String, usize) {
    let s = i;
    while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
        i += 1;
    }
    (c[s..i].iter().collect(), i)
}

fn is_path(c: &[char], i: usize) -> bool {
    i + 1 < c.len() && c[i] == ':' && c[i + 1] == ':'
}

/// The paths of the use tree at `i` (after a `::`), and where it ends.
fn tree(c: &[char], mut i: usize) -> (Vec<Vec<String>>, usize) {
    while i < c.len() && c[i].is_whitespace() {
        i += 1;
    }
    if i < c.len() && c[i] == '{' {
        i += 1;
        let mut all = Vec::new();
        loop {
            while i < c.len() && (c[i].is_whitespace() || c[i] == ',') {
                i += 1;
            }
            if i >= c.len() || c[i] == '}' {
                return (all, i + 1);
            }
            let (sub, next) = tree(c, i);
            all.extend(sub);
            // skip an `as name`
            i = next;
            while i < c.len() && c[i] != ',' && c[i] != '}' {
                i += 1;
            }
        }
    }
    let (w, end) = ident(c, i);
    if w.is_empty() {
        return (vec![vec![]], i);
    }
    if is_path(c, end) {
        let (subs, next) = tree(c, end + 2);
        return (
            subs.into_iter()
                .map(|mut s| {
                    s.insert(0, w.clone());
                    s
                })
                .collect(),
            next,
        );
    }
    (vec![vec![w]], end)
}

fn longest_module(path: &[String], modules: &BTreeSet<String>) -> String {
    (0..=path.len()).rev().map(|n| path[..n].join("::")).find(|m| modules.contains(m)).unwrap_or_default()
}

/// Every circle of modules in `g` (strongly connected components of more than one module).
pub fn circles(g: &Graph) -> Vec<Vec<String>> {
    // Tarjan's algorithm, iteratively small enough to write recursively: crates have tens of modules.
    struct T<'a> {
        g: &'a Graph,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(t: &mut T<'a>, v: &'a str) {
        let n = t.index.len();
        t.index.insert(v, n);
        t.low.insert(v, n);
        t.stack.push(v);
        for w in t.g.get(v).into_iter().flatten() {
            let w = w.as_str();
            if !t.index.contains_key(w) {
                visit(t, w);
                let lw = t.low[w];
                let lv = t.low.get_mut(v).expect("visited");
                *lv = (*lv).min(lw);
            } else if t.stack.contains(&w) {
                let iw = t.index[w];
                let lv = t.low.get_mut(v).expect("visited");
                *lv = (*lv).min(iw);
            }
        }
        if t.low[v] == t.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = t.stack.pop() {
                comp.push(w.to_owned());
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                t.out.push(comp);
            }
        }
    }
    let mut t = T { g, index: BTreeMap::new(), low: BTreeMap::new(), stack: Vec::new(), out: Vec::new() };
    for v in g.keys() {
        if !t.index.contains_key(v.as_str()) {
            visit(&mut t, v);
        }
    }
    t.out
}

/// The edges of `g` that point from a lower layer to a higher one (`layers` lowest first, by top module).
pub fn upward(g: &Graph, layers: &[&[&str]]) -> Vec<(String, String)> {
    let rank = |m: &str| {
        let top = m.split("::").next().unwrap_or("");
        layers.iter().position(|l| l.contains(&top))
    };
    let mut out = Vec::new();
    for (from, tos) in g {
        for to in tos {
            if let (Some(a), Some(b)) = (rank(from), rank(to)) {
                if b > a {
                    out.push((from.clone(), to.clone()));
                }
            }
        }
    }
    out
}

/// The crates checked, and whether the core's layers apply.
pub fn crates(root: &Path) -> Vec<(PathBuf, bool)> {
    vec![
        (root.join("core/src/lib.rs"), true),
        (root.join("grpc/src/lib.rs"), false),
        (root.join("service/src/lib.rs"), false),
        (root.join("report/src/lib.rs"), false),
        (root.join("fmu/src/lib.rs"), false),
        (root.join("xtask/src/main.rs"), false),
    ]
}

/// Every violation in the workspace at `root`, one line each.
pub fn check(root: &Path) -> Vec<String> {
    let mut problems = Vec::new();
    for (file, layered) in crates(root) {
        if !file.exists() {
            continue;
        }
        let g = graph(&file);
        let name = file.strip_prefix(root).unwrap_or(&file).display().to_string();
        for c in circles(&g) {
            problems.push(format!("{name}: modules import each other in a circle: {}", c.join(", ")));
        }
        if layered {
            for (a, b) in upward(&g, &CORE_LAYERS) {
                problems.push(format!("{name}: `{a}` imports `{b}`, a layer above it"));
            }
        }
    }
    problems
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_workspace_has_no_circle_of_modules_and_the_core_no_upward_import() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace root");
        let g = graph(&root.join("core/src/lib.rs"));
        assert!(g.len() > 30, "the reader found the core's modules: {g:?}");
        assert!(g["analysis::linearize"].contains("analysis::trim"), "the reader sees imports: {g:?}");
        let problems = check(root);
        assert!(problems.is_empty(), "{}", problems.join("\n"));
    }

    #[test]
    fn a_circle_and_an_upward_edge_are_found() {
        let mut g = Graph::new();
        g.entry("model::a".into()).or_default().insert("model::b".into());
        g.entry("model::b".into()).or_default().insert("model::c".into());
        g.entry("model::c".into()).or_default().insert("model::a".into());
        g.entry("model::c".into()).or_default().insert("flight::x".into());
        g.entry("flight::x".into()).or_default();
        assert_eq!(circles(&g), vec![vec!["model::a".to_string(), "model::b".into(), "model::c".into()]]);
        assert_eq!(upward(&g, &CORE_LAYERS), vec![("model::c".to_string(), "flight::x".to_string())]);
    }

    #[test]
    fn use_groups_super_and_child_paths_resolve_to_modules() {
        let modules: BTreeSet<String> = ["", "a", "a::b", "a::c", "d", "d::e"].iter().map(|s| s.to_string()).collect();
        let code =
            strip("use crate::{a::b::X, d::{e::Y, self}};\n// crate::a::c::Z\nuse super::c as q; fn f() { e::g(); }");
        let mut r = references(&code, "d", &modules);
        r.sort();
        r.dedup();
        assert_eq!(r, vec!["", "a::b", "d", "d::e"]);
        let r = references(&strip("use super::c::W;"), "a::b", &modules);
        assert_eq!(r, vec!["a::c"]);
    }
}

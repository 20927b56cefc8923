//! The shape of the source: the `use` graph of `src/` has no cycle, no function runs over 80
//! lines and no file over 400 unless its doc comment says "Long because" and why. Test modules
//! (from `#[cfg(test)]` on) are not counted for functions and imports.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const MAX_FN_LINES: usize = 80;
const MAX_FILE_LINES: usize = 400;

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("src readable").flatten() {
        let p = e.path();
        if p.is_dir() {
            sources(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

fn src_files() -> Vec<(String, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut paths = Vec::new();
    sources(&root, &mut paths);
    paths.sort();
    paths
        .iter()
        .map(|p| {
            let rel = p.strip_prefix(&root).expect("under src").with_extension("");
            let name = rel.to_string_lossy().replace('/', "::");
            let name = name.strip_suffix("::mod").unwrap_or(&name).to_string();
            (name, std::fs::read_to_string(p).expect("utf-8 source"))
        })
        .collect()
}

/// The code before the first `#[cfg(test)]`.
fn non_test(text: &str) -> &str {
    text.find("#[cfg(test)]").map_or(text, |i| &text[..i])
}

/// Modules named by `crate::`, `super::` and `orthonav::` paths in `text` (the first segment,
/// or the first two where that names a module file).
fn targets(module: &str, text: &str, modules: &BTreeSet<String>) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let parent = module.rsplit_once("::").map_or("", |(p, _)| p);
    for line in non_test(text).lines() {
        let code = line.split("//").next().unwrap_or("");
        for (prefix, base) in [("crate::", ""), ("orthonav::", ""), ("super::", parent)] {
            for (i, _) in code.match_indices(prefix) {
                let rest = &code[i + prefix.len()..];
                let seg: Vec<&str> = rest
                    .split("::")
                    .take(2)
                    .map(|s| {
                        s.split(|c: char| !c.is_alphanumeric() && c != '_')
                            .next()
                            .unwrap_or("")
                    })
                    .collect();
                let join = |a: &str, b: &str| {
                    if a.is_empty() {
                        b.to_string()
                    } else {
                        format!("{a}::{b}")
                    }
                };
                let one = join(base, seg[0]);
                let two = seg.get(1).map(|s| join(&one, s));
                let t = match two {
                    Some(t) if modules.contains(&t) => t,
                    _ => one,
                };
                if modules.contains(&t) && t != module && !module.starts_with(&format!("{t}::")) {
                    out.insert(t);
                }
            }
        }
    }
    out
}

#[test]
fn module_graph_has_no_cycle() {
    let files = src_files();
    let modules: BTreeSet<String> = files.iter().map(|(n, _)| n.clone()).collect();
    let graph: BTreeMap<String, BTreeSet<String>> = files
        .iter()
        .map(|(n, t)| (n.clone(), targets(n, t, &modules)))
        .collect();
    // Depth-first search; a grey node met again closes a cycle.
    fn visit(
        n: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) {
        state.insert(n.to_string(), 1);
        path.push(n.to_string());
        for m in g.get(n).into_iter().flatten() {
            match state.get(m) {
                Some(1) => panic!("module cycle: {} -> {m}", path.join(" -> ")),
                Some(_) => {}
                None => visit(m, g, state, path),
            }
        }
        path.pop();
        state.insert(n.to_string(), 2);
    }
    let mut state = BTreeMap::new();
    for n in graph.keys() {
        if !state.contains_key(n) {
            visit(n, &graph, &mut state, &mut Vec::new());
        }
    }
}

#[test]
fn functions_and_files_are_short_or_say_why() {
    let mut long = Vec::new();
    for (name, text) in src_files() {
        let all: Vec<&str> = text.lines().collect();
        let head: String = all
            .iter()
            .take_while(|l| l.starts_with("//!"))
            .copied()
            .collect();
        if all.len() > MAX_FILE_LINES && !head.contains("Long because") {
            long.push(format!("{name}: {} lines", all.len()));
        }
        let code: Vec<&str> = non_test(&text).lines().collect();
        for (i, l) in code.iter().enumerate() {
            let t = l.trim_start();
            let is_fn = ["fn ", "pub fn ", "pub(super) fn ", "pub(crate) fn "]
                .iter()
                .any(|p| t.starts_with(p));
            if !is_fn {
                continue;
            }
            let indent = l.len() - t.len();
            let close = format!("{}}}", " ".repeat(indent));
            let Some(end) =
                (i..code.len()).find(|&k| code[k] == close || (k == i && l.ends_with(';')))
            else {
                continue;
            };
            let doc: String = code[..i]
                .iter()
                .rev()
                .take_while(|d| {
                    d.trim_start().starts_with("///") || d.trim_start().starts_with("#[")
                })
                .copied()
                .collect();
            if end + 1 - i > MAX_FN_LINES && !doc.contains("Long because") {
                long.push(format!("{name}:{}: {} lines: {t}", i + 1, end + 1 - i));
            }
        }
    }
    assert!(
        long.is_empty(),
        "too long without a reason:\n{}",
        long.join("\n")
    );
}

//! The core's layout (issue 30): rooms that read as the pipeline, imports that run only
//! down it, no circle between files, and files and items small enough to read. The source
//! is read as text: comments and string literals are blanked, then every `crate::` path is
//! an edge from the file that names it to the module it names.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The rooms in pipeline order; a file may use its own room and the rooms before it.
/// `limits` (the checks of every input value) is below every room.
const ROOMS: [&str; 8] = ["limits", "numerics", "structure", "ground", "control", "devices", "analysis", "study"];
const MAX_FILE_LINES: usize = 600;
const MAX_ITEM_LINES: usize = 150;

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// The bottom room, `numerics`, is the crate mpolc-numerics (re-exported as
/// `mpolc_core::numerics`): its files are read as that room's, its `crate::` as `crate::numerics::`.
fn numerics_src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../mpolc-numerics/src")
}

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The module path of a file below `root`, whose modules are `prefix`'s: `control/law.rs` →
/// `control::law`, `control/mod.rs` → `control`, `lib.rs` → `prefix`.
fn module_of(path: &Path, root: &Path, prefix: &str) -> String {
    let rel = path.strip_prefix(root).unwrap().with_extension("");
    let mut parts: Vec<String> = prefix.split("::").filter(|p| !p.is_empty()).map(str::to_owned).collect();
    parts.extend(rel.iter().map(|p| p.to_string_lossy().into_owned()));
    if parts.last().is_some_and(|p| p == "mod" || p == "lib") {
        parts.pop();
    }
    parts.join("::")
}

/// The text with comments, string and character literals replaced by spaces (lines kept).
fn code_only(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    let blank = |s: &[u8], out: &mut String| out.extend(s.iter().map(|&c| if c == b'\n' { '\n' } else { ' ' }));
    while i < b.len() {
        let rest = &b[i..];
        let end = if rest.starts_with(b"//") {
            i + rest.iter().position(|&c| c == b'\n').unwrap_or(rest.len())
        } else if rest.starts_with(b"/*") {
            i + 2 + rest[2..].windows(2).position(|w| w == b"*/").expect("closed block comment") + 2
        } else if rest[0] == b'r'
            && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_'))
            && rest.get(1).is_some_and(|&c| c == b'"' || c == b'#')
        {
            let hashes = rest[1..].iter().take_while(|&&c| c == b'#').count();
            if rest.get(1 + hashes) != Some(&b'"') {
                out.push('r');
                i += 1;
                continue;
            }
            let close: Vec<u8> = std::iter::once(b'"').chain(std::iter::repeat_n(b'#', hashes)).collect();
            let body = 2 + hashes;
            i + body
                + rest[body..].windows(close.len()).position(|w| w == close).expect("closed raw string")
                + close.len()
        } else if rest[0] == b'"' {
            let mut j = 1;
            while rest[j] != b'"' {
                j += if rest[j] == b'\\' { 2 } else { 1 };
            }
            i + j + 1
        } else if rest[0] == b'\'' && rest.get(2) == Some(&b'\'') {
            // A character literal 'x' (a lifetime 'a has no closing quote).
            i + 3
        } else if rest[0] == b'\'' && rest.get(1) == Some(&b'\\') {
            // An escaped one: '\n', '\'', '\u{…}'.
            i + 3 + rest[3..].iter().position(|&c| c == b'\'').expect("closed char") + 1
        } else {
            out.push(rest[0] as char);
            i += 1;
            continue;
        };
        blank(&b[i..end], &mut out);
        i = end;
    }
    out
}

/// The modules a file's code names through `crate::…`, as the longest prefix of each path
/// that is a module of the crate (`crate::numerics::linalg::gemv` → `numerics::linalg`;
/// `use crate::{a::X, b}` → `a`, `b`).
fn uses(code: &str, modules: &BTreeSet<String>) -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    let mut add = |path: &str| {
        let segs: Vec<&str> = path.split("::").map(str::trim).collect();
        if let Some(m) = (1..=segs.len()).rev().map(|k| segs[..k].join("::")).find(|m| modules.contains(m)) {
            found.insert(m);
        }
    };
    let mut rest = code;
    while let Some(at) = rest.find("crate::") {
        let after = &rest[at + "crate::".len()..];
        if let Some(group) = after.strip_prefix('{') {
            // One level of braces at the top: each entry's path up to a nested brace.
            let mut depth = 0;
            let mut entry = String::new();
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        add(entry.split('{').next().unwrap_or(""));
                        entry.clear();
                        continue;
                    }
                    _ => {}
                }
                entry.push(c);
            }
            add(entry.split('{').next().unwrap_or(""));
        } else {
            let len = after.find(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':')).unwrap_or(after.len());
            add(after[..len].trim_end_matches(':'));
        }
        rest = after;
    }
    found
}

fn room(module: &str) -> usize {
    let first = module.split("::").next().unwrap_or("");
    ROOMS.iter().position(|r| *r == first).unwrap_or_else(|| panic!("module {module} is in no room of {ROOMS:?}"))
}

struct Source {
    module: String,
    code: String,
    lines: usize,
}

fn sources() -> Vec<Source> {
    let mut all = Vec::new();
    for (root, prefix) in [(src(), ""), (numerics_src(), "numerics")] {
        let mut paths = Vec::new();
        files(&root, &mut paths);
        assert!(!paths.is_empty(), "{}: no sources found", root.display());
        paths.sort();
        all.extend(paths.iter().map(|p| {
            let text = std::fs::read_to_string(p).unwrap();
            let mut code = code_only(&text);
            if !prefix.is_empty() {
                code = code.replace("crate::", &format!("crate::{prefix}::"));
            }
            Source { module: module_of(p, &root, prefix), code, lines: text.lines().count() }
        }));
    }
    all
}

#[test]
fn every_file_is_in_a_room_and_imports_run_down_the_pipeline() {
    let sources = sources();
    let modules: BTreeSet<String> = sources.iter().map(|s| s.module.clone()).collect();
    let mut wrong = Vec::new();
    for s in sources.iter().filter(|s| !s.module.is_empty()) {
        for used in uses(&s.code, &modules) {
            if !used.is_empty() && room(&used) > room(&s.module) {
                wrong.push(format!("{} uses {}", s.module, used));
            }
        }
    }
    assert!(wrong.is_empty(), "imports against the pipeline {ROOMS:?}:\n{}", wrong.join("\n"));
}

#[test]
fn the_module_graph_has_no_circle() {
    let sources = sources();
    let modules: BTreeSet<String> = sources.iter().map(|s| s.module.clone()).collect();
    // The crate root and the rooms' mod.rs only declare and re-export: their edges are not imports.
    let room_maps: BTreeSet<&str> = ROOMS.iter().copied().filter(|r| *r != "limits").collect();
    let graph: BTreeMap<&str, BTreeSet<String>> = sources
        .iter()
        .filter(|s| !s.module.is_empty() && !room_maps.contains(s.module.as_str()))
        .map(|s| {
            let mut deps = uses(&s.code, &modules);
            deps.retain(|d| d != &s.module && !d.is_empty() && !room_maps.contains(d.as_str()));
            (s.module.as_str(), deps)
        })
        .collect();
    // Depth-first search; a node met again while on the stack closes a circle.
    fn visit<'a>(
        node: &'a str,
        graph: &'a BTreeMap<&str, BTreeSet<String>>,
        state: &mut BTreeMap<&'a str, bool>,
        stack: &mut Vec<&'a str>,
    ) -> Option<Vec<String>> {
        match state.get(node) {
            Some(true) => return None,
            Some(false) => {
                let from = stack.iter().position(|n| *n == node).unwrap();
                return Some(stack[from..].iter().map(|s| s.to_string()).chain([node.to_owned()]).collect());
            }
            None => {}
        }
        state.insert(node, false);
        stack.push(node);
        for dep in graph.get(node).into_iter().flatten() {
            if let Some(circle) = visit(dep, graph, state, stack) {
                return Some(circle);
            }
        }
        stack.pop();
        state.insert(node, true);
        None
    }
    let mut state = BTreeMap::new();
    for node in graph.keys() {
        if let Some(circle) = visit(node, &graph, &mut state, &mut Vec::new()) {
            panic!("modules import each other: {}", circle.join(" → "));
        }
    }
}

#[test]
fn files_and_items_are_small() {
    let mut long = Vec::new();
    for s in sources() {
        if s.lines > MAX_FILE_LINES {
            long.push(format!("{}: {} lines (at most {MAX_FILE_LINES})", s.module, s.lines));
        }
        // Each `fn`, `struct` or `enum` with a body: from its keyword to its closing brace.
        let code = s.code.as_bytes();
        let mut at = 0;
        while let Some(found) = ["fn ", "struct ", "enum "]
            .iter()
            .filter_map(|k| s.code[at..].find(k).map(|p| (at + p, k.len())))
            .filter(|&(p, _)| p == 0 || !(code[p - 1].is_ascii_alphanumeric() || code[p - 1] == b'_'))
            .min()
        {
            let (start, len) = found;
            at = start + len;
            let (Some(open), semi) = (s.code[at..].find('{'), s.code[at..].find(';')) else { continue };
            if semi.is_some_and(|semi| semi < open) {
                continue;
            }
            let mut depth = 0;
            let mut close = at + open;
            for (k, c) in s.code[at + open..].char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    _ => continue,
                }
                if depth == 0 {
                    close = at + open + k;
                    break;
                }
            }
            let first = s.code[..start].matches('\n').count() + 1;
            let lines = s.code[start..close].matches('\n').count() + 1;
            if lines > MAX_ITEM_LINES {
                let name: String = s.code[at..].chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect();
                long.push(format!("{}:{first} {name}: {lines} lines (at most {MAX_ITEM_LINES})", s.module));
            }
        }
    }
    assert!(long.is_empty(), "too long:\n{}", long.join("\n"));
}

/// The CLI (one file per command), the binding (one file per Python area) and the no_std
/// kernel keep to the core's file length too.
#[test]
fn the_cli_s_the_binding_s_and_the_kernel_s_files_are_small() {
    let crates = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let mut long = Vec::new();
    for krate in ["mpolc-cli", "mpolc-py", "mpolc-kernel"] {
        let mut paths = Vec::new();
        files(&crates.join(krate).join("src"), &mut paths);
        assert!(!paths.is_empty(), "{krate}: no sources found");
        for path in paths {
            let lines = std::fs::read_to_string(&path).unwrap().lines().count();
            if lines > MAX_FILE_LINES {
                long.push(format!("{}: {lines} lines (at most {MAX_FILE_LINES})", path.display()));
            }
        }
    }
    assert!(long.is_empty(), "too long:\n{}", long.join("\n"));
}

#[test]
fn the_reader_finds_the_imports_it_must() {
    let modules: BTreeSet<String> = ["a", "a::b", "c", "d"].iter().map(|s| s.to_string()).collect();
    let code = code_only(
        "use crate::a::b::{X, Y};\n// crate::d\nlet s = \"crate::d\";\nuse crate::{c::Z, a::{W}};\nfn f<'a>(x: &'a str) -> [char; 2] { ['x', '\\''] }",
    );
    let found: Vec<String> = uses(&code, &modules).into_iter().collect();
    assert_eq!(found, ["a", "a::b", "c"]);
}

/// The flat module paths of before the rooms still name the same items (deprecated), also
/// for items that moved to another file: code written against them still builds.
#[test]
#[allow(deprecated)]
fn the_flat_paths_of_before_still_resolve() {
    use mpolc_core::{analysis, control, devices, ground, limits, numerics, structure, study};
    use std::any::type_name_of_val as item;
    assert_eq!(item(&mpolc_core::linalg::spectral_radius), item(&numerics::eigen::spectral_radius));
    assert_eq!(item(&mpolc_core::linalg::mul), item(&numerics::linalg::mul));
    assert_eq!(item(&mpolc_core::discretize::expm), item(&numerics::expm::expm));
    assert_eq!(item(&mpolc_core::discretize::discretize), item(&structure::discretize::discretize));
    assert_eq!(item(&mpolc_core::record::read_record), item(&ground::record::read_record));
    assert_eq!(mpolc_core::record::MAX_STEPS, limits::MAX_STEPS);
    assert_eq!(item(&mpolc_core::hardware::run), item(&analysis::hardware_run::run));
    assert_eq!(mpolc_core::simulate::Outcome::Stable, analysis::history::Outcome::Stable);
    assert_eq!(item(&mpolc_core::stationary::analyse), item(&study::rms::analyse));
    assert_eq!(item(&mpolc_core::frequency::linear_grid), item(&analysis::frequency::linear_grid));
    assert_eq!(item(&mpolc_core::gains::olc_gains), item(&control::gains::olc_gains));
    assert_eq!(item(&mpolc_core::config::energy_weight), item(&study::config::energy_weight));
    let _: fn(&mpolc_core::config::Study) -> Result<mpolc_core::suite::Design, mpolc_core::suite::SuiteError> =
        study::suite::Design::new;
    let _: Option<mpolc_core::sensors::Output> = None::<devices::sensors::Output>;
    let _: Option<mpolc_core::controller::Law> = None::<control::law::Law>;
}

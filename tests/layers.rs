//! The crate's folders are its layers, and nothing imports upward.
//!
//! Every `crate::…` path (and every `super::…` path that leaves its top-level module) in
//! `src/` outside comments and `#[cfg(test)]` modules names a top-level module; that module
//! must sit in a lower layer of [`LAYERS`] than the importing one. Modules in one layer
//! (the engine plant and the sensors) may not import each other either, so the graph has no
//! circles. A planted upward import and a planted circle must both be reported.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Bottom layer first; the order `src/lib.rs` declares them in.
const LAYERS: &[&[&str]] = &[
    &["math"],
    &["vehicle"],
    &["model"],
    &["plant", "sensor"],
    &["control"],
    &["estimate"],
    &["sim"],
    &["experiment"],
    &["run"],
    &["output"],
    &["campaign"],
    &["analysis"],
    &["validate"],
    &["cli"],
];

/// Files at the crate's root that are not layers: the library root, the binary and the
/// tests' seeded generator.
const ROOT_FILES: &[&str] = &["lib", "main", "test_rng"];

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
}

/// The source without comments, string literals and `#[cfg(test)]` items' bodies.
fn code_only(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        if text[i..].starts_with("//") {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if text[i..].starts_with("/*") {
            let end = text[i + 2..].find("*/").map_or(b.len(), |e| i + 2 + e + 2);
            i = end;
        } else if text[i..].starts_with("r#\"") && !prev_is_ident(text, i) {
            i = text[i + 3..].find("\"#").map_or(b.len(), |e| i + 3 + e + 2);
            out.push_str("\"\"");
        } else if b[i] == b'\'' {
            // A char literal ('x', '\n', '"') is skipped; a lifetime ('a) is kept.
            let rest = &text[i + 1..];
            let mut chars = rest.char_indices();
            match (chars.next(), chars.next()) {
                (Some((_, '\\')), _) => {
                    i += 1 + rest[1..].find('\'').map_or(rest.len(), |e| e + 2);
                }
                (Some((_, c)), Some((k, '\''))) => {
                    i += 1 + k + 1;
                    let _ = c;
                }
                _ => {
                    out.push('\'');
                    i += 1;
                }
            }
        } else if b[i] == b'"' {
            i += 1;
            while i < b.len() && b[i] != b'"' {
                i += if b[i] == b'\\' { 2 } else { 1 };
            }
            i += 1;
            out.push_str("\"\"");
        } else if text[i..].starts_with("#[cfg(test)]") {
            // Skip the item: up to its `;` or through its balanced `{ … }`.
            let mut depth = 0usize;
            i += "#[cfg(test)]".len();
            while i < b.len() {
                match b[i] {
                    b'{' => depth += 1,
                    b'}' => {
                        depth -= 1;
                        if depth == 0 {
                            i += 1;
                            break;
                        }
                    }
                    b';' if depth == 0 => {
                        i += 1;
                        break;
                    }
                    _ => {}
                }
                i += 1;
            }
        } else {
            let c = text[i..].chars().next().unwrap();
            out.push(c);
            i += c.len_utf8();
        }
    }
    out
}

fn prev_is_ident(text: &str, i: usize) -> bool {
    text[..i]
        .chars()
        .last()
        .is_some_and(|c| c.is_alphanumeric() || c == '_')
}

fn ident_at(s: &str) -> &str {
    let s = s.trim_start();
    let end = s
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(s.len());
    &s[..end]
}

/// The top-level modules a file names through `crate::` (single paths and `{…}` groups) and
/// through `super::` chains that climb to the crate's root. `depth` is the number of
/// `super::` that reach the root from this file (1 for `src/m/mod.rs` and `src/m.rs`'s
/// submodules' parents, …).
fn imported_modules(code: &str, depth: usize) -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    let mut rest = code;
    while let Some(at) = rest.find("crate::") {
        let before = rest[..at].chars().last();
        let after = &rest[at + "crate::".len()..];
        rest = after;
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue; // e.g. `muav_validate::`'s tail or `$crate::`
        }
        collect(after, &mut found);
    }
    let chain = "super::".repeat(depth);
    let mut rest = code;
    while let Some(at) = rest.find(&chain) {
        let before = rest[..at].chars().last();
        let after = &rest[at + chain.len()..];
        rest = after;
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
            continue;
        }
        if after.starts_with("super::") {
            continue;
        }
        collect(after, &mut found);
    }
    found
}

fn collect(after: &str, found: &mut BTreeSet<String>) {
    if let Some(group) = after.strip_prefix('{') {
        let mut depth = 0usize;
        let mut item_start = true;
        for (k, c) in group.char_indices() {
            match c {
                '{' => depth += 1,
                '}' if depth == 0 => break,
                '}' => depth -= 1,
                ',' if depth == 0 => item_start = true,
                _ if item_start && !c.is_whitespace() => {
                    let id = ident_at(&group[k..]);
                    if !id.is_empty() && id != "self" {
                        found.insert(id.to_string());
                    }
                    item_start = false;
                }
                _ => {}
            }
        }
    } else {
        let id = ident_at(after);
        if !id.is_empty() {
            found.insert(id.to_string());
        }
    }
}

/// One upward or sideways import: (file, importing module, imported module).
type Violation = (String, String, String);

fn check_file(rel: &Path, text: &str) -> Vec<Violation> {
    let parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    let top = parts[0].clone();
    if parts.len() == 1 && ROOT_FILES.contains(&top.as_str()) {
        return Vec::new();
    }
    // Module depth below the root: src/m.rs and src/m/mod.rs are 1, src/m/a.rs is 2, …
    let depth = parts.len() - usize::from(parts.last().is_some_and(|p| p == "mod"));
    let own = layer_of(&top);
    let mut bad = Vec::new();
    for dep in imported_modules(&code_only(text), depth) {
        if dep == top || ROOT_FILES.contains(&dep.as_str()) {
            continue;
        }
        let ok = match (own, layer_of(&dep)) {
            (Some(a), Some(b)) => b < a,
            _ => false, // a module missing from LAYERS is a violation until it is placed
        };
        if !ok {
            bad.push((rel.display().to_string(), top.clone(), dep));
        }
    }
    bad
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("src/ is readable") {
        let path = entry.expect("a directory entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

#[test]
fn no_module_imports_from_its_own_or_a_higher_layer() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    files.sort();
    let mut bad = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).expect("a readable source file");
        bad.extend(check_file(f.strip_prefix(&src).unwrap(), &text));
    }
    assert!(
        files.len() > 50,
        "found only {} files under src/",
        files.len()
    );
    assert!(
        bad.is_empty(),
        "imports against the layers (file: module -> imported):\n{}",
        bad.iter()
            .map(|(f, a, b)| format!("  {f}: {a} -> {b}"))
            .collect::<Vec<_>>()
            .join("\n")
    );
}

#[test]
fn every_top_level_module_is_placed_in_a_layer_in_the_declared_order() {
    let lib = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs"))
        .expect("src/lib.rs");
    let declared: Vec<String> = code_only(&lib)
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod "))
        .map(|m| m.trim_end_matches(';').to_string())
        .collect();
    let layered: Vec<String> = LAYERS
        .iter()
        .flat_map(|l| l.iter().map(|m| m.to_string()))
        .collect();
    assert_eq!(
        declared, layered,
        "src/lib.rs declares its modules in the layers' order"
    );
}

#[test]
fn a_planted_upward_import_and_a_planted_circle_are_reported() {
    let clean = "use crate::model::Model;\nuse crate::{math::trig, vehicle::Vehicle};\n";
    assert!(check_file(Path::new("control/lqr.rs"), clean).is_empty());
    // Upward: the model importing the controller, in a group, after a comment and a test
    // module that may import anything.
    let upward = "// crate::cli in a comment\n#[cfg(test)]\nmod tests { use crate::cli::run; }\n\
                  use crate::{vehicle::Vehicle, control::trim::static_trim};\n";
    let found = check_file(Path::new("model/mod.rs"), upward);
    assert_eq!(found.len(), 1, "{found:?}");
    assert_eq!(found[0].2, "control");
    // Sideways: plant and sensor are one layer; either importing the other is a circle risk.
    let sideways = "fn f() { let _ = crate::sensor::imu::Imu::new; }";
    assert_eq!(
        check_file(Path::new("plant/actuated.rs"), sideways).len(),
        1
    );
    // `super::` from a top-level module reaches the root: `run/mod.rs` naming the campaign.
    let via_super = "use super::campaign::trial::mix_seed;";
    assert_eq!(check_file(Path::new("run/mod.rs"), via_super).len(), 1);
    // … but from a submodule it stays inside its own module.
    assert!(check_file(Path::new("run/metrics.rs"), "use super::RunOutcome;").is_empty());
}

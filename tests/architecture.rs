//! Architecture: the layer list in `src/lib.rs`'s crate doc is a contract. Every top-level
//! module sits in one numbered layer, and a module may refer only to modules of its own layer
//! or of lower ones. The test reads the list, then every `crate::` path under `src/` —
//! `use crate::…` lines (grouped forms included), inline `crate::x::` paths and `$crate::`
//! in macros, test modules included — with comments and string literals blanked first, so a
//! path in a doc link or a message does not count.
//!
//! The list is one line per layer, bottom first, the layer's modules as leading rustdoc links:
//!
//! ```text
//! //! 1. [`geometry`], [`color`]: foundations
//! //! 2. [`free_path`]: what σ(τ, s) is
//! ```

use std::collections::BTreeMap;
use std::path::Path;

/// Module name → layer number (1 = bottom), as `src/lib.rs` states it.
#[derive(Debug)]
struct Layers {
    of: BTreeMap<String, usize>,
}

/// One `crate::<module>` reference in a source file.
#[derive(Debug, PartialEq)]
struct Reference {
    module: String,
    line: usize,
}

/// The layer list of `lib_rs` (the text of `src/lib.rs`), checked against the modules it
/// declares. Err lists every problem found: no list, a list that skips a number, a layer
/// without modules, a module in two layers, a declared module in no layer, a listed module
/// that is not declared.
fn parse_layers(lib_rs: &str) -> Result<Layers, String> {
    let mut problems = Vec::new();
    let mut of = BTreeMap::new();
    // The list is the first run of numbered `//!` lines starting at 1; an indented line
    // continues the item above it, anything else ends the list.
    let mut next = 1;
    for (i, line) in lib_rs.lines().enumerate() {
        let doc = line.trim_start().strip_prefix("//!");
        let item = doc
            .and_then(|d| d.trim_start().split_once(". "))
            .and_then(|(n, rest)| Some((n.parse::<usize>().ok()?, rest)));
        let Some((number, rest)) = item else {
            let continues = doc.is_some_and(|d| d.starts_with("   ") && !d.trim().is_empty());
            if next > 1 && !continues {
                break;
            }
            continue;
        };
        if next == 1 && number != 1 {
            continue;
        }
        if number != next {
            problems.push(format!("src/lib.rs:{}: layer {number} where layer {next} was expected", i + 1));
        }
        next = number + 1;
        let modules = leading_links(rest);
        if modules.is_empty() {
            problems.push(format!("src/lib.rs:{}: layer {number} names no module as [`name`]", i + 1));
        }
        for m in modules {
            if let Some(first) = of.insert(m.clone(), number) {
                problems.push(format!("src/lib.rs:{}: {m} is in layers {first} and {number}", i + 1));
            }
        }
    }
    if of.is_empty() {
        return Err("src/lib.rs states no layer list: its crate doc needs lines of the form \
                    `//! 1. [`module`], [`module`]: text`, bottom layer first"
            .into());
    }
    let declared = declared_modules(lib_rs);
    for m in &declared {
        if !of.contains_key(m) {
            problems.push(format!("src/lib.rs declares `mod {m}` but no layer lists it"));
        }
    }
    for m in of.keys() {
        if !declared.contains(m) {
            problems.push(format!("src/lib.rs lists [`{m}`] in layer {} but declares no `mod {m}`", of[m]));
        }
    }
    if problems.is_empty() { Ok(Layers { of }) } else { Err(problems.join("\n")) }
}

/// The names of the rustdoc links ``[`name`]`` that start `text`, separated by commas; the
/// text after them is free.
fn leading_links(text: &str) -> Vec<String> {
    let mut names = Vec::new();
    let mut rest = text.trim_start();
    while let Some(after) = rest.strip_prefix("[`") {
        let Some((name, tail)) = after.split_once("`]") else { break };
        names.push(name.to_string());
        rest = tail.trim_start();
        match rest.strip_prefix(',') {
            Some(tail) => rest = tail.trim_start(),
            None => break,
        }
    }
    names
}

/// The modules `lib_rs` declares at its top level (`mod x;`, `pub mod x;`, `pub(crate) mod
/// x { … }`).
fn declared_modules(lib_rs: &str) -> Vec<String> {
    let tokens = tokens(&blank_comments_and_strings(lib_rs));
    let mut depth = 0usize;
    let mut mods = Vec::new();
    for (i, (t, _)) in tokens.iter().enumerate() {
        match t.as_str() {
            "{" => depth += 1,
            "}" => depth = depth.saturating_sub(1),
            "mod" if depth == 0 => {
                if let Some((name, _)) = tokens.get(i + 1).filter(|(n, _)| is_ident(n)) {
                    mods.push(name.clone());
                }
            }
            _ => {}
        }
    }
    mods
}

/// `src` with every comment (line, doc, nested block) and every string, byte-string, raw
/// string and character literal replaced by spaces; line breaks are kept, so line numbers
/// still match the file.
fn blank_comments_and_strings(src: &str) -> String {
    let c: Vec<char> = src.chars().collect();
    let mut out = String::with_capacity(src.len());
    let blank = |out: &mut String, s: &[char]| {
        out.extend(s.iter().map(|&ch| if ch == '\n' { '\n' } else { ' ' }));
    };
    let mut i = 0;
    while i < c.len() {
        let start = i;
        if c[i] == '/' && c.get(i + 1) == Some(&'/') {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
            blank(&mut out, &c[start..i]);
        } else if c[i] == '/' && c.get(i + 1) == Some(&'*') {
            // Block comments nest in Rust.
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
            blank(&mut out, &c[start..i.min(c.len())]);
        } else if c[i] == '"' {
            i = end_of_string(&c, i + 1);
            blank(&mut out, &c[start..i]);
        } else if c[i] == '\'' {
            // A character literal ('x', '\n', '\u{..}', '"') or a lifetime / label ('a).
            if c.get(i + 1) == Some(&'\\') {
                i += 3;
                while i < c.len() && c[i] != '\'' {
                    i += 1;
                }
                i = (i + 1).min(c.len());
                blank(&mut out, &c[start..i]);
            } else if c.get(i + 2) == Some(&'\'') {
                i += 3;
                blank(&mut out, &c[start..i]);
            } else {
                out.push('\'');
                i += 1;
            }
        } else if c[i].is_alphabetic() || c[i] == '_' {
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
            let word: String = c[start..i].iter().collect();
            let raw = matches!(word.as_str(), "r" | "br" | "cr");
            let mut hashes = 0;
            while raw && c.get(i + hashes) == Some(&'#') {
                hashes += 1;
            }
            if raw && c.get(i + hashes) == Some(&'"') {
                // r#"…"#: ends at a quote followed by as many hashes.
                i += hashes + 1;
                while i < c.len() && !(c[i] == '"' && (1..=hashes).all(|h| c.get(i + h) == Some(&'#'))) {
                    i += 1;
                }
                i = (i + 1 + hashes).min(c.len());
                blank(&mut out, &c[start..i]);
            } else if matches!(word.as_str(), "b" | "c") && c.get(i) == Some(&'"') {
                i = end_of_string(&c, i + 1);
                blank(&mut out, &c[start..i]);
            } else {
                out.push_str(&word);
            }
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

/// The index just past the closing quote of a string whose contents start at `i`.
fn end_of_string(c: &[char], mut i: usize) -> usize {
    while i < c.len() && c[i] != '"' {
        i += if c[i] == '\\' { 2 } else { 1 };
    }
    (i + 1).min(c.len())
}

fn is_ident(t: &str) -> bool {
    t.starts_with(|ch: char| ch.is_alphabetic() || ch == '_')
}

/// The tokens of blanked source with their 1-based lines: identifiers (and numbers), `::`,
/// and single punctuation characters.
fn tokens(code: &str) -> Vec<(String, usize)> {
    let c: Vec<char> = code.chars().collect();
    let mut out = Vec::new();
    let (mut i, mut line) = (0, 1);
    while i < c.len() {
        let start = i;
        if c[i] == '\n' {
            line += 1;
            i += 1;
        } else if c[i].is_whitespace() {
            i += 1;
        } else if c[i].is_alphanumeric() || c[i] == '_' {
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
            out.push((c[start..i].iter().collect(), line));
        } else if c[i] == ':' && c.get(i + 1) == Some(&':') {
            out.push(("::".into(), line));
            i += 2;
        } else {
            out.push((c[i].to_string(), line));
            i += 1;
        }
    }
    out
}

/// Every `crate::<name>` in `src`: inline paths and `use` paths alike (`$crate::` counts as
/// `crate::`), and each item of a grouped `crate::{a::B, c}` at the line where it is written.
/// `name` may be any item at the crate root; the caller keeps the modules.
fn references(src: &str) -> Vec<Reference> {
    let t = tokens(&blank_comments_and_strings(src));
    let at = |i: usize| t.get(i).map_or("", |(s, _)| s.as_str());
    let mut refs = Vec::new();
    for i in 0..t.len() {
        if at(i) != "crate" || at(i + 1) != "::" {
            continue;
        }
        if is_ident(at(i + 2)) {
            refs.push(Reference { module: at(i + 2).into(), line: t[i + 2].1 });
        } else if at(i + 2) == "{" {
            // Only the first segment of each item at the group's top level names a module.
            let (mut depth, mut item_start) = (0usize, true);
            for (tok, line) in &t[i + 2..] {
                match tok.as_str() {
                    "{" => depth += 1,
                    "}" => depth -= 1,
                    "," if depth == 1 => item_start = true,
                    name if depth == 1 && item_start && is_ident(name) => {
                        if name != "self" {
                            refs.push(Reference { module: name.into(), line: *line });
                        }
                        item_start = false;
                    }
                    _ => {}
                }
                if depth == 0 {
                    break;
                }
            }
        }
    }
    refs
}

/// The top-level module a file under `src/` belongs to: its first path component, or the
/// stem of a top-level file. None for `lib.rs` and `main.rs`.
fn module_of(rel: &str) -> Option<String> {
    let under_src = rel.strip_prefix("src/").unwrap_or(rel);
    match under_src.split_once('/') {
        Some((dir, _)) => Some(dir.to_string()),
        None if under_src == "lib.rs" || under_src == "main.rs" => None,
        None => Some(under_src.trim_end_matches(".rs").to_string()),
    }
}

/// Every upward reference in `files` (path relative to the crate root, text), one entry per
/// source line and module used, as `src/path.rs:LINE: <module> (layer i) uses crate::<other>
/// (layer j)`, plus any file whose module is in no layer.
fn violations(layers: &Layers, files: &[(String, String)]) -> Vec<String> {
    let mut found = Vec::new();
    for (rel, text) in files {
        let Some(module) = module_of(rel) else { continue };
        let Some(&own) = layers.of.get(&module) else {
            found.push(format!("{rel}: module {module} is in no layer of src/lib.rs"));
            continue;
        };
        for r in references(text) {
            match layers.of.get(&r.module) {
                Some(&other) if other > own => found.push(format!(
                    "{rel}:{}: {module} (layer {own}) uses crate::{} (layer {other})",
                    r.line, r.module
                )),
                _ => {}
            }
        }
    }
    found.dedup();
    found
}

/// Every `.rs` file under `dir`, as (path relative to `root` with `/` separators, text).
fn rust_files(root: &Path, dir: &Path, out: &mut Vec<(String, String)>) {
    let entries = std::fs::read_dir(dir).unwrap_or_else(|e| panic!("cannot list {}: {e}", dir.display()));
    for entry in entries {
        let path = entry.expect("directory entry").path();
        if path.is_dir() {
            rust_files(root, &path, out);
        } else if path.extension().is_some_and(|x| x == "rs") {
            let rel = path.strip_prefix(root).expect("under the root");
            let rel = rel.components().map(|c| c.as_os_str().to_string_lossy()).collect::<Vec<_>>().join("/");
            let text = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
            out.push((rel, text));
        }
    }
}

#[test]
fn modules_use_only_their_own_and_lower_layers() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let lib = std::fs::read_to_string(root.join("src/lib.rs")).expect("src/lib.rs");
    let layers = parse_layers(&lib).unwrap_or_else(|e| panic!("the layer list of src/lib.rs:\n{e}"));
    let mut files = Vec::new();
    rust_files(root, &root.join("src"), &mut files);
    files.sort();
    // The walk must have reached every module, or a missed folder would pass unchecked.
    for m in layers.of.keys() {
        assert!(
            files.iter().any(|(rel, _)| module_of(rel).as_deref() == Some(m.as_str())),
            "no file under src/ belongs to module {m}"
        );
    }
    let found = violations(&layers, &files);
    assert!(
        found.is_empty(),
        "{} references go up the layers of src/lib.rs:\n{}",
        found.len(),
        found.join("\n")
    );
}

// The checker's own tests, on a small fake crate.

const FAKE_LIB: &str = "\
//! A fake crate.
//!
//! 1. [`geometry`], [`color`]: foundations
//! 2. [`density`]: where τ(x) comes from, see [`scene`]
//! 3. [`scene`]: the scene
//!
//! Text after the list, [`density`] again. A later numbered list is not the layers:
//!
//! 1. [`scene`] first

pub mod color;
pub mod density;
pub mod geometry;
mod scene;
";

fn fake(files: &[(&str, &str)]) -> Vec<String> {
    let layers = parse_layers(FAKE_LIB).expect("the fake list parses");
    let files: Vec<(String, String)> = files.iter().map(|(p, t)| (p.to_string(), t.to_string())).collect();
    violations(&layers, &files)
}

#[test]
fn the_list_gives_each_module_its_layer() {
    let layers = parse_layers(FAKE_LIB).unwrap();
    let of: Vec<(&str, usize)> = layers.of.iter().map(|(m, &l)| (m.as_str(), l)).collect();
    assert_eq!(of, [("color", 1), ("density", 2), ("geometry", 1), ("scene", 3)]);
}

#[test]
fn a_missing_list_fails() {
    let err = parse_layers("//! No layers here.\npub mod geometry;\n").unwrap_err();
    assert!(err.contains("no layer list"), "{err}");
}

#[test]
fn a_declared_module_in_no_layer_fails() {
    let lib = format!("{FAKE_LIB}pub mod film;\n");
    let err = parse_layers(&lib).unwrap_err();
    assert!(err.contains("declares `mod film` but no layer lists it"), "{err}");
}

#[test]
fn a_listed_module_that_is_not_declared_fails() {
    let lib = FAKE_LIB.replace("mod scene;", "");
    let err = parse_layers(&lib).unwrap_err();
    assert!(err.contains("lists [`scene`] in layer 3 but declares no `mod scene`"), "{err}");
}

#[test]
fn a_skipped_or_repeated_layer_fails() {
    let lib = FAKE_LIB.replace("//! 3. [`scene`]", "//! 4. [`scene`], [`color`]");
    let err = parse_layers(&lib).unwrap_err();
    assert!(err.contains("layer 4 where layer 3 was expected"), "{err}");
    assert!(err.contains("color is in layers 1 and 4"), "{err}");
}

#[test]
fn an_upward_use_fails() {
    let found = fake(&[("src/geometry.rs", "use std::fmt;\nuse crate::density::Grid;\n")]);
    assert_eq!(found, ["src/geometry.rs:2: geometry (layer 1) uses crate::density (layer 2)"]);
}

#[test]
fn an_upward_inline_path_fails() {
    let src = "fn f() {\n    let s = crate::scene::Scene::default();\n}\n";
    let found = fake(&[("src/density/grid.rs", src)]);
    assert_eq!(found, ["src/density/grid.rs:2: density (layer 2) uses crate::scene (layer 3)"]);
}

#[test]
fn an_upward_item_of_a_grouped_use_fails_at_its_line() {
    let src = "use crate::{\n    color::Rgb,\n    density::{Grid, Lookup},\n    scene,\n};\n";
    let found = fake(&[("src/color.rs", src)]);
    assert_eq!(
        found,
        [
            "src/color.rs:3: color (layer 1) uses crate::density (layer 2)",
            "src/color.rs:4: color (layer 1) uses crate::scene (layer 3)",
        ]
    );
}

#[test]
fn macros_and_test_modules_count() {
    let src = "macro_rules! m { () => { $crate::scene::Scene::new() }; }\n\
               #[cfg(test)]\nmod tests {\n    use crate::density::Grid;\n}\n";
    let found = fake(&[("src/geometry.rs", src)]);
    assert_eq!(
        found,
        [
            "src/geometry.rs:1: geometry (layer 1) uses crate::scene (layer 3)",
            "src/geometry.rs:4: geometry (layer 1) uses crate::density (layer 2)",
        ]
    );
}

#[test]
fn comments_and_strings_do_not_count() {
    let src = r###"//! See [`crate::scene::Scene`].
/// Calls [`crate::density::Grid`].
/* A block /* nested crate::scene:: */ crate::scene::X */
fn f(x: &'static str) -> char {
    // use crate::scene::Scene;
    let a = "crate::scene::Scene \" crate::density::";
    let b = r#"use crate::{scene, density};"#;
    let c = b"crate::scene::";
    let d = '"';
    let e = '\'';
    let _ = (a, b, c, d, e, x);
    let g = "after the quote char: crate::scene::";
    'l: loop { break 'l; }
    pub(crate) fn h() {}
    '"'
}
"###;
    assert_eq!(fake(&[("src/color.rs", src)]), Vec::<String>::new());
    // The blanking keeps the line count, so code after the literals keeps its line.
    let after = format!("{src}use crate::scene::Scene;\n");
    let line = src.lines().count() + 1;
    assert_eq!(
        fake(&[("src/color.rs", &after)]),
        [format!("src/color.rs:{line}: color (layer 1) uses crate::scene (layer 3)")]
    );
}

#[test]
fn same_and_lower_layers_are_allowed() {
    let found = fake(&[
        ("src/geometry.rs", "use crate::color::Rgb;\nuse crate::geometry::Vec3;\n"),
        (
            "src/scene/mod.rs",
            "use crate::{density::Grid, geometry::Vec3};\nfn f() { crate::color::BLACK; }\n",
        ),
        ("src/lib.rs", "use crate::scene::Scene;\n"),
        ("src/main.rs", "use kiri::scene::Scene;\n"),
    ]);
    assert_eq!(found, Vec::<String>::new());
}

#[test]
fn a_file_of_an_unlisted_module_fails() {
    let found = fake(&[("src/film.rs", "use crate::color::Rgb;\n")]);
    assert_eq!(found, ["src/film.rs: module film is in no layer of src/lib.rs"]);
}

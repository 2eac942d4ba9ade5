//! The library's layers, bottom first. A module may use only modules below it, so that each
//! can be read, tested and reused without what sits above it (a mesh knows no scene, a scene
//! no prepass, a plan no renderer). `ARCHITECTURE.md` shows the same order; the test below
//! reads every `crate::` path in `src/` and fails on one that points up or sideways. Within a
//! module the files point one way too: no two files use each other (a module's `mod.rs`, which
//! declares its files and re-exports them, excepted), checked over every `super::` and
//! `crate::` path.

/// Bottom to top. Modules on one line (a slice) are peers that use neither each other.
pub const LAYERS: &[&[&str]] = &[
    &["atomic_file", "file_name", "fnv", "mesh"],
    &["subdiv"],
    &["terrain"],
    &["texture"],
    &["scene"],
    &["trace"],
    &["prepass"],
    &["lod"],
    &["bake"],
    &["eval"],
    &["cli"],
];

#[cfg(test)]
mod tests {
    use super::LAYERS;
    use std::path::Path;

    fn layer_of(module: &str) -> Option<usize> {
        LAYERS.iter().position(|layer| layer.contains(&module))
    }

    /// Every `crate::<module>` a file names, with its line.
    fn crate_paths(text: &str) -> Vec<(usize, String)> {
        let mut out = Vec::new();
        for (number, line) in text.lines().enumerate() {
            let mut rest = line;
            while let Some(at) = rest.find("crate::") {
                rest = &rest[at + "crate::".len()..];
                let name: String = rest
                    .chars()
                    .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                    .collect();
                out.push((number + 1, name));
            }
        }
        out
    }

    fn files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                files(&path, out);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path);
            }
        }
    }

    #[test]
    fn every_module_uses_only_the_layers_below_it() {
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let mut all = Vec::new();
        files(&src, &mut all);
        let mut violations = Vec::new();
        let mut checked = 0;
        for path in &all {
            let relative = path.strip_prefix(&src).unwrap();
            let first = relative.components().next().unwrap();
            let module = first.as_os_str().to_str().unwrap().trim_end_matches(".rs");
            if ["lib", "main", "layers"].contains(&module) {
                continue;
            }
            let Some(own) = layer_of(module) else {
                violations.push(format!("{}: module {module} has no layer", path.display()));
                continue;
            };
            for (line, used) in crate_paths(&std::fs::read_to_string(path).unwrap()) {
                checked += 1;
                match layer_of(&used) {
                    Some(layer) if used == module || layer < own => {}
                    _ => violations.push(format!(
                        "{}:{line}: {module} uses crate::{used}",
                        relative.display()
                    )),
                }
            }
        }
        assert!(
            checked > 100,
            "only {checked} crate paths found: is the scan broken?"
        );
        assert!(violations.is_empty(), "{}", violations.join("\n"));
    }

    /// The module path of a file under `src/`: `terrain/stitch.rs` is `[terrain, stitch]`,
    /// `lod/budget/mod.rs` is `[lod, budget]`.
    fn module_path(relative: &Path) -> Vec<String> {
        let mut parts: Vec<String> = (relative.components())
            .map(|c| {
                c.as_os_str()
                    .to_str()
                    .unwrap()
                    .trim_end_matches(".rs")
                    .to_string()
            })
            .collect();
        if parts.last().is_some_and(|p| p == "mod") {
            parts.pop();
        }
        parts
    }

    /// The file a module path names, longest prefix first: `None` for the crate root and for
    /// a module's facade (`mod.rs`: it declares its children and re-exports them, so a child
    /// that names one of those re-exports names the facade, not a sibling).
    fn file_of(src: &Path, path: &[String]) -> Option<std::path::PathBuf> {
        (1..=path.len()).rev().find_map(|n| {
            let stem = path[..n].join("/");
            let file = src.join(format!("{stem}.rs"));
            if file.is_file() {
                return Some(file);
            }
            src.join(&stem)
                .join("mod.rs")
                .is_file()
                .then_some(None)
                .flatten()
        })
    }

    /// Every `super::` and `crate::` path of `text` outside comments and its test module, as
    /// module paths from the crate root; `use super::{a::X, b}` gives one per item.
    fn used_paths(text: &str, own: &[String]) -> Vec<Vec<String>> {
        let body = text.split("#[cfg(test)]\nmod tests").next().unwrap();
        let code: String = (body.lines())
            .filter(|l| !l.trim_start().starts_with("//"))
            .collect::<Vec<_>>()
            .join("\n");
        let ident = |s: &str| -> Vec<String> {
            (s.split("::"))
                .map(|p| p.trim())
                .take_while(|p| !p.is_empty() && p.chars().all(|c| c.is_alphanumeric() || c == '_'))
                .map(str::to_string)
                .collect()
        };
        let mut out = Vec::new();
        for (at, _) in code.match_indices("::") {
            let before = &code[..at];
            let start = before
                .rfind(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
                .map_or(0, |i| i + 1);
            let head = &code[start..at];
            let base: Vec<String> = if head == "crate" {
                Vec::new()
            } else if !head.is_empty() && head.split("::").all(|p| p == "super") {
                let ups = head.split("::").count();
                own[..own.len().saturating_sub(ups)].to_vec()
            } else {
                continue;
            };
            let rest = &code[at + 2..];
            let items: Vec<&str> = match rest.strip_prefix('{') {
                Some(group) => group.split('}').next().unwrap().split(',').collect(),
                None => vec![rest],
            };
            for item in items {
                let tail = ident(item.trim_start_matches('{'));
                if !tail.is_empty() {
                    out.push([base.clone(), tail].concat());
                }
            }
        }
        out
    }

    #[test]
    fn no_two_files_use_each_other() {
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let mut all = Vec::new();
        files(&src, &mut all);
        let mut uses = std::collections::BTreeSet::new();
        for path in &all {
            let own = module_path(path.strip_prefix(&src).unwrap());
            let text = std::fs::read_to_string(path).unwrap();
            for used in used_paths(&text, &own) {
                if let Some(file) = file_of(&src, &used).filter(|f| f != path) {
                    uses.insert((path.clone(), file));
                }
            }
        }
        assert!(
            uses.len() > 100,
            "only {} file uses found: is the scan broken?",
            uses.len()
        );
        let cycles: Vec<String> = (uses.iter())
            .filter(|(a, b)| a < b && uses.contains(&(b.clone(), a.clone())))
            .map(|(a, b)| {
                let name = |p: &Path| p.strip_prefix(&src).unwrap().display().to_string();
                format!("{} and {} use each other", name(a), name(b))
            })
            .collect();
        assert!(cycles.is_empty(), "{}", cycles.join("\n"));
    }

    #[test]
    fn the_file_scan_resolves_super_groups_and_crate_paths() {
        let own = vec!["terrain".to_string(), "stitch".to_string()];
        let found = used_paths(
            "use super::lattice::{A, B};\nuse super::{weld::Key, build};\n// super::x::Y\nlet p = crate::lod::plan::Plan::new();",
            &own,
        );
        let joined: Vec<String> = found.iter().map(|p| p.join("::")).collect();
        assert_eq!(
            joined,
            [
                "terrain::lattice",
                "terrain::weld::Key",
                "terrain::build",
                "lod::plan::Plan"
            ]
        );
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        assert_eq!(
            file_of(&src, &found[0]),
            Some(src.join("terrain/lattice.rs"))
        );
        assert_eq!(
            file_of(&src, &["lod".into(), "Plan".into()]),
            None,
            "a facade"
        );
    }

    #[test]
    fn the_scan_sees_upward_uses() {
        let found = crate_paths("use crate::scene::Scene; let x = crate::lod::Plan::default();");
        let names: Vec<&str> = found.iter().map(|(_, n)| n.as_str()).collect();
        assert_eq!(names, ["scene", "lod"]);
    }

    #[test]
    fn every_module_of_the_crate_has_a_layer() {
        let lib = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs"));
        for line in lib.unwrap().lines() {
            if let Some(name) = line
                .strip_prefix("pub mod ")
                .and_then(|r| r.strip_suffix(';'))
            {
                assert!(
                    name == "layers" || layer_of(name).is_some(),
                    "module {name} is not in LAYERS"
                );
            }
        }
    }
}

//! The library's layers, bottom first. A module may use only modules below it, so that each
//! can be read, tested and reused without what sits above it (a mesh knows no scene, a scene
//! no prepass, a plan no renderer). `ARCHITECTURE.md` shows the same order; the test below
//! reads every `crate::` path in `src/` and fails on one that points up or sideways.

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

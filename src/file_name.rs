//! File names made from names that came from a scene or a glTF: the one place where a name
//! becomes part of a path, so that no name writes outside the folder it is meant for. A name
//! keeps its ASCII letters, digits, `-` and `_` (and `.` where asked, never first); everything
//! else, `/`, `\`, NUL and `..` included, becomes `_`; an empty name becomes `_`; a name longer
//! than [`MOST_BYTES`] is cut there; a name Windows reserves for a device (`CON`, `nul.png`,
//! `COM1`: a bake folder may be copied to a Windows farm) gets a `_` after its first part.
//! Callers refuse two names that come out the same.

/// The longest stem written: room for suffixes (`.tile-12-34.uniform.ply`) within the 255 bytes
/// a file name may have on Linux and macOS.
pub const MOST_BYTES: usize = 120;

/// A file stem for `name`; `dots` keeps `.` inside it (texture names such as `terrain.normal`).
pub fn stem(name: &str, dots: bool) -> String {
    let mut out: String = (name.chars())
        .enumerate()
        .map(|(i, c)| {
            let kept =
                c.is_ascii_alphanumeric() || c == '-' || c == '_' || (dots && c == '.' && i > 0);
            if kept {
                c
            } else {
                '_'
            }
        })
        .take(MOST_BYTES)
        .collect();
    if out.is_empty() {
        out.push('_');
    }
    let first = out.split('.').next().unwrap_or_default();
    if is_windows_device(first) {
        out.insert(first.len(), '_');
        out.truncate(MOST_BYTES);
    }
    out
}

/// Whether `name` (without extension) is a device name Windows reserves in every folder.
fn is_windows_device(name: &str) -> bool {
    let upper = name.to_ascii_uppercase();
    let numbered = |prefix: &str| {
        (upper.strip_prefix(prefix))
            .is_some_and(|n| n.len() == 1 && n.as_bytes()[0].is_ascii_digit() && n != "0")
    };
    ["CON", "PRN", "AUX", "NUL"].contains(&upper.as_str()) || numbered("COM") || numbered("LPT")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_name_leaves_its_folder() {
        for name in [
            "../../escape",
            "/etc/passwd",
            "a/../b",
            "..",
            ".",
            "",
            "nul\0byte",
            "c:\\x",
        ] {
            for dots in [false, true] {
                let s = stem(name, dots);
                assert!(!s.is_empty() && !s.starts_with('.'), "{name:?} -> {s:?}");
                assert!(!s.contains(['/', '\\', '\0']), "{name:?} -> {s:?}");
                let path = std::path::Path::new("out").join(&s);
                assert_eq!(path.parent(), Some(std::path::Path::new("out")), "{name:?}");
                assert_eq!(path.components().count(), 2, "{name:?} -> {s:?}");
            }
        }
        assert_eq!(stem("terrain.normal", true), "terrain.normal");
        assert_eq!(stem("terrain.normal", false), "terrain_normal");
        assert_eq!(stem(&"x".repeat(1000), true).len(), MOST_BYTES);
        assert_eq!(stem("é", true), "_");
        assert_eq!(stem("CON", false), "CON_");
        assert_eq!(stem("nul.png", true), "nul_.png");
        assert_eq!(stem("com1", true), "com1_");
        assert_eq!(stem("COM0", true), "COM0");
        assert_eq!(stem("console", true), "console");
    }
}

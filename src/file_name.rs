//! File names made from names that came from a scene or a glTF: the one place where a name
//! becomes part of a path, so that no name writes outside the folder it is meant for. A name
//! keeps its ASCII letters, digits, `-` and `_` (and `.` where asked, never first); everything
//! else, `/`, `\`, NUL and `..` included, becomes `_`; an empty name becomes `_`; a name longer
//! than [`MOST_BYTES`] is cut there. Callers refuse two names that come out the same.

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
    out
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
    }
}

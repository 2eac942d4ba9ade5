//! The bundled demo scene. Its files are embedded in the binary and written to a temporary
//! folder when a command needs them, so that an installed `lodplan` (`cargo install`, no source
//! tree beside it) runs its own demo and benchmarks.

use anyhow::{Context, Result};
use std::path::PathBuf;

/// Every file the demo scene reads, at its path relative to `terrain_fixtures/`.
const FILES: &[(&str, &[u8])] = &[
    (
        "demo/scene.json",
        include_bytes!("../../terrain_fixtures/demo/scene.json"),
    ),
    (
        "demo/quad.obj",
        include_bytes!("../../terrain_fixtures/demo/quad.obj"),
    ),
    (
        "topobathy.png",
        include_bytes!("../../terrain_fixtures/topobathy.png"),
    ),
    (
        "bunny/bunny10k_textured.obj",
        include_bytes!("../../terrain_fixtures/bunny/bunny10k_textured.obj"),
    ),
    (
        "bunny/bunny10k_textured.mtl",
        include_bytes!("../../terrain_fixtures/bunny/bunny10k_textured.mtl"),
    ),
    (
        "bunny/TextureDouble_A.png",
        include_bytes!("../../terrain_fixtures/bunny/TextureDouble_A.png"),
    ),
];

/// The demo scene written out; the folder is removed when this is dropped.
#[derive(Debug)]
pub struct DemoScene {
    root: PathBuf,
}

impl DemoScene {
    /// Writes the embedded files into a fresh folder under the system's temporary directory.
    pub fn write() -> Result<Self> {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let root =
            std::env::temp_dir().join(format!("lodplan-demo-{}-{nanos}", std::process::id()));
        std::fs::create_dir(&root).with_context(|| format!("cannot create {}", root.display()))?;
        let demo = Self { root };
        for (relative, bytes) in FILES {
            let path = demo.root.join(relative);
            if let Some(parent) = path.parent() {
                std::fs::create_dir_all(parent)
                    .with_context(|| format!("cannot create {}", parent.display()))?;
            }
            std::fs::write(&path, bytes)
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        Ok(demo)
    }

    /// The scene file, beside the files it names.
    pub fn scene_path(&self) -> PathBuf {
        self.root.join("demo/scene.json")
    }

    /// The demo's textured bunny (a real scanned mesh), which the benchmarks subdivide.
    pub fn bunny_path(&self) -> PathBuf {
        self.root.join("bunny/bunny10k_textured.obj")
    }

    #[cfg(test)]
    fn root(&self) -> &std::path::Path {
        &self.root
    }
}

impl Drop for DemoScene {
    fn drop(&mut self) {
        // Best effort: a leftover temporary folder is harmless, a panic in drop is not.
        let _ = std::fs::remove_dir_all(&self.root);
    }
}

#[cfg(test)]
mod tests {
    use super::DemoScene;

    #[test]
    fn the_embedded_demo_loads_and_is_removed_afterwards() {
        let demo = DemoScene::write().unwrap();
        let scene = crate::scene::load_scene(&demo.scene_path()).unwrap();
        assert_eq!(scene.objects.len(), 4, "terrain, bunny, mirror, sign");
        let root = demo.root().to_path_buf();
        drop(demo);
        assert!(!root.exists());
    }

    #[test]
    fn the_embedded_files_are_the_fixtures() {
        let fixtures = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("terrain_fixtures");
        for (relative, bytes) in super::FILES {
            assert_eq!(
                std::fs::read(fixtures.join(relative)).unwrap(),
                *bytes,
                "{relative}"
            );
        }
    }
}

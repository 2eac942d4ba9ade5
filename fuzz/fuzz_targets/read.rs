//! One fuzz target for every reader of outside files: `LODPLAN_FUZZ_READER` names which
//! (`scene`, `plan`, `manifest`, `obj`, `png`, `jpeg`, `exr`, `gltf`, `glb`; `scripts/fuzz` runs
//! each in turn). Before libFuzzer reads its corpus, the reader's seeds (valid files made by the
//! current code) are written into `fuzz/corpus/<reader>/`. A broken rule panics, which libFuzzer
//! records as a crash.
#![no_main]

// The suite uses what this target does not (mutation hints); one copy serves both.
#[allow(dead_code)]
#[path = "../readers.rs"]
mod readers;

use readers::{Reader, Workspace};
use std::sync::OnceLock;

static SETUP: OnceLock<(Reader, Workspace)> = OnceLock::new();

fn setup() -> &'static (Reader, Workspace) {
    SETUP.get_or_init(|| {
        let name = std::env::var("LODPLAN_FUZZ_READER").unwrap_or_default();
        let reader = Reader::named(&name).unwrap_or_else(|| {
            panic!(
                "LODPLAN_FUZZ_READER={name:?}: name one of {:?}",
                Reader::ALL
            )
        });
        (reader, Workspace::new())
    })
}

libfuzzer_sys::fuzz_target!(
    init: {
        let (reader, workspace) = setup();
        let corpus = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("corpus")
            .join(reader.name());
        std::fs::create_dir_all(&corpus).expect("the corpus folder");
        for (i, seed) in workspace.seeds(*reader).iter().enumerate() {
            std::fs::write(corpus.join(format!("seed-{i}")), seed).expect("a seed file");
        }
    },
    |input: &[u8]| {
        let (reader, workspace) = setup();
        if let Err(why) = workspace.check(*reader, input) {
            panic!("{}: {why}", reader.name());
        }
    }
);

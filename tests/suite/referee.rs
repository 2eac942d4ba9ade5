//! pymeshlab, the independent referee: every mesh `lodplan bake` writes for the demo scene (and
//! for the demo from a second, closer camera, one of the stability views, and for the demo meshed
//! by the greedy TIN) is loaded by pymeshlab,
//! whose topological measures must agree with lodplan's own report (boundary edges, all on the
//! terrain border; no non-manifold edges or vertices) and whose Hausdorff distance between the
//! planned and the uniform mesh must agree with lodplan's within a stated tolerance.
//!
//! pymeshlab lives in the project-local `.venv` that `./scripts/test` creates; with
//! `LODPLAN_REQUIRE_REFEREE=1` (set there) a missing venv fails the test instead of skipping it.

use crate::common;

use lodplan::eval::hausdorff;
use lodplan::mesh::TriMesh;
use serde_json::{json, Value};
use std::path::Path;

/// Surface samples per mesh and direction, for both sides.
const SAMPLES: usize = 200_000;
/// Both Hausdorff estimates are maxima over surface samples (lower bounds that converge from
/// below): they must agree within 5 % of the larger, plus 1e-4 of the terrain's extent.
const RELATIVE: f64 = 0.05;

fn bake(scene: &Path, out: &Path) -> Value {
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_lodplan"))
        .args([
            "bake",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .args(["--backend", "cpu", "--force"])
        .output()
        .unwrap();
    common::assert_success(&output);
    serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap()
}

#[test]
fn pymeshlab_agrees_with_lodplan_on_every_baked_mesh() {
    let Some(python) = common::venv_python("pymeshlab") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let closeup = json!([{ "eye": [-30, 6, 10], "target": [-4, 2, 30], "fov_y_deg": 30, "near": 0.1, "far": 1000 }]);
    let mut meshes = Vec::new();
    let mut expected = Vec::new();
    let mut pairs = Vec::new();
    let views = [
        ("demo", None, "rtin"),
        ("closeup", Some(closeup), "rtin"),
        ("demo-tin", None, "tin"),
    ];
    for (name, cameras, mesher) in views {
        let scene_dir = dir.path().join(name);
        std::fs::create_dir_all(&scene_dir).unwrap();
        let scene = common::demo_with(&scene_dir, |s| {
            // 8 px: the close-up's finest regions at level 8 (at 1 px, level 10: a 5.7 M
            // triangle uniform mesh, minutes in pymeshlab for no more evidence).
            s["plan"]["subdivision"]["pixel_error"] = serde_json::json!(8.0);
            s["plan"]["subdivision"]["mesher"] = serde_json::json!(mesher);
            if let Some(c) = &cameras {
                s["cameras"] = c.clone();
            }
        });
        let out = scene_dir.join("bake");
        let manifest = bake(&scene, &out);
        for object in manifest["objects"].as_array().unwrap() {
            let tile = &object["tiles"][0];
            let topology = &tile["topology"];
            let planned = out.join(tile["obj"].as_str().unwrap());
            let uniform = out.join(object["uniform"]["tiles"][0]["obj"].as_str().unwrap());
            for file in ["obj", "ply"] {
                meshes.push(out.join(tile[file].as_str().unwrap()));
                expected.push(topology.clone());
            }
            let load = |p: &Path| TriMesh::load_obj(p).unwrap();
            let ours = hausdorff(&load(&planned), &load(&uniform), SAMPLES);
            pairs.push((planned, uniform, ours));
        }
    }
    assert!(meshes.len() >= 6, "every bake has a terrain");
    let job = dir.path().join("job.json");
    let job_pairs: Vec<Value> = pairs
        .iter()
        .map(|(a, b, _)| json!([a, b, SAMPLES]))
        .collect();
    std::fs::write(
        &job,
        json!({ "meshes": meshes, "pairs": job_pairs }).to_string(),
    )
    .unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/referee.py");
    let output = std::process::Command::new(python)
        .arg(script)
        .arg(&job)
        .output()
        .unwrap();
    common::assert_success(&output);
    let report: Value = serde_json::from_slice(&output.stdout).unwrap();
    // One report per mesh and per pair asked for: a short report must not pass by zipping less.
    let (meshes, measured) = (
        report["meshes"].as_array().unwrap(),
        report["pairs"].as_array().unwrap(),
    );
    assert_eq!(meshes.len(), expected.len(), "pymeshlab's meshes");
    assert_eq!(measured.len(), pairs.len(), "pymeshlab's pairs");
    for (m, ours) in meshes.iter().zip(&expected) {
        let what = m["path"].as_str().unwrap();
        assert_eq!(m["faces"], ours["triangles"], "{what}");
        assert_eq!(m["vertices"], ours["vertices"], "{what}");
        assert_eq!(m["boundary_edges"], ours["boundary_edges"], "{what}");
        assert_eq!(m["non_two_manifold_edges"], 0, "{what}");
        assert_eq!(m["non_two_manifold_vertices"], 0, "{what}");
        assert_eq!(
            m["unreferenced_vertices"], ours["isolated_vertices"],
            "{what}"
        );
        assert_eq!(
            m["border_on_rectangle"], true,
            "{what}: a boundary edge inside the terrain"
        );
        assert!(m["border_vertices"].as_u64().unwrap() > 0, "{what}");
    }
    for (p, (a, _, ours)) in measured.iter().zip(&pairs) {
        let theirs = p["a_to_b"]
            .as_f64()
            .unwrap()
            .max(p["b_to_a"].as_f64().unwrap());
        let slack = RELATIVE * theirs.max(*ours) + 1e-4 * 120.0;
        eprintln!(
            "{}: Hausdorff pymeshlab {theirs:.5}, lodplan {ours:.5}",
            a.display()
        );
        assert!(
            (theirs - ours).abs() <= slack,
            "{}: pymeshlab Hausdorff {theirs}, lodplan {ours}",
            a.display()
        );
        assert!(*ours > 0.0, "planned and uniform differ somewhere");
    }
}

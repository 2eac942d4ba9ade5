//! The greedy TIN peer against pydelatin 0.4.0 (Fogleman's hmm, the reference implementation of
//! Garland-Heckbert insertion) on a real DEM: at the same tolerance the same size of mesh, and
//! every grid point within the tolerance.

use crate::common;

use lodplan::terrain::{GreedyTin, HeightMap};
use std::path::Path;

/// The ETOPO5 crop around Everest (128 x 96), in metres of the fixture's scale.
fn everest() -> (Vec<f32>, usize, usize) {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("terrain_fixtures/etopo5_everest_128x96.png");
    let map = HeightMap::load(&path).unwrap();
    let heights = map.values.iter().map(|v| v * 1000.0).collect();
    (heights, map.width as usize, map.height as usize)
}

/// The largest vertical distance of a grid point from the TIN, each point interpolated in the
/// triangle holding it: checked here, not read off the insertion's own queue.
fn max_error(tin: &GreedyTin, heights: &[f32], width: usize) -> f64 {
    let points = tin.points();
    let orient = |a: [i64; 2], b: [i64; 2], c: [i64; 2]| {
        (b[0] - c[0]) * (a[1] - c[1]) - (b[1] - c[1]) * (a[0] - c[0])
    };
    let h = |p: [i64; 2]| heights[p[1] as usize * width + p[0] as usize] as f64;
    let mut worst: f64 = 0.0;
    for t in tin.triangles() {
        let [a, b, c] = t.map(|v| points[v as usize]);
        let area = orient(a, b, c) as f64;
        for y in a[1].min(b[1]).min(c[1])..=a[1].max(b[1]).max(c[1]) {
            for x in a[0].min(b[0]).min(c[0])..=a[0].max(b[0]).max(c[0]) {
                let p = [x, y];
                let w = [orient(b, c, p), orient(c, a, p), orient(a, b, p)];
                if w.iter().all(|&w| w >= 0) {
                    let z = (w[0] as f64 * h(a) + w[1] as f64 * h(b) + w[2] as f64 * h(c)) / area;
                    worst = worst.max((z - h(p)).abs());
                }
            }
        }
    }
    worst
}

#[test]
fn the_greedy_tin_matches_pydelatin_on_a_real_dem() {
    let (heights, width, height) = everest();
    let tolerances = [200.0, 50.0, 10.0, 2.0];
    let mut ours = Vec::new();
    for &tolerance in &tolerances {
        let mut tin = GreedyTin::new(&heights, width, height);
        tin.refine_to(tolerance);
        let error = max_error(&tin, &heights, width);
        assert!(error <= tolerance, "{tolerance}: a grid point {error} away");
        ours.push(tin.triangles().len());
    }
    assert!(ours.windows(2).all(|w| w[0] < w[1]), "{ours:?}");
    let Some(python) = common::venv_python("pydelatin") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let raw = dir.path().join("heights.f32");
    let bytes: Vec<u8> = heights.iter().flat_map(|h| h.to_le_bytes()).collect();
    std::fs::write(&raw, bytes).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/tin_delatin.py");
    let output = std::process::Command::new(python)
        .arg(script)
        .arg(&raw)
        .args([width, height].map(|s| s.to_string()))
        .args(tolerances.map(|t| t.to_string()))
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let rows: Vec<serde_json::Value> = String::from_utf8(output.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows.len(), tolerances.len(), "one row per tolerance");
    for ((row, &tolerance), &triangles) in rows.iter().zip(&tolerances).zip(&ours) {
        let theirs = row["triangles"].as_u64().unwrap() as f64;
        let ratio = triangles as f64 / theirs;
        eprintln!("tolerance {tolerance}: lodplan {triangles} triangles, pydelatin {theirs}");
        assert!(
            (0.9..=1.1).contains(&ratio),
            "tolerance {tolerance}: {triangles} triangles against pydelatin's {theirs}"
        );
        assert!(row["error"].as_f64().unwrap() <= tolerance);
    }
}

//! Cross-checks against the real libraries: native sqrt(3) against OpenMesh's Sqrt3T (feature
//! `openmesh`), OpenSubdiv's Loop against its closed-form regular rules (feature `opensubdiv`),
//! and `lodplan subdivide` with every scheme this build has.

use crate::common;

use lodplan::mesh::TriMesh;
use lodplan::subdiv::Scheme;
use std::path::Path;

/// The checks against the libraries themselves, in builds that have them.
#[cfg(any(feature = "openmesh", feature = "opensubdiv"))]
mod libraries {
    use super::*;
    use glam::DVec3;
    use lodplan::subdiv::{regular_grid, subdivide, Base, Smoothing};
    use std::collections::HashMap;

    #[cfg(feature = "openmesh")]
    fn bunny() -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("terrain_fixtures/bunny/bunny10k_textured.obj");
        let (p, t, _) = TriMesh::load_obj(&path).unwrap().welded();
        (p, t)
    }

    /// A regular `n x n` triangle grid (valence 6 inside) with heights from a fixed hash.
    fn bumpy_grid(n: u32) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        regular_grid(n, |i, j| ((i * 7919 + j * 104_729) % 1000) as f64 / 1000.0)
    }

    /// For every point of `a`, the distance to the nearest point of `b` (a hash grid of cell `h`;
    /// points farther than `h` count as `h`).
    fn matched_distances(a: &[DVec3], b: &[DVec3], h: f64) -> Vec<f64> {
        let cell = |p: DVec3| (p / h).floor().as_ivec3().to_array();
        let mut grid: HashMap<[i32; 3], Vec<DVec3>> = HashMap::new();
        for &p in b {
            grid.entry(cell(p)).or_default().push(p);
        }
        a.iter()
            .map(|&p| {
                let c = cell(p);
                let mut best = h;
                for dx in -1..=1 {
                    for dy in -1..=1 {
                        for dz in -1..=1 {
                            for q in grid
                                .get(&[c[0] + dx, c[1] + dy, c[2] + dz])
                                .into_iter()
                                .flatten()
                            {
                                best = best.min(p.distance(*q));
                            }
                        }
                    }
                }
                best
            })
            .collect()
    }

    #[cfg(feature = "openmesh")]
    fn diagonal(p: &[DVec3]) -> f64 {
        let (lo, hi) = p.iter().fold((DVec3::MAX, DVec3::MIN), |(lo, hi), &q| {
            (lo.min(q), hi.max(q))
        });
        (hi - lo).length()
    }

    #[cfg(feature = "openmesh")]
    #[test]
    fn native_sqrt3_matches_openmesh_on_the_bunny_and_an_open_grid() {
        for (name, (positions, triangles)) in [("bunny", bunny()), ("grid", bumpy_grid(12))] {
            let base = Base {
                positions: &positions,
                triangles: &triangles,
                sharp_corners: &[],
            };
            let tolerance = 1e-5 * diagonal(&positions);
            for steps in 1..=4 {
                let (native, nt) =
                    subdivide(Scheme::Sqrt3, &base, steps, Smoothing::Smooth).unwrap();
                let (om, ot) =
                    subdivide(Scheme::Sqrt3Openmesh, &base, steps, Smoothing::Smooth).unwrap();
                assert_eq!(native.len(), om.len(), "{name}, {steps} steps: vertices");
                assert_eq!(nt.len(), ot.len(), "{name}, {steps} steps: faces");
                for (from, to, what) in [
                    (&native, &om, "native in OpenMesh"),
                    (&om, &native, "OpenMesh in native"),
                ] {
                    let d = matched_distances(from, to, 100.0 * tolerance);
                    let worst = d.iter().copied().fold(0.0, f64::max);
                    assert!(
                        worst <= tolerance,
                        "{name}, {steps} steps, {what}: {worst} > {tolerance}"
                    );
                }
            }
        }
    }

    #[cfg(feature = "opensubdiv")]
    #[test]
    fn opensubdiv_loop_applies_the_regular_rules() {
        let (positions, triangles) = bumpy_grid(6);
        let base = Base {
            positions: &positions,
            triangles: &triangles,
            sharp_corners: &[],
        };
        let (refined, refined_triangles) =
            subdivide(Scheme::Loop, &base, 1, Smoothing::Smooth).unwrap();
        let edges = lodplan::mesh::EdgeTable::new(&triangles)
            .unwrap()
            .ends
            .len();
        assert_eq!(refined.len(), positions.len() + edges, "V' = V + E");
        assert_eq!(refined_triangles.len(), 4 * triangles.len(), "F' = 4 F");
        let at = |i: u32, j: u32| positions[(j * 7 + i) as usize];
        let found = |want: DVec3, what: &str| {
            let d = matched_distances(&[want], &refined, 1.0)[0];
            assert!(d < 1e-5, "{what}: nearest refined point {d} away");
        };
        // Interior vertex (3, 3), valence 6: (1 - 6 beta) v + beta * neighbours, beta = 1/16.
        let ring = [(4, 3), (2, 3), (3, 4), (3, 2), (2, 4), (4, 2)];
        let sum: DVec3 = ring.iter().map(|&(i, j)| at(i, j)).sum();
        found(at(3, 3) * (1.0 - 6.0 / 16.0) + sum / 16.0, "vertex rule");
        // Interior edge (3,3)-(4,3), opposite corners (3,4) and (4,2): 3/8 (a + b) + 1/8 (c + d).
        found(
            (at(3, 3) + at(4, 3)) * 0.375 + (at(3, 4) + at(4, 2)) * 0.125,
            "edge rule",
        );
    }
}

fn subdivide_cli(input: &Path, scheme: &str, steps: u32, output: &Path) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_lodplan"))
        .args(["subdivide", input.to_str().unwrap(), "--scheme", scheme])
        .args([
            "--steps",
            &steps.to_string(),
            "-o",
            output.to_str().unwrap(),
        ])
        .output()
        .unwrap()
}

#[test]
fn subdivide_writes_every_available_scheme_and_refuses_the_missing_ones() {
    let dir = common::SceneDir::new();
    let quad = dir.path("quad.obj");
    let mut schemes = Vec::new();
    let mut missing = Vec::new();
    for (scheme, triangles) in [
        (Scheme::Sqrt3, 2 * 9usize),
        (Scheme::Sqrt3Openmesh, 2 * 9),
        (Scheme::Loop, 2 * 16),
        (Scheme::CatmullClark, 2 * 3 * 4 * 2),
    ] {
        if scheme.is_built() {
            schemes.push((scheme.name(), triangles));
        } else {
            missing.push(scheme.name());
        }
    }
    for (scheme, triangles) in schemes {
        let out = dir.path(&format!("{scheme}.obj"));
        let output = subdivide_cli(&quad, scheme, 2, &out);
        assert!(
            output.status.success(),
            "{scheme}: {}",
            String::from_utf8_lossy(&output.stderr)
        );
        let mesh = TriMesh::load_obj(&out).unwrap();
        assert_eq!(mesh.triangles.len(), triangles, "{scheme}");
        // The quad has no UV seams: UVs come along, inside the unit square.
        let uvs = mesh.uvs.as_ref().expect("UVs carried");
        assert!(uvs.iter().all(|t| (-1e-6..=1.0 + 1e-6).contains(&t.x) && (-1e-6..=1.0 + 1e-6).contains(&t.y)), "{scheme}");
    }
    for scheme in missing {
        let out = dir.path("missing.obj");
        let output = subdivide_cli(&quad, scheme, 1, &out);
        assert!(!output.status.success());
        assert!(
            String::from_utf8_lossy(&output.stderr).contains("--features"),
            "{scheme}"
        );
        assert!(!out.exists());
    }
    // A bad input names the file and writes nothing.
    let broken = dir.write("broken.obj", "v 0 0 0\nf 1 2 3\n");
    let out = dir.path("out.obj");
    let output = subdivide_cli(&broken, "sqrt3", 1, &out);
    assert!(!output.status.success());
    assert!(String::from_utf8_lossy(&output.stderr).contains("broken.obj"));
    assert!(!out.exists());
}

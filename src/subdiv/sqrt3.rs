//! Native sqrt(3) subdivision (Kobbelt, "sqrt(3)-subdivision", SIGGRAPH 2000).
//!
//! One step: insert a vertex in every face, connect it to the corners (1-to-3 split), flip every
//! old edge, and relax the old vertices with `alpha_n = (4 - 2 cos(2 pi / n)) / 9`. On the
//! boundary, old edges are never flipped; every second step (odd generations, counting from 0 at
//! the start of each call) trisects each boundary edge instead of splitting its face, with new
//! points at `(P1 + 16 P2 + 10 P3) / 27` and `(10 P2 + 16 P3 + P4) / 27` and old boundary
//! vertices relaxed to `(4 P_prev + 19 P + 4 P_next) / 27`. This is also what OpenMesh's
//! `Sqrt3T` does, so the two can be cross-checked step for step.
//!
//! The step is written as one pass over edges: every interior old edge becomes the two triangles
//! of its flip, every boundary edge one triangle, so faces go 3x per step with no mesh editing.

use crate::mesh::{EdgeTable, NO_FACE};
use anyhow::Result;
use glam::DVec3;
use rayon::prelude::*;

/// How new vertices are placed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Smoothing {
    /// Kobbelt's relaxation: the limit surface is C2 (C1 at extraordinary vertices).
    Smooth,
    /// No relaxation, linear trisection: new points lie in the old faces. For a height field's
    /// flat (u, v) domain, so that displacement samples the height map exactly.
    Flat,
}

/// Subdivides a triangle mesh `steps` times. Fails, naming the first offending element, on
/// meshes sqrt(3) cannot take: non-manifold edges, inconsistent winding, repeated corners.
pub fn sqrt3(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    steps: u32,
    smoothing: Smoothing,
) -> Result<(Vec<DVec3>, Vec<[u32; 3]>)> {
    let mut positions = positions.to_vec();
    let mut triangles = triangles.to_vec();
    for generation in 0..steps {
        (positions, triangles) = step(&positions, &triangles, generation % 2 == 1, smoothing)?;
    }
    Ok((positions, triangles))
}

fn step(
    positions: &[DVec3],
    triangles: &[[u32; 3]],
    odd: bool,
    smoothing: Smoothing,
) -> Result<(Vec<DVec3>, Vec<[u32; 3]>)> {
    let edges = EdgeTable::new(triangles)?;
    let v_old = positions.len() as u32;

    // On odd steps, the local index of each face's boundary edge (faces split by trisection).
    // Each call starts at an even step, after which every face has at most one boundary edge:
    // an even step gives each boundary edge the triangle (a, b, centroid), whose other edges are
    // interior, and an odd step gives it (p1, p2, x), likewise.
    let boundary_side: Vec<Option<u8>> = edges
        .face_edges
        .par_iter()
        .map(|fe| {
            let mut sides = (0..3u8).filter(|&k| odd && edges.is_boundary(fe[k as usize]));
            let side = sides.next();
            debug_assert!(
                sides.next().is_none(),
                "two boundary edges after an even step"
            );
            side
        })
        .collect();

    // New vertex numbering: old vertices, then one centroid per non-trisected face (in face
    // order), then two points per boundary edge (in edge order) on odd steps.
    let mut centroid_index = vec![u32::MAX; triangles.len()];
    let mut next = v_old;
    for (f, side) in boundary_side.iter().enumerate() {
        if side.is_none() {
            centroid_index[f] = next;
            next += 1;
        }
    }
    let mut trisection_index = vec![u32::MAX; edges.ends.len()];
    if odd {
        for (e, slot) in trisection_index.iter_mut().enumerate() {
            if edges.is_boundary(e as u32) {
                *slot = next;
                next += 2;
            }
        }
    }

    // Neighbour sums: all neighbours (interior rule) and boundary neighbours (boundary rule).
    let mut ring_sum = vec![DVec3::ZERO; positions.len()];
    let mut valence = vec![0u32; positions.len()];
    let mut boundary_sum = vec![DVec3::ZERO; positions.len()];
    let mut boundary_count = vec![0u32; positions.len()];
    for (e, &[a, b]) in edges.ends.iter().enumerate() {
        let (a, b) = (a as usize, b as usize);
        ring_sum[a] += positions[b];
        ring_sum[b] += positions[a];
        valence[a] += 1;
        valence[b] += 1;
        if edges.is_boundary(e as u32) {
            boundary_sum[a] += positions[b];
            boundary_sum[b] += positions[a];
            boundary_count[a] += 1;
            boundary_count[b] += 1;
        }
    }

    let mut out = vec![DVec3::ZERO; next as usize];
    let (old, new) = out.split_at_mut(v_old as usize);
    old.par_iter_mut().enumerate().for_each(|(v, p)| {
        let here = positions[v];
        *p = match smoothing {
            Smoothing::Flat => here,
            Smoothing::Smooth if boundary_count[v] == 0 && valence[v] > 0 => {
                let n = valence[v] as f64;
                let alpha = (4.0 - 2.0 * (2.0 * std::f64::consts::PI / n).cos()) / 9.0;
                (1.0 - alpha) * here + alpha / n * ring_sum[v]
            }
            Smoothing::Smooth if odd && boundary_count[v] == 2 => {
                (4.0 * boundary_sum[v] + 19.0 * here) / 27.0
            }
            Smoothing::Smooth => here,
        };
    });
    for (f, t) in triangles.iter().enumerate() {
        if centroid_index[f] != u32::MAX {
            let [a, b, c] = t.map(|v| positions[v as usize]);
            new[(centroid_index[f] - v_old) as usize] = (a + b + c) / 3.0;
        }
    }
    for (e, &first) in trisection_index.iter().enumerate() {
        if first == u32::MAX {
            continue;
        }
        let [a, b] = edges.ends[e];
        let (p2, p3) = (positions[a as usize], positions[b as usize]);
        let (near, far) = match smoothing {
            Smoothing::Flat => ((2.0 * p2 + p3) / 3.0, (p2 + 2.0 * p3) / 3.0),
            Smoothing::Smooth => {
                let p1 = boundary_sum[a as usize] - p3;
                let p4 = boundary_sum[b as usize] - p2;
                (
                    (p1 + 16.0 * p2 + 10.0 * p3) / 27.0,
                    (10.0 * p2 + 16.0 * p3 + p4) / 27.0,
                )
            }
        };
        new[(first - v_old) as usize] = near;
        new[(first + 1 - v_old) as usize] = far;
    }

    // The vertex of face f's sub-triangle beside its edge k: its centroid, or for a trisected
    // face the trisection point next to that edge.
    let apex = |f: u32, k: usize| -> u32 {
        let f = f as usize;
        match boundary_side[f] {
            None => centroid_index[f],
            Some(kb) => {
                let first = trisection_index[edges.face_edges[f][kb as usize] as usize];
                if k == (kb as usize + 1) % 3 {
                    first + 1
                } else {
                    first
                }
            }
        }
    };
    let local = |f: u32, e: u32| {
        edges.face_edges[f as usize]
            .iter()
            .position(|&x| x == e)
            .unwrap()
    };
    let new_triangles: Vec<[u32; 3]> = (0..edges.ends.len() as u32)
        .into_par_iter()
        .flat_map_iter(|e| {
            let [a, b] = edges.ends[e as usize];
            let [f, g] = edges.faces[e as usize];
            let pair = if g != NO_FACE {
                let (cf, cg) = (apex(f, local(f, e)), apex(g, local(g, e)));
                [Some([a, cg, cf]), Some([b, cf, cg])]
            } else if odd {
                let first = trisection_index[e as usize];
                let t = triangles[f as usize];
                let x = t[(local(f, e) + 2) % 3];
                [Some([first, first + 1, x]), None]
            } else {
                [Some([a, b, centroid_index[f as usize]]), None]
            };
            pair.into_iter().flatten()
        })
        .collect();
    Ok((out, new_triangles))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::topology_report;

    /// An n x n grid of unit squares, two triangles each, counter-clockwise in (x, y).
    fn grid(n: u32) -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let mut p = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                p.push(DVec3::new(i as f64, j as f64, 0.0));
            }
        }
        let node = |i: u32, j: u32| j * (n + 1) + i;
        let mut t = Vec::new();
        for j in 0..n {
            for i in 0..n {
                t.push([node(i, j), node(i + 1, j), node(i, j + 1)]);
                t.push([node(i + 1, j), node(i + 1, j + 1), node(i, j + 1)]);
            }
        }
        (p, t)
    }

    fn tetrahedron() -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let p = vec![
            DVec3::new(1.0, 1.0, 1.0),
            DVec3::new(1.0, -1.0, -1.0),
            DVec3::new(-1.0, 1.0, -1.0),
            DVec3::new(-1.0, -1.0, 1.0),
        ];
        (p, vec![[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]])
    }

    #[test]
    fn closed_meshes_triple_faces_and_stay_closed() {
        let (p, t) = tetrahedron();
        for steps in 1..=5 {
            let (p2, t2) = sqrt3(&p, &t, steps, Smoothing::Smooth).unwrap();
            assert_eq!(t2.len(), 4 * 3usize.pow(steps));
            // Euler: V - E + F = 2 with E = 3F / 2.
            assert_eq!(
                p2.len() as i64 - (3 * t2.len() / 2) as i64 + t2.len() as i64,
                2
            );
            let report = topology_report(p2.len(), &t2).unwrap();
            assert_eq!(report.boundary_edges, 0);
            assert_eq!(report.isolated_vertices, 0);
        }
    }

    #[test]
    fn open_grid_counts_follow_the_boundary_rule() {
        // V' = V + F (even step), V' = V + F + B and B' = 3B (odd step); F' = 3F always.
        let (p, t) = grid(3);
        let (mut v, mut f, mut b) = (16usize, 18usize, 12usize);
        for steps in 1..=4u32 {
            if steps % 2 == 1 {
                v += f;
            } else {
                v += f + b;
                b *= 3;
            }
            f *= 3;
            let (p2, t2) = sqrt3(&p, &t, steps, Smoothing::Flat).unwrap();
            let report = topology_report(p2.len(), &t2).unwrap();
            assert_eq!(
                (report.vertices, report.triangles, report.boundary_edges),
                (v, f, b),
                "{steps} steps"
            );
            assert_eq!(report.isolated_vertices, 0);
        }
        // Known values after 1..4 steps of the 3x3 grid, written out.
        let counts: Vec<_> = (1..=4)
            .map(|s| sqrt3(&p, &t, s, Smoothing::Flat).unwrap())
            .map(|(p, t)| (p.len(), t.len()))
            .collect();
        assert_eq!(counts, vec![(34, 54), (100, 162), (262, 486), (784, 1458)]);
    }

    #[test]
    fn flat_subdivision_keeps_a_planar_domain_valid() {
        let (p, t) = grid(4);
        let (p2, t2) = sqrt3(&p, &t, 4, Smoothing::Flat).unwrap();
        let total: f64 = t2
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|v| p2[v as usize]);
                let area = 0.5 * (b - a).cross(c - a).z;
                assert!(area > 0.0, "a flipped or degenerate triangle");
                area
            })
            .sum();
        assert!(
            (total - 16.0).abs() < 1e-9,
            "the domain is covered exactly once"
        );
        assert!(p2.iter().all(|q| q.z == 0.0 && q.x >= 0.0 && q.x <= 4.0));
    }

    #[test]
    fn regular_vertex_follows_the_closed_form_weights() {
        // A valence-6 interior vertex: alpha = (4 - 2 cos 60deg) / 9 = 1/3, so its new position
        // is 2/3 of itself plus 1/18 of each neighbour.
        let (mut p, t) = grid(4);
        let centre = (2 * 5 + 2) as usize;
        p[centre].z = 1.0; // lift it; the neighbours stay at z = 0
        let (p2, _) = sqrt3(&p, &t, 1, Smoothing::Smooth).unwrap();
        assert!((p2[centre].z - 2.0 / 3.0).abs() < 1e-12);
        // A face centroid next to it: (1 + 0 + 0) / 3.
        let (p1, t1) = (p.clone(), t.clone());
        let f = t1
            .iter()
            .position(|f| f.contains(&(centre as u32)))
            .unwrap();
        let (q, _) = sqrt3(&p1, &t1, 1, Smoothing::Smooth).unwrap();
        assert!((q[p.len() + f].z - 1.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn boundary_points_follow_the_27ths_rule() {
        // Straight boundary, one vertex lifted: after one even and one odd step, the old
        // boundary vertex moves to (4 + 19 * 1 + 4 * 0 ... ) / 27 of the lift in z.
        let (mut p, t) = grid(4);
        p[2].z = 1.0; // boundary vertex (2, 0), neighbours (1, 0) and (3, 0) on the boundary
        let (p2, _) = sqrt3(&p, &t, 2, Smoothing::Smooth).unwrap();
        // Even step keeps boundary vertices; odd step: (4 * 0 + 19 * 1 + 4 * 0) / 27.
        assert!((p2[2].z - 19.0 / 27.0).abs() < 1e-12, "{}", p2[2].z);
    }

    #[test]
    fn bad_topology_is_refused_with_the_element() {
        let (p, mut t) = grid(1);
        t.push([0, 1, 2]); // a duplicate face: edge 1-2 now has three faces
        let err = sqrt3(&p, &t, 1, Smoothing::Flat).unwrap_err().to_string();
        assert!(
            err.contains("non-manifold") || err.contains("same direction"),
            "{err}"
        );
        let (p, mut t) = grid(1);
        t[1] = [t[1][0], t[1][2], t[1][1]]; // flip one face
        let err = sqrt3(&p, &t, 1, Smoothing::Flat).unwrap_err().to_string();
        assert!(err.contains("inconsistent winding"), "{err}");
        // A lone triangle has three boundary edges on one face: the even first step gives each
        // its own face, so the odd second step can trisect them (3 -> 9 boundary edges).
        let tri = [DVec3::ZERO, DVec3::X, DVec3::Y];
        let (p3, t3) = sqrt3(&tri, &[[0, 1, 2]], 3, Smoothing::Smooth).unwrap();
        let report = topology_report(p3.len(), &t3).unwrap();
        assert_eq!((report.triangles, report.boundary_edges), (27, 9));
    }
}

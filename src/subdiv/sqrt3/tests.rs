use super::*;
use crate::mesh::topology_report;
use crate::mesh::NO_FACE;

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

/// The table a step carries to the next equals the one sorting the step's triangles finds, up
/// to edge order: the same edges, traversed the same way by the same faces at the same corners.
#[test]
fn each_step_carries_the_edge_table_sorting_would_find() {
    let bumpy = {
        let (mut p, t) = grid(5);
        for (i, q) in p.iter_mut().enumerate() {
            q.z = ((i * 7919) % 13) as f64 / 13.0;
        }
        (p, t)
    };
    let lone = (vec![DVec3::ZERO, DVec3::X, DVec3::Y], vec![[0, 1, 2]]);
    let canonical = |table: &EdgeTable| {
        let mut rows: Vec<_> = (0..table.ends.len())
            .map(|e| {
                let (ends, faces, corners) = (table.ends[e], table.faces[e], table.corners[e]);
                // An interior edge may be listed from either face: name it from its lower end.
                if ends[0] < ends[1] || faces[1] == NO_FACE {
                    (ends, faces, corners)
                } else {
                    (
                        [ends[1], ends[0]],
                        [faces[1], faces[0]],
                        [corners[1], corners[0]],
                    )
                }
            })
            .collect();
        rows.sort_unstable();
        (rows, table.face_edges.len())
    };
    for (name, (positions, triangles)) in [
        ("tetrahedron", tetrahedron()),
        ("grid", grid(3)),
        ("bumpy grid", bumpy),
        ("lone triangle", lone),
    ] {
        let mut edges = EdgeTable::new(&triangles).unwrap();
        let (mut p, mut t) = (positions, triangles);
        for generation in 0..5 {
            let layout = Layout::new(&edges, &t, p.len() as u32, generation % 2 == 1);
            let next_p = place_vertices(&p, &layout, Smoothing::Smooth);
            let next_t = connect(&layout);
            let carried = carry::next_edge_table(&layout, &next_t);
            let sorted = EdgeTable::new(&next_t).unwrap();
            assert_eq!(
                canonical(&carried),
                canonical(&sorted),
                "{name}, after step {generation}"
            );
            for (e, pair) in carried.faces.iter().enumerate() {
                for (side, &f) in pair.iter().enumerate().filter(|(_, &f)| f != NO_FACE) {
                    let k = carried.corners[e][side] as usize;
                    assert_eq!(carried.face_edges[f as usize][k], e as u32, "{name}");
                }
            }
            (p, t, edges) = (next_p, next_t, carried);
        }
    }
}

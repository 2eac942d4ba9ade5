//! Meshes a subdivision scheme cannot take, found before it runs: degenerate faces (a repeated
//! corner), duplicate faces (the same three vertices twice), isolated vertices, non-manifold
//! edges (three or more faces), inconsistent winding (two faces traversing their shared edge
//! the same way) and non-manifold vertices (faces around one vertex in several fans: two sheets
//! touching at a point). [`check_mesh`] names the first offender; [`repair_mesh`] fixes all but
//! non-manifold edges and vertices (which have no unique fix) and non-orientable surfaces.
//!
//! Faces are numbered from 1 in file order; vertices are named by position, since welding
//! coincident OBJ vertices renumbers them.

use super::edges::sorted_half_edges;
use glam::{DVec3, Vec2};
use serde::Serialize;

/// What [`repair_mesh`] changed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Repairs {
    /// Faces that repeated a corner, dropped.
    pub degenerate_faces: usize,
    /// Faces with the same three vertices as an earlier one, dropped.
    pub duplicate_faces: usize,
    /// Vertices no face used, dropped.
    pub isolated_vertices: usize,
    /// Faces turned to agree with their piece's first face.
    pub flipped_faces: usize,
}

impl Repairs {
    /// Whether anything changed.
    pub fn any(&self) -> bool {
        *self != Self::default()
    }
}

/// A defect that stops a subdivision scheme: what [`check_mesh`] and [`repair_mesh`] report,
/// typed so that a caller can act on it (repair, or point at the face). Faces count from 1 in
/// file order; vertices are named by position.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshDefect {
    /// A face repeats a vertex.
    #[error("face {face} repeats a vertex (degenerate face)")]
    DegenerateFace {
        /// The face, from 1.
        face: usize,
    },
    /// Two faces use the same three vertices.
    #[error("faces {first} and {second} use the same three vertices (duplicate face)")]
    DuplicateFace {
        /// The earlier face, from 1.
        first: usize,
        /// The later face, from 1.
        second: usize,
    },
    /// A vertex no face uses.
    #[error("vertex at {} is used by no face (isolated vertex)", at(*.position))]
    IsolatedVertex {
        /// Its position.
        position: DVec3,
    },
    /// An edge with three or more faces.
    #[error(
        "the edge from {} to {} has {} faces ({}): non-manifold, and no repair picks which belong together",
        at(*.from), at(*.to), .faces.len(), list(.faces)
    )]
    NonManifoldEdge {
        /// One end.
        from: DVec3,
        /// The other end.
        to: DVec3,
        /// Its faces, from 1.
        faces: Vec<u32>,
    },
    /// Two faces traverse their shared edge the same way.
    #[error(
        "faces {first} and {second} traverse their shared edge in the same direction (inconsistent winding)"
    )]
    InconsistentWinding {
        /// The first face met, from 1.
        first: usize,
        /// The face that disagrees with it, from 1.
        second: usize,
    },
    /// A connected piece whose faces no winding makes agree (a Moebius strip).
    #[error("a connected piece is non-orientable (like a Moebius strip): no winding fixes it")]
    NonOrientable,
    /// The faces around one vertex form several fans: sheets touching at a point.
    #[error(
        "vertex at {} joins {fans} separate fans of faces (non-manifold vertex: surfaces touching at one point)",
        at(*.position)
    )]
    NonManifoldVertex {
        /// Its position.
        position: DVec3,
        /// How many fans.
        fans: u32,
    },
}

fn list(faces: &[u32]) -> String {
    faces
        .iter()
        .map(u32::to_string)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Fails with the first defect, in the order of the module's list.
pub fn check_mesh(positions: &[DVec3], triangles: &[[u32; 3]]) -> Result<(), MeshDefect> {
    if let Some(f) = triangles.iter().position(is_degenerate) {
        return Err(MeshDefect::DegenerateFace { face: f + 1 });
    }
    if let Some((a, b)) = first_duplicate(triangles) {
        return Err(MeshDefect::DuplicateFace {
            first: a + 1,
            second: b + 1,
        });
    }
    if let Some(v) = unused(positions.len(), triangles).iter().position(|&u| u) {
        return Err(MeshDefect::IsolatedVertex {
            position: positions[v],
        });
    }
    let flips = orientation(positions, triangles)?;
    if let Some((f, g)) = flips.first_conflict {
        return Err(MeshDefect::InconsistentWinding {
            first: f + 1,
            second: g + 1,
        });
    }
    if let Some((v, fans)) = super::first_pinch(positions.len(), triangles) {
        return Err(MeshDefect::NonManifoldVertex {
            position: positions[v],
            fans,
        });
    }
    Ok(())
}

/// A repaired mesh: positions, UVs (when the input had them), triangles, and what changed.
#[derive(Debug, Clone, PartialEq)]
pub struct Repaired {
    /// Positions of the kept vertices.
    pub positions: Vec<DVec3>,
    /// Their UVs, when the input had them.
    pub uvs: Option<Vec<Vec2>>,
    /// The kept faces, over the kept vertices.
    pub triangles: Vec<[u32; 3]>,
    /// What changed.
    pub repairs: Repairs,
}

/// Drops degenerate and duplicate faces (keeping the first of each group), makes the winding
/// of every connected piece agree with its first face, and drops isolated vertices (with their
/// UVs). Non-manifold edges and vertices and non-orientable pieces stay errors.
pub fn repair_mesh(
    positions: &[DVec3],
    uvs: Option<&[Vec2]>,
    triangles: &[[u32; 3]],
) -> Result<Repaired, MeshDefect> {
    let mut repairs = Repairs::default();
    let mut kept: Vec<[u32; 3]> = Vec::with_capacity(triangles.len());
    let mut seen = std::collections::HashSet::new();
    for t in triangles {
        if is_degenerate(t) {
            repairs.degenerate_faces += 1;
        } else if !seen.insert(sorted(*t)) {
            repairs.duplicate_faces += 1;
        } else {
            kept.push(*t);
        }
    }
    let o = orientation(positions, &kept)?;
    if let Some((v, fans)) = super::first_pinch(positions.len(), &kept) {
        return Err(MeshDefect::NonManifoldVertex {
            position: positions[v],
            fans,
        });
    }
    if o.non_orientable {
        return Err(MeshDefect::NonOrientable);
    }
    for (t, flip) in kept.iter_mut().zip(&o.flip) {
        if *flip {
            t.swap(1, 2);
            repairs.flipped_faces += 1;
        }
    }
    let unused = unused(positions.len(), &kept);
    repairs.isolated_vertices = unused.iter().filter(|&&u| u).count();
    let mut remap = vec![u32::MAX; positions.len()];
    let mut new_positions = Vec::new();
    let mut new_uvs = Vec::new();
    for v in (0..positions.len()).filter(|&v| !unused[v]) {
        remap[v] = new_positions.len() as u32;
        new_positions.push(positions[v]);
        if let Some(uvs) = uvs {
            new_uvs.push(uvs[v]);
        }
    }
    Ok(Repaired {
        positions: new_positions,
        uvs: uvs.map(|_| new_uvs),
        triangles: kept.iter().map(|t| t.map(|v| remap[v as usize])).collect(),
        repairs,
    })
}

fn is_degenerate(t: &[u32; 3]) -> bool {
    t[0] == t[1] || t[1] == t[2] || t[0] == t[2]
}

fn sorted(mut t: [u32; 3]) -> [u32; 3] {
    t.sort_unstable();
    t
}

fn at(p: DVec3) -> String {
    format!("({}, {}, {})", p.x, p.y, p.z)
}

/// The first pair of faces (by the later one's index) with the same vertex set.
fn first_duplicate(triangles: &[[u32; 3]]) -> Option<(usize, usize)> {
    let mut first = std::collections::HashMap::new();
    triangles
        .iter()
        .enumerate()
        .find_map(|(f, t)| first.insert(sorted(*t), f).map(|g| (g, f)))
}

fn unused(vertices: usize, triangles: &[[u32; 3]]) -> Vec<bool> {
    let mut unused = vec![true; vertices];
    for t in triangles {
        for &v in t {
            unused[v as usize] = false;
        }
    }
    unused
}

/// Per face, whether to flip it so that each connected piece agrees with its first face.
struct Orientation {
    flip: Vec<bool>,
    /// The first two faces (in face order of the search) that disagree as given.
    first_conflict: Option<(usize, usize)>,
    non_orientable: bool,
}

/// Walks faces across manifold edges; fails on an edge with three or more faces.
fn orientation(positions: &[DVec3], triangles: &[[u32; 3]]) -> Result<Orientation, MeshDefect> {
    // Half-edges grouped by their undirected edge (the sort `EdgeTable` uses), faces in order.
    let half = sorted_half_edges(triangles);
    // Face of a half-edge, and whether it runs from the smaller vertex to the larger.
    let face_and_direction = |&(_, he): &(u64, u32)| {
        let (f, k) = ((he / 3) as usize, (he % 3) as usize);
        let t = triangles[f];
        (f as u32, t[k] < t[(k + 1) % 3])
    };
    let mut neighbours: Vec<Vec<(u32, bool)>> = vec![Vec::new(); triangles.len()];
    for group in half.chunk_by(|x, y| x.0 == y.0) {
        if group.len() > 2 {
            let faces: Vec<u32> = group.iter().map(|h| face_and_direction(h).0 + 1).collect();
            let (a, b) = ((group[0].0 >> 32) as usize, group[0].0 as u32 as usize);
            return Err(MeshDefect::NonManifoldEdge {
                from: positions[a],
                to: positions[b],
                faces,
            });
        }
        if let [x, y] = group {
            // Consistent neighbours traverse the edge in opposite directions.
            let ((f, x_forward), (g, y_forward)) = (face_and_direction(x), face_and_direction(y));
            let same = x_forward == y_forward;
            neighbours[f as usize].push((g, same));
            neighbours[g as usize].push((f, same));
        }
    }
    let mut flip = vec![false; triangles.len()];
    let mut visited = vec![false; triangles.len()];
    let mut first_conflict = None;
    let mut non_orientable = false;
    for start in 0..triangles.len() {
        if visited[start] {
            continue;
        }
        visited[start] = true;
        let mut stack = vec![start];
        while let Some(f) = stack.pop() {
            for &(g, same) in &neighbours[f] {
                let g = g as usize;
                if same && first_conflict.is_none() {
                    first_conflict = Some((f.min(g), f.max(g)));
                }
                let wanted = flip[f] ^ same;
                if !visited[g] {
                    visited[g] = true;
                    flip[g] = wanted;
                    stack.push(g);
                } else if flip[g] != wanted {
                    non_orientable = true;
                }
            }
        }
    }
    Ok(Orientation {
        flip,
        first_conflict,
        non_orientable,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defects_are_typed_for_callers_that_act_on_them() {
        let p = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::ONE].to_vec();
        assert_eq!(
            check_mesh(&p, &[[0, 1, 2], [0, 2, 1], [1, 3, 2]]),
            Err(MeshDefect::DuplicateFace {
                first: 1,
                second: 2
            })
        );
        assert_eq!(
            check_mesh(&p, &[[0, 1, 2], [1, 1, 3]]),
            Err(MeshDefect::DegenerateFace { face: 2 })
        );
    }

    fn square() -> (Vec<DVec3>, Vec<[u32; 3]>) {
        let p = [[0., 0.], [1., 0.], [1., 1.], [0., 1.]].map(|[x, y]| DVec3::new(x, y, 0.0));
        (p.to_vec(), vec![[0, 1, 2], [0, 2, 3]])
    }

    #[test]
    fn each_defect_is_named_and_repaired() {
        let (p, t) = square();
        check_mesh(&p, &t).unwrap();
        let flipped = vec![[0, 1, 2], [0, 3, 2]];
        let err = check_mesh(&p, &flipped).unwrap_err().to_string();
        assert!(
            err.contains("faces 1 and 2") && err.contains("inconsistent winding"),
            "{err}"
        );
        let fixed = repair_mesh(&p, None, &flipped).unwrap();
        assert_eq!(
            (fixed.triangles, fixed.repairs.flipped_faces),
            (t.clone(), 1)
        );
        let twice = vec![[0, 1, 2], [0, 2, 3], [2, 0, 1]];
        let err = check_mesh(&p, &twice).unwrap_err().to_string();
        assert!(
            err.contains("faces 1 and 3") && err.contains("duplicate"),
            "{err}"
        );
        let mut extra = p.clone();
        extra.push(DVec3::splat(7.0));
        let err = check_mesh(&extra, &t).unwrap_err().to_string();
        assert!(
            err.contains("(7, 7, 7)") && err.contains("isolated"),
            "{err}"
        );
        let kept = repair_mesh(&extra, None, &t).unwrap();
        assert_eq!(
            (kept.positions.len(), kept.repairs.isolated_vertices),
            (4, 1)
        );
        let degenerate = vec![[0, 1, 2], [0, 2, 2]];
        assert!(check_mesh(&p, &degenerate)
            .unwrap_err()
            .to_string()
            .contains("face 2 repeats"));
        let mut fan = p.clone();
        fan.push(DVec3::new(0.5, 0.5, 1.0));
        let fin = vec![[0, 1, 2], [0, 2, 3], [0, 2, 4]];
        for err in [
            check_mesh(&fan, &fin).unwrap_err(),
            repair_mesh(&fan, None, &fin).unwrap_err(),
        ] {
            assert!(
                err.to_string().contains("3 faces (1, 2, 3): non-manifold"),
                "{err}"
            );
        }
    }
}

//! Welding and stitching refined regions into one crack-free flat mesh. Every border vertex of
//! every region lies on one integer lattice ([`Lattice`]), so border vertices are welded by an
//! exact key; a border triangle whose side holds other regions' vertices (a finer neighbour's
//! points, several smaller neighbours' corners) becomes a fan through them ([`BorderLines`]
//! finds them), so no T-junction is left.

use super::{Partition, Terrain};
use glam::{DVec3, Vec2};
use std::collections::{BTreeSet, HashMap};

/// One region after subdivision, in the flat domain.
pub(super) struct RegionMesh {
    /// Vertex positions in the flat (u, v) domain (z = 0).
    pub uv: Vec<DVec3>,
    /// Triangles over them.
    pub triangles: Vec<[u32; 3]>,
    /// Boundary edges `[a, b]`, directed as their triangle runs.
    pub border: Vec<[u32; 2]>,
}

/// The regions welded and stitched, before displacement.
#[derive(Debug, Default)]
pub(super) struct FlatMesh {
    /// Every vertex's (u, v).
    pub uvs: Vec<Vec2>,
    /// Triangles over them.
    pub triangles: Vec<[u32; 3]>,
    /// Per triangle, its region.
    pub triangle_region: Vec<u32>,
}

/// A lattice point: integer (u, v) in units of the finest border segment.
type Key = (i64, i64);

/// The lattice every border vertex of every region lies on: a region of `w` leaves has cells of
/// `w / C` leaves and border points at `j / segments` of a cell, and `segments` divides
/// `finest` (both are powers of the same base), so `C * finest` units per leaf hold them all
/// exactly.
pub(super) struct Lattice {
    units: [i64; 2],
}

impl Lattice {
    /// The lattice of `terrain` cut by `partition`, `finest` border segments per base edge.
    pub fn new(terrain: &Terrain, partition: &Partition, finest: i64) -> Self {
        Self {
            units: [0, 1].map(|a| {
                (partition.leaves[a] as i64) * (terrain.cells_per_region[a] as i64) * finest
            }),
        }
    }

    fn key_of(&self, p: DVec3) -> Key {
        let [ux, uz] = self.units;
        (
            (p.x * ux as f64).round() as i64,
            (p.y * uz as f64).round() as i64,
        )
    }

    fn uv_of_key(&self, (kx, kz): Key) -> Vec2 {
        let [ux, uz] = self.units;
        Vec2::new(
            (kx as f64 / ux as f64) as f32,
            (kz as f64 / uz as f64) as f32,
        )
    }
}

/// Welds `regions` (border vertices by lattice key, interior vertices their region's alone) and
/// stitches every border triangle against the other regions' border vertices.
pub(super) fn stitch(regions: &[RegionMesh], lattice: &Lattice) -> FlatMesh {
    let mut out = FlatMesh::default();
    // All regions are welded first, so that a region can find its neighbours' border vertices.
    let mut welded: HashMap<Key, u32> = HashMap::new();
    let globals: Vec<Vec<u32>> = (regions.iter())
        .map(|region| weld(region, lattice, &mut out.uvs, &mut welded))
        .collect();
    let lines = BorderLines::new(welded.keys().copied());
    for (r, region) in regions.iter().enumerate() {
        // Per border segment of this region, the keys of its points: its start, then every
        // other region's border vertex on it (a finer neighbour's, a smaller neighbour's
        // corner), in order.
        let segment_points: HashMap<[u32; 2], Vec<Key>> = (region.border.iter())
            .map(|&[a, b]| {
                let ends = [a, b].map(|v| lattice.key_of(region.uv[v as usize]));
                ([a, b], lines.points_from(ends[0], ends[1]))
            })
            .collect();
        for tri in &region.triangles {
            let sides = Sides {
                region,
                global: &globals[r],
                segment_points: &segment_points,
                welded: &welded,
            };
            for t in sides.stitch_triangle(*tri, &mut out.uvs) {
                out.triangles.push(t);
                out.triangle_region.push(r as u32);
            }
        }
    }
    out
}

/// One region's vertices in the welded mesh, appending those it adds to `uvs`.
fn weld(
    region: &RegionMesh,
    lattice: &Lattice,
    uvs: &mut Vec<Vec2>,
    welded: &mut HashMap<Key, u32>,
) -> Vec<u32> {
    let mut on_border = vec![false; region.uv.len()];
    for &[a, b] in &region.border {
        on_border[a as usize] = true;
        on_border[b as usize] = true;
    }
    (region.uv.iter().zip(&on_border))
        .map(|(&p, &border)| {
            let mut push = |uv: Vec2| {
                uvs.push(uv);
                uvs.len() as u32 - 1
            };
            if border {
                let key = lattice.key_of(p);
                *welded
                    .entry(key)
                    .or_insert_with(|| push(lattice.uv_of_key(key)))
            } else {
                push(Vec2::new(p.x as f32, p.y as f32))
            }
        })
        .collect()
}

/// What stitching one region's triangles needs to see.
struct Sides<'a> {
    region: &'a RegionMesh,
    /// The region's vertex ids in the welded mesh.
    global: &'a [u32],
    segment_points: &'a HashMap<[u32; 2], Vec<Key>>,
    welded: &'a HashMap<Key, u32>,
}

impl Sides<'_> {
    /// The triangles that replace `tri`: itself when no side holds other points, a fan
    /// otherwise. A fan through a centroid appends that vertex to `uvs`.
    fn stitch_triangle(&self, tri: [u32; 3], uvs: &mut Vec<Vec2>) -> Vec<[u32; 3]> {
        // The triangle's outline, corner by corner, with inserted border points.
        let mut outline = Vec::with_capacity(3);
        let mut split_sides = Vec::new();
        for k in 0..3 {
            let (a, b) = (tri[k], tri[(k + 1) % 3]);
            match self.segment_points.get(&[a, b]) {
                Some(points) if points.len() > 1 => {
                    split_sides.push(k);
                    outline.extend(points.iter().map(|key| self.welded[key]));
                }
                _ => outline.push(self.global[a as usize]),
            }
        }
        let n = outline.len();
        match split_sides.as_slice() {
            [] => vec![tri.map(|v| self.global[v as usize])],
            // Points on one side: a fan from the opposite corner over the outline's pieces (the
            // two sides at the apex are the fan's own edges).
            [k] => {
                let apex = self.global[tri[(k + 2) % 3] as usize];
                (0..n)
                    .map(|i| (outline[i], outline[(i + 1) % n]))
                    .filter(|&(a, b)| a != apex && b != apex)
                    .map(|(a, b)| [a, b, apex])
                    .collect()
            }
            // Points on several sides (a one-triangle-wide region corner): a fan from the
            // centroid, which sees every outline point.
            _ => {
                let uv = &self.region.uv;
                let centre = tri.iter().map(|&v| uv[v as usize]).sum::<DVec3>() / 3.0;
                uvs.push(Vec2::new(centre.x as f32, centre.y as f32));
                let c = uvs.len() as u32 - 1;
                (0..n)
                    .map(|i| [outline[i], outline[(i + 1) % n], c])
                    .collect()
            }
        }
    }
}

/// Every welded border vertex, by the grid line it lies on: for finding the points that other
/// regions put on a border segment.
struct BorderLines {
    /// Per `kz`, the `kx` of the vertices on that line of constant v.
    along_u: HashMap<i64, BTreeSet<i64>>,
    /// Per `kx`, the `kz` of the vertices on that line of constant u.
    along_v: HashMap<i64, BTreeSet<i64>>,
}

impl BorderLines {
    fn new(keys: impl Iterator<Item = (i64, i64)>) -> Self {
        let mut lines = Self {
            along_u: HashMap::new(),
            along_v: HashMap::new(),
        };
        for (kx, kz) in keys {
            lines.along_u.entry(kz).or_default().insert(kx);
            lines.along_v.entry(kx).or_default().insert(kz);
        }
        lines
    }

    /// The points of the segment from `a` to `b` (on a line of constant u or v): `a`, then every
    /// border vertex strictly between them, in order from `a`; `b` is the next segment's.
    fn points_from(&self, a: (i64, i64), b: (i64, i64)) -> Vec<(i64, i64)> {
        // `along_u` keys a line by its kz and holds kx; `along_v` the other way round.
        let along_u = a.1 == b.1;
        debug_assert!(along_u || a.0 == b.0, "region borders run along u or v");
        let (line, at, from, to) = if along_u {
            (&self.along_u, a.1, a.0, b.0)
        } else {
            (&self.along_v, a.0, a.1, b.1)
        };
        let point = |along: i64| if along_u { (along, at) } else { (at, along) };
        let mut points = vec![a];
        if let Some(set) = line.get(&at) {
            let inner = set.range(from.min(to) + 1..from.max(to));
            if from < to {
                points.extend(inner.map(|&k| point(k)));
            } else {
                points.extend(inner.rev().map(|&k| point(k)));
            }
        }
        points
    }
}

#[cfg(test)]
mod tests {
    use super::BorderLines;

    #[test]
    fn a_segment_holds_the_border_vertices_strictly_between_its_ends_in_order() {
        // A coarse segment along u from (0, 3) to (6, 3), with a finer neighbour's points at
        // kx = 2 and 4 on it, one point off the segment (kx = 8) and one on another line.
        let lines = BorderLines::new([(0, 3), (2, 3), (4, 3), (6, 3), (8, 3), (2, 5)].into_iter());
        assert_eq!(lines.points_from((0, 3), (6, 3)), [(0, 3), (2, 3), (4, 3)]);
        // Run backwards, the points come from the other end.
        assert_eq!(lines.points_from((6, 3), (0, 3)), [(6, 3), (4, 3), (2, 3)]);
        // Along v, on a line that holds only the segment's own ends.
        let lines = BorderLines::new([(2, 3), (2, 5)].into_iter());
        assert_eq!(lines.points_from((2, 5), (2, 3)), [(2, 5)]);
    }
}

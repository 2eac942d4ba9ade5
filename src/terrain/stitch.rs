//! Welding and stitching refined regions into one crack-free flat mesh. Every border vertex of
//! every region lies on one integer lattice ([`Lattice`]), so border vertices are welded by an
//! exact key (or by their place on a side two regions share exactly: `border_ids`); a border
//! triangle whose side holds other regions' vertices (a finer neighbour's points, several
//! smaller neighbours' corners) becomes a fan through them (`border_lines` finds them), so no
//! T-junction is left.

use super::border_ids::{shared_sides, BorderIds, Side};
use super::border_lines::BorderLines;
use super::lattice::{LatticeRow, RowBorder, TriangleRun};
use super::region_mesh::RegionMesh;
use super::weld::{Key, KeyHashing, RegionFrame, Segment};
use super::{LeafRect, Partition, Terrain};
use glam::{DVec3, Vec2};
use std::collections::HashMap;

/// A terrain's regions refined, welded and stitched in the flat (u, v) domain, before
/// displacement.
#[derive(Debug, Default)]
pub struct FlatMesh {
    /// Every vertex's (u, v).
    pub uvs: Vec<Vec2>,
    /// Triangles over them.
    pub triangles: Vec<[u32; 3]>,
    /// Per triangle, its region.
    pub triangle_region: Vec<u32>,
}

/// The lattice every vertex of every region lies on: a region of `w` leaves has cells of
/// `w / C` leaves, border points at `j / segments` of a cell and an odd level's centroids at a
/// third of its finest cells; `segments` divides `finest` (both are powers of 3), so
/// `3 * C * finest` units per leaf hold them all exactly. Every vertex's (u, v) is computed from
/// its key, so a vertex has one (u, v) however it was made.
pub(super) struct Lattice {
    /// Units per leaf along u and v.
    per_leaf: [i64; 2],
    /// Units across the terrain along u and v.
    units: [i64; 2],
}

impl Lattice {
    /// The lattice of `terrain` cut by `partition`, `finest` border segments per base edge.
    pub fn new(terrain: &Terrain, partition: &Partition, finest: i64) -> Self {
        let per_leaf = [0, 1].map(|a| 3 * terrain.cells_per_region[a] as i64 * finest);
        Self {
            per_leaf,
            units: [0, 1].map(|a| partition.leaves[a] as i64 * per_leaf[a]),
        }
    }

    /// Units across the terrain along u and v: what scales a flat (u, v) to its key.
    pub fn units(&self) -> [i64; 2] {
        self.units
    }

    /// Where `rect`, cut into `cells` base cells, lies on the lattice.
    pub fn frame(&self, rect: &LeafRect, cells: [u32; 2]) -> RegionFrame {
        let size = rect.size();
        RegionFrame {
            origin: (
                rect.x0 as i64 * self.per_leaf[0],
                rect.z0 as i64 * self.per_leaf[1],
            ),
            cells,
            cell_units: [0, 1].map(|a| size[a] as i64 * self.per_leaf[a] / cells[a] as i64),
        }
    }

    fn uv_of_key(&self, (kx, kz): Key) -> Vec2 {
        Vec2::new(self.u_of(kx), self.v_of(kz))
    }

    /// The u of a key's `kx`.
    fn u_of(&self, kx: i64) -> f32 {
        (kx as f64 / self.units[0] as f64) as f32
    }

    /// The v of a key's `kz`.
    fn v_of(&self, kz: i64) -> f32 {
        (kz as f64 / self.units[1] as f64) as f32
    }
}

/// Welds `regions` (border vertices by lattice key, interior vertices their region's alone) and
/// stitches every border triangle of the emitted ones against the other regions' border
/// vertices. `ids[i]` is region `i`'s index in the partition (its triangles' region);
/// `emitted[i]` says whether its triangles are wanted: a tile emits its own regions and lists
/// its neighbours only for their border vertices, which is all stitching needs of them, so a
/// tile's triangles are the whole terrain's (`terrain::tile`). Only the vertices the emitted
/// triangles use are kept, in the order they were welded.
pub(super) fn stitch(
    regions: &[RegionMesh],
    ids: &[u32],
    emitted: &[bool],
    lattice: &Lattice,
) -> FlatMesh {
    let total = |f: fn(&RegionMesh) -> usize| {
        (regions.iter().zip(emitted))
            .filter(|(_, &e)| e)
            .map(|(r, _)| f(r))
            .sum::<usize>()
    };
    let mut out = FlatMesh {
        uvs: Vec::with_capacity(total(RegionMesh::vertex_count)),
        triangles: Vec::with_capacity(total(RegionMesh::triangle_count)),
        triangle_region: Vec::with_capacity(total(RegionMesh::triangle_count)),
    };
    // Each region's border segments, as vertex pairs and as their ends' keys: made once for
    // welding, the border lines and the splits.
    let borders: Vec<Vec<Segment>> = regions.iter().map(RegionMesh::border).collect();
    let ends: Vec<[Key; 2]> = borders.iter().flatten().map(|&(_, ends)| ends).collect();
    let lines = BorderLines::of_segments(&ends);
    let (shared, pairs) = shared_sides(regions, emitted, &borders, &lines);
    let mut side_ids: Vec<Vec<u32>> = vec![Vec::new(); pairs];
    // All regions are welded first, so that a region can find its neighbours' border vertices.
    // Every border vertex ends a segment of its region's border: sized once, not rehashed.
    let border_vertices = borders.iter().map(Vec::len).sum();
    let mut welded: HashMap<Key, u32, KeyHashing> =
        HashMap::with_capacity_and_hasher(border_vertices, KeyHashing::default());
    let mut welds: Vec<Option<Weld>> = Vec::with_capacity(regions.len());
    for (((region, border), &emitted), shared) in
        regions.iter().zip(&borders).zip(emitted).zip(&shared)
    {
        if emitted {
            let mut ids = BorderIds {
                welded: &mut welded,
                side_ids: &mut side_ids,
                shared: *shared,
            };
            welds.push(Some(weld(region, border, lattice, &mut out.uvs, &mut ids)));
        } else {
            weld_border(border, lattice, &mut out.uvs, &mut welded);
            welds.push(None);
        }
    }
    for (r, (((region, weld), border), &id)) in
        (regions.iter().zip(&welds).zip(&borders).zip(ids)).enumerate()
    {
        let Some(weld) = weld else { continue };
        // Per border segment of this region, the keys of its points: its start, then every
        // other region's border vertex on it (a finer neighbour's, a smaller neighbour's
        // corner), in order. Only segments that hold such points are kept.
        let split_segments = match shared[r] {
            // Every side shared: each holds only its own ends.
            [Some(_), Some(_), Some(_), Some(_)] => HashMap::default(),
            _ => lines.split_segments(border),
        };
        let sides = Sides {
            region,
            lattice,
            weld,
            split_segments: &split_segments,
            welded: &welded,
        };
        let global = weld.global.as_slice();
        // A region whose every side matches its neighbours' points (all of a uniform grid's)
        // has nothing to stitch: its border triangles are copied as the interior's are.
        let conforming = split_segments.is_empty();
        region.for_each_run(|run| match run {
            TriangleRun::One(tri, true) if !conforming => sides.stitch_triangle(tri, &mut out),
            TriangleRun::One(tri, _) => out.triangles.push(tri.map(|v| global[v as usize])),
            TriangleRun::Interior {
                pattern,
                per_repeat,
                count,
            } => {
                // Each vertex of the pattern walks a run of consecutive region vertices.
                let walk = |t: [u32; 3]| t.map(|v| &global[v as usize..][..count]);
                let [a, b, c] = walk(pattern[0]);
                if per_repeat == 1 {
                    let ids = a.iter().zip(b).zip(c);
                    out.triangles.extend(ids.map(|((&a, &b), &c)| [a, b, c]));
                } else {
                    let [d, e, f] = walk(pattern[1]);
                    let pick = |k: usize| match (k / 2, k % 2) {
                        (i, 0) => [a[i], b[i], c[i]],
                        (i, _) => [d[i], e[i], f[i]],
                    };
                    out.triangles.extend((0..2 * count).map(pick));
                }
            }
        });
        // Every triangle the region added, fans included, is the region's: one fill, not a
        // push per triangle.
        out.triangle_region.resize(out.triangles.len(), id);
    }
    if emitted.iter().all(|&e| e) {
        // Every vertex belongs to an emitted region's triangles.
        return out;
    }
    drop_unused_vertices(out)
}

/// Keeps the vertices that triangles use, in their order.
fn drop_unused_vertices(mut mesh: FlatMesh) -> FlatMesh {
    let mut used = vec![false; mesh.uvs.len()];
    mesh.triangles
        .iter()
        .flatten()
        .for_each(|&v| used[v as usize] = true);
    let mut new_id = vec![u32::MAX; mesh.uvs.len()];
    let mut uvs = Vec::with_capacity(mesh.uvs.len());
    for (v, uv) in mesh.uvs.iter().enumerate().filter(|&(v, _)| used[v]) {
        new_id[v] = uvs.len() as u32;
        uvs.push(*uv);
    }
    for t in &mut mesh.triangles {
        *t = t.map(|v| new_id[v as usize]);
    }
    mesh.uvs = uvs;
    mesh
}

/// One region's vertices in the welded mesh.
struct Weld {
    /// Per region vertex, its id in the welded mesh.
    global: Vec<u32>,
    /// Per region vertex, whether it lies on the region's border.
    on_border: Vec<bool>,
}

/// Welds one region's vertices (`border` its border segments), appending those it adds to
/// `uvs`.
fn weld(
    region: &RegionMesh,
    border: &[Segment],
    lattice: &Lattice,
    uvs: &mut Vec<Vec2>,
    ids: &mut BorderIds,
) -> Weld {
    let mut on_border = vec![false; region.vertex_count()];
    for &([a, b], _) in border {
        on_border[a as usize] = true;
        on_border[b as usize] = true;
    }
    let mut global = Vec::with_capacity(on_border.len());
    match region {
        RegionMesh::Lattice(l) => {
            // Interior vertices are copied a run at a time: no lookup, no branch per vertex.
            let interior = |global: &mut Vec<u32>, uvs: &mut Vec<Vec2>, row: &LatticeRow| {
                let (first, v) = (uvs.len() as u32, row.v);
                uvs.extend(row.columns.iter().map(|&(_, u)| Vec2::new(u, v)));
                global.extend(first..uvs.len() as u32);
            };
            // Rows of nodes so far: the first is the bottom side, the last the top.
            let mut node_row = 0;
            l.for_each_row(
                |kx| lattice.u_of(kx),
                |kz| lattice.v_of(kz),
                |row| {
                    let mut place = |global: &mut Vec<u32>, uvs: &mut Vec<Vec2>, kx, u, on| {
                        global.push(ids.place(uvs, (kx, row.kz), Vec2::new(u, row.v), on));
                    };
                    match row.border {
                        RowBorder::None => interior(&mut global, uvs, row),
                        RowBorder::All => {
                            let side = if node_row == 0 {
                                Side::Bottom
                            } else {
                                Side::Top
                            };
                            let last = row.columns.len() - 1;
                            for (c, &(kx, u)) in row.columns.iter().enumerate() {
                                let inside = c > 0 && c < last;
                                place(&mut global, uvs, kx, u, inside.then(|| (side, c - 1)));
                            }
                        }
                        RowBorder::Ends => {
                            let [(kx0, u0), middle @ .., (kx1, u1)] = row.columns else {
                                unreachable!("a lattice row has at least two nodes")
                            };
                            let inside = node_row - 1;
                            place(&mut global, uvs, *kx0, *u0, Some((Side::Left, inside)));
                            interior(
                                &mut global,
                                uvs,
                                &LatticeRow {
                                    columns: middle,
                                    ..*row
                                },
                            );
                            place(&mut global, uvs, *kx1, *u1, Some((Side::Right, inside)));
                        }
                    }
                    if row.border != RowBorder::None {
                        node_row += 1;
                    }
                },
            );
        }
        RegionMesh::Listed(l) => {
            for (v, &key) in l.keys.iter().enumerate() {
                let uv = match &l.off_lattice {
                    Some(uv) if !on_border[v] => Vec2::new(uv[v].x as f32, uv[v].y as f32),
                    _ => lattice.uv_of_key(key),
                };
                if on_border[v] {
                    global.push(ids.place(uvs, key, uv, None));
                } else {
                    uvs.push(uv);
                    global.push(uvs.len() as u32 - 1);
                }
            }
        }
    }
    Weld { global, on_border }
}

/// Welds a neighbour's border vertices only: the points a tile's own border triangles may need.
fn weld_border(
    border: &[Segment],
    lattice: &Lattice,
    uvs: &mut Vec<Vec2>,
    welded: &mut HashMap<Key, u32, KeyHashing>,
) {
    for &(_, ends) in border {
        for key in ends {
            welded.entry(key).or_insert_with(|| {
                uvs.push(lattice.uv_of_key(key));
                uvs.len() as u32 - 1
            });
        }
    }
}

/// What stitching one region's triangles needs to see.
struct Sides<'a> {
    region: &'a RegionMesh,
    lattice: &'a Lattice,
    weld: &'a Weld,
    /// The region's border segments that other regions' vertices split.
    split_segments: &'a HashMap<[u32; 2], Vec<Key>, KeyHashing>,
    welded: &'a HashMap<Key, u32, KeyHashing>,
}

impl Sides<'_> {
    /// The points that split side `k` of `tri`, when it is a border segment that holds any.
    fn split(&self, tri: [u32; 3], k: usize) -> Option<&Vec<Key>> {
        let (a, b) = (tri[k], tri[(k + 1) % 3]);
        let on_border = &self.weld.on_border;
        if on_border[a as usize] && on_border[b as usize] {
            self.split_segments.get(&[a, b])
        } else {
            None
        }
    }

    /// Appends to `out` the triangles that replace `tri`: itself when no side holds other
    /// points, a fan otherwise. A fan through a centroid appends that vertex. Kept out of line:
    /// the interior triangles' loop around it stays small enough to inline.
    #[inline(never)]
    fn stitch_triangle(&self, tri: [u32; 3], out: &mut FlatMesh) {
        let global = &self.weld.global;
        let splits = [0, 1, 2].map(|k| self.split(tri, k));
        let mut push = |t: [u32; 3]| out.triangles.push(t);
        if splits.iter().all(Option::is_none) {
            push(tri.map(|v| global[v as usize]));
            return;
        }
        // The triangle's outline, corner by corner, with inserted border points.
        let mut outline = Vec::with_capacity(6);
        for (k, split) in splits.iter().enumerate() {
            match split {
                Some(points) => outline.extend(points.iter().map(|key| self.welded[key])),
                None => outline.push(global[tri[k] as usize]),
            }
        }
        let n = outline.len();
        let split_sides: Vec<usize> = (0..3).filter(|&k| splits[k].is_some()).collect();
        match split_sides.as_slice() {
            // Points on one side: a fan from the opposite corner over the outline's pieces (the
            // two sides at the apex are the fan's own edges).
            [k] => {
                let apex = global[tri[(k + 2) % 3] as usize];
                (0..n)
                    .map(|i| (outline[i], outline[(i + 1) % n]))
                    .filter(|&(a, b)| a != apex && b != apex)
                    .for_each(|(a, b)| push([a, b, apex]));
            }
            // Points on several sides (a one-triangle-wide region corner): a fan from the
            // centroid, which sees every outline point.
            _ => {
                let centre = match self.region.off_lattice() {
                    Some(uv) => tri.iter().map(|&v| uv[v as usize]).sum::<DVec3>() / 3.0,
                    None => {
                        let keys = tri.map(|v| self.region.key(v));
                        let [kx, kz] = [|k: &Key| k.0, |k: &Key| k.1]
                            .map(|f| keys.iter().map(f).sum::<i64>() as f64);
                        let [ux, uz] = self.lattice.units.map(|u| 3.0 * u as f64);
                        DVec3::new(kx / ux, kz / uz, 0.0)
                    }
                };
                out.uvs.push(Vec2::new(centre.x as f32, centre.y as f32));
                let c = out.uvs.len() as u32 - 1;
                for i in 0..n {
                    push([outline[i], outline[(i + 1) % n], c]);
                }
            }
        }
    }
}

//! Welding and stitching refined regions into one crack-free flat mesh. Every border vertex of
//! every region lies on one integer lattice ([`Lattice`]), so border vertices are welded by an
//! exact key; a border triangle whose side holds other regions' vertices (a finer neighbour's
//! points, several smaller neighbours' corners) becomes a fan through them ([`BorderLines`]
//! finds them), so no T-junction is left.

use super::lattice::{LatticeRegion, LatticeRow, RowBorder, TriangleRun};
use super::weld::{Key, ListedRegion, RegionFrame, Segment};
use super::{LeafRect, Partition, Terrain};
use glam::{DVec3, Vec2};
use std::collections::HashMap;

/// One region after subdivision, in the flat domain.
pub(super) enum RegionMesh {
    /// Native sqrt(3): known by formula.
    Lattice(LatticeRegion),
    /// Made by a scheme's steps.
    Listed(ListedRegion),
}

impl RegionMesh {
    fn vertex_count(&self) -> usize {
        match self {
            Self::Lattice(l) => l.vertex_count(),
            Self::Listed(l) => l.keys.len(),
        }
    }

    fn triangle_count(&self) -> usize {
        match self {
            Self::Lattice(l) => l.triangle_count(),
            Self::Listed(l) => l.triangles.len(),
        }
    }

    fn key(&self, v: u32) -> Key {
        match self {
            Self::Lattice(l) => l.key(v),
            Self::Listed(l) => l.keys[v as usize],
        }
    }

    /// The border segments with their ends' keys.
    fn border(&self) -> Vec<Segment> {
        match self {
            Self::Lattice(l) => l.border(),
            Self::Listed(l) => (l.border.iter())
                .map(|&e| (e, e.map(|v| l.keys[v as usize])))
                .collect(),
        }
    }

    fn off_lattice(&self) -> Option<&[DVec3]> {
        match self {
            Self::Lattice(_) => None,
            Self::Listed(l) => l.off_lattice.as_deref(),
        }
    }

    /// Calls `f` with every triangle, in runs ([`TriangleRun`]).
    fn for_each_run(&self, mut f: impl FnMut(TriangleRun)) {
        match self {
            Self::Lattice(l) => l.for_each_run(f),
            Self::Listed(l) => (l.triangles.iter()).for_each(|&t| f(TriangleRun::One(t, true))),
        }
    }
}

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
    // All regions are welded first, so that a region can find its neighbours' border vertices.
    // Every border vertex ends a segment of its region's border: sized once, not rehashed.
    let border_vertices = borders.iter().map(Vec::len).sum();
    let mut welded: HashMap<Key, u32, KeyHashing> =
        HashMap::with_capacity_and_hasher(border_vertices, KeyHashing::default());
    let welds: Vec<Option<Weld>> = (regions.iter().zip(&borders).zip(emitted))
        .map(|((region, border), &emitted)| {
            if emitted {
                Some(weld(region, border, lattice, &mut out.uvs, &mut welded))
            } else {
                weld_border(border, lattice, &mut out.uvs, &mut welded);
                None
            }
        })
        .collect();
    let ends: Vec<[Key; 2]> = borders.iter().flatten().map(|&(_, ends)| ends).collect();
    let lines = BorderLines::of_segments(&ends);
    for (((region, weld), border), &id) in regions.iter().zip(&welds).zip(&borders).zip(ids) {
        let Some(weld) = weld else { continue };
        // Per border segment of this region, the keys of its points: its start, then every
        // other region's border vertex on it (a finer neighbour's, a smaller neighbour's
        // corner), in order. Only segments that hold such points are kept.
        let split_segments = lines.split_segments(border);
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
    welded: &mut HashMap<Key, u32, KeyHashing>,
) -> Weld {
    let mut on_border = vec![false; region.vertex_count()];
    for &([a, b], _) in border {
        on_border[a as usize] = true;
        on_border[b as usize] = true;
    }
    let mut global = Vec::with_capacity(on_border.len());
    // A vertex on the border at `key` and `uv`: welded.
    let mut place_border = |global: &mut Vec<u32>, uvs: &mut Vec<Vec2>, key: Key, uv: Vec2| {
        let id = *welded.entry(key).or_insert_with(|| {
            uvs.push(uv);
            uvs.len() as u32 - 1
        });
        global.push(id);
    };
    match region {
        RegionMesh::Lattice(l) => {
            // Interior vertices are copied a run at a time: no lookup, no branch per vertex.
            let interior = |global: &mut Vec<u32>, uvs: &mut Vec<Vec2>, row: &LatticeRow| {
                let (first, v) = (uvs.len() as u32, row.v);
                uvs.extend(row.columns.iter().map(|&(_, u)| Vec2::new(u, v)));
                global.extend(first..uvs.len() as u32);
            };
            l.for_each_row(
                |kx| lattice.u_of(kx),
                |kz| lattice.v_of(kz),
                |row| match row.border {
                    RowBorder::None => interior(&mut global, uvs, row),
                    RowBorder::All => (row.columns.iter()).for_each(|&(kx, u)| {
                        place_border(&mut global, uvs, (kx, row.kz), Vec2::new(u, row.v))
                    }),
                    RowBorder::Ends => {
                        let [(kx0, u0), middle @ .., (kx1, u1)] = row.columns else {
                            unreachable!("a lattice row has at least two nodes")
                        };
                        place_border(&mut global, uvs, (*kx0, row.kz), Vec2::new(*u0, row.v));
                        interior(
                            &mut global,
                            uvs,
                            &LatticeRow {
                                columns: middle,
                                ..*row
                            },
                        );
                        place_border(&mut global, uvs, (*kx1, row.kz), Vec2::new(*u1, row.v));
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
                    place_border(&mut global, uvs, key, uv);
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

/// Every border segment's ends, by the grid line they lie on: for finding the points that other
/// regions put on a border segment. A vertex is listed on the lines of its own segments only,
/// which is enough: a point strictly inside another region's segment lies on a segment of its
/// own along the same line (a partition's regions do not overlap).
#[derive(Default)]
struct BorderLines {
    /// Per `kz`, the sorted `kx` of the segment ends on that line of constant v.
    along_u: HashMap<i64, Vec<i64>, KeyHashing>,
    /// Per `kx`, the sorted `kz` of the segment ends on that line of constant u.
    along_v: HashMap<i64, Vec<i64>, KeyHashing>,
}

impl BorderLines {
    /// The lines of `segments` (every border segment of every region), each `[a, b]`.
    fn of_segments(segments: &[[Key; 2]]) -> Self {
        let mut lines = Self::default();
        for run in segments.chunk_by(|p, q| line_of(*p) == line_of(*q)) {
            let (along_u, at) = line_of(run[0]);
            let (lines, along): (_, fn(&Key) -> i64) = match along_u {
                true => (&mut lines.along_u, |k| k.0),
                false => (&mut lines.along_v, |k| k.1),
            };
            let line = lines.entry(at).or_default();
            let start = line.len();
            line.extend(run.iter().flatten().map(along));
            // A run (a region's side: every inner point twice) is sorted and deduplicated on
            // its own, so a line is left as a few ascending runs, which a stable sort merges
            // rather than sorting every point again.
            line[start..].sort_unstable();
            let kept = start + dedup_sorted(&mut line[start..]);
            line.truncate(kept);
        }
        for line in lines.along_u.values_mut().chain(lines.along_v.values_mut()) {
            line.sort();
            line.dedup();
        }
        lines
    }

    /// Per segment of one region's `border` that other regions' border vertices split, its
    /// points ([`Self::points_from`]). Consecutive segments on one line (a lattice region's
    /// side) are first checked together: when the line holds nothing in their span but their
    /// own ends, none of them is split, found with two searches for the side
    /// instead of two per segment.
    fn split_segments(&self, border: &[Segment]) -> HashMap<[u32; 2], Vec<Key>, KeyHashing> {
        let mut split = HashMap::default();
        for run in border.chunk_by(|(_, p), (_, q)| line_of(*p) == line_of(*q)) {
            if self.holds_only_its_ends(run) {
                continue;
            }
            let points = run
                .iter()
                .filter_map(|&(edge, [a, b])| Some((edge, self.points_from(a, b)?)));
            split.extend(points);
        }
        split
    }

    /// Whether the line of `run` (segments on one line) holds no point in the run's span but
    /// the run's own ends: then no segment of the run has a point strictly inside. A region's
    /// border segments do not overlap, so `n` of them in `k` chains have `n + k` ends, all on
    /// the line: `n + 1` points in the span means one chain and nothing else.
    fn holds_only_its_ends(&self, run: &[Segment]) -> bool {
        let (along_u, at) = line_of(run[0].1);
        let along = |k: Key| if along_u { k.0 } else { k.1 };
        let ends = || run.iter().flat_map(|&(_, ends)| ends.map(along));
        let (Some(lo), Some(hi)) = (ends().min(), ends().max()) else {
            return true;
        };
        let lines = if along_u {
            &self.along_u
        } else {
            &self.along_v
        };
        let Some(line) = lines.get(&at) else {
            return false;
        };
        let inside = line.partition_point(|&k| k <= hi) - line.partition_point(|&k| k < lo);
        inside == run.len() + 1
    }

    /// The points of the segment from `a` to `b` (on a line of constant u or v): `a`, then every
    /// border vertex strictly between them, in order from `a`; `b` is the next segment's. None
    /// when nothing lies between them (most segments: nothing to allocate for them).
    fn points_from(&self, a: Key, b: Key) -> Option<Vec<Key>> {
        // `along_u` keys a line by its kz and holds kx; `along_v` the other way round.
        let along_u = a.1 == b.1;
        debug_assert!(along_u || a.0 == b.0, "region borders run along u or v");
        let (lines, at, from, to) = if along_u {
            (&self.along_u, a.1, a.0, b.0)
        } else {
            (&self.along_v, a.0, a.1, b.1)
        };
        let point = |along: i64| if along_u { (along, at) } else { (at, along) };
        let line = lines.get(&at)?;
        let (lo, hi) = (from.min(to), from.max(to));
        let inner = &line[line.partition_point(|&k| k <= lo)..line.partition_point(|&k| k < hi)];
        if inner.is_empty() {
            return None;
        }
        let mut points = Vec::with_capacity(inner.len() + 1);
        points.push(a);
        if from < to {
            points.extend(inner.iter().map(|&k| point(k)));
        } else {
            points.extend(inner.iter().rev().map(|&k| point(k)));
        }
        Some(points)
    }
}

/// The line a border segment lies on: along u (constant v, keyed by its `kz`) or along v
/// (constant u, keyed by its `kx`).
fn line_of([a, b]: [Key; 2]) -> (bool, i64) {
    if a.1 == b.1 {
        (true, a.1)
    } else {
        (false, a.0)
    }
}

/// Moves the distinct values of sorted `values` to its front; how many there are.
fn dedup_sorted(values: &mut [i64]) -> usize {
    let mut kept = 0;
    for i in 0..values.len() {
        if kept == 0 || values[i] != values[kept - 1] {
            values[kept] = values[i];
            kept += 1;
        }
    }
    kept
}

/// Hashing for lattice keys and vertex pairs: a multiply-rotate mix (the keys are not chosen by
/// an adversary, so std's SipHash, built against hash flooding, only cost time: it was a large
/// part of welding under `perf`). Deterministic, like everything else in a bake.
type KeyHashing = std::hash::BuildHasherDefault<KeyHasher>;

#[derive(Default)]
struct KeyHasher(u64);

impl std::hash::Hasher for KeyHasher {
    fn write(&mut self, bytes: &[u8]) {
        for chunk in bytes.chunks(8) {
            let mut word = [0u8; 8];
            word[..chunk.len()].copy_from_slice(chunk);
            self.write_u64(u64::from_le_bytes(word));
        }
    }

    fn write_u64(&mut self, n: u64) {
        self.0 = (self.0.rotate_left(26) ^ n).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    }

    fn write_i64(&mut self, n: i64) {
        self.write_u64(n as u64);
    }

    fn write_u32(&mut self, n: u32) {
        self.write_u64(u64::from(n));
    }

    fn write_usize(&mut self, n: usize) {
        self.write_u64(n as u64);
    }

    fn finish(&self) -> u64 {
        // The high bits are the best mixed; hashbrown takes its control bits from the top.
        self.0 ^ (self.0 >> 29)
    }
}

#[cfg(test)]
mod tests {
    use super::{BorderLines, Segment};

    #[test]
    fn only_the_segments_another_region_splits_are_listed() {
        // Region A's top side along v = 0 from u = 0 to 6 in segments of 2, directed right to
        // left as a lattice region's bottom side runs; then its right side (u = 6). Beyond
        // A's top, region B has the same points on [0, 4] and region C halves A's last
        // segment (a point at 5).
        let a: Vec<Segment> = vec![
            ([1, 0], [(2, 0), (0, 0)]),
            ([2, 1], [(4, 0), (2, 0)]),
            ([3, 2], [(6, 0), (4, 0)]),
            ([3, 4], [(6, 0), (6, 2)]),
        ];
        let others = [
            [(0, 0), (2, 0)],
            [(2, 0), (4, 0)],
            [(4, 0), (5, 0)],
            [(5, 0), (6, 0)],
        ];
        let ends: Vec<_> = a.iter().map(|s| s.1).chain(others).collect();
        let lines = BorderLines::of_segments(&ends);
        let split = lines.split_segments(&a);
        assert_eq!(split.len(), 1, "{split:?}");
        assert_eq!(split[&[3, 2]], vec![(6, 0), (5, 0)]);
        // Without C, A's side holds only its own ends: nothing is split.
        let lines = BorderLines::of_segments(&ends[..6]);
        assert!(lines.split_segments(&a).is_empty());
        // Segments with a gap (2 to 4, where B's point 3 lies) hold more ends than one chain:
        // looked at one by one, neither holds the point.
        let gap: Vec<Segment> = vec![([1, 0], [(2, 0), (0, 0)]), ([3, 2], [(6, 0), (4, 0)])];
        let ends: Vec<_> = (gap.iter().map(|s| s.1))
            .chain([[(2, 0), (3, 0)], [(3, 0), (4, 0)]])
            .collect();
        let lines = BorderLines::of_segments(&ends);
        assert!(lines.split_segments(&gap).is_empty());
    }

    #[test]
    fn a_segment_holds_the_border_vertices_strictly_between_its_ends_in_order() {
        // A coarse segment along u from (0, 3) to (6, 3), with a finer neighbour's segments
        // ending at kx = 2 and 4 on it, one point off the segment (kx = 8) and a segment on
        // another line.
        let lines = BorderLines::of_segments(&[
            [(0, 3), (6, 3)],
            [(0, 3), (2, 3)],
            [(2, 3), (4, 3)],
            [(4, 3), (6, 3)],
            [(6, 3), (8, 3)],
            [(2, 5), (4, 5)],
        ]);
        assert_eq!(
            lines.points_from((0, 3), (6, 3)),
            Some(vec![(0, 3), (2, 3), (4, 3)])
        );
        // Run backwards, the points come from the other end.
        assert_eq!(
            lines.points_from((6, 3), (0, 3)),
            Some(vec![(6, 3), (4, 3), (2, 3)])
        );
        // Along v, on a line that holds only the segment's own ends: nothing splits it.
        let lines = BorderLines::of_segments(&[[(2, 3), (2, 5)], [(2, 5), (4, 5)]]);
        assert_eq!(lines.points_from((2, 5), (2, 3)), None);
        // A line nobody's segment lies on.
        assert_eq!(lines.points_from((7, 1), (7, 3)), None);
    }
}

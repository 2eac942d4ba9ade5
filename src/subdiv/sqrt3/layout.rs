//! Where one sqrt(3) step puts what it makes: the number of every new vertex and the index of
//! every new triangle, as functions of the old faces and edges. The step (which writes the new
//! mesh) and the carried edge table (which says how its triangles meet) both read them here, so
//! the two cannot disagree.

use crate::mesh::EdgeTable;

/// Where each item's outputs start: a fixed stride, or a prefix sum of per-item counts (one
/// more entry than items, the last being the total).
pub(super) enum Offsets {
    Stride(u32),
    Prefix(Vec<u32>),
}

impl Offsets {
    pub(super) fn prefix(counts: impl ExactSizeIterator<Item = u32>) -> Self {
        let mut starts = Vec::with_capacity(counts.len() + 1);
        let mut sum = 0;
        starts.push(0);
        for c in counts {
            sum += c;
            starts.push(sum);
        }
        Self::Prefix(starts)
    }

    /// Where item `i`'s outputs start (for `i` = the item count: the total).
    pub(super) fn at(&self, i: usize) -> u32 {
        match self {
            Self::Stride(s) => s * i as u32,
            Self::Prefix(starts) => starts[i],
        }
    }
}

/// Boundary trisection on an odd step: the faces with a boundary edge get two points on it
/// instead of a centroid.
struct Trisection {
    /// Per old face, the local index of its boundary edge, or `NONE`.
    boundary_side: Vec<u8>,
    /// Per old face, its centroid's vertex number (unused for trisected faces).
    centroid: Vec<u32>,
    /// Per old edge, the first of its two trisection points (unused for interior edges).
    first_point: Vec<u32>,
}

const NONE: u8 = u8::MAX;

/// One step's numbering. New vertices: the old ones, then one centroid per non-trisected face
/// (in face order), then two points per trisected boundary edge (in edge order). New triangles:
/// per old edge in edge order, the two of its flip (interior) or one (boundary).
pub(super) struct Layout<'a> {
    pub(super) edges: &'a EdgeTable,
    pub(super) triangles: &'a [[u32; 3]],
    pub(super) old_vertices: u32,
    pub(super) vertices: u32,
    /// Old boundary edges.
    pub(super) boundary_edges: u32,
    trisection: Option<Trisection>,
    /// Per old edge, its first new triangle.
    pub(super) triangle_start: Offsets,
}

impl<'a> Layout<'a> {
    /// The numbering of a step over `triangles` (with `old_vertices` vertices); `odd` steps
    /// trisect the boundary.
    pub(super) fn new(
        edges: &'a EdgeTable,
        triangles: &'a [[u32; 3]],
        old_vertices: u32,
        odd: bool,
    ) -> Self {
        let boundary = (0..edges.ends.len() as u32)
            .filter(|&e| edges.is_boundary(e))
            .count() as u32;
        let triangle_start = if boundary > 0 {
            Offsets::prefix((0..edges.ends.len()).map(|e| 2 - edges.is_boundary(e as u32) as u32))
        } else {
            Offsets::Stride(2)
        };
        let faces = triangles.len() as u32;
        let (trisection, vertices) = if odd && boundary > 0 {
            // Each boundary edge's face loses its centroid and the edge gains two points.
            let vertices = old_vertices + faces + boundary;
            (Some(Trisection::new(edges, old_vertices)), vertices)
        } else {
            (None, old_vertices + faces)
        };
        Self {
            edges,
            triangles,
            old_vertices,
            vertices,
            boundary_edges: boundary,
            trisection,
            triangle_start,
        }
    }

    /// Whether this step trisects boundary edges (an odd step on a mesh with a boundary).
    pub(super) fn trisects(&self) -> bool {
        self.trisection.is_some()
    }

    /// The local index of face `f`'s trisected boundary edge, if it has one this step.
    pub(super) fn trisected_side(&self, f: usize) -> Option<usize> {
        let side = self.trisection.as_ref()?.boundary_side[f];
        (side != NONE).then_some(side as usize)
    }

    /// Face `f`'s centroid, unless the face is trisected.
    pub(super) fn centroid(&self, f: usize) -> Option<u32> {
        match &self.trisection {
            None => Some(self.old_vertices + f as u32),
            Some(t) => (t.boundary_side[f] == NONE).then(|| t.centroid[f]),
        }
    }

    /// The first of boundary edge `e`'s two trisection points (the one nearer `ends[e][0]`).
    pub(super) fn first_point(&self, e: usize) -> u32 {
        self.trisection
            .as_ref()
            .expect("an odd step with a boundary")
            .first_point[e]
    }

    /// The vertex of face f's sub-triangles beside its edge k: its centroid, or for a trisected
    /// face the trisection point next to that edge.
    pub(super) fn apex(&self, f: usize, k: usize) -> u32 {
        match self.trisected_side(f) {
            None => self.centroid(f).expect("a face that is not trisected"),
            Some(kb) => {
                let first = self.first_point(self.edges.face_edges[f][kb] as usize);
                if k == (kb + 1) % 3 {
                    first + 1
                } else {
                    first
                }
            }
        }
    }

    /// Old edge `e`'s new triangles: `[a, apex of g, apex of f]` and `[b, apex of f, apex of g]`
    /// for an interior edge a -> b of f (b -> a of g); `[p1, p2, x]` for a trisected boundary
    /// edge (its points and the face's third corner); `[a, b, centroid]` for another.
    pub(super) fn new_triangles(&self, e: usize) -> [Option<[u32; 3]>; 2] {
        let [a, b] = self.edges.ends[e];
        let [f, g] = self.edges.faces[e].map(|f| f as usize);
        let [kf, kg] = self.edges.corners[e].map(usize::from);
        if !self.edges.is_boundary(e as u32) {
            let (cf, cg) = (self.apex(f, kf), self.apex(g, kg));
            [Some([a, cg, cf]), Some([b, cf, cg])]
        } else if self.trisected_side(f).is_some() {
            let first = self.first_point(e);
            [
                Some([first, first + 1, self.triangles[f][(kf + 2) % 3]]),
                None,
            ]
        } else {
            [Some([a, b, self.apex(f, kf)]), None]
        }
    }

    /// Of face f's edge k (corner k to k + 1), the new triangle holding corner k and the half-edge
    /// in it from the apex to corner k (`3 * triangle + local`): local 2 of every new triangle.
    pub(super) fn left_half(&self, f: usize, k: usize) -> u32 {
        let e = self.edges.face_edges[f][k] as usize;
        let first = self.triangle_start.at(e);
        let second = !self.edges.is_boundary(e as u32) && self.edges.faces[e][0] as usize != f;
        3 * (first + second as u32) + 2
    }

    /// Of face f's edge k, the new triangle holding corner k + 1 and the half-edge in it from
    /// corner k + 1 to the apex: local 0 of a flip triangle, local 1 of `[a, b, centroid]`.
    pub(super) fn right_half(&self, f: usize, k: usize) -> u32 {
        let e = self.edges.face_edges[f][k] as usize;
        let first = self.triangle_start.at(e);
        if self.edges.is_boundary(e as u32) {
            3 * first + 1
        } else {
            let second = self.edges.faces[e][0] as usize == f;
            3 * (first + second as u32)
        }
    }
}

impl Trisection {
    fn new(edges: &EdgeTable, old_vertices: u32) -> Self {
        // Each call starts at an even step, after which every face has at most one boundary
        // edge: an even step gives each boundary edge the triangle (a, b, centroid), whose
        // other edges are interior, and an odd step gives it (p1, p2, x), likewise.
        let boundary_side: Vec<u8> = edges
            .face_edges
            .iter()
            .map(|fe| {
                let mut sides = (0..3u8).filter(|&k| edges.is_boundary(fe[k as usize]));
                let side = sides.next().unwrap_or(NONE);
                debug_assert!(
                    sides.next().is_none(),
                    "two boundary edges after an even step"
                );
                side
            })
            .collect();
        let mut next = old_vertices;
        let centroid = boundary_side
            .iter()
            .map(|&side| {
                let c = next;
                next += (side == NONE) as u32;
                c
            })
            .collect();
        let first_point = (0..edges.ends.len() as u32)
            .map(|e| {
                let p = next;
                next += 2 * edges.is_boundary(e) as u32;
                p
            })
            .collect();
        Self {
            boundary_side,
            centroid,
            first_point,
        }
    }
}

//! A greedy TIN of a terrain: Garland and Heckbert's insertion (1995, "Fast polygonal
//! approximation of terrains and height fields"), as Fogleman's hmm, Mapbox's Delatin and their
//! Python binding pydelatin build it, and as terrain tools for Cesium and Mapbox tiles do. The
//! point of largest vertical error is inserted into a Delaunay triangulation of the grid until
//! no grid point lies farther from the mesh than the tolerance. It knows nothing of the view:
//! error-bounded everywhere, the peer a terrain user would pick instead of a plan
//! (`plan.subdivision.mesher: tin`, and `compare --peers tin`).

/// A greedy TIN over a `width x height` grid of heights, refined until its error is within a
/// tolerance ([`GreedyTin::refine_to`]); with weights, until every point's error times its
/// weight is (a tolerance per point: the view-dependent TIN, weight 1 / tolerance).
#[derive(Debug, Clone)]
pub struct GreedyTin<'a> {
    heights: &'a [f32],
    /// Per grid point, what its vertical error is multiplied by; `None`: 1.
    weights: Option<&'a [f32]>,
    width: usize,
    /// Vertices, as grid points (x, y).
    points: Vec<[i64; 2]>,
    /// Three vertex indices per triangle, wound as [`orient`] counts positive.
    corners: Vec<u32>,
    /// Per half-edge (3 per triangle), the opposite half-edge; `NONE` on the grid's border.
    opposite: Vec<u32>,
    /// Per triangle, its grid point of largest error.
    candidate: Vec<[i64; 2]>,
    queue: Queue,
    /// Triangles made since the last rasterization.
    pending: Vec<u32>,
}

const NONE: u32 = u32::MAX;

impl<'a> GreedyTin<'a> {
    /// The two triangles over the grid's corners (`heights` row-major, `width` per row, at
    /// least 2 x 2; every height finite).
    pub fn new(heights: &'a [f32], width: usize, height: usize) -> Self {
        Self::start(heights, None, width, height)
    }

    /// [`GreedyTin::new`] with every grid point's error multiplied by its weight (finite, at
    /// least 0; 0: any error): the error [`GreedyTin::refine_to`] bounds.
    pub fn weighted(heights: &'a [f32], weights: &'a [f32], width: usize, height: usize) -> Self {
        assert_eq!(weights.len(), heights.len(), "one weight per height");
        Self::start(heights, Some(weights), width, height)
    }

    fn start(heights: &'a [f32], weights: Option<&'a [f32]>, width: usize, height: usize) -> Self {
        assert!(width >= 2 && height >= 2 && heights.len() == width * height);
        let mut tin = Self {
            heights,
            weights,
            width,
            points: Vec::new(),
            corners: Vec::new(),
            opposite: Vec::new(),
            candidate: Vec::new(),
            queue: Queue::default(),
            pending: Vec::new(),
        };
        let (x1, y1) = (width as i64 - 1, height as i64 - 1);
        let p0 = tin.add_point([0, 0]);
        let p1 = tin.add_point([x1, 0]);
        let p2 = tin.add_point([0, y1]);
        let p3 = tin.add_point([x1, y1]);
        let t0 = tin.add_triangle([p3, p0, p2], [NONE; 3], None);
        tin.add_triangle([p0, p3, p1], [t0, NONE, NONE], None);
        tin.flush();
        tin
    }

    /// Inserts `points` (grid points on the grid's border, none a corner, none twice), in order,
    /// splitting the border edges they lie on: a side shared with a neighbouring block is fixed
    /// first, the same way on both. Give those points weight 0, so that nothing is inserted on
    /// the side again.
    pub fn insert_border(&mut self, points: &[[i64; 2]]) {
        for &p in points {
            let on = |e: usize| {
                let [a, b] =
                    [e, e - e % 3 + (e + 1) % 3].map(|i| self.points[self.corners[i] as usize]);
                let between = (p[0] - a[0]) * (p[0] - b[0]) + (p[1] - a[1]) * (p[1] - b[1]) < 0;
                self.opposite[e] == NONE && orient(a, b, p) == 0 && between
            };
            let e = (0..self.opposite.len())
                .find(|&e| on(e))
                .unwrap_or_else(|| panic!("{p:?} lies on no border edge"));
            self.remove(e as u32 / 3);
            let pn = self.add_point(p);
            self.split_edge(pn, e as u32);
        }
        self.flush();
    }

    /// Inserts points until no grid point is farther than `tolerance` (height units) from the
    /// mesh vertically, or every grid point is a vertex.
    pub fn refine_to(&mut self, tolerance: f64) {
        while self.max_error() > tolerance {
            self.step();
            self.flush();
        }
    }

    /// The largest vertical distance of a grid point from the mesh.
    pub fn max_error(&self) -> f64 {
        self.queue.top_error()
    }

    /// The vertices (grid points `[x, y]`).
    pub fn points(&self) -> &[[i64; 2]] {
        &self.points
    }

    /// The triangles, wound as every terrain mesh is: counter-clockwise seen from +y with x
    /// along u and y along v.
    pub fn triangles(&self) -> Vec<[u32; 3]> {
        (self.corners.chunks_exact(3))
            .map(|c| [c[0], c[1], c[2]])
            .collect()
    }

    fn height_at(&self, [x, y]: [i64; 2]) -> f64 {
        self.heights[y as usize * self.width + x as usize] as f64
    }

    fn add_point(&mut self, p: [i64; 2]) -> u32 {
        self.points.push(p);
        (self.points.len() - 1) as u32
    }

    /// Writes triangle `corners` with the opposite half-edges of its edges (ab, bc, ca) at
    /// half-edge `at` (a multiple of 3; `None`: a new triangle) and links them back. Returns its
    /// first half-edge.
    fn add_triangle(&mut self, corners: [u32; 3], opposite: [u32; 3], at: Option<u32>) -> u32 {
        let e = at.unwrap_or(self.corners.len() as u32);
        let t = e / 3;
        if e as usize == self.corners.len() {
            self.corners.extend(corners);
            self.opposite.extend(opposite);
            self.candidate.push([0, 0]);
            self.queue.grow();
        } else {
            self.corners[e as usize..e as usize + 3].copy_from_slice(&corners);
            self.opposite[e as usize..e as usize + 3].copy_from_slice(&opposite);
        }
        for (k, &o) in opposite.iter().enumerate() {
            if o != NONE {
                self.opposite[o as usize] = e + k as u32;
            }
        }
        self.pending.push(t);
        e
    }

    /// Rasterizes every pending triangle for its candidate and queues it.
    fn flush(&mut self) {
        for t in std::mem::take(&mut self.pending) {
            let c = 3 * t as usize;
            let [a, b, c] = [c, c + 1, c + 2].map(|i| self.points[self.corners[i] as usize]);
            let (error, at) = self.largest_error(a, b, c);
            self.candidate[t as usize] = at;
            self.queue.push(t, error);
        }
    }

    /// The grid point inside triangle `p0 p1 p2` farthest from its plane, and how far (0 when
    /// it is a corner): an incremental rasterization over the triangle's bounding box.
    fn largest_error(&self, p0: [i64; 2], p1: [i64; 2], p2: [i64; 2]) -> (f64, [i64; 2]) {
        let min = [0, 1].map(|k| p0[k].min(p1[k]).min(p2[k]));
        let max = [0, 1].map(|k| p0[k].max(p1[k]).max(p2[k]));
        let (mut w00, mut w01, mut w02) = (
            orient(p1, p2, min),
            orient(p2, p0, min),
            orient(p0, p1, min),
        );
        let (a01, b01) = (p1[1] - p0[1], p0[0] - p1[0]);
        let (a12, b12) = (p2[1] - p1[1], p1[0] - p2[0]);
        let (a20, b20) = (p0[1] - p2[1], p2[0] - p0[0]);
        let area = orient(p0, p1, p2) as f64;
        let [z0, z1, z2] = [p0, p1, p2].map(|p| self.height_at(p) / area);
        let (mut largest, mut at) = (0.0, p0);
        for y in min[1]..=max[1] {
            // Skip to where the row enters the triangle.
            let mut dx = 0;
            for (w, a) in [(w00, a12), (w01, a20), (w02, a01)] {
                if w < 0 && a > 0 {
                    dx = dx.max(-w / a);
                }
            }
            let (mut w0, mut w1, mut w2) = (w00 + a12 * dx, w01 + a20 * dx, w02 + a01 * dx);
            let mut was_inside = false;
            for x in min[0] + dx..=max[0] {
                if w0 >= 0 && w1 >= 0 && w2 >= 0 {
                    was_inside = true;
                    let z = z0 * w0 as f64 + z1 * w1 as f64 + z2 * w2 as f64;
                    let i = y as usize * self.width + x as usize;
                    let mut error = (z - self.heights[i] as f64).abs();
                    if let Some(weights) = self.weights {
                        error *= weights[i] as f64;
                    }
                    if error > largest {
                        (largest, at) = (error, [x, y]);
                    }
                } else if was_inside {
                    break;
                }
                (w0, w1, w2) = (w0 + a12, w1 + a20, w2 + a01);
            }
            (w00, w01, w02) = (w00 + b12, w01 + b20, w02 + b01);
        }
        if [p0, p1, p2].contains(&at) {
            largest = 0.0;
        }
        (largest, at)
    }

    /// Inserts the candidate of the triangle of largest error.
    fn step(&mut self) {
        let t = self.queue.pop();
        let e = 3 * t;
        let [p0, p1, p2] = [e, e + 1, e + 2].map(|i| self.corners[i as usize]);
        let [a, b, c] = [p0, p1, p2].map(|p| self.points[p as usize]);
        let p = self.candidate[t as usize];
        let pn = self.add_point(p);
        if orient(a, b, p) == 0 {
            self.split_edge(pn, e);
        } else if orient(b, c, p) == 0 {
            self.split_edge(pn, e + 1);
        } else if orient(c, a, p) == 0 {
            self.split_edge(pn, e + 2);
        } else {
            let [h0, h1, h2] = [e, e + 1, e + 2].map(|i| self.opposite[i as usize]);
            let t0 = self.add_triangle([p0, p1, pn], [h0, NONE, NONE], Some(e));
            let t1 = self.add_triangle([p1, p2, pn], [h1, NONE, t0 + 1], None);
            let t2 = self.add_triangle([p2, p0, pn], [h2, t0 + 2, t1 + 1], None);
            self.legalize(&[t0, t1, t2]);
        }
    }

    /// Inserts `pn`, which lies on half-edge `a`, splitting the triangles on both sides.
    fn split_edge(&mut self, pn: u32, a: u32) {
        let a0 = a - a % 3;
        let (al, ar) = (a0 + (a + 1) % 3, a0 + (a + 2) % 3);
        let [p0, pr, pl] = [ar, a, al].map(|i| self.corners[i as usize]);
        let (hal, har) = (self.opposite[al as usize], self.opposite[ar as usize]);
        let b = self.opposite[a as usize];
        if b == NONE {
            let t0 = self.add_triangle([pn, p0, pr], [NONE, har, NONE], Some(a0));
            let t1 = self.add_triangle([p0, pn, pl], [t0, NONE, hal], None);
            self.legalize(&[t0 + 1, t1 + 2]);
            return;
        }
        let b0 = b - b % 3;
        let (bl, br) = (b0 + (b + 2) % 3, b0 + (b + 1) % 3);
        let p1 = self.corners[bl as usize];
        let (hbl, hbr) = (self.opposite[bl as usize], self.opposite[br as usize]);
        self.remove(b0 / 3);
        let t0 = self.add_triangle([p0, pr, pn], [har, NONE, NONE], Some(a0));
        let t1 = self.add_triangle([pr, p1, pn], [hbr, NONE, t0 + 1], Some(b0));
        let t2 = self.add_triangle([p1, pl, pn], [hbl, NONE, t1 + 1], None);
        let t3 = self.add_triangle([pl, p0, pn], [hal, t0 + 2, t2 + 1], None);
        self.legalize(&[t0, t1, t2, t3]);
    }

    /// Restores the Delaunay condition across each half-edge of `edges` (in order) and across
    /// the edges its flips expose, depth first.
    fn legalize(&mut self, edges: &[u32]) {
        let mut stack: Vec<u32> = edges.iter().rev().copied().collect();
        while let Some(a) = stack.pop() {
            //           pl                    pl
            //          /||\                  /  \
            //       al/ || \bl            al/    \a
            //        /  ||  \              /      \
            //       /  a||b  \    flip    /___ar___\
            //     p0\   ||   /p1   =>   p0\---bl---/p1
            //        \  ||  /              \      /
            //       ar\ || /br             b\    /br
            //          \||/                  \  /
            //           pr                    pr
            let b = self.opposite[a as usize];
            if b == NONE {
                continue;
            }
            let (a0, b0) = (a - a % 3, b - b % 3);
            let (al, ar) = (a0 + (a + 1) % 3, a0 + (a + 2) % 3);
            let (bl, br) = (b0 + (b + 2) % 3, b0 + (b + 1) % 3);
            let [p0, pr, pl, p1] = [ar, a, al, bl].map(|i| self.corners[i as usize]);
            let point = |p: u32| self.points[p as usize];
            if !in_circle(point(p0), point(pr), point(pl), point(p1)) {
                continue;
            }
            let [hal, har, hbl, hbr] = [al, ar, bl, br].map(|i| self.opposite[i as usize]);
            self.remove(a0 / 3);
            self.remove(b0 / 3);
            let t0 = self.add_triangle([p0, p1, pl], [NONE, hbl, hal], Some(a0));
            let t1 = self.add_triangle([p1, p0, pr], [t0, har, hbr], Some(b0));
            stack.push(t1 + 2);
            stack.push(t0 + 1);
        }
    }

    /// Takes triangle `t` out of the queue, or out of the pending list if it was never queued.
    fn remove(&mut self, t: u32) {
        if !self.queue.remove(t) {
            let at = (self.pending.iter().position(|&p| p == t))
                .expect("a triangle is queued or pending");
            self.pending.swap_remove(at);
        }
    }
}

/// Twice the signed area of (a, b, c), positive when counter-clockwise seen from +y with x
/// along u and y along v (clockwise in a plane with y up, as image rows run down).
fn orient(a: [i64; 2], b: [i64; 2], c: [i64; 2]) -> i64 {
    (b[0] - c[0]) * (a[1] - c[1]) - (b[1] - c[1]) * (a[0] - c[0])
}

/// Whether `p` lies inside the circle through `a`, `b`, `c` (exact in integers: grid
/// coordinates below 2^16 keep every product below 2^63).
fn in_circle(a: [i64; 2], b: [i64; 2], c: [i64; 2], p: [i64; 2]) -> bool {
    let [dx, dy] = [a[0] - p[0], a[1] - p[1]];
    let [ex, ey] = [b[0] - p[0], b[1] - p[1]];
    let [fx, fy] = [c[0] - p[0], c[1] - p[1]];
    let (ap, bp, cp) = (dx * dx + dy * dy, ex * ex + ey * ey, fx * fx + fy * fy);
    dx * (ey * cp - bp * fy) - dy * (ex * cp - bp * fx) + ap * (ex * fy - ey * fx) < 0
}

/// A max-heap of triangles by error, each triangle's place in it kept, so that a triangle a
/// flip replaces leaves the heap.
#[derive(Debug, Clone, Default)]
struct Queue {
    /// (error, triangle), the largest error first.
    heap: Vec<(f64, u32)>,
    /// Per triangle, its index in `heap`, or `NONE`.
    place: Vec<u32>,
}

impl Queue {
    fn grow(&mut self) {
        self.place.push(NONE);
    }

    fn top_error(&self) -> f64 {
        self.heap.first().map_or(0.0, |&(e, _)| e)
    }

    fn push(&mut self, t: u32, error: f64) {
        self.place[t as usize] = self.heap.len() as u32;
        self.heap.push((error, t));
        self.up(self.heap.len() - 1);
    }

    fn pop(&mut self) -> u32 {
        let t = self.heap[0].1;
        let removed = self.remove(t);
        debug_assert!(removed);
        t
    }

    /// Removes `t`; false when it was not queued.
    fn remove(&mut self, t: u32) -> bool {
        let i = self.place[t as usize];
        if i == NONE {
            return false;
        }
        let (i, last) = (i as usize, self.heap.len() - 1);
        if i != last {
            self.swap(i, last);
        }
        self.heap.pop();
        self.place[t as usize] = NONE;
        if i < self.heap.len() && !self.down(i) {
            self.up(i);
        }
        true
    }

    fn before(&self, i: usize, j: usize) -> bool {
        self.heap[i].0 > self.heap[j].0
    }

    fn swap(&mut self, i: usize, j: usize) {
        self.heap.swap(i, j);
        self.place[self.heap[i].1 as usize] = i as u32;
        self.place[self.heap[j].1 as usize] = j as u32;
    }

    fn up(&mut self, mut i: usize) {
        while i > 0 {
            let parent = (i - 1) / 2;
            if !self.before(i, parent) {
                break;
            }
            self.swap(i, parent);
            i = parent;
        }
    }

    /// Sifts `i` down; whether it moved.
    fn down(&mut self, start: usize) -> bool {
        let mut i = start;
        loop {
            let left = 2 * i + 1;
            if left >= self.heap.len() {
                break;
            }
            let right = left + 1;
            let child = if right < self.heap.len() && self.before(right, left) {
                right
            } else {
                left
            };
            if !self.before(child, i) {
                break;
            }
            self.swap(i, child);
            i = child;
        }
        i > start
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::EdgeTable;

    /// The TIN's height at grid point `p`, by barycentric interpolation in the triangle that
    /// holds it (none: `None`).
    fn mesh_height(tin: &GreedyTin, heights: &[f32], width: usize, p: [i64; 2]) -> Option<f64> {
        tin.triangles().into_iter().find_map(|t| {
            let [a, b, c] = t.map(|v| tin.points()[v as usize]);
            let area = orient(a, b, c) as f64;
            let w = [orient(b, c, p), orient(c, a, p), orient(a, b, p)];
            if w.iter().any(|&w| w < 0) {
                return None;
            }
            let h = |q: [i64; 2]| heights[q[1] as usize * width + q[0] as usize] as f64;
            Some((w[0] as f64 * h(a) + w[1] as f64 * h(b) + w[2] as f64 * h(c)) / area)
        })
    }

    fn bumps(width: usize, height: usize) -> Vec<f32> {
        (0..width * height)
            .map(|i| {
                let (x, y) = ((i % width) as f32, (i / width) as f32);
                (x * 0.31).sin() * 3.0 + (y * 0.17).cos() * 2.0 + (x * y * 0.01).sin()
            })
            .collect()
    }

    #[test]
    fn a_plane_is_two_triangles() {
        let heights: Vec<f32> = (0..33 * 17).map(|i| (i % 33) as f32 * 0.5).collect();
        let mut tin = GreedyTin::new(&heights, 33, 17);
        tin.refine_to(1e-6);
        assert_eq!(tin.triangles().len(), 2);
        assert_eq!(tin.max_error(), 0.0);
    }

    #[test]
    fn every_grid_point_lies_within_the_tolerance_of_a_valid_triangulation() {
        let (w, h) = (41, 29);
        let heights = bumps(w, h);
        for tolerance in [1.0, 0.1, 0.01] {
            let mut tin = GreedyTin::new(&heights, w, h);
            tin.refine_to(tolerance);
            let triangles = tin.triangles();
            // Manifold, consistently wound, counter-clockwise, covering the grid once: every
            // edge has two triangles but on the border, and the areas add up to the grid's.
            let edges = EdgeTable::new(&triangles).unwrap();
            let mut area = 0;
            for t in &triangles {
                let [a, b, c] = t.map(|v| tin.points()[v as usize]);
                assert!(orient(a, b, c) > 0, "{t:?} is not counter-clockwise");
                area += orient(a, b, c);
            }
            assert_eq!(area, 2 * (w as i64 - 1) * (h as i64 - 1));
            for (e, [a, b]) in edges.ends.iter().enumerate() {
                if edges.is_boundary(e as u32) {
                    let [p, q] = [a, b].map(|&v| tin.points()[v as usize]);
                    let on_border = |k: usize, end: i64| p[k] == end && q[k] == end;
                    let border = on_border(0, 0)
                        || on_border(1, 0)
                        || on_border(0, w as i64 - 1)
                        || on_border(1, h as i64 - 1);
                    assert!(border, "open edge {p:?}-{q:?} inside the grid");
                }
            }
            // Independently of the rasterizer: every grid point against the triangle holding it.
            let mut worst: f64 = 0.0;
            for y in 0..h as i64 {
                for x in 0..w as i64 {
                    let z = mesh_height(&tin, &heights, w, [x, y]).expect("covered");
                    let error = (z - heights[y as usize * w + x as usize] as f64).abs();
                    worst = worst.max(error);
                }
            }
            assert!(worst <= tolerance, "{tolerance}: {worst}");
            assert!(worst <= tin.max_error() + 1e-9 || tin.max_error() <= tolerance);
        }
    }

    #[test]
    fn weights_hold_each_point_to_its_own_tolerance() {
        let (w, h) = (33, 25);
        let heights = bumps(w, h);
        // The left half to 0.01, the right half to 0.5, the top rows to nothing.
        let tolerance = |x: usize, y: usize| match (x < w / 2, y > 20) {
            (_, true) => f64::INFINITY,
            (true, false) => 0.01,
            (false, false) => 0.5,
        };
        let weights: Vec<f32> = (0..w * h)
            .map(|i| (1.0 / tolerance(i % w, i / w)) as f32)
            .collect();
        let mut tin = GreedyTin::weighted(&heights, &weights, w, h);
        tin.refine_to(1.0);
        let (mut left, mut right) = (0, 0);
        for y in 0..h {
            for x in 0..w {
                let p = [x as i64, y as i64];
                let z = mesh_height(&tin, &heights, w, p).expect("covered");
                let error = (z - heights[y * w + x] as f64).abs();
                assert!(error <= tolerance(x, y) * (1.0 + 1e-6), "{p:?}: {error}");
            }
        }
        for &[x, y] in tin.points() {
            match (x < w as i64 / 2, y > 20) {
                (_, true) => {}
                (true, false) => left += 1,
                (false, false) => right += 1,
            }
        }
        assert!(
            left > 3 * right,
            "{left} vertices held to 0.01, {right} to 0.5"
        );
    }

    #[test]
    fn finer_tolerances_insert_more_points_and_all_of_them_at_zero() {
        let (w, h) = (21, 21);
        let heights = bumps(w, h);
        let mut last = 0;
        for tolerance in [0.5, 0.05, 0.0] {
            let mut tin = GreedyTin::new(&heights, w, h);
            tin.refine_to(tolerance);
            assert!(tin.points().len() > last, "{tolerance}");
            last = tin.points().len();
        }
        assert_eq!(last, w * h, "at 0 every grid point is a vertex");
    }

    #[test]
    fn the_triangulation_is_delaunay() {
        let (w, h) = (31, 23);
        let heights = bumps(w, h);
        let mut tin = GreedyTin::new(&heights, w, h);
        tin.refine_to(0.05);
        let points = tin.points();
        for t in tin.triangles() {
            let [a, b, c] = t.map(|v| points[v as usize]);
            for (i, &p) in points.iter().enumerate() {
                if !t.contains(&(i as u32)) {
                    assert!(!in_circle(a, b, c, p), "{p:?} inside the circle of {t:?}");
                }
            }
        }
    }
}

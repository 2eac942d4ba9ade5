//! What one prepass view produces: per raster pixel, who is visible and its derivatives.

/// Per-pixel prepass output, one array per render target (structure of arrays, as read back).
///
/// Derivatives are per *rendered* pixel: the raster-pixel differences are multiplied by
/// `R_rast / R_rend` per axis (the paper's eq. 1-2 factor) before they are stored.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Raster width in pixels (guard band included).
    pub width: u32,
    /// Raster height in pixels.
    pub height: u32,
    /// `[object index + 1, region]`; object 0 means background.
    pub ids: Vec<[u32; 2]>,
    /// `[du/dx, dv/dx, du/dy, dv/dy]` of the material-transformed UV.
    pub uv_derivatives: Vec<[f32; 4]>,
    /// Singular values `[min, max]` of the world-position Jacobian: world units per rendered
    /// pixel in the finest and the coarsest screen direction.
    pub world_footprint: Vec<[f32; 2]>,
}

impl Frame {
    /// A frame that shows nothing (every pixel background).
    pub fn empty(width: u32, height: u32) -> Self {
        let n = (width * height) as usize;
        Self {
            width,
            height,
            ids: vec![[0, 0]; n],
            uv_derivatives: vec![[0.0; 4]; n],
            world_footprint: vec![[0.0; 2]; n],
        }
    }
}

/// Singular values of the 3x2 Jacobian `[dp/dx, dp/dy]`, smallest first. The same closed form
/// runs in `shaders/prepass.wgsl`, so both backends store the same quantity.
pub fn jacobian_singular_values(dx: [f32; 3], dy: [f32; 3]) -> [f32; 2] {
    let dot = |a: [f32; 3], b: [f32; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let (a, b, c) = (dot(dx, dx), dot(dx, dy), dot(dy, dy));
    let mean = 0.5 * (a + c);
    let spread = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    [
        (mean - spread).max(0.0).sqrt(),
        (mean + spread).max(0.0).sqrt(),
    ]
}

#[cfg(test)]
mod tests {
    use super::jacobian_singular_values;

    #[test]
    fn singular_values_of_known_jacobians() {
        // Orthogonal columns: the singular values are their lengths.
        let [lo, hi] = jacobian_singular_values([3.0, 0.0, 0.0], [0.0, 0.0, 0.5]);
        assert!((lo - 0.5).abs() < 1e-6 && (hi - 3.0).abs() < 1e-6);
        // Parallel columns: rank one, the smaller value vanishes.
        let [lo, hi] = jacobian_singular_values([1.0, 1.0, 0.0], [2.0, 2.0, 0.0]);
        assert!(lo.abs() < 1e-3 && (hi - 10f32.sqrt()).abs() < 1e-5);
        // A rotation in the plane keeps them.
        let (c, s) = (0.6f32, 0.8f32);
        let [lo, hi] = jacobian_singular_values([2.0 * c, 2.0 * s, 0.0], [-s, c, 0.0]);
        assert!((lo - 1.0).abs() < 1e-5 && (hi - 2.0).abs() < 1e-5);
    }
}

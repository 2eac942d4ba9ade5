//! Ray tracing a scene: every object's world-space triangles with their shading attributes in
//! an `obvhs` BVH, intersected with a watertight ray/triangle test. Used by the prepass (mirrors,
//! shadows, hidden ground) and by the evaluation renderer.

mod geometry;
mod watertight;

pub use geometry::{interpolate, Hit, SceneGeometry, TriangleShading};

//! lodplan: plan the detail of precomputed content from a rasterization prepass.
//!
//! Data flow (see `ARCHITECTURE.md`): a [`scene::Scene`] is loaded and validated, turned into a
//! [`prepass::DrawList`] (a flat triangle soup with per-vertex UVs already transformed by each
//! material), rasterized by a [`prepass::Backend`] per view (opaque, then transparent, with a
//! guard band) into [`prepass::Frame`]s, turned into [`prepass::Footprints`] (direct, through
//! glass, sub-pixel, reflected), and reduced by [`lod`] into a [`lod::Plan`]: per view, then the
//! element-wise maximum over views.

#![warn(missing_docs)]

pub mod atomic_file;
pub mod bake;
pub mod cli;
pub mod eval;
pub mod file_name;
pub mod fnv;
pub mod layers;
pub mod lod;
pub mod mesh;
pub mod prepass;
pub mod scene;
pub mod subdiv;
pub mod terrain;
pub mod texture;
pub mod trace;

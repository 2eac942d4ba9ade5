//! lodplan's integration tests, one binary with a module per topic: the crate, wgpu and the
//! peers are linked once, not once per topic. `cargo test --test suite <module>::` runs one.

mod common;

mod bake;
mod budget;
mod cli;
mod compare;
mod cycles;
mod cycles_gltf;
mod eval;
mod gltf;
mod gltf_out;
mod gpu_mip_oracle;
mod partition;
mod peers;
mod readers;
mod referee;
mod referees;
mod reflections;
mod shards;
mod stability;
mod terrain;
mod texture_formula;
mod textures;
mod tin;
mod usd;

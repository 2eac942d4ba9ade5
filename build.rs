//! Compiles the OpenMesh shim in `ffi/` when the `openmesh` feature is on (Debian's
//! `libopenmesh-dev` provides the headers and `libOpenMeshCore`).

fn main() {
    println!("cargo:rerun-if-changed=ffi/openmesh_sqrt3.cpp");
    if std::env::var_os("CARGO_FEATURE_OPENMESH").is_none() {
        return;
    }
    cc::Build::new()
        .cpp(true)
        .std("c++17")
        .opt_level(3)
        .define("_USE_MATH_DEFINES", None)
        .warnings(false)
        .file("ffi/openmesh_sqrt3.cpp")
        .compile("lodplan_openmesh");
    println!("cargo:rustc-link-lib=OpenMeshCore");
}

// lodplan's shim over OpenMesh's uniform sqrt(3) subdivider (Debian's libopenmesh-dev).
//
// One C function in, one opaque result out: Rust passes a triangle mesh, the shim builds an
// OpenMesh TriMesh with double-precision points, runs Sqrt3T, and keeps the result until Rust
// has copied it and frees it. Pitfall (documented by OpenMesh's own design): the subdivider must
// be attached once and called once with n steps; calling s(1) n times resets its internal
// generation counter, and boundary edges would then be trisected on the wrong steps.
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <OpenMesh/Tools/Subdivider/Uniform/Sqrt3T.hh>

#include <cstdint>
#include <exception>
#include <vector>

namespace {
struct Traits : OpenMesh::DefaultTraits {
  typedef OpenMesh::Vec3d Point;
  typedef OpenMesh::Vec3d Normal;
};
typedef OpenMesh::TriMesh_ArrayKernelT<Traits> Mesh;
}  // namespace

struct lodplan_om_result {
  std::vector<double> positions;
  std::vector<uint32_t> triangles;
};

extern "C" {

// Subdivides `steps` times; returns null on failure (a face OpenMesh rejects, or an exception).
lodplan_om_result* lodplan_om_sqrt3(const double* positions, size_t vertex_count,
                                    const uint32_t* triangles, size_t triangle_count,
                                    uint32_t steps) {
  try {
    Mesh mesh;
    std::vector<Mesh::VertexHandle> handles;
    handles.reserve(vertex_count);
    for (size_t i = 0; i < vertex_count; ++i) {
      handles.push_back(mesh.add_vertex(
          Mesh::Point(positions[3 * i], positions[3 * i + 1], positions[3 * i + 2])));
    }
    for (size_t t = 0; t < triangle_count; ++t) {
      const auto f = mesh.add_face(handles[triangles[3 * t]], handles[triangles[3 * t + 1]],
                                   handles[triangles[3 * t + 2]]);
      if (!f.is_valid()) return nullptr;
    }
    if (steps > 0) {
      OpenMesh::Subdivider::Uniform::Sqrt3T<Mesh> subdivider;
      if (!subdivider.attach(mesh) || !subdivider(steps)) return nullptr;
      subdivider.detach();
    }
    auto* result = new lodplan_om_result;
    result->positions.reserve(3 * mesh.n_vertices());
    for (const auto v : mesh.vertices()) {
      const auto& p = mesh.point(v);
      result->positions.insert(result->positions.end(), {p[0], p[1], p[2]});
    }
    result->triangles.reserve(3 * mesh.n_faces());
    for (const auto f : mesh.faces()) {
      for (const auto v : mesh.fv_range(f)) result->triangles.push_back(v.idx());
    }
    return result;
  } catch (const std::exception&) {
    return nullptr;
  }
}

size_t lodplan_om_vertex_count(const lodplan_om_result* r) { return r->positions.size() / 3; }
size_t lodplan_om_triangle_count(const lodplan_om_result* r) { return r->triangles.size() / 3; }
const double* lodplan_om_positions(const lodplan_om_result* r) { return r->positions.data(); }
const uint32_t* lodplan_om_triangles(const lodplan_om_result* r) { return r->triangles.data(); }
void lodplan_om_free(lodplan_om_result* r) { delete r; }
}

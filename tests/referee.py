"""pymeshlab as the independent referee of lodplan's meshes (run by tests/referee.rs).

Reads a job (JSON): {"meshes": [path, ...], "pairs": [[a, b, samples], ...]} and prints, as JSON,
per mesh pymeshlab's topological measures plus whether every border vertex lies on the mesh's
x/z bounding rectangle (the terrain border), and per pair the Hausdorff distance both ways.
It only measures; tests/referee.rs compares with lodplan's own numbers.
"""
import json
import sys

import pymeshlab


def load(path):
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(path)
    return ms


def mesh_report(path):
    ms = load(path)
    topo = ms.get_topological_measures()
    mesh = ms.current_mesh()
    v = mesh.vertex_matrix()
    lo, hi = v.min(axis=0), v.max(axis=0)
    extent = float(max(hi[0] - lo[0], hi[2] - lo[2]))
    ms.compute_selection_from_mesh_border()
    border = v[mesh.vertex_selection_array()]
    tol = 1e-5 * extent
    on_rect = (
        (abs(border[:, 0] - lo[0]) <= tol)
        | (abs(border[:, 0] - hi[0]) <= tol)
        | (abs(border[:, 2] - lo[2]) <= tol)
        | (abs(border[:, 2] - hi[2]) <= tol)
    )
    return {
        "path": path,
        "vertices": int(topo["vertices_number"]),
        "faces": int(topo["faces_number"]),
        "boundary_edges": int(topo["boundary_edges"]),
        "non_two_manifold_edges": int(topo["non_two_manifold_edges"]),
        "non_two_manifold_vertices": int(topo["non_two_manifold_vertices"]),
        "unreferenced_vertices": int(topo["unreferenced_vertices"]),
        "border_vertices": int(len(border)),
        "border_on_rectangle": bool(on_rect.all()),
    }


def hausdorff(a, b, samples):
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(a)
    ms.load_new_mesh(b)
    # At least every vertex of the sampled mesh: a coarse region's largest distance is often at
    # one vertex (a peak) of the fine mesh, which a smaller random sample misses.
    one = lambda s, t: float(
        ms.get_hausdorff_distance(
            sampledmesh=s,
            targetmesh=t,
            samplenum=max(samples, ms.mesh(s).vertex_number()),
        )["max"]
    )
    return {"a": a, "b": b, "a_to_b": one(0, 1), "b_to_a": one(1, 0)}


def main():
    job = json.load(open(sys.argv[1]))
    print(
        json.dumps(
            {
                "pymeshlab": pymeshlab.__version__ if hasattr(pymeshlab, "__version__") else "",
                "meshes": [mesh_report(p) for p in job["meshes"]],
                "pairs": [hausdorff(a, b, n) for a, b, n in job["pairs"]],
            }
        )
    )


if __name__ == "__main__":
    main()

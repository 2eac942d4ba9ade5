"""Blender's own glTF importer as a referee of what `lodplan bake` writes.

Run as `blender -b --factory-startup -P scripts/blender_import_gltf.py -- SCENE.gltf REPORT.json`:
imports the file into an empty scene and writes what Blender found (mesh objects and their
triangles, materials, cameras, and every image with its size in pixels) as JSON, and for every
mesh whose material feeds an image through a tangent-space Normal Map node, the image and the
mean tangent, bitangent and normal Blender's own tangent space (MikkTSpace) gives its corners,
in glTF's axes, and per vertex its corners' mean tangent and normal in the mesh's own glTF
coordinates (what a map baked against the mesh's frame must agree with). Any import error exits
non-zero.
"""
import json
import sys

import bpy
import numpy

# Debian's Blender 3.4 importer still uses `numpy.bool`, which its numpy (1.24) removed: give the
# alias back (it was the builtin `bool`) so that the importer runs unchanged.
if not hasattr(numpy, "bool"):
    numpy.bool = bool


def normal_mapped(obj):
    """The image a tangent-space Normal Map node of `obj`'s material reads, or None."""
    for slot in obj.material_slots:
        if slot.material is None or slot.material.node_tree is None:
            continue
        for node in slot.material.node_tree.nodes:
            if node.type == "NORMAL_MAP" and node.space == "TANGENT":
                for link in node.inputs["Color"].links:
                    if link.from_node.type == "TEX_IMAGE":
                        return link.from_node.image.name
    return None


def tangent_space(obj):
    """Mean corner tangent, bitangent and normal in glTF's axes (Blender's Z up is glTF's Y)."""
    mesh = obj.data
    # The imported custom normals, as Cycles takes them for an auto-smooth mesh: without this,
    # the tangents follow the faces instead.
    mesh.calc_normals_split()
    mesh.calc_tangents(uvmap=mesh.uv_layers.active.name)
    to_world = obj.matrix_world.to_3x3()
    sums = [[0.0] * 3 for _ in range(3)]
    for loop in mesh.loops:
        for total, v in zip(sums, (loop.tangent, loop.bitangent, loop.normal)):
            w = to_world @ v
            for k, c in enumerate((w.x, w.z, -w.y)):
                total[k] += c
    n = max(len(mesh.loops), 1)
    return [[c / n for c in total] for total in sums]


def vertex_frames(obj):
    """Per vertex (Blender keeps the glTF's vertex order), its corners' mean MikkTSpace tangent
    and normal in the mesh's glTF coordinates (Blender's (x, y, z) is glTF's (x, -z, y))."""
    mesh = obj.data
    mesh.calc_normals_split()
    mesh.calc_tangents(uvmap=mesh.uv_layers.active.name)
    tangents = numpy.zeros((len(mesh.vertices), 3))
    normals = numpy.zeros((len(mesh.vertices), 3))
    for loop in mesh.loops:
        tangents[loop.vertex_index] += (loop.tangent.x, loop.tangent.z, -loop.tangent.y)
        normals[loop.vertex_index] += (loop.normal.x, loop.normal.z, -loop.normal.y)
    return tangents.round(6).tolist(), normals.round(6).tolist()


def main():
    path, report_path = sys.argv[sys.argv.index("--") + 1:]
    bpy.ops.wm.read_factory_settings(use_empty=True)
    result = bpy.ops.import_scene.gltf(filepath=path)
    if "FINISHED" not in result:
        sys.exit(f"glTF import of {path} returned {result}")
    meshes = [o for o in bpy.data.objects if o.type == "MESH"]
    images = {}
    for image in bpy.data.images:
        image.reload()
        images[image.name] = list(image.size)
    report = {
        "meshes": {o.name: sum(len(p.vertices) - 2 for p in o.data.polygons) for o in meshes},
        "materials": sorted(m.name for m in bpy.data.materials),
        "cameras": sorted(o.name for o in bpy.data.objects if o.type == "CAMERA"),
        "images": images,
        "normal_maps": {},
    }
    for obj in meshes:
        image = normal_mapped(obj)
        if image is not None:
            tangent, bitangent, normal = tangent_space(obj)
            vertex_tangents, vertex_normals = vertex_frames(obj)
            report["normal_maps"][obj.name] = {
                "image": image, "tangent": tangent, "bitangent": bitangent, "normal": normal,
                "vertex_tangents": vertex_tangents, "vertex_normals": vertex_normals,
            }
    with open(report_path, "w") as f:
        json.dump(report, f, indent=1)


main()

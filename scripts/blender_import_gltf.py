"""Blender's own glTF importer as a referee of what `lodplan bake` writes.

Run as `blender -b --factory-startup -P scripts/blender_import_gltf.py -- SCENE.gltf REPORT.json`:
imports the file into an empty scene and writes what Blender found (mesh objects and their
triangles, materials, cameras, and every image with its size in pixels) as JSON. Any import
error exits non-zero.
"""
import json
import sys

import bpy
import numpy

# Debian's Blender 3.4 importer still uses `numpy.bool`, which its numpy (1.24) removed: give the
# alias back (it was the builtin `bool`) so that the importer runs unchanged.
if not hasattr(numpy, "bool"):
    numpy.bool = bool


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
    }
    with open(report_path, "w") as f:
        json.dump(report, f, indent=1)


main()

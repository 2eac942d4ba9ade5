"""Render a lodplan bake in Blender Cycles, the outside referee of the terrain's image.

    blender -b --factory-startup -P scripts/cycles_render.py -- \
        --scene SCENE.json --bake BAKE_DIR --out IMAGE.png \
        [--mesh planned|uniform] [--resolution WxH] [--samples N]

Loads every terrain of BAKE_DIR/manifest.json (the planned OBJ, or the uniform reference one
with --mesh uniform) with its normal map wired as Cycles expects an object-space map, and renders
it from the scene's first camera under one sun (the scene's `lights.sun_direction`, or lodplan's
default; none when `lights.sun` is black), direct light only, a fixed seed, and behind it the
scene's sky (`lights.sky_horizon` to `lights.sky_zenith`, as lodplan's renderer shows rays that
miss; seen by the camera only, it lights nothing): the same inputs give the same image, so two
meshes differ only by their geometry. Only the terrains are rendered: the referee judges the
baked terrain.

Axes: lodplan (and the OBJ) are y-up; Blender is z-up. The OBJ is imported without axis
conversion and its object rotated +90 degrees about x, so the object's own space is the OBJ's and
the object-space normal map (lodplan writes world = OBJ coordinates, RGB = (n + 1) / 2) needs no
conversion; cameras and the sun go through the same rotation.
"""

import argparse
import json
import math
import os
import sys

import bpy
from mathutils import Matrix, Vector

# Towards the sun when the scene names none: lodplan's `DEFAULT_LIGHTING.sun_direction` (y-up).
SUN_DIRECTION = (-0.4082483, 0.8164966, 0.4082483)
SUN_STRENGTH = 3.0
ALBEDO = 0.6
# lodplan's world (y-up) to Blender's (z-up): +90 degrees about x.
Y_UP_TO_Z_UP = Matrix.Rotation(math.radians(90.0), 4, "X")


# lodplan's `DEFAULT_LIGHTING` sky radiance (linear RGB) at the horizon and the zenith.
SKY_HORIZON = (0.75, 0.8, 0.88)
SKY_ZENITH = (0.3, 0.45, 0.75)


def sky_world(lights):
    """The scene's sky behind the terrain, as lodplan's renderer shows it to rays that miss:
    the horizon colour below the horizon, blended linearly to the zenith by the ray's height.
    Seen by camera rays only: it lights nothing, so the terrain is lit by the sun alone."""
    world = bpy.data.worlds.new("world")
    world.use_nodes = True
    nodes, links = world.node_tree.nodes, world.node_tree.links
    direction = nodes.new("ShaderNodeTexCoord")
    axes = nodes.new("ShaderNodeSeparateXYZ")
    mix = nodes.new("ShaderNodeMixRGB")
    mix.use_clamp = True
    mix.inputs["Color1"].default_value = (*lights.get("sky_horizon", SKY_HORIZON), 1.0)
    mix.inputs["Color2"].default_value = (*lights.get("sky_zenith", SKY_ZENITH), 1.0)
    links.new(direction.outputs["Generated"], axes.inputs["Vector"])
    links.new(axes.outputs["Z"], mix.inputs["Fac"])
    links.new(mix.outputs["Color"], nodes["Background"].inputs["Color"])
    visibility = world.cycles_visibility
    visibility.diffuse = visibility.glossy = visibility.transmission = visibility.scatter = False
    return world


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="cycles_render.py")
    p.add_argument("--scene", required=True, help="the lodplan scene JSON (camera, render size)")
    p.add_argument("--bake", required=True, help="a `lodplan bake` output directory")
    p.add_argument("--out", required=True, help="PNG to write")
    p.add_argument("--mesh", choices=["planned", "uniform"], default="planned")
    p.add_argument("--resolution", help="WxH instead of the scene's render size")
    p.add_argument("--samples", type=int, default=4)
    return p.parse_args(argv)


def fail(message):
    print(f"cycles_render.py: {message}", file=sys.stderr)
    sys.exit(2)


def to_blender(p):
    return Y_UP_TO_Z_UP @ Vector(p)


def look_at(obj, eye, target, up):
    forward = (target - eye).normalized()
    right = forward.cross(up).normalized()
    true_up = right.cross(forward)
    # Blender cameras and lights look down their local -z with +y up.
    rotation = Matrix((right, true_up, -forward)).transposed()
    obj.matrix_world = Matrix.Translation(eye) @ rotation.to_4x4()


def terrain_material(name, normal_map):
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    bsdf = nodes.new("ShaderNodeBsdfDiffuse")
    bsdf.inputs["Color"].default_value = (ALBEDO, ALBEDO, ALBEDO, 1.0)
    links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    if normal_map:
        image = bpy.data.images.load(normal_map)
        image.colorspace_settings.name = "Non-Color"
        tex = nodes.new("ShaderNodeTexImage")
        tex.image = image
        tex.interpolation = "Linear"
        tex.extension = "EXTEND"
        nm = nodes.new("ShaderNodeNormalMap")
        nm.space = "OBJECT"
        links.new(tex.outputs["Color"], nm.inputs["Color"])
        links.new(nm.outputs["Normal"], bsdf.inputs["Normal"])
    return mat


def main():
    args = parse_args()
    with open(args.scene) as f:
        scene_file = json.load(f)
    manifest_path = os.path.join(args.bake, "manifest.json")
    try:
        with open(manifest_path) as f:
            manifest = json.load(f)
    except OSError as e:
        fail(f"cannot read {manifest_path}: {e}")
    cameras = scene_file.get("cameras") or []
    if not cameras:
        fail(f"{args.scene} has no camera")
    if not manifest.get("objects"):
        fail(f"{manifest_path} lists no terrain")

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    for bake in manifest["objects"]:
        mesh = bake if args.mesh == "planned" else bake["uniform"]
        before = set(bpy.data.objects)
        # One OBJ per tile; tiles share their border vertices exactly, so they meet seamlessly.
        # A tile may hold no triangle (a TIN's triangles can span tiles): nothing to import.
        for tile in mesh["tiles"]:
            if tile["triangles"] == 0:
                continue
            path = os.path.join(args.bake, tile["obj"])
            count = len(bpy.data.objects)
            bpy.ops.wm.obj_import(filepath=path, forward_axis="Y", up_axis="Z")
            if len(bpy.data.objects) == count:
                fail(f"Blender imported nothing from {path}")
        imported = [o for o in bpy.data.objects if o not in before]
        normal = bake.get("normal_map")
        normal_path = os.path.join(args.bake, normal["path"]) if normal else None
        mat = terrain_material(bake["name"], normal_path)
        for o in imported:
            o.matrix_world = Y_UP_TO_Z_UP
            o.data.materials.clear()
            o.data.materials.append(mat)

    cam = scene_file["cameras"][0]
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    scene.collection.objects.link(camera)
    camera.data.sensor_fit = "VERTICAL"
    camera.data.angle_y = math.radians(cam["fov_y_deg"])
    camera.data.clip_start = cam.get("near", 0.01)
    camera.data.clip_end = cam.get("far", 10000.0)
    look_at(
        camera,
        to_blender(cam["eye"]),
        to_blender(cam["target"]),
        to_blender(cam.get("up", [0.0, 1.0, 0.0])),
    )
    scene.camera = camera

    lights = scene_file.get("lights") or {}
    if max(lights.get("sun", [1.0])) > 0.0:
        sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", type="SUN"))
        scene.collection.objects.link(sun)
        sun.data.energy = SUN_STRENGTH
        sun.data.angle = 0.0
        towards = to_blender(lights.get("sun_direction", SUN_DIRECTION)).normalized()
        look_at(sun, Vector((0.0, 0.0, 0.0)), -towards, Vector((0.0, 1.0, 0.0)))

    scene.world = sky_world(lights)

    render = scene.render
    if args.resolution:
        w, h = args.resolution.lower().split("x")
        render.resolution_x, render.resolution_y = int(w), int(h)
    else:
        render.resolution_x = scene_file["render"]["width"]
        render.resolution_y = scene_file["render"]["height"]
    render.resolution_percentage = 100
    render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = args.samples
    scene.cycles.use_denoising = False
    scene.cycles.seed = 0
    scene.cycles.use_animated_seed = False
    scene.cycles.max_bounces = 0
    scene.cycles.use_adaptive_sampling = False
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    render.image_settings.file_format = "PNG"
    render.image_settings.color_mode = "RGB"
    render.image_settings.color_depth = "8"
    render.filepath = os.path.abspath(args.out)
    bpy.ops.render.render(write_still=True)
    if not os.path.exists(render.filepath):
        fail(f"Cycles wrote no image to {render.filepath}")


main()

"""Render a lodplan bake's glTF in Blender Cycles, the way a user opens it: the outside referee of
`lodplan compare --referee cycles`, which embeds this file and runs it as

    blender -b --factory-startup -noaudio -P cycles_gltf.py -- \
        --gltf BAKE/scene.gltf --out IMAGE.exr --resolution WxH --samples N --seed S \
        [--camera NAME] [--sun R,G,B --sun-direction X,Y,Z --ambient R,G,B \
         --sky-horizon R,G,B --sky-zenith R,G,B] \
        [--adaptive OBJECT --heightmap PNG --height-scale S --height-offset O \
         --interpolation Linear|Cubic --dicing-rate PX] [--true-normals OBJECT ...]

Blender's own glTF importer reads the file: its meshes, every material and texture (base colour,
normal, metallic-roughness, emission, KHR_texture_transform), its cameras. What glTF has no slot
for, lodplan lists in each material's `extras.lodplan` and this script wires as a user would:
`maps.bump` into a Bump node (heights of the map's full range span 0.25 world units, lodplan's
`BUMP_HEIGHT`), `maps.roughness` into the BSDF's roughness, `maps.opacity` into its alpha, and
`mirror` as a metal of roughness 0.

Lights are lodplan's (`scene.lights`, passed as arguments; lodplan's defaults otherwise): one
sun of the scene's irradiance (a Cycles sun of strength pi x the colour's largest channel: a
diffuse surface then reflects albedo x irradiance, as lodplan's Lambert does), and a world that
diffuse rays see as the uniform ambient and camera and glossy rays as the sky gradient.

With `--adaptive`, the terrain node OBJECT (its mesh a coarse uniform bake, its transform without
rotation or scale) is what a Cycles user makes instead of a plan: flattened, given Cycles'
adaptive subdivision (experimental feature set, a simple subdivision modifier, dicing by
`--dicing-rate` pixels) and displaced at render time by the height map through the material's
displacement output (`offset + value * scale`, the map's samples at its texel corners as
lodplan's `HeightMap::sample` reads them, row 0 at v = 0) and shaded by the diced surface's own
normals, the material's normal map unplugged. `compare --peers cycles-adaptive`.

With `--true-normals OBJECT` (once per terrain node), that terrain is shaded with its own
triangles' normals and the object-space map: its custom normals (the flat frame's, which the
tangent-space map needs) cleared, so its vertices carry the normals of its own triangles, and
its normal map read in object space.
Cycles' sky light on a slope depends on the interpolated normal as well as on the mapped one, so
the flat normals darken slopes against the surface itself (`compare --true-normals`). The
tiles of a tiled bake each take their own triangles' normals, so their borders may show; the
sweep bakes each point whole.

Image: the camera named (else the file's first), box pixel filter one pixel wide (as lodplan's
supersampled referee), N samples at fixed seed, no adaptive sampling, no denoising, direct light
plus mirror and glass bounces (diffuse bounces 0, as lodplan's renderer). Written as linear
OpenEXR: lodplan applies its own tone map, so every referee's images are comparable.
"""

import argparse
import math
import sys

import bpy
import numpy
from mathutils import Vector

# Debian's Blender 3.4 importer still uses `numpy.bool`, which its numpy (1.24) removed.
if not hasattr(numpy, "bool"):
    numpy.bool = bool

# lodplan's `DEFAULT_LIGHTING` (linear RGB; y-up directions).
DEFAULT = {
    "sun": (1.0, 0.96, 0.9),
    "sun_direction": (-0.4082483, 0.8164966, 0.4082483),
    "ambient": (0.25, 0.28, 0.33),
    "sky_horizon": (0.75, 0.8, 0.88),
    "sky_zenith": (0.3, 0.45, 0.75),
}
# lodplan's `BUMP_HEIGHT`: world height of a bump map's full range.
BUMP_HEIGHT = 0.25
# lodplan's `MAX_DEPTH`: mirror bounces plus transparent layers a camera ray may take.
MAX_DEPTH = 4


def fail(message):
    print(f"cycles_gltf.py: {message}", file=sys.stderr)
    sys.exit(2)


def triple(text):
    values = tuple(float(v) for v in text.split(","))
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected three numbers R,G,B, got {text!r}")
    return values


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="cycles_gltf.py")
    p.add_argument("--gltf", required=True)
    p.add_argument("--out", required=True, help="OpenEXR to write (linear radiance)")
    p.add_argument("--resolution", required=True, help="WxH")
    p.add_argument("--samples", type=int, default=64)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--camera", help="the camera node's name (default: the first camera)")
    p.add_argument("--adaptive", help="the terrain node to subdivide and displace at render time")
    p.add_argument("--heightmap")
    p.add_argument("--height-scale", type=float, default=1.0)
    p.add_argument("--height-offset", type=float, default=0.0)
    p.add_argument("--interpolation", choices=["Linear", "Cubic"], default="Linear")
    p.add_argument("--dicing-rate", type=float, default=1.0)
    p.add_argument("--true-normals", action="append", default=[],
                   help="a terrain node to shade with its true normals (repeatable)")
    for name in DEFAULT:
        p.add_argument("--" + name.replace("_", "-"), type=triple, default=DEFAULT[name])
    return p.parse_args(argv)


def to_blender(v):
    """glTF's / lodplan's y-up into Blender's z-up (what the importer does to the scene)."""
    return Vector((v[0], -v[2], v[1]))


def principled(material):
    for node in material.node_tree.nodes:
        if node.type == "BSDF_PRINCIPLED":
            return node
    return None


def image_node(tree, path):
    image = bpy.data.images.load(bpy.path.abspath(path), check_existing=True)
    image.colorspace_settings.name = "Non-Color"
    node = tree.nodes.new("ShaderNodeTexImage")
    node.image = image
    node.interpolation = "Linear"
    return node


def uv_input(tree, bsdf, texture):
    """The UVs (with their KHR_texture_transform mapping) the base colour reads, so that the
    extra maps share the material's transform; the active UV map otherwise."""
    base = bsdf.inputs["Base Color"]
    for link in base.links:
        source = link.from_node
        if source.type == "TEX_IMAGE" and source.inputs["Vector"].links:
            tree.links.new(source.inputs["Vector"].links[0].from_socket, texture.inputs["Vector"])
            return


def wire_extras(material, base_dir, images):
    """lodplan's maps that glTF has no slot for, and its mirrors."""
    extras = material.get("lodplan")
    if extras is None or material.node_tree is None:
        return
    bsdf = principled(material)
    if bsdf is None:
        return
    tree = material.node_tree
    extras = extras.to_dict() if hasattr(extras, "to_dict") else dict(extras)
    maps = extras.get("maps", {})
    for slot, index in maps.items():
        path = images[int(index)]
        texture = image_node(tree, f"{base_dir}/{path}")
        uv_input(tree, bsdf, texture)
        if slot == "bump":
            bump = tree.nodes.new("ShaderNodeBump")
            bump.inputs["Distance"].default_value = BUMP_HEIGHT
            tree.links.new(texture.outputs["Color"], bump.inputs["Height"])
            normal = bsdf.inputs["Normal"]
            if normal.links:
                tree.links.new(normal.links[0].from_socket, bump.inputs["Normal"])
            tree.links.new(bump.outputs["Normal"], normal)
        elif slot == "roughness":
            tree.links.new(texture.outputs["Color"], bsdf.inputs["Roughness"])
        elif slot == "opacity":
            tree.links.new(texture.outputs["Color"], bsdf.inputs["Alpha"])
    if extras.get("mirror"):
        bsdf.inputs["Metallic"].default_value = 1.0
        if not bsdf.inputs["Roughness"].links:
            bsdf.inputs["Roughness"].default_value = 0.0


def world(args):
    """Ambient for diffuse rays, the sky gradient for camera and glossy rays (as lodplan's
    renderer: misses show the sky, the ambient term is uniform and unoccluded)."""
    w = bpy.data.worlds.new("lodplan")
    w.use_nodes = True
    nodes, links = w.node_tree.nodes, w.node_tree.links
    background = nodes["Background"]
    coords = nodes.new("ShaderNodeTexCoord")
    axes = nodes.new("ShaderNodeSeparateXYZ")
    sky = nodes.new("ShaderNodeMixRGB")
    sky.use_clamp = True
    sky.inputs["Color1"].default_value = (*args.sky_horizon, 1.0)
    sky.inputs["Color2"].default_value = (*args.sky_zenith, 1.0)
    links.new(coords.outputs["Generated"], axes.inputs["Vector"])
    links.new(axes.outputs["Z"], sky.inputs["Fac"])
    path = nodes.new("ShaderNodeLightPath")
    seen = nodes.new("ShaderNodeMath")
    seen.operation = "MAXIMUM"
    links.new(path.outputs["Is Camera Ray"], seen.inputs[0])
    links.new(path.outputs["Is Glossy Ray"], seen.inputs[1])
    choose = nodes.new("ShaderNodeMixRGB")
    choose.inputs["Color1"].default_value = (*args.ambient, 1.0)
    links.new(seen.outputs["Value"], choose.inputs["Fac"])
    links.new(sky.outputs["Color"], choose.inputs["Color2"])
    links.new(choose.outputs["Color"], background.inputs["Color"])
    background.inputs["Strength"].default_value = 1.0
    return w


def sun(args, scene):
    strength = max(args.sun)
    if strength <= 0.0:
        return
    light = bpy.data.lights.new("sun", type="SUN")
    light.color = tuple(c / strength for c in args.sun)
    light.energy = math.pi * strength
    light.angle = 0.0
    obj = bpy.data.objects.new("sun", light)
    scene.collection.objects.link(obj)
    towards = to_blender(args.sun_direction).normalized()
    # A sun shines down its local -z.
    obj.rotation_euler = (-towards).to_track_quat("-Z", "Y").to_euler()


def object_space_normals(tree, node):
    """The terrain's normal map read in object space: it is baked in the flat terrain's tangent
    frame, which on the flat base mesh is Blender's object frame with v along -y, so the map's
    green flips and nothing else moves. Read in tangent space it would tilt the displaced
    surface's normal by its own slope a second time. Once per node: a second call returns."""
    if node.space == "OBJECT":
        return
    node.space = "OBJECT"
    source = node.inputs["Color"].links[0].from_socket
    split = tree.nodes.new("ShaderNodeSeparateRGB")
    join = tree.nodes.new("ShaderNodeCombineRGB")
    flip = tree.nodes.new("ShaderNodeMath")
    flip.operation = "SUBTRACT"
    flip.inputs[0].default_value = 1.0
    tree.links.new(source, split.inputs[0])
    tree.links.new(split.outputs[0], join.inputs[0])
    tree.links.new(split.outputs[1], flip.inputs[1])
    tree.links.new(flip.outputs[0], join.inputs[1])
    tree.links.new(split.outputs[2], join.inputs[2])
    tree.links.new(join.outputs[0], node.inputs["Color"])


def terrain_nodes(scene, name):
    """The mesh objects the glTF importer made of terrain node `name` (one per tile)."""
    return [o for o in scene.objects if o.type == "MESH" and o.name.split(".")[0] == name]


def true_normals(args, scene):
    """Each `--true-normals` terrain with the normals of its own triangles (its custom normals
    cleared, every face smooth) and its normal map read in object space; a terrain diced at
    render time has its displaced surface's own normals."""
    for name in args.true_normals:
        matches = terrain_nodes(scene, name)
        if not matches:
            fail(f"no terrain node {name!r} to shade with its true normals")
        for obj in matches:
            if obj.cycles.use_adaptive_subdivision:
                continue
            with bpy.context.temp_override(object=obj, active_object=obj, selected_objects=[obj]):
                bpy.ops.mesh.customdata_custom_splitnormals_clear()
            for polygon in obj.data.polygons:
                polygon.use_smooth = True
            for material in obj.data.materials:
                tree = material.node_tree
                for node in [n for n in tree.nodes if n.type == "NORMAL_MAP"]:
                    object_space_normals(tree, node)


def adaptive_terrain(args, scene):
    """The terrain node flattened and displaced by the height map at render time, diced by
    Cycles' adaptive subdivision."""
    matches = terrain_nodes(scene, args.adaptive)
    if not matches or not args.heightmap:
        fail(f"no terrain node {args.adaptive!r} (or no --heightmap) to subdivide adaptively")
    image = bpy.data.images.load(bpy.path.abspath(args.heightmap), check_existing=True)
    image.colorspace_settings.name = "Non-Color"
    w, h = image.size
    for obj in matches:
        for v in obj.data.vertices:
            v.co.z = 0.0
        obj.cycles.use_adaptive_subdivision = True
        modifier = obj.modifiers.new("adaptive", "SUBSURF")
        modifier.subdivision_type = "SIMPLE"
        for material in obj.data.materials:
            material.cycles.displacement_method = "DISPLACEMENT"
            tree = material.node_tree
            coords = tree.nodes.new("ShaderNodeTexCoord")
            # Samples at texel corners (uv 0 and 1 on the first and last sample), row 0 at v = 0:
            # u' = (u (w - 1) + 0.5) / w, v' = 1 - (v (h - 1) + 0.5) / h.
            mapping = tree.nodes.new("ShaderNodeMapping")
            mapping.inputs["Scale"].default_value = ((w - 1) / w, -(h - 1) / h, 1.0)
            mapping.inputs["Location"].default_value = (0.5 / w, (h - 0.5) / h, 0.0)
            texture = tree.nodes.new("ShaderNodeTexImage")
            texture.image = image
            texture.interpolation = args.interpolation
            texture.extension = "EXTEND"
            displacement = tree.nodes.new("ShaderNodeDisplacement")
            displacement.inputs["Midlevel"].default_value = -args.height_offset / args.height_scale
            displacement.inputs["Scale"].default_value = args.height_scale
            tree.links.new(coords.outputs["UV"], mapping.inputs["Vector"])
            tree.links.new(mapping.outputs["Vector"], texture.inputs["Vector"])
            tree.links.new(texture.outputs["Color"], displacement.inputs["Height"])
            output = next(n for n in tree.nodes if n.type == "OUTPUT_MATERIAL")
            tree.links.new(displacement.outputs["Displacement"], output.inputs["Displacement"])
            # Shaded by the diced surface's own normals: the baked normal map, at whatever size,
            # would stand between the surface and its judge (read in object space at the height
            # map's size it was 1.3 MSE and +0.16 levels off the surface on the ground fixture,
            # at 480 x 270 and 64 samples, where dicing at 1 and at 0.5 px differ by 0.055).
            for node in [n for n in tree.nodes if n.type == "NORMAL_MAP"]:
                for link in list(node.outputs["Normal"].links):
                    tree.links.remove(link)
    scene.cycles.feature_set = "EXPERIMENTAL"
    scene.cycles.dicing_rate = args.dicing_rate
    scene.cycles.max_subdivisions = 16


def main():
    args = parse_args()
    try:
        width, height = (int(v) for v in args.resolution.lower().split("x"))
    except ValueError:
        fail(f"--resolution must be WxH, got {args.resolution!r}")
    bpy.ops.wm.read_factory_settings(use_empty=True)
    result = bpy.ops.import_scene.gltf(filepath=args.gltf)
    if "FINISHED" not in result:
        fail(f"glTF import of {args.gltf} returned {result}")
    scene = bpy.context.scene
    cameras = [o for o in scene.objects if o.type == "CAMERA"]
    if args.camera is not None:
        cameras = [o for o in cameras if o.name == args.camera] or [
            o for o in cameras if o.name.split(".")[0] == args.camera
        ]
    if not cameras:
        named = f"named {args.camera!r} " if args.camera else ""
        fail(f"{args.gltf} has no camera {named}to render from")
    scene.camera = cameras[0]

    import json
    import os

    with open(args.gltf) as f:
        images = [i.get("uri", "") for i in json.load(f).get("images", [])]
    base_dir = os.path.dirname(os.path.abspath(args.gltf))
    for material in bpy.data.materials:
        wire_extras(material, base_dir, images)

    scene.world = world(args)
    sun(args, scene)
    if args.adaptive is not None:
        adaptive_terrain(args, scene)
    true_normals(args, scene)

    render = scene.render
    render.resolution_x, render.resolution_y = width, height
    render.resolution_percentage = 100
    render.engine = "CYCLES"
    render.filter_size = 1.0
    c = scene.cycles
    c.device = "CPU"
    c.samples = args.samples
    c.seed = args.seed
    c.use_animated_seed = False
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.pixel_filter_type = "BOX"
    c.filter_width = 1.0
    c.max_bounces = MAX_DEPTH * 2
    c.diffuse_bounces = 0
    c.glossy_bounces = MAX_DEPTH
    c.transmission_bounces = MAX_DEPTH
    c.transparent_max_bounces = MAX_DEPTH * 2
    c.volume_bounces = 0
    c.caustics_reflective = True
    c.caustics_refractive = True
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    render.image_settings.file_format = "OPEN_EXR"
    render.image_settings.color_mode = "RGB"
    render.image_settings.color_depth = "32"
    render.filepath = args.out
    bpy.ops.render.render(write_still=True)


main()

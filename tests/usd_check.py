"""Reads a bake's scene.usda with Pixar's USD (PyPI usd-core) as lodplan's tests do: runs every
registered validator (what usdchecker runs since OpenUSD 25.x) and prints, as JSON, the errors,
the stage metadata, each Mesh's triangle count and each material's texture files, UV
transform and, for its normal map, the transform and wrap modes it reads with.

    .venv/bin/python tests/usd_check.py BAKE/scene.usda
"""
import json
import sys

from pxr import Sdf, Usd, UsdGeom, UsdShade, UsdValidation

path = sys.argv[1]
stage = Usd.Stage.Open(path)
registry = UsdValidation.ValidationRegistry()
validators = registry.GetOrLoadAllValidators()
context = UsdValidation.ValidationContext(validators)
errors = []
for error in context.Validate(stage):
    if error.GetType() == UsdValidation.ValidationErrorType.Error:
        errors.append(error.GetErrorAsString())
meshes = {}
materials = {}
cameras = []
for prim in stage.Traverse():
    if prim.IsA(UsdGeom.Mesh):
        mesh = UsdGeom.Mesh(prim)
        counts = mesh.GetFaceVertexCountsAttr().Get()
        st = UsdGeom.PrimvarsAPI(prim).GetPrimvar("st")
        binding = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()[0]
        meshes[str(prim.GetPath())] = {
            "triangles": len(counts),
            "all_triangles": all(c == 3 for c in counts),
            "points": len(mesh.GetPointsAttr().Get()),
            "normals": len(mesh.GetNormalsAttr().Get() or []),
            "st": len(st.Get() or []) if st else 0,
            "material": str(binding.GetPath()) if binding else None,
        }
    elif prim.IsA(UsdShade.Material):
        files = []
        for shader in prim.GetChildren():
            file = shader.GetAttribute("inputs:file")
            if file and file.Get() is not None:
                files.append(file.Get().path)
        def transform_of(name):
            transform = prim.GetChild(name)
            if not transform:
                return None
            return {key: list(transform.GetAttribute("inputs:" + key).Get())
                    if key != "rotation" else transform.GetAttribute("inputs:rotation").Get()
                    for key in ("scale", "rotation", "translation")}
        normal = None
        reader = prim.GetChild("Normal")
        if reader:
            normal = {
                "file": reader.GetAttribute("inputs:file").Get().path,
                "transform": transform_of("NormalTransform"),
                "wrap": [reader.GetAttribute("inputs:wrapS").Get(),
                         reader.GetAttribute("inputs:wrapT").Get()],
            }
        materials[str(prim.GetPath())] = {
            "files": files, "uv_transform": transform_of("Transform"), "normal": normal,
        }
    elif prim.IsA(UsdGeom.Camera):
        cameras.append(str(prim.GetPath()))
print(json.dumps({
    "errors": errors,
    "up_axis": UsdGeom.GetStageUpAxis(stage),
    "meters_per_unit": UsdGeom.GetStageMetersPerUnit(stage),
    "meshes": meshes,
    "materials": materials,
    "cameras": cameras,
}, indent=1))

"""Reads a bake's scene.usda with Pixar's USD (PyPI usd-core) as lodplan's tests do: runs every
registered validator (what usdchecker runs since OpenUSD 25.x) and prints, as JSON, the errors,
the stage metadata, each Mesh's triangle count and each material's texture files and UV
transform.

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
        transform = prim.GetChild("Transform")
        uv = None
        if transform:
            uv = {name: list(transform.GetAttribute("inputs:" + name).Get())
                  if name != "rotation" else transform.GetAttribute("inputs:rotation").Get()
                  for name in ("scale", "rotation", "translation")}
        materials[str(prim.GetPath())] = {"files": files, "uv_transform": uv}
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

"""The Python package against the command line and an outside referee (pymeshlab), on the
bundled demo scene. Run by ./scripts/test in .venv after `pip install ./python`; LODPLAN_BIN
names the lodplan binary to compare with."""

import json
import os
import re
import signal
import subprocess
import threading
from pathlib import Path

import numpy as np
import pymeshlab
import pytest

import lodplan

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "terrain_fixtures" / "demo" / "scene.json"


def cli():
    binary = os.environ.get("LODPLAN_BIN", str(ROOT / "target" / "debug" / "lodplan"))
    if not Path(binary).is_file():
        pytest.fail(f"no lodplan binary at {binary} (set LODPLAN_BIN)")
    return binary


def test_a_plan_from_python_is_the_cli_plan_byte_for_byte(tmp_path):
    path = tmp_path / "plan.json"
    for extra, kwargs in [
        ([], {}),
        (["--pixel-error", "4", "--budget-mb", "3"], {"pixel_error": 4, "budget_mb": 3}),
        (["--silhouette-error", "1"], {"silhouette_error": 1}),
    ]:
        subprocess.run(
            [cli(), "plan", str(DEMO), "--backend", "cpu", "--reproducible", "-o", str(path)] + extra,
            check=True,
            capture_output=True,
        )
        plan = lodplan.plan(DEMO, backend="cpu", reproducible=True, **kwargs)
        assert plan.to_json() == path.read_text(), kwargs
        # The same plan as Python objects.
        names = [t.name for t in plan.textures]
        assert names == [t["name"] for t in plan.to_dict()["textures"]]
        terrain = next(o for o in plan.objects if o.name == "terrain")
        assert len(terrain.regions) > 1
        # Unseen regions have no footprint (null), seen ones a positive one.
        assert all(r.level >= 0 for r in terrain.regions)
        footprints = [r.world_per_pixel for r in terrain.regions if r.world_per_pixel is not None]
        assert footprints and min(footprints) > 0


def test_a_baked_terrain_from_numpy_is_watertight_inside_its_border(tmp_path):
    out = tmp_path / "bake"
    calls = []
    bake = lodplan.bake(DEMO, out, backend="cpu", no_uniform=True, progress=lambda d, t: calls.append((d, t)))
    assert (out / "manifest.json").is_file() and (out / "scene.gltf").is_file()
    assert calls and calls[-1][0] == calls[-1][1] > 0, calls[-3:]
    mesh = bake.terrain_mesh("terrain")
    terrain = next(o for o in bake.manifest.objects if o.name == "terrain")
    assert len(mesh.indices) == terrain.triangles
    assert mesh.positions.shape == mesh.normals.shape == (len(mesh.uvs), 3)
    assert np.isfinite(mesh.positions).all() and np.isfinite(mesh.normals).all()
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=mesh.positions.astype(np.float64), face_matrix=mesh.indices.astype(np.int32)))
    topology = ms.get_topological_measures()
    assert topology["non_two_manifold_edges"] == 0
    assert topology["connected_components_number"] == 1
    # Every open edge lies on the terrain's rectangle: none inside it.
    lo, hi = mesh.uvs.min(axis=0), mesh.uvs.max(axis=0)
    on_border = lambda uv: bool(np.isclose(uv, lo).any() or np.isclose(uv, hi).any())
    edges = {}
    for a, b, c in mesh.indices.tolist():
        for e in ((a, b), (b, c), (c, a)):
            key = tuple(sorted(e))
            edges[key] = edges.get(key, 0) + 1
    open_edges = [e for e, n in edges.items() if n == 1]
    assert len(open_edges) == topology["boundary_edges"] > 0
    inside = [e for e in open_edges if not (on_border(mesh.uvs[e[0]]) and on_border(mesh.uvs[e[1]]))]
    assert inside == []


def test_a_missing_scene_raises_with_its_path():
    missing = ROOT / "no" / "such" / "scene.json"
    with pytest.raises(lodplan.LodplanError, match=re.escape(str(missing))):
        lodplan.plan(missing)
    # A bad option is lodplan's refusal too, naming the flag.
    with pytest.raises(lodplan.LodplanError, match="pixel-error"):
        lodplan.plan(DEMO, backend="cpu", pixel_error=-1)


def test_an_interrupted_bake_leaves_no_output(tmp_path):
    out = tmp_path / "bake"
    # Ctrl-C as an interactive interpreter takes it: a shell that starts a command in the
    # background (CI's may) leaves SIGINT ignored, and Python then installs no handler.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            lodplan.bake(DEMO, out, backend="cpu")
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [], "no staging folder left"


@pytest.mark.parametrize("page", ["README.md", "docs/src/python.md"])
def test_the_documented_example_runs(tmp_path, page):
    text = (ROOT / page).read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    # Its output folder, in a temporary one.
    code = re.sub(r'"out/([\w-]+)"', lambda m: repr(str(tmp_path / m.group(1))), code)
    result = subprocess.run(
        [os.sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
    )
    assert result.returncode == 0, result.stderr


def test_compare_returns_the_report_it_writes(tmp_path):
    out = tmp_path / "cmp"
    report = lodplan.compare(
        DEMO, out, backend="cpu", render=(160, 90), reference_size=64,
        pixel_errors=[16], levels=3, hausdorff_samples=2000,
    )
    written = json.loads((out / "compare.json").read_text())
    assert report.to_dict() == written
    assert report.reference.level == 3
    series = {p.series for p in report.points}
    assert {"uniform", "planned-edge", "planned-error"} <= series, series

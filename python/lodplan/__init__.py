"""lodplan from Python: plan, bake and compare precomputed content at the detail a render needs.

Every call is the command of the same name (``lodplan plan``, ``lodplan bake``, ``lodplan
compare``) with its options as keyword arguments (``budget_mb=5`` is ``--budget-mb 5``), parsed
by the command's own parser: the same defaults, the same refusals, and the plan file byte for
byte. Work runs outside the GIL; a failure raises :class:`LodplanError` with lodplan's message,
which names the file and the field.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any, Callable, Optional, Sequence, Union

import numpy as np

from . import _lodplan
from ._lodplan import LodplanError

__all__ = [
    "LodplanError",
    "Plan",
    "Bake",
    "TerrainMesh",
    "Record",
    "plan",
    "bake",
    "compare",
]

PathLike = Union[str, "os.PathLike[str]"]


class Record:
    """A JSON object of lodplan's files with attribute access (``texture.width``); nested
    objects are records too, lists are lists. ``to_dict()`` gives the JSON object."""

    __slots__ = ("_data",)

    def __init__(self, data: dict):
        self._data = data

    def __getattr__(self, name: str) -> Any:
        try:
            return _wrap(self._data[name])
        except KeyError:
            raise AttributeError(f"{type(self).__name__} has no field {name!r}") from None

    def __dir__(self):
        return sorted(self._data)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Record) and self._data == other._data

    def __repr__(self) -> str:
        name = self._data.get("name")
        label = f" {name!r}" if isinstance(name, str) else ""
        return f"<{type(self).__name__}{label}: {', '.join(sorted(self._data))}>"

    def to_dict(self) -> dict:
        """The JSON object, as lodplan wrote it."""
        return self._data


def _wrap(value: Any) -> Any:
    if isinstance(value, dict):
        return Record(value)
    if isinstance(value, list):
        return [_wrap(v) for v in value]
    return value


class Plan:
    """A plan: per texture the size to bake or resize it to, per terrain its regions and their
    levels and tolerances (``lodplan plan``'s file). ``to_json()`` is that file's text."""

    def __init__(self, text: str):
        self._text = text
        self._data = json.loads(text)

    def to_json(self) -> str:
        """The plan file's text, byte for byte what ``lodplan plan -o`` writes."""
        return self._text

    @property
    def textures(self) -> list:
        """Every texture: ``name``, ``width``, ``height``, ``reference``, ``bytes``,
        ``status``, ``source``, ``required`` ..."""
        return [Record(t) for t in self._data["textures"]]

    @property
    def objects(self) -> list:
        """Every object: ``name``, ``status``, ``source``, ``pixels``, and for a terrain its
        ``regions`` (``index``, ``leaves``, ``level``, ``world_per_pixel`` ...)."""
        return [Record(o) for o in self._data["objects"]]

    @property
    def totals(self) -> Record:
        """Texture bytes planned against their reference sizes."""
        return Record(self._data["totals"])

    def to_dict(self) -> dict:
        """The plan as a JSON object."""
        return self._data

    def __repr__(self) -> str:
        return f"<Plan: {len(self._data['textures'])} textures, {len(self._data['objects'])} objects>"


class TerrainMesh:
    """A terrain's planned mesh as numpy arrays: ``positions`` (N x 3 float32, the terrain's
    frame, as the baked OBJ has it), ``normals`` (N x 3, the height field's), ``uvs`` (N x 2),
    ``indices`` (M x 3 uint32, counter-clockwise seen from above) and ``regions`` (M, each
    triangle's region of the plan)."""

    __slots__ = ("positions", "normals", "uvs", "indices", "regions")

    def __init__(self, arrays: dict):
        self.positions: np.ndarray = arrays["positions"]
        self.normals: np.ndarray = arrays["normals"]
        self.uvs: np.ndarray = arrays["uvs"]
        self.indices: np.ndarray = arrays["indices"]
        self.regions: np.ndarray = arrays["regions"]

    def __repr__(self) -> str:
        return f"<TerrainMesh: {len(self.positions)} vertices, {len(self.indices)} triangles>"


class Bake:
    """A finished bake in ``out``: its ``manifest`` (``manifest.json``), its ``plan``, and
    every terrain's planned mesh in memory (:meth:`terrain_mesh`)."""

    def __init__(self, baked: Any, out: Path):
        self._baked = baked
        self.out = out
        self.manifest = Record(json.loads(baked.manifest_json()))
        self.plan = Plan(baked.plan_json())

    def terrain_mesh(self, name: str) -> TerrainMesh:
        """The planned mesh of terrain object ``name`` (all its tiles as one), made again in
        memory exactly as the bake made it: no file is read."""
        return TerrainMesh(self._baked.terrain_mesh(name))

    def __repr__(self) -> str:
        return f"<Bake in {str(self.out)!r}>"


def _arguments(options: dict) -> list:
    """Keyword arguments as the command line takes them: ``budget_mb=5`` is ``--budget-mb 5``,
    ``True`` a bare flag, ``None`` and ``False`` nothing, a sequence comma-joined."""
    args = []
    for key, value in options.items():
        if value is None or value is False:
            continue
        flag = "--" + key.replace("_", "-")
        if value is True:
            args.append(flag)
        elif isinstance(value, (list, tuple)):
            args.append(f"{flag}={','.join(str(v) for v in value)}")
        else:
            text = os.fspath(value) if isinstance(value, os.PathLike) else str(value)
            # `--flag=value`: a value such as -1 is not taken for a flag.
            args.append(f"{flag}={text}")
    return args


def plan(
    scene: PathLike,
    *,
    backend: str = "auto",
    reproducible: bool = False,
    target: Optional[str] = None,
    budget_mb: Optional[float] = None,
    formula: Optional[str] = None,
    metric: Optional[str] = None,
    mesher: Optional[str] = None,
    pixel_error: Optional[float] = None,
    silhouette_error: Optional[float] = None,
    reflections: Optional[str] = None,
    per_view: bool = False,
    camera: Optional[str] = None,
) -> Plan:
    """Runs the prepass on ``scene`` (a scene JSON or a glTF file) and plans it, as ``lodplan
    plan`` does. ``reproducible=True`` writes zeros for timings, so the same scene gives the
    same plan byte for byte; the other options override the scene's ``plan`` settings."""
    options = dict(locals())
    scene = options.pop("scene")
    return Plan(_lodplan.plan(["plan", os.fspath(scene)] + _arguments(options)))


def bake(
    scene: PathLike,
    out: PathLike,
    *,
    plan: Optional[Union[Plan, PathLike]] = None,
    force: bool = False,
    tile_leaves: Optional[int] = None,
    uniform: Optional[int] = None,
    no_uniform: bool = False,
    texture_format: Optional[str] = None,
    max_memory_gb: Optional[float] = None,
    backend: str = "auto",
    reproducible: bool = False,
    target: Optional[str] = None,
    budget_mb: Optional[float] = None,
    formula: Optional[str] = None,
    metric: Optional[str] = None,
    mesher: Optional[str] = None,
    pixel_error: Optional[float] = None,
    silhouette_error: Optional[float] = None,
    reflections: Optional[str] = None,
    per_view: bool = False,
    camera: Optional[str] = None,
    progress: Optional[Callable[[int, int], Any]] = None,
) -> Bake:
    """Plans ``scene`` (or takes ``plan``: a :class:`Plan` or a plan file) and bakes it into
    ``out`` as ``lodplan bake`` does: textures at their planned sizes, the planned terrain
    meshes, a uniform reference, glTF and USD, ``manifest.json``. ``out`` appears complete or
    not at all, also when the bake is interrupted (Ctrl-C raises KeyboardInterrupt once the
    staged output is discarded). ``progress(done, total)`` is called about ten times a second
    with the texel rows synthesized."""
    options = dict(locals())
    for key in ("scene", "out", "plan", "progress"):
        options.pop(key)
    out = Path(out)
    with tempfile.TemporaryDirectory(prefix="lodplan-") as work:
        if isinstance(plan, Plan):
            path = Path(work) / "plan.json"
            path.write_text(plan.to_json())
            plan = path
        args = ["bake", os.fspath(scene), "--out", os.fspath(out)]
        if plan is not None:
            args += ["--plan", os.fspath(plan)]
        baked = _lodplan.bake(args + _arguments(options), progress)
    return Bake(baked, out)


def compare(
    scene: PathLike,
    out: PathLike,
    *,
    force: bool = False,
    pixel_errors: Optional[Sequence[float]] = None,
    render: Optional[Union[str, Sequence[int]]] = None,
    reference_size: Optional[int] = None,
    levels: Optional[int] = None,
    mesher: Optional[str] = None,
    silhouette_error: Optional[float] = None,
    peers: Optional[Sequence[str]] = None,
    tin_tolerances: Optional[Sequence[float]] = None,
    hausdorff_samples: Optional[int] = None,
    max_reference_triangles: Optional[int] = None,
    budgets: Optional[Sequence[float]] = None,
    budget_mb: Optional[float] = None,
    target: Optional[str] = None,
    referee: Optional[str] = None,
    supersample: Optional[int] = None,
    samples: Optional[int] = None,
    dicing_rates: Optional[Sequence[float]] = None,
    backend: str = "auto",
    camera: Optional[str] = None,
) -> Record:
    """Bakes, renders and measures uniform subdivision, the peers and the plan at each of
    ``pixel_errors`` against a reference, as ``lodplan compare`` does (``out`` gets
    ``compare.json``, ``compare.md``, charts and images); returns ``compare.json`` as a
    record (``points``, ``equal_error``, ``reference`` ...). ``render`` is ``"640x360"`` or
    ``(640, 360)``."""
    options = dict(locals())
    scene, out = options.pop("scene"), options.pop("out")
    if isinstance(render, (list, tuple)):
        options["render"] = "x".join(str(v) for v in render)
    args = ["compare", os.fspath(scene), "--out", os.fspath(out)] + _arguments(options)
    return Record(json.loads(_lodplan.compare(args)))

"""The guide's result tables, rendered from the files in docs/results that the commands wrote.

A table in docs/src/*.md stands between `<!-- results: KIND DIR -->` and `<!-- end results -->`;
DIR (under docs/results) holds the command's own output and `meta.json` (the command, the
machine, the commit, the date). `python3 tests/results_tables.py` fails when a table no longer
matches its file (./scripts/test runs it); `--write` renders them again after a re-measurement
(re-measuring is the command in meta.json, not CI: most take longer than CI allows).
"""

import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"(<!-- results: (\S+) (\S+) -->\n)(.*?)(<!-- end results -->)", re.S)


def ratio(x):
    return "-" if x is None else f"{x:.2f}x"


def compare_equal_error(data):
    points = {p["label"]: p for p in data["points"]}
    rows = [
        "| target | triangles | geometry MB | MSE | uniform at equal MSE | uniform / plan, geometry | greedy TIN / plan, geometry |",
        "|---:|---:|---:|---:|---|---:|---:|",
    ]
    for e in data["equal_error"]:
        p = points[e["planned"]]
        if p["series"] != "planned-error" or p.get("pixel_error") is None:
            continue
        rows.append(
            f"| {p['pixel_error']:g} px | {p['triangles']:,} | {p['geometry_bytes'] / 1e6:.3f} | "
            f"{p['mse']:.3f} | {e.get('uniform') or '-'} | {ratio(e.get('interpolated_geometry_ratio'))} | "
            f"{ratio(e.get('tin_geometry_ratio'))} |"
        )
    return rows


def compare_points(data):
    r = data["reference"]
    k = r.get("cells_per_texel")
    reference = (
        f"the texel grid at {k} x {k} cells per texel, {r['triangles']:,} triangles "
        f"(MSE {r['half_grid_mse']:.3f} against the grid at {k // 2})"
        if k else f"uniform level {r['level']}, {r['triangles']:,} triangles"
    )
    rows = [
        f"Reference: {reference}.",
        "",
        "| series | setting | triangles | geometry MB | MSE | geometry MSE | FLIP |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for p in data["points"]:
        if p["series"] not in ("uniform", "tin", "planned-error"):
            continue
        setting = (
            f"level {p['level']}" if p["series"] == "uniform"
            else f"{p['tolerance']:.3g} vertical" if p["series"] == "tin"
            else f"{p['pixel_error']:g} px"
        )
        rows.append(
            f"| {p['series']} | {setting} | {p['triangles']:,} | {p['geometry_bytes'] / 1e6:.3f} | "
            f"{p['mse']:.2f} | {p['geometry_mse']:.2f} | {p['flip']:.3f} |"
        )
    return rows


def bench_demo(data):
    rows = [
        "| build | median wall | peak resident | speed vs baseline | peak vs baseline |",
        "|---|---:|---:|---:|---:|",
    ]
    for i, r in enumerate(data["demo"]):
        name = "this build" if i == 0 else f"baseline ({Path(r['binary']).name})"
        rows.append(
            f"| {name} | {r['median_s']:.1f} s | {r['peak_mb']:.0f} MB | "
            f"{ratio(r.get('speed_vs_baseline'))} | {ratio(r.get('peak_vs_baseline'))} |"
        )
    return rows


KINDS = {
    "compare-equal-error": ("compare.json", compare_equal_error),
    "compare-points": ("compare.json", compare_points),
    "bench-demo": ("bench.json", bench_demo),
}


def render(kind, folder):
    name, rows_of = KINDS[kind]
    folder = ROOT / "docs" / "results" / folder
    data = json.loads((folder / name).read_text())
    meta = json.loads((folder / "meta.json").read_text())
    rows = rows_of(data)
    rows.append("")
    rows.append(
        f"Measured by `{meta['command']}` on {meta['machine']}, commit {meta['commit']}, "
        f"{meta['date']} (`docs/results/{folder.name}/{name}`)."
    )
    return "\n".join(rows) + "\n"


def main():
    write = "--write" in sys.argv[1:]
    stale, count = [], 0
    for page in sorted((ROOT / "docs" / "src").glob("*.md")):
        text = page.read_text()

        def fill(m):
            nonlocal count
            count += 1
            table = render(m.group(2), m.group(3))
            if table != m.group(4):
                stale.append(f"{page.relative_to(ROOT)}: {m.group(2)} {m.group(3)}")
            return m.group(1) + table + m.group(5)

        new = BLOCK.sub(fill, text)
        if write and new != text:
            page.write_text(new)
    if count == 0:
        sys.exit("results_tables: no result table found: is the marker syntax broken?")
    if stale and not write:
        sys.exit("tables that no longer match their files (run tests/results_tables.py --write):\n  " + "\n  ".join(stale))
    print(f"results_tables: {count} tables {'written' if write else 'match their files'}")


if __name__ == "__main__":
    main()

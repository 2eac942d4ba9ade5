"""Every relative link of the README, ARCHITECTURE.md and the guide (docs/src) names a file
that exists, and every chapter of the guide is in its SUMMARY.md. Run by ./scripts/test (mdBook
itself fails on a SUMMARY entry without its file, not on a broken link inside a chapter)."""

import re
import sys
from pathlib import Path

root = Path(__file__).resolve().parents[1]
pages = [root / "README.md", root / "ARCHITECTURE.md", *sorted((root / "docs" / "src").glob("*.md"))]
link = re.compile(r"\]\(([^)\s]+)\)")
broken = []
for page in pages:
    text = page.read_text()
    # Links inside code blocks are code, not links.
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    for target in link.findall(text):
        if re.match(r"[a-z]+:", target) or target.startswith("#"):
            continue
        path = target.split("#", 1)[0]
        if path and not (page.parent / path).exists():
            broken.append(f"{page.relative_to(root)}: {target}")
summary = (root / "docs" / "src" / "SUMMARY.md").read_text()
listed = set(link.findall(summary))
for chapter in sorted((root / "docs" / "src").glob("*.md")):
    if chapter.name != "SUMMARY.md" and chapter.name not in listed:
        broken.append(f"docs/src/{chapter.name}: not in SUMMARY.md")
if broken:
    print("broken links:\n  " + "\n  ".join(broken), file=sys.stderr)
    sys.exit(1)
print(f"check_doc_links: {len(pages)} pages, every relative link resolves")

"""The README's gallery: a handful of a reproduce report's figures, copied byte for byte beside a manifest.

``battctl reproduce --quick --gallery docs/gallery`` (or :func:`write_gallery` on a report already written)
copies the figures of :data:`GALLERY` out of ``OUT/report/`` and writes ``MANIFEST.json``: per image, the
thesis figure number, the registry's caption, the report nodes it was drawn from and their content keys,
its size and SHA-256; for the whole set, the battctl version, git commit, SUNDIALS major version and mode
(quick or full) that the report's header names.  The images are the report's own PNGs (7 x 4.4 in at
90 dpi, about 630 x 400 px), so the gallery shows exactly what the report shows.
"""
from __future__ import annotations

import hashlib
import json
import os
import shutil
import struct
import warnings
from pathlib import Path
from typing import Sequence

from .figures import FIGURES, NODES, figure_file

#: The thesis figures of the gallery, in the README's order: the film-growth map, the fitted trip lengths,
#: blending against CDCS, the film-vs-economy Pareto set and the switched charge of Chapter 4.
GALLERY = ("2.6", "2.16", "3.4", "3.14", "4.5")

#: Above this a gallery image is too heavy for a README page [bytes] (a warning, not an error).
MAX_BYTES = 120_000

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

#: The report header's fields the manifest copies (header field -> manifest key).
HEADER_FIELDS = {"battctl": "battctl_version", "git commit": "git_commit", "mode": "mode",
                 "SUNDIALS major version": "sundials_major"}


def png_size(data: bytes) -> tuple[int, int]:
    """Width and height [px] of a PNG from its IHDR chunk; ValueError if ``data`` is not a PNG."""
    if data[:8] != PNG_SIGNATURE or data[12:16] != b"IHDR":
        raise ValueError("data: not a PNG file (no PNG signature and IHDR chunk)")
    return struct.unpack(">II", data[16:24])


def read_header(report: Path) -> dict:
    """The field/value table at the top of ``report/index.md`` as a dict of strings."""
    out = {}
    for line in (Path(report) / "index.md").read_text().splitlines():
        if line.startswith("## "):
            break
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if line.startswith("|") and len(cells) == 2 and cells[0] not in ("field", "---"):
            out[cells[0]] = cells[1]
    return out


def _report_folder(report: os.PathLike) -> Path:
    root = Path(report)
    for cand in (root, root / "report"):
        if (cand / "index.md").is_file():
            return cand
    raise FileNotFoundError(f"report: no index.md in {root} or {root / 'report'} (run `battctl reproduce` first)")


def write_gallery(report: os.PathLike, dest: os.PathLike, numbers: Sequence[str] = GALLERY) -> Path:
    """Copy the report's figures ``numbers`` into ``dest`` and write ``dest/MANIFEST.json``.

    Parameters
    ----------
    report : path
        A ``battctl reproduce`` output folder, or its ``report/`` folder (``index.md`` and the
        ``fig_*.png`` of :func:`battctl.reproduce.figures.write_figures`).
    dest : path
        The gallery folder (made if absent).  Images listed by a previous manifest there and not
        selected now are removed; no other file is touched.
    numbers : sequence of str
        Thesis figure numbers known to :data:`battctl.reproduce.figures.FIGURES`.

    Returns
    -------
    Path
        The manifest's path.
    """
    folder = _report_folder(report)
    captions = {num: caption for num, caption, _ in FIGURES}
    if isinstance(numbers, str) or not numbers:
        raise TypeError(f"numbers: expected a non-empty sequence of figure numbers, got {numbers!r}")
    unknown = [n for n in numbers if n not in captions]
    if unknown:
        raise ValueError(f"numbers: {unknown} are not figures of the report ({', '.join(captions)})")
    if len(set(numbers)) != len(numbers):
        raise ValueError(f"numbers: {list(numbers)} names a figure twice")
    head = read_header(folder)
    missing = [k for k in HEADER_FIELDS if k not in head]
    if missing:
        raise ValueError(f"report: {folder / 'index.md'} has no header field(s) {missing}")
    if head["git commit"].endswith("-dirty") or head["git commit"] == "not a git checkout":
        warnings.warn(f"report: made from {head['git commit']!r}; a committed gallery should come from a clean "
                      "checkout (its manifest names the commit)", stacklevel=2)
    log_file = folder.parent / "run_log.json"
    keys = {r["node"]: r["key"] for r in json.loads(log_file.read_text())} if log_file.is_file() else {}
    out = Path(dest)
    out.mkdir(parents=True, exist_ok=True)
    manifest_path = out / "MANIFEST.json"
    images = []
    for num in numbers:
        src = folder / figure_file(num)
        if not src.is_file():
            raise FileNotFoundError(f"report: {src} is missing (figure {num})")
        data = src.read_bytes()
        width, height = png_size(data)
        if len(data) > MAX_BYTES:
            warnings.warn(f"figure {num}: {len(data)} bytes, more than a README image should weigh ({MAX_BYTES})",
                          stacklevel=2)
        shutil.copyfile(src, out / src.name)
        images.append({"file": src.name, "figure": num, "caption": captions[num], "nodes": list(NODES[num]),
                       "node_keys": {n: keys.get(n, "unknown") for n in NODES[num]}, "width_px": width,
                       "height_px": height, "bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()})
    if manifest_path.is_file():
        kept = {im["file"] for im in images}
        for old in json.loads(manifest_path.read_text()).get("images", []):
            stale = out / Path(old.get("file", "")).name
            if old.get("file") and stale.name not in kept and stale.suffix == ".png" and stale.is_file():
                stale.unlink()
    manifest = {"generator": "battctl.reproduce.gallery.write_gallery",
                **{key: head[field] for field, key in HEADER_FIELDS.items()},
                "command": f"battctl reproduce --{head['mode']} --gallery {dest}", "images": images}
    manifest_path.write_text(json.dumps(manifest, indent=1) + "\n")
    return manifest_path

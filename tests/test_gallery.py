"""The README gallery (docs/gallery, issue 24): what the README shows is what the manifest lists, the
manifest names figures the report's registry knows, the images are real PNGs of README size made from a
commit of this history, and a ``--quick`` run regenerates the same files (slow) -- generated, not pasted."""
from __future__ import annotations

import hashlib
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from battctl.reproduce.figures import FIGURES, NODES, figure_file
from battctl.reproduce.gallery import GALLERY, MAX_BYTES, png_size, write_gallery

ROOT = Path(__file__).resolve().parents[1]
GALLERY_DIR = ROOT / "docs" / "gallery"
#: ![alt](path) of an image of the gallery, in the README (docs/gallery/...) or a docs page (gallery/...)
IMAGE = re.compile(r"!\[([^\]]*)\]\(((?:docs/)?gallery/[^)\s]+)\)")


def manifest(folder: Path = GALLERY_DIR) -> dict:
    return json.loads((folder / "MANIFEST.json").read_text())


def by_file(m: dict) -> dict:
    return {im["file"]: im for im in m["images"]}


def test_readme_shows_every_manifest_image_under_its_figure_number():
    text = (ROOT / "README.md").read_text()
    refs = IMAGE.findall(text)
    images = by_file(manifest())
    assert sorted(Path(p).name for _, p in refs) == sorted(images), "README gallery != docs/gallery/MANIFEST.json"
    for alt, path in refs:
        assert (ROOT / path).is_file(), path
        assert alt.startswith(f"Fig. {images[Path(path).name]['figure']}:"), (alt, path)
    gal = text.split("## Gallery", 1)[1].split("\n## ", 1)[0]
    assert manifest()["command"] in gal and "--quick" in gal            # how to regenerate them
    for im in images.values():                                            # a caption per image
        assert re.search(rf"\*\*Fig\. {re.escape(im['figure'])}\*\*", gal), im["figure"]


def test_docs_link_the_gallery():
    page = (ROOT / "docs" / "reproduce.md").read_text()
    refs = IMAGE.findall(page)
    assert refs and all((ROOT / "docs" / p).is_file() for _, p in refs)
    assert {Path(p).name for _, p in refs} <= set(by_file(manifest()))
    assert "--gallery docs/gallery" in page
    assert "reproduce.md#the-readme-gallery" in (ROOT / "docs" / "index.md").read_text()


def test_manifest_names_figures_of_the_report_registry():
    m = manifest()
    captions = {num: cap for num, cap, _ in FIGURES}
    assert [im["figure"] for im in m["images"]] == list(GALLERY), "GALLERY changed: regenerate docs/gallery"
    for im in m["images"]:
        num = im["figure"]
        assert num in captions, f"Fig. {num} is not in battctl.reproduce.figures.FIGURES any more"
        assert im["file"] == figure_file(num) and im["nodes"] == list(NODES[num])
        assert im["caption"] == captions[num], f"Fig. {num}'s caption changed: regenerate docs/gallery"
        assert set(im["node_keys"]) == set(NODES[num]) and all(re.fullmatch(r"[0-9a-f]{64}", k)
                                                                 for k in im["node_keys"].values())
    assert m["mode"] in ("quick", "full") and re.fullmatch(r"\d+\.\d+\.\d+\S*", m["battctl_version"])
    assert m["sundials_major"] in ("6", "7")
    listed = {im["file"] for im in m["images"]} | {"MANIFEST.json"}
    assert {p.name for p in GALLERY_DIR.iterdir()} == listed, "docs/gallery holds files the manifest does not list"


def test_images_are_pngs_of_readme_size_with_content():
    from matplotlib.image import imread

    for im in manifest()["images"]:
        path = GALLERY_DIR / im["file"]
        data = path.read_bytes()
        assert len(data) == im["bytes"] <= MAX_BYTES and hashlib.sha256(data).hexdigest() == im["sha256"]
        assert png_size(data) == (im["width_px"], im["height_px"])
        pix = imread(path)
        assert pix.shape[:2] == (im["height_px"], im["width_px"])
        assert 400 <= pix.shape[1] <= 1200 and 250 <= pix.shape[0] <= 900
        grey = pix[..., :3].mean(axis=2)
        # a plot, not a blank or flat image: white margins, dark ink (axes, text) and many colours
        assert 0.2 < np.mean(grey > 0.95) < 0.995 and np.mean(grey < 0.3) > 0.005, im["file"]
        assert len(np.unique(pix[..., :3].reshape(-1, 3), axis=0)) > 50, im["file"]


def _git(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=30)


def test_manifest_commit_is_in_this_history():
    if shutil.which("git") is None or _git("rev-parse", "--is-inside-work-tree").stdout.strip() != "true":
        pytest.skip("not a git checkout")
    commit = manifest()["git_commit"]
    assert not commit.endswith("-dirty"), f"the gallery was made from a modified checkout ({commit})"
    if _git("cat-file", "-e", f"{commit}^{{commit}}").returncode != 0:
        if _git("rev-parse", "--is-shallow-repository").stdout.strip() == "true":
            pytest.skip(f"a shallow clone without {commit}")
        pytest.fail(f"the manifest's commit {commit} is not in this repository")
    r = _git("merge-base", "--is-ancestor", commit, "HEAD")
    assert r.returncode == 0, f"{commit} is not an ancestor of HEAD: regenerate docs/gallery"


# --- the generator on a synthetic report ---------------------------------------------------------------

def _tiny_report(root: Path, numbers=("2.6", "3.4"), commit: str = "0123456789ab") -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rep = root / "report"
    rep.mkdir(parents=True)
    head = {"battctl": "0.1.0", "git commit": commit, "mode": "quick", "SUNDIALS major version": "6"}
    (rep / "index.md").write_text("# r\n\n| field | value |\n| --- | --- |\n"
                                  + "".join(f"| {k} | {v} |\n" for k, v in head.items()) + "\n## Wall\n")
    (root / "run_log.json").write_text(json.dumps([{"node": n, "key": "ab" * 32} for n in NODES["2.6"]]))
    for k, num in enumerate(numbers):
        fig = plt.figure(figsize=(2, 1.5))
        fig.add_subplot(111).plot([0, 1], [0, k])
        fig.savefig(rep / figure_file(num), dpi=50)
        plt.close(fig)
    return rep


def test_write_gallery_copies_bytes_and_names_the_header(tmp_path):
    rep = _tiny_report(tmp_path / "out")
    dest = tmp_path / "g"
    (dest).mkdir()
    (dest / "notes.txt").write_text("kept")
    m = json.loads(write_gallery(tmp_path / "out", dest, ("2.6", "3.4")).read_text())
    assert (m["git_commit"], m["mode"], m["battctl_version"]) == ("0123456789ab", "quick", "0.1.0")
    assert m["command"] == f"battctl reproduce --quick --gallery {dest}"
    for im in m["images"]:
        assert (dest / im["file"]).read_bytes() == (rep / im["file"]).read_bytes()
    assert m["images"][0]["node_keys"] == {"film_map": "ab" * 32}
    assert m["images"][1]["node_keys"] == {"strategies": "unknown"}          # not in the run log
    write_gallery(rep, dest, ("3.4",))                     # a smaller selection removes the old image only
    assert sorted(p.name for p in dest.iterdir()) == ["MANIFEST.json", "fig_3_4.png", "notes.txt"]


def test_write_gallery_names_bad_input(tmp_path):
    with pytest.raises(FileNotFoundError, match="report: no index.md"):
        write_gallery(tmp_path, tmp_path / "g")
    rep = _tiny_report(tmp_path / "out")
    with pytest.raises(ValueError, match=r"numbers: \['9.9'\] are not figures"):
        write_gallery(rep, tmp_path / "g", ("2.6", "9.9"))
    with pytest.raises(FileNotFoundError, match="figure 3.14"):
        write_gallery(rep, tmp_path / "g", ("3.14",))
    dirty = _tiny_report(tmp_path / "dirty", commit="0123456789ab-dirty")
    with pytest.warns(UserWarning, match="clean checkout"):
        write_gallery(dirty, tmp_path / "g", ("2.6",))


# --- regenerated from a real --quick run --------------------------------------------------------------

@pytest.mark.slow
def test_quick_run_regenerates_the_committed_gallery(reproduce_quick_run):
    """The session's ``battctl reproduce --quick --gallery`` run wrote the same files as docs/gallery: the
    same names, pixel sizes, figures and nodes, and byte sizes within a factor of 2."""
    fresh, committed = manifest(reproduce_quick_run / "gallery"), manifest()
    assert fresh["mode"] == committed["mode"] == "quick"
    new, old = by_file(fresh), by_file(committed)
    assert sorted(new) == sorted(old)
    for name, im in old.items():
        assert (new[name]["figure"], new[name]["nodes"]) == (im["figure"], im["nodes"])
        assert (new[name]["width_px"], new[name]["height_px"]) == (im["width_px"], im["height_px"])
        assert 0.5 < new[name]["bytes"] / im["bytes"] < 2.0, name
        assert (reproduce_quick_run / "gallery" / name).stat().st_size == new[name]["bytes"]

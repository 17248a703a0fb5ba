"""The full ``geoswim demo`` (run once per session by the ``demo_dir`` fixture of
conftest.py): every file the index links exists, the summary's findings are in range, the
images decode and are not blank, the animations have many frames."""

from __future__ import annotations

import json
import pathlib
from html.parser import HTMLParser
from typing import Any, List, Tuple

import numpy as np
import pytest

WITHHELD_B = 0.05


class _Links(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.links: List[Tuple[str, str, str]] = []  # (tag, attribute, value)
        self.alts: List[Tuple[str, str]] = []  # (src, alt) of every <img>

    def handle_starttag(self, tag: str, attrs: List[Tuple[str, Any]]) -> None:
        a = dict(attrs)
        for name in ("href", "src"):
            if a.get(name):
                self.links.append((tag, name, str(a[name])))
        if tag == "img":
            self.alts.append((str(a.get("src", "")), str(a.get("alt") or "")))


def _parse(demo_dir: pathlib.Path) -> _Links:
    p = _Links()
    p.feed((demo_dir / "index.html").read_text(encoding="utf-8"))
    return p


def _files(demo_dir: pathlib.Path) -> List[str]:
    return [v for (_, _, v) in _parse(demo_dir).links if not v.startswith("#")]


def _summary(demo_dir: pathlib.Path) -> Any:
    return json.loads((demo_dir / "demo.json").read_text(encoding="utf-8"))


def gif_frame_count(data: bytes) -> int:
    """Number of images in a GIF, by walking its blocks (GIF89a specification)."""
    assert data[:6] in (b"GIF87a", b"GIF89a"), data[:6]
    pos = 13
    flags = data[10]
    if flags & 0x80:
        pos += 3 * (1 << ((flags & 0x07) + 1))

    def skip_sub_blocks(p: int) -> int:
        while data[p] != 0:
            p += data[p] + 1
        return p + 1

    frames = 0
    while True:
        block = data[pos]
        if block == 0x3B:  # trailer
            return frames
        if block == 0x21:  # extension: label, then sub-blocks
            pos = skip_sub_blocks(pos + 2)
        elif block == 0x2C:  # image descriptor
            frames += 1
            local = data[pos + 9]
            pos += 10
            if local & 0x80:
                pos += 3 * (1 << ((local & 0x07) + 1))
            pos = skip_sub_blocks(pos + 1)  # LZW minimum code size, then the data
        else:
            raise AssertionError(f"unexpected GIF block 0x{block:02x} at byte {pos}")


def test_every_linked_file_exists(demo_dir: pathlib.Path) -> None:
    files = _files(demo_dir)
    assert len(files) > 40
    for f in files:
        assert not f.startswith("/") and "://" not in f, f"not a relative link: {f}"
        assert (demo_dir / f).is_file(), f"index.html links a missing file: {f}"
    kinds = {pathlib.Path(f).suffix for f in files}
    for kind in (".npz", ".csv", ".json", ".mcap", ".png", ".gif", ".html", ".toml"):
        assert kind in kinds, f"no {kind} file linked"
    for src, alt in _parse(demo_dir).alts:
        assert len(alt) > 15, f"{src} has no useful alt text"


def test_summary_reports_what_was_found(demo_dir: pathlib.Path) -> None:
    s = _summary(demo_dir)
    assert s["quick"] is False
    assert s["convention"] == "xi = -A alpha_dot"
    d = s["diagnosis"]
    assert d["effect"] == "elongation", d
    assert abs(d["b"] - WITHHELD_B) <= 0.3 * WITHHELD_B, d
    assert d["found_withheld"] is True
    assert s["robot"]["withheld"] == {"effect": "elongation", "law": "quadratic", "b": WITHHELD_B}
    o = s["optimal_gait"]
    assert o["efficiency"] == o["efficiency_x"]  # one sign: signed efficiency along x
    assert o["travel"] == ("-x" if o["efficiency"] < 0 else "+x")
    # the optimal gait beats the circle of the Python/CLI contract checks by a wide margin
    assert abs(o["efficiency"]) > 0.02
    assert s["empirical"]["supported"] > 100
    assert s["total_seconds"] < 600
    index = (demo_dir / "index.html").read_text(encoding="utf-8")
    assert "found the withheld elongation" in index
    assert "ξ = −A(α) α̇" in index


def test_images_decode_and_are_not_blank(demo_dir: pathlib.Path) -> None:
    mpimg = pytest.importorskip("matplotlib.image")
    pngs = [f for f in _files(demo_dir) if f.endswith(".png")]
    assert len(pngs) > 30
    for f in pngs:
        img = np.asarray(mpimg.imread(demo_dir / f))
        assert img.ndim == 3 and img.shape[0] > 200 and img.shape[1] > 200, (f, img.shape)
        assert float(img[..., :3].std()) > 0.02, f"{f} looks blank"
        # something is drawn in the middle half, not only axes and titles
        h, w = img.shape[:2]
        middle = img[h // 4 : 3 * h // 4, w // 4 : 3 * w // 4, :3]
        assert float(middle.std()) > 0.01, f"{f}: the middle is empty"


def test_animations_have_many_frames(demo_dir: pathlib.Path) -> None:
    gifs = [f for f in _files(demo_dir) if f.endswith(".gif")]
    assert {"optimal/swim.gif", "optimal/race.gif"} <= set(gifs)
    for f in gifs:
        n = gif_frame_count((demo_dir / f).read_bytes())
        assert n > 1, f"{f}: {n} frames"
        assert n == 121, f"{f}: {n} frames"
        # one palette and only the changed pixels per frame keep the file small
        size = (demo_dir / f).stat().st_size
        assert size < 1_500_000, f"{f}: {size} bytes"
    # the frame data: one row per backbone point and frame
    rows = (demo_dir / "optimal" / "swim.csv").read_text().splitlines()
    assert rows[0].startswith("swimmer,frame,t,")
    assert len(rows) - 1 >= 121 * 50


def test_animation_frames_composite_to_whole_pictures(demo_dir: pathlib.Path) -> None:
    """Decoded by an independent reader (Pillow, which applies the frames' disposal and
    transparency), every frame is a full picture and the swimmer moves."""
    image = pytest.importorskip("PIL.Image")
    for f in ("optimal/swim.gif", "optimal/race.gif"):
        with image.open(demo_dir / f) as im:
            frames = []
            for k in (0, im.n_frames // 2, im.n_frames - 1):
                im.seek(k)
                frames.append(np.asarray(im.convert("RGB"), dtype=float))
        for a in frames:
            assert a.std() > 10, f"{f}: a blank frame"
            assert (a.sum(axis=2) < 150).sum() > 500, f"{f}: nothing dark drawn"
        assert np.abs(frames[0] - frames[-1]).max() > 100, f"{f}: the swimmer does not move"


def test_before_after_velocities_match_the_diagnosis(demo_dir: pathlib.Path) -> None:
    """The before/after figure's data (velocity_N.csv) give back the per-log and pooled
    RMSEs of diagnosis.json, and the index shows the held-out circle's figure."""
    report = json.loads((demo_dir / "diagnosis" / "diagnosis.json").read_text(encoding="utf-8"))
    logs = report["gap"]["per_log"]
    assert len(logs) == 3
    sse = {"before": np.zeros(3), "after": np.zeros(3)}
    n = 0
    for i, log in enumerate(logs, start=1):
        data = np.genfromtxt(demo_dir / "diagnosis" / f"velocity_{i}.csv", delimiter=",", names=True)
        assert len(data) == log["frames"]
        for key, column in (("before", "nominal"), ("after", "after")):
            err = np.array(
                [data[f"{c}_measured"] - data[f"{c}_{column}"] for c in ("vx", "vy", "omega")]
            )
            rmse = np.sqrt((err**2).mean(axis=1))
            np.testing.assert_allclose(rmse, log[key]["rmse"], rtol=0, atol=1e-9)
            sse[key] += (err**2).sum(axis=1)
        n += len(data)
    for key in ("before", "after"):
        np.testing.assert_allclose(np.sqrt(sse[key] / n), report["gap"][key]["rmse"], rtol=0, atol=1e-9)
    circle = next(i for i, log in enumerate(logs, start=1) if log["name"].endswith("circle.mcap"))
    assert f"diagnosis/velocity_{circle}.png" in _files(demo_dir)


def test_logs_are_geoswim_mcap(demo_dir: pathlib.Path) -> None:
    logs = [f for f in _files(demo_dir) if f.endswith(".mcap")]
    assert len(logs) == 3
    for f in logs:
        data = (demo_dir / f).read_bytes()
        assert data[:8] == b"\x89MCAP0\r\n" and data[-8:] == b"\x89MCAP0\r\n", f

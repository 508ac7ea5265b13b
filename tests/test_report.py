"""The HTML report is one self-contained file; the mission video replays a record."""

from __future__ import annotations

import re
from html.parser import HTMLParser
from pathlib import Path

import pytest

from hopsim.batch.runner import run_batch
from hopsim.errors import UserError
from hopsim.report.html import write_report
from hopsim.testing import fakes

PLANNERS = ["normal", "protrusion"]


class _Refs(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.src: list[str] = []
        self.href: list[str] = []
        self.tags: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append(tag)
        for k, v in attrs:
            if k == "src":
                self.src.append(v or "")
            elif k == "href":
                self.href.append(v or "")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("rep") / "r"
    run_batch(["valley-plateau"], PLANNERS, "0-5", out=out, workers=2, mission_fn=fakes.crashing_mission,
              valid_planners=PLANNERS, progress=False)
    return out


def test_report_is_self_contained(run_dir: Path) -> None:
    path = write_report(run_dir, n_sample_seeds=2)
    assert path == run_dir / "report.html"
    text = path.read_text()
    refs = _Refs()
    refs.feed(text)
    assert len(refs.src) >= 5  # success, failures, hops + 2 trajectory figures
    assert all(s.startswith("data:image/png;base64,") for s in refs.src)
    assert "link" not in refs.tags and "script" not in refs.tags
    assert not re.search(r"url\(|@import|https?://", text)
    assert refs.href, "mission links expected"
    for h in refs.href:  # relative links to the missions' files, each of which exists
        assert not h.startswith("/") and "://" not in h
        assert (run_dir / h).exists(), h
    assert "McNemar" in text and "crashed" in text


def test_report_without_terrain_falls_back(run_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import hopsim.report.plots as plots

    seen: list[object] = []
    real = plots.trajectory_plot

    def spy(*args: object) -> bytes:
        seen.append(args[-1])
        return real(*args)

    monkeypatch.setattr(plots, "load_terrain", lambda _d: None)
    monkeypatch.setattr(plots, "trajectory_plot", spy)
    path = write_report(run_dir, tmp_path / "r.html", n_sample_seeds=1)
    assert seen == [None] and path.read_text().count("data:image/png") == 4


def test_report_missing_run_dir(tmp_path: Path) -> None:
    with pytest.raises(UserError, match="no such run directory"):
        write_report(tmp_path / "nope")


def test_video_errors(tmp_path: Path) -> None:
    from hopsim.report.video import make_video

    with pytest.raises(UserError, match="no such mission directory"):
        make_video(tmp_path / "nope")
    (tmp_path / "m").mkdir()
    with pytest.raises(UserError, match="not a mission directory"):
        make_video(tmp_path / "m")


def test_video_replays_a_record(run_dir: Path, tmp_path: Path) -> None:
    from hopsim.report.video import make_video

    mdir = run_dir / "missions" / "valley-plateau" / "normal" / "seed_0"
    out = make_video(mdir, tmp_path / "m.mp4", fps=8, width=160, height=128)
    assert out.stat().st_size > 1000
    import imageio.v2 as imageio

    reader = imageio.get_reader(out)
    first = reader.get_data(0)
    n = reader.count_frames()
    reader.close()
    assert first.shape == (128, 160, 3) and n > 5
    assert first.std() > 1.0  # something was rendered, not a blank frame

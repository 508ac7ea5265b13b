"""One mission's page: `hopsim run` writes it, `hopsim report MISSION_DIR` too; self-contained; loads in a browser."""

from __future__ import annotations

import base64
import contextlib
import io
import json
import os
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest

from hopsim.cli import main
from hopsim.report import mission_page
from hopsim.report.mission_page import write_mission_page

# A reduced mission (as tests/test_mission.py): small images and pyramid, two hops, oracle perception (~15 s).
REDUCED = ["camera.width=160", "camera.height=120", "camera.frame_interval_s=0.3", "max_hops=2",
           "planner.pyramid_levels=[50,100,200]"]
BROWSER = "chromium"
CHECK_ID = "hopsim-image-check"
# Test-only: counts the images the browser decoded (the page itself has no script).
CHECK_SCRIPT = ("<script>window.addEventListener('load', () => {const im = Array.from(document.images);"
                "const ok = im.filter(i => i.complete && i.naturalWidth > 0).length;"
                f"const d = document.createElement('div'); d.id = '{CHECK_ID}';"
                "d.textContent = ok + '/' + im.length; document.body.appendChild(d);});</script>")


class _Page(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.imgs: list[str] = []
        self.hrefs: list[str] = []
        self.ids: set[str] = set()
        self.tags: list[str] = []
        self.videos: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        self.tags.append(tag)
        if a.get("id"):
            self.ids.add(a["id"] or "")
        if tag == "img":
            self.imgs.append(a.get("src") or "")
        elif tag == "video":
            self.videos.append(a.get("src") or "")
        elif tag == "a" and a.get("href"):
            self.hrefs.append(a["href"] or "")


def _parse(path: Path) -> _Page:
    p = _Page()
    p.feed(path.read_text(encoding="utf-8"))
    return p


@pytest.fixture(scope="module")
def mission(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, str]:
    """(mission dir, page path, stdout of `hopsim run`)."""
    out = tmp_path_factory.mktemp("mission") / "m"
    sets = [x for s in REDUCED for x in ("--set", s)]
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["run", "valley-plateau", "--seed", "3", "--perception", "oracle", "--out", str(out), *sets])
    assert rc == 0, buf.getvalue()
    return out, out / "report.html", buf.getvalue()


def test_run_writes_the_page_and_prints_its_path(mission: tuple[Path, Path, str]) -> None:
    _, page, stdout = mission
    assert page.is_file()
    assert f"mission page: {page}" in stdout.splitlines()


def test_page_is_self_contained_with_a_section_per_hop(mission: tuple[Path, Path, str]) -> None:
    out, page, _ = mission
    record = json.loads((out / "record.json").read_text())
    text = page.read_text(encoding="utf-8")
    p = _parse(page)
    assert "script" not in p.tags and "link" not in p.tags
    assert not re.search(r"url\(|@import|https?://", text)
    plan_figs = sorted((out / "hop_01" / "plan").glob("fig*.png"))
    assert len(plan_figs) == 8  # Figs. 7, 8, 10-14 and 15
    assert len(p.imgs) >= 1 + len(plan_figs)  # trajectory + plan figures (+ camera frames)
    for src in p.imgs:
        head, _, payload = src.partition(";base64,")
        assert head in ("data:image/png", "data:image/jpeg"), src[:40]
        assert len(base64.b64decode(payload, validate=True)) > 100
    for hop in record["hops"]:
        assert f"hop-{hop['index']:02d}" in p.ids
    for name in ("summary", "trajectory", "hops", "timings", "video"):
        assert name in p.ids
    for h in p.hrefs:  # anchors exist, files are relative and exist next to the page
        if h.startswith("#"):
            assert h[1:] in p.ids, h
        else:
            assert not h.startswith("/") and "://" not in h and (page.parent / h).is_file(), h
    for fig in plan_figs:
        assert f"hop_01/plan/{fig.name}" in p.hrefs
    assert record["code_version"] in text and "perception metrics" in text.lower()
    assert "position_error_m" in text  # the perception metrics table of a hop


def test_report_command_writes_the_page_for_a_mission_dir(mission: tuple[Path, Path, str], tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    out, _, _ = mission
    elsewhere = tmp_path / "pages" / "m.html"
    assert main(["report", str(out), "--out", str(elsewhere)]) == 0
    assert capsys.readouterr().out.strip() == str(elsewhere)
    p = _parse(elsewhere)
    files = [h for h in p.hrefs if not h.startswith("#")]
    assert files and all((elsewhere.parent / h).is_file() for h in files)  # relative to the page's folder


def test_video_embedded_when_small_linked_when_large(mission: tuple[Path, Path, str], tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    out, _, _ = mission
    mdir = tmp_path / "m"
    mdir.mkdir()
    for name in ("record.json", "config.yaml"):  # no hop folders: the page still has a section per hop
        shutil.copy(out / name, mdir / name)
    (mdir / "mission.mp4").write_bytes(b"\0\0\0\x18ftypmp42" + bytes(200))
    p = _parse(write_mission_page(mdir))
    assert p.videos == ["data:video/mp4;base64," + base64.b64encode((mdir / "mission.mp4").read_bytes()).decode()]
    assert {f"hop-{i:02d}" for i in range(2)} <= p.ids
    monkeypatch.setattr(mission_page, "VIDEO_EMBED_MAX_BYTES", 10)
    assert _parse(write_mission_page(mdir)).videos == ["mission.mp4"]


def test_report_of_a_folder_that_is_neither_says_so(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["report", str(tmp_path)]) == 2
    assert "not a batch run directory" in capsys.readouterr().err


def _browser() -> str:
    path = shutil.which(BROWSER)
    if path is None:
        why = f"no `{BROWSER}` binary on PATH (Debian: apt-get install -y chromium)"
        if os.environ.get("HOPSIM_REQUIRE_BROWSER"):
            pytest.fail(f"HOPSIM_REQUIRE_BROWSER is set but there is {why}")
        pytest.skip(f"{why}; set HOPSIM_REQUIRE_BROWSER=1 to fail instead")
    return path


def test_every_image_loads_in_a_headless_browser(mission: tuple[Path, Path, str], tmp_path: Path) -> None:
    _, page, _ = mission
    browser = _browser()
    checked = tmp_path / "checked.html"
    checked.write_text(page.read_text(encoding="utf-8").replace("</body>", CHECK_SCRIPT + "</body>"), "utf-8")
    n_imgs = len(_parse(page).imgs)
    cmd = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={tmp_path / 'profile'}", "--virtual-time-budget=5000", "--dump-dom",
           checked.as_uri()]
    dom = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False).stdout
    m = re.search(rf'<div id="{CHECK_ID}">(\d+)/(\d+)</div>', dom)
    assert m, f"the check script did not run; DOM starts {dom[:200]!r}"
    assert (int(m[1]), int(m[2])) == (n_imgs, n_imgs)

"""``hopsim report RUN_DIR``: one self-contained HTML file (figures embedded as base64 PNG).

Only links to the missions' own files are relative (they live next to the report in RUN_DIR);
nothing is loaded from outside the file, so the report can be mailed or archived as is.
"""

from __future__ import annotations

import html
from pathlib import Path
from typing import Any

from hopsim.batch.compare import Comparison, compare_store, pair_rows, table_rows
from hopsim.batch.spec import MissionKey
from hopsim.batch.store import open_run
from hopsim.report import plots
from hopsim.report.htmlparts import document
from hopsim.report.htmlparts import figure as _img
from hopsim.report.htmlparts import table as _table
from hopsim.report.mission_page import is_mission_dir, write_mission_page


def sample_seeds(c: Comparison, missions: list[dict[str, Any]], scenario: str, n: int) -> list[int]:
    """Seeds every planner ran, those where the planners disagree first (the instructive ones)."""
    by: dict[int, dict[str, bool]] = {}
    for m in missions:
        if m["scenario"] == scenario:
            by.setdefault(int(m["seed"]), {})[m["planner"]] = bool(m["success"])
    complete = sorted(s for s, d in by.items() if len(d) == len(c.planners))
    disagree = [s for s in complete if len(set(by[s].values())) > 1]
    rest = [s for s in complete if s not in disagree]
    return (disagree + rest)[:n]


def _mission_links(run_dir: Path, rel: str) -> str:
    """Relative links to one mission's record, config and figures (only files that exist)."""
    mdir = run_dir / rel
    links = []
    for name in ("record.json", "config.yaml", "trajectory.png"):
        if (mdir / name).is_file():
            links.append(f'<a href="{html.escape(rel)}/{name}">{name.split(".")[0]}</a>')
    if mdir.is_dir():
        figs = sorted(p.relative_to(run_dir).as_posix() for p in mdir.glob("hop_*/**/*.png"))
        for f in figs[:24]:  # a vision mission has many frames; the plan figures come first alphabetically
            links.append(f'<a href="{html.escape(f)}">{html.escape(Path(f).relative_to(rel).as_posix())}</a>')
        if len(figs) > 24:
            links.append(f"… {len(figs) - 24} more")
    return " · ".join(links) or "no files"


def write_report(run_dir: str | Path, out: str | Path | None = None, *, n_sample_seeds: int = 3) -> Path:
    """The ``hopsim report`` command; returns the path of the written HTML file (default RUN_DIR/report.html).

    A single mission's directory gets the mission page (:mod:`hopsim.report.mission_page`) instead.
    """
    run = Path(run_dir)
    if is_mission_dir(run):  # one mission (``hopsim run``'s output): its own page
        return write_mission_page(run, out)
    c = compare_store(run)  # raises the one-line UserError for a missing run directory
    with open_run(run) as store:
        meta = store.meta()
        missions = store.missions()
        parts = [f"<h1>hopsim batch report: {html.escape(run.name)}</h1>",
                 f"<p>{len(missions)} missions; perception <code>{html.escape(str(meta.get('perception')))}</code>; "
                 f"overrides <code>{html.escape(' '.join(meta.get('overrides', [])) or 'none')}</code>.</p>",
                 "<h2>Comparison</h2>", _table(*table_rows(c)),
                 "<p>Success = <code>reached_goal</code>; interval: 95 % Wilson; hops to goal over successful "
                 "missions; progress = start distance − final distance to the goal.</p>",
                 "<h2>Paired tests (exact McNemar)</h2>", _table(*pair_rows(c))]
        if missions:
            parts += ["<h2>Success rates</h2>", _img(plots.success_plot(c), "success rates"),
                      "<h2>Failure modes</h2>", _img(plots.failure_plot(c), "failure modes"),
                      "<h2>Hops to goal</h2>", _img(plots.hops_plot(c, missions), "hops to goal")]
        parts.append("<h2>Trajectories (sample seeds)</h2>")
        for scen in c.scenarios:
            for seed in sample_seeds(c, missions, scen, n_sample_seeds):
                recs = {p: store.record(MissionKey(scen, p, seed)) for p in c.planners}
                recs = {p: r for p, r in recs.items() if r is not None}
                terrain = None
                for p in c.planners:
                    mdir = run / MissionKey(scen, p, seed).rel_dir()
                    if (mdir / "config.yaml").is_file():
                        terrain = plots.load_terrain(mdir)
                        break
                parts.append(_img(plots.trajectory_plot(scen, seed, recs, c.planners, terrain),
                                  f"{scen} seed {seed}"))
        parts.append("<h2>Missions</h2>")
        for scen in c.scenarios:
            for p in c.planners:
                sel = [m for m in missions if m["scenario"] == scen and m["planner"] == p]
                if not sel:
                    continue
                body = "".join(
                    f"<tr><td>{m['seed']}</td><td>{html.escape(m['status'])}</td><td>{m['n_hops']}</td>"
                    f"<td>{_mission_links(run, m['mission_dir'])}</td></tr>" for m in sel)
                parts.append(f"<details><summary>{html.escape(scen)} / {html.escape(p)} ({len(sel)})</summary>"
                             "<table><thead><tr><th>seed</th><th>status</th><th>hops</th><th>files</th></tr>"
                             f"</thead><tbody>{body}</tbody></table></details>")
    doc = document(f"hopsim report {run.name}", parts)
    path = Path(out) if out else run / "report.html"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(doc, encoding="utf-8")
    return path

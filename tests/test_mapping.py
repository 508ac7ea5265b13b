"""The fused map (hopsim/mapping): newest flight per cell, memory bounds, heights against the terrain's truth,
and the mission that plans on it."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hopsim.mapping.config import MapConfig
from hopsim.mapping.fused import BYTES_PER_POINT, FusedMap, cell_keys, fuse_flight
from hopsim.perception.cloud import PointCloud
from hopsim.testing.clouds import plateau, terrain_cloud

ROOT = Path(__file__).resolve().parents[1]
CFG = MapConfig(mode="fused")
BENCH = plateau(3.0, 6.0, 2.0, 0.5)  # a 0.5 m bench from x = 3 to 6 m


def _flight(center: tuple[float, float], n: int = 20_000, seed: int = 0, lift: float = 0.0) -> PointCloud:
    c = terrain_cloud(BENCH, n, center=center, radius=5.0, seed=seed)
    return c.translated(np.array([0.0, 0.0, lift]))


def test_a_newer_flight_replaces_an_older_one_cell_by_cell() -> None:
    first = _flight((0.0, 0.0), seed=1)
    second = _flight((4.0, 0.0), seed=2, lift=0.05)  # 5 cm off: its relative placement error
    m = fuse_flight(FusedMap.empty(), first, 0, 0.1, np.zeros(2), CFG)
    m = fuse_flight(m, second, 1, 0.14, np.array([4.0, 0.0]), CFG)
    keys = cell_keys(m.cloud.points, CFG.cell_m)
    for k in np.unique(keys):  # never two flights in one cell
        assert len(np.unique(m.hop[keys == k])) == 1
    new_cells = set(cell_keys(second.points, CFG.cell_m).tolist())
    from_first = m.hop == 0
    assert from_first.any() and not (set(keys[from_first].tolist()) & new_cells)  # kept only where unseen
    assert (m.hop == 1).sum() == len(second)  # the newest flight whole
    both = np.isin(cell_keys(second.points, CFG.cell_m), cell_keys(first.points, CFG.cell_m))
    assert np.array_equal(m.observations[m.hop == 1], np.where(both, 2, 1))
    assert set(np.unique(m.sigma_m[from_first]).tolist()) == {np.float32(0.1)}
    assert m.hops() == [0, 1] and m.nbytes == BYTES_PER_POINT * len(m)


def test_the_map_heights_are_the_terrain_where_any_flight_saw_it() -> None:
    """Against the truth: every point lies on the bench, and the map covers the union of the flights."""
    flights = [_flight((4.0 * k, 0.0), seed=k) for k in range(3)]
    m = FusedMap.empty()
    for k, f in enumerate(flights):
        m = fuse_flight(m, f, k, 0.1, np.array([4.0 * k, 0.0]), CFG)
    p = m.cloud.points
    np.testing.assert_allclose(p[:, 2], BENCH(p[:, 0], p[:, 1]), atol=1e-9)
    union = set(np.concatenate([cell_keys(f.points, CFG.cell_m) for f in flights]).tolist())
    assert set(cell_keys(p, CFG.cell_m).tolist()) == union
    assert np.all(np.linalg.norm(m.cloud.normals, axis=1) == pytest.approx(1.0))


def test_memory_is_bounded_by_the_window_and_the_point_limit() -> None:
    cfg = MapConfig(mode="fused", window_m=6.0, max_points=25_000)
    m = FusedMap.empty()
    for k in range(6):  # six flights 4 m apart: the window keeps the last ones
        m = fuse_flight(m, _flight((4.0 * k, 0.0), seed=k), k, 0.1, np.array([4.0 * k, 0.0]), cfg)
        assert len(m) <= cfg.max_points and m.nbytes <= cfg.max_points * BYTES_PER_POINT
        assert np.all(np.abs(m.cloud.points[:, 0] - 4.0 * k) <= cfg.window_m)
        assert k in m.hops() and m.hops()[0] >= k - 2  # over the limit, the oldest flights went first


def test_fusion_is_deterministic() -> None:
    a = fuse_flight(fuse_flight(FusedMap.empty(), _flight((0, 0), seed=1), 0, 0.1, np.zeros(2), CFG),
                    _flight((3, 1), seed=2), 1, 0.14, np.array([3.0, 1.0]), CFG)
    b = fuse_flight(fuse_flight(FusedMap.empty(), _flight((0, 0), seed=1), 0, 0.1, np.zeros(2), CFG),
                    _flight((3, 1), seed=2), 1, 0.14, np.array([3.0, 1.0]), CFG)
    assert np.array_equal(a.cloud.points, b.cloud.points) and np.array_equal(a.observations, b.observations)


@pytest.mark.slow
def test_a_fused_mission_plans_on_more_of_the_ring_than_its_last_flight(tmp_path: Path) -> None:
    """The real loop, reduced (oracle, 4 hops): the map covers at least the flight's annulus, grows by a
    flight a hop, and the last-flight mode records no map (it is the paper's per-hop map)."""
    def fly(mode: str) -> dict:
        out = tmp_path / mode
        proc = subprocess.run([sys.executable, "-m", "hopsim.cli", "run", "valley-plateau", "--seed", "1004",
                               "--set", "max_hops=4", "--set", f"mapping.mode={mode}", "--no-artifacts",
                               "--out", str(out)], cwd=ROOT, capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr[-2000:]
        return json.loads((out / "record.json").read_text())

    fused = [h["perception"] for h in fly("fused")["hops"][:-1]]
    assert len(fused) >= 2
    assert [p["map_hops"] for p in fused] == list(range(1, len(fused) + 1))
    assert all(p["annulus_coverage_map"] >= p["annulus_coverage_flight"] - 1e-9 for p in fused)
    assert fused[-1]["annulus_coverage_map"] > fused[-1]["annulus_coverage_flight"] + 0.05
    assert all("map_points" not in h["perception"] for h in fly("last_flight")["hops"])

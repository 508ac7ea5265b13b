"""hopsim.numerics against numpy/LAPACK with explicit tolerances, and the guard that keeps BLAS out of the
simulated mission (issue 28: a BLAS kernel's last bit moved a hop by 0.6 m)."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from hopsim import numerics as N  # noqa: N812

RNG = np.random.default_rng(20261218)
HOPSIM = Path(__file__).resolve().parents[1] / "hopsim"


def _ulps(got: np.ndarray, ref: np.ndarray) -> float:
    return float(np.max(np.abs(got - ref) / np.spacing(np.abs(ref))))


def test_log_within_two_ulp_and_its_special_values() -> None:
    x = np.concatenate([RNG.uniform(1e-300, 1.0, 4000), RNG.uniform(0.0, 1e6, 4000)[1:],
                        10.0 ** RNG.uniform(-300, 300, 4000), [0.5, 2.0, np.e]])
    assert _ulps(N.log(x), np.log(x)) <= 2.0
    special = N.log(np.array([0.0, 1.0, np.inf, -1.0, np.nan]))
    assert special[0] == -np.inf and special[1] == 0.0 and special[2] == np.inf and np.isnan(special[3:]).all()


def test_exp_within_two_ulp_and_its_special_values() -> None:
    x = np.concatenate([RNG.uniform(-700.0, 700.0, 8000), RNG.uniform(-1.0, 1.0, 4000)])
    assert _ulps(N.exp(x), np.exp(x)) <= 2.0
    special = N.exp(np.array([0.0, -np.inf, np.inf, -2000.0, 2000.0, np.nan]))
    assert special[0] == 1.0 and special[1] == 0.0 and special[2] == np.inf
    assert special[3] == 0.0 and special[4] == np.inf and np.isnan(special[5])


@pytest.mark.parametrize(("a_shape", "b_shape"), [((7, 3), (3, 3)), ((3, 3), (3,)), ((3,), (3, 4)),
                                                  ((5, 3, 3), (5, 3, 3)), ((4, 6), (6,)), ((2, 40), (40,))])
def test_matmul_and_dot_match_numpy(a_shape: tuple[int, ...], b_shape: tuple[int, ...]) -> None:
    a, b = RNG.standard_normal(a_shape), RNG.standard_normal(b_shape)
    np.testing.assert_allclose(N.matmul(a, b), a @ b, rtol=0, atol=1e-13)
    if len(b_shape) == 1 and b_shape[0] == a_shape[-1]:
        np.testing.assert_allclose(N.dot(a, b), a @ b, rtol=0, atol=1e-13)


def test_matmul_refuses_mismatched_shapes() -> None:
    with pytest.raises(ValueError, match="inner dimensions"):
        N.matmul(np.ones((2, 3)), np.ones((2, 3)))


def test_norm_transform_and_rigid_inverse() -> None:
    v = RNG.standard_normal(5)
    assert N.norm(v) == pytest.approx(np.linalg.norm(v), rel=1e-15)
    np.testing.assert_allclose(N.norms(RNG.standard_normal((4, 3)) * 0 + 3.0), np.full(4, np.sqrt(27.0)))
    q, _ = np.linalg.qr(RNG.standard_normal((3, 3)))
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = q, RNG.standard_normal(3)
    np.testing.assert_allclose(N.rigid_inverse(T), np.linalg.inv(T), atol=1e-14)
    pts = RNG.standard_normal((6, 3))
    np.testing.assert_allclose(N.transform_points(pts, q, T[:3, 3]), pts @ q.T + T[:3, 3], atol=1e-14)


def test_plane_through_3_points_and_line_fit() -> None:
    xy = RNG.standard_normal((3, 2))
    z = 0.3 * xy[:, 0] - 1.2 * xy[:, 1] + 0.7
    gx, gy, c = N.plane_through_3_points(np.column_stack([xy, z]))
    assert (gx, gy, c) == pytest.approx((0.3, -1.2, 0.7), abs=1e-12)
    assert np.isnan(N.plane_through_3_points(np.array([[0, 0, 0], [1, 1, 1], [2, 2, 5.0]]))[0])  # collinear
    x = np.linspace(0, 1, 17)
    y = 2.5 * x + 0.1 * np.sin(9 * x)
    assert N.line_fit_slope(x, y) == pytest.approx(np.polyfit(x, y, 1)[0], rel=1e-12)


def test_sym3_eigh_matches_lapack_including_degenerate_matrices() -> None:
    A = RNG.standard_normal((500, 3, 3))
    A = A + np.swapaxes(A, 1, 2)
    special = np.stack([np.zeros((3, 3)), np.eye(3), np.diag([3.0, 1.0, 2.0]), np.diag([1.0, 1.0, 5.0]),
                        np.outer([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]), np.diag([1e-300, 1.0, 0.0])])
    for M in (A, special):
        w, V = N.sym3_eigh(M)
        w_ref = np.linalg.eigvalsh(M)
        scale = np.maximum(np.abs(w_ref).max(axis=1, keepdims=True), 1e-300)
        np.testing.assert_allclose(w / scale, w_ref / scale, atol=1e-13)
        VtV = np.einsum("nij,njk->nik", np.swapaxes(V, 1, 2), V)
        np.testing.assert_allclose(VtV, np.broadcast_to(np.eye(3), M.shape), atol=1e-13)  # orthonormal
        np.testing.assert_allclose(np.einsum("nij,nj->ni", M, V[:, :, 0]), w[:, :1] * V[:, :, 0],
                                   atol=1e-12 * float(scale.max()))  # the smallest pair is an eigenpair


def test_smallest_principal_axis_is_the_plane_normal() -> None:
    n = np.array([0.2, -0.3, 0.93])
    n /= np.linalg.norm(n)
    basis = np.linalg.svd(n[None])[2][1:]  # two directions in the plane
    pts = RNG.standard_normal((400, 2)) @ basis * 3.0 + 1e-3 * RNG.standard_normal((400, 1)) * n + [5.0, 1.0, 2.0]
    axis = N.smallest_principal_axis(pts)
    assert abs(float(axis @ n)) == pytest.approx(1.0, abs=1e-6)
    assert abs(float(axis @ np.linalg.svd(pts - pts.mean(0))[2][-1])) == pytest.approx(1.0, abs=1e-12)


# ---- the guard: no BLAS/LAPACK-dispatching call in the code a simulated (oracle) mission runs ----------
# numpy sends these to OpenBLAS, whose kernel (and so the last bit) depends on the processor.
_LINALG = {"inv", "solve", "lstsq", "eig", "eigh", "eigvals", "eigvalsh", "svd", "det", "qr", "cholesky", "pinv",
           "cond", "matrix_rank", "slogdet", "matrix_power", "multi_dot", "tensorsolve", "tensorinv", "norm"}
_NUMPY = {"np.dot", "np.matmul", "np.inner", "np.vdot", "np.tensordot", "np.polyfit", "np.linalg.lstsq"}
# Modules that may use BLAS, and why (vision is held to the same rule: its BLAS calls were the ones that
# moved a vision mission's bits; COLMAP's own statically linked OpenBLAS did not).
ALLOWED = {
    "testing": "test doubles, not installed", "report": "figures of finished missions",
    "numerics.py": "the kernel-independent forms themselves",
}


def _blas_calls(path: Path) -> list[str]:
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.MatMult):
            out.append(f"{node.lineno}: @")
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            name = ast.unparse(node.func)
            if name.startswith("np.linalg.") and node.func.attr in _LINALG:
                if node.func.attr == "norm" and any(k.arg == "axis" for k in node.keywords):
                    continue  # norm along an axis is sqrt(sum(x*x)): no BLAS
                out.append(f"{node.lineno}: {name}")
            elif name in _NUMPY or node.func.attr == "dot":
                out.append(f"{node.lineno}: {name}")
            elif name == "np.einsum" and any(k.arg == "optimize" for k in node.keywords):
                out.append(f"{node.lineno}: {name}(optimize=...) may call BLAS")
    return out


def test_the_simulated_mission_calls_no_blas() -> None:
    offenders = {}
    for path in sorted(HOPSIM.rglob("*.py")):
        rel = path.relative_to(HOPSIM).as_posix()
        if rel in ALLOWED or rel.split("/")[0] in ALLOWED or "_data" in rel:
            continue
        if calls := _blas_calls(path):
            offenders[rel] = calls
    assert not offenders, ("BLAS-dispatching numpy calls in the simulated mission (use hopsim.numerics): "
                           f"{offenders}")


def test_the_guard_sees_what_it_guards(tmp_path: Path) -> None:
    src = tmp_path / "m.py"
    src.write_text("import numpy as np\na = b @ c\nn = np.linalg.norm(v)\nm = np.linalg.norm(v, axis=1)\n"
                   "x = np.linalg.solve(a, b)\ny = a.dot(b)\n")
    assert [c.split(": ")[1] for c in _blas_calls(src)] == ["@", "np.linalg.norm", "np.linalg.solve", "a.dot"]


def test_cos_matches_libm_on_the_slope_range() -> None:
    from hopsim.numerics import cos

    x = np.linspace(-np.pi / 2, np.pi / 2, 2001)
    assert np.abs(cos(x) - np.cos(x)).max() < 1e-12

"""Small linear algebra whose bits do not depend on the machine's BLAS/LAPACK kernels.

numpy hands ``@``, ``np.dot``, a 1-D ``np.linalg.norm`` and every ``np.linalg`` solver to OpenBLAS,
which picks its kernels at run time from the processor (or from ``OPENBLAS_CORETYPE``): an FMA kernel
rounds ``a·b + c`` once, an SSE3 one twice, and a multi-threaded one splits sums differently. The
last-bit difference is harmless by itself, but contact dynamics amplify it: under
``OPENBLAS_CORETYPE=Prescott`` the first, blind hop of a mission came to rest 0.6 m from where it
rests under the default kernel (issue 28). Everything the simulated mission computes (terrain, rocks,
world, calibration, aim, oracle perception, planning) therefore uses the helpers below instead.

They are built only from numpy's element-wise ``+ - * /`` and ``sqrt`` (each exactly rounded by IEEE
754, SIMD or not, and never fused into an FMA by numpy) and from ``np.sum`` reductions (numpy's own
pairwise summation, compiled once into the wheel, not dispatched by processor). The products and sums
run in a fixed order, so the result is the same on every x86-64 machine with the same numpy wheel.
The matrices here are tiny (3×3, 4×4, N×3 by 3×3), so the loops cost nothing measurable.

numpy's element-wise ``exp`` and ``log`` are dispatched by processor as well (float32: AVX2/FMA3 and
AVX-512 versions that differ in the last bit from the baseline one; float64: AVX-512F versions), so
:func:`exp` and :func:`log` below are polynomial forms made of the same exactly rounded operations.
"""

from __future__ import annotations

import numpy as np

_LN2_HI, _LN2_LO = 6.93147180369123816490e-01, 1.90821492927058770002e-10  # ln 2 split (fdlibm): k·hi is exact
_INV_LN2 = 1.44269504088896338700e00
_SQRT_HALF = 0.70710678118654752440
_LOG_COEFFS = tuple(1.0 / (2 * k + 1) for k in range(11))  # 2·atanh(s) = 2 Σ s^(2k+1)/(2k+1), |s| <= 0.172
_EXP_COEFFS = tuple(1.0 / float(np.prod(np.arange(1, n + 1))) for n in range(14))  # Σ r^n/n!, |r| <= 0.347
_JACOBI_SWEEPS = 6  # cyclic Jacobi sweeps of a 3x3 symmetric matrix: converged to the last bit after ~4


def log(x: np.ndarray) -> np.ndarray:
    """Natural log, float64, within ~2 ulp of libm: x = m·2^e with m in [√½, √2), log m = 2·atanh((m−1)/(m+1)).

    0 gives −inf, a negative number or NaN gives NaN, +inf gives +inf (as ``np.log``, without warnings)."""
    x = np.asarray(x, float)
    m, e = np.frexp(x)  # exact: x = m·2^e, m in [0.5, 1)
    low = m < _SQRT_HALF
    m = np.where(low, m * 2.0, m)
    e = np.where(low, e - 1, e).astype(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = (m - 1.0) / (m + 1.0)
        s2 = s * s
        p = np.full_like(s, _LOG_COEFFS[-1])
        for c in _LOG_COEFFS[-2::-1]:
            p = p * s2 + c
        out = e * _LN2_HI + (2.0 * s * p + e * _LN2_LO)
    out = np.where(x == 0.0, -np.inf, out)
    out = np.where(np.isposinf(x), np.inf, out)
    return np.where((x < 0.0) | np.isnan(x), np.nan, out)


def exp(x: np.ndarray) -> np.ndarray:
    """e^x, float64, within ~2 ulp of libm: x = k·ln2 + r, |r| <= ln2/2, a degree-13 Taylor sum, times 2^k
    (``np.ldexp``, exact). −inf gives 0, +inf gives +inf, NaN gives NaN."""
    x = np.asarray(x, float)
    xc = np.clip(np.nan_to_num(x, nan=0.0), -1100.0, 1100.0)  # past ±745 the result is 0 or inf anyway
    k = np.rint(xc * _INV_LN2)
    r = (xc - k * _LN2_HI) - k * _LN2_LO
    p = np.full_like(r, _EXP_COEFFS[-1])
    for c in _EXP_COEFFS[-2::-1]:
        p = p * r + c
    with np.errstate(over="ignore", under="ignore"):
        out = np.ldexp(p, k.astype(np.int64))
    return np.where(np.isnan(x), np.nan, out)


_COS_COEFFS = tuple((-1.0) ** k / float(np.prod(np.arange(1, 2 * k + 1))) for k in range(14))  # (-1)^k/(2k)!


def cos(rad: np.ndarray) -> np.ndarray:
    """cos on [-π/2, π/2], float64, from its Taylor series (degree 26, within 1e-13 of libm at ±π/2):
    numpy's element-wise cos is dispatched by processor too. Outside that range it is not accurate."""
    x2 = np.asarray(rad, float) ** 2
    out = np.full_like(x2, _COS_COEFFS[-1])
    for c in _COS_COEFFS[-2::-1]:
        out = out * x2 + c
    return out


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray | float:
    """Σ_k a[..., k]·b[..., k] over the last axis, accumulated k = 0, 1, … (broadcasts).

    A 1-D pair gives a float (like ``a @ b``); longer vectors (a grid of heights) are summed with
    ``np.sum`` of the products, which is pairwise and fixed-order too.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(a.shape[-1], b.shape[-1])
    if n > 16:
        out = np.sum(a * b, axis=-1)
    else:
        out = a[..., 0] * b[..., 0]
        for k in range(1, n):
            out = out + a[..., k] * b[..., k]
    return float(out) if np.ndim(out) == 0 else out


def norm(v: np.ndarray) -> float:
    """Euclidean length of a vector (``np.linalg.norm(v)`` goes through BLAS ``ddot``)."""
    v = np.asarray(v, float).ravel()
    return float(np.sqrt(dot(v, v)))


def norms(v: np.ndarray) -> np.ndarray:
    """Euclidean length of each row of ``v`` (…, k) over its last axis."""
    v = np.asarray(v, float)
    return np.sqrt(dot(v, v))


def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` for small inner dimensions: (…, m, k) @ (…, k, n), (…, m, k) @ (k,), (k,) @ (k, n).

    The sum over k runs in a fixed order; stacked operands broadcast as numpy's matmul does.
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    if b.ndim == 1:  # matrix (or stack) times vector
        return np.asarray(dot(a, b))
    if a.ndim == 1:  # row vector times matrix
        out = a[0] * b[..., 0, :]
        for k in range(1, a.shape[0]):
            out = out + a[k] * b[..., k, :]
        return out
    if a.shape[-1] != b.shape[-2]:
        raise ValueError(f"matmul: inner dimensions differ: {a.shape} @ {b.shape}")
    out = a[..., :, 0:1] * b[..., 0:1, :]
    for k in range(1, a.shape[-1]):
        out = out + a[..., :, k : k + 1] * b[..., k : k + 1, :]
    return out


def gram(X: np.ndarray, Y: np.ndarray | None = None) -> np.ndarray:
    """``X.T @ Y`` (``X.T @ X`` without Y) for tall X (N, k), Y (N, l), small k and l: each entry one
    fixed-order ``np.sum`` over the N rows."""
    X = np.asarray(X, float)
    Y = X if Y is None else np.asarray(Y, float)
    out = np.empty((X.shape[1], Y.shape[1]))
    for i in range(X.shape[1]):
        for j in range(Y.shape[1]):
            out[i, j] = np.sum(X[:, i] * Y[:, j])
    return out


def transform_points(points: np.ndarray, rotation: np.ndarray, translation: np.ndarray | None = None) -> np.ndarray:
    """``points @ rotation.T + translation``: each row of ``points`` (N, 3) rotated, then moved."""
    out = matmul(np.asarray(points, float), np.asarray(rotation, float).T)
    return out if translation is None else out + np.asarray(translation, float)


def rigid_inverse(T: np.ndarray) -> np.ndarray:
    """Inverse of a 4×4 rigid transform [R t; 0 1]: [Rᵀ −Rᵀt; 0 1] (exact for a rotation, no LU)."""
    T = np.asarray(T, float)
    out = np.eye(4)
    Rt = T[:3, :3].T
    out[:3, :3] = Rt
    out[:3, 3] = -matmul(Rt, T[:3, 3])
    return out


def plane_through_3_points(points: np.ndarray) -> tuple[float, float, float]:
    """(gx, gy, c) of z = gx·x + gy·y + c through three points (N, 3): the exactly determined least squares.

    NaN when the three points are collinear in plan view (the caller falls back)."""
    p = np.asarray(points, float)
    n = np.cross(p[1] - p[0], p[2] - p[0])
    if n[2] == 0.0:
        return float("nan"), float("nan"), float("nan")
    gx, gy = -n[0] / n[2], -n[1] / n[2]
    return float(gx), float(gy), float(p[0, 2] - gx * p[0, 0] - gy * p[0, 1])


def line_fit_slope(x: np.ndarray, y: np.ndarray) -> float:
    """Least-squares slope of y on x (what ``np.polyfit(x, y, 1)[0]`` gives, without LAPACK)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    dx, dy = x - np.mean(x), y - np.mean(y)
    return float(np.sum(dx * dy) / np.sum(dx * dx))


def symmetric_eigh(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (ascending) and eigenvectors (columns) of symmetric n×n matrices (…, n, n), n small.

    What ``np.linalg.eigh`` returns (LAPACK ``dsyevd``, kernel-dependent), by a fixed number of cyclic
    Jacobi sweeps over the stack: only + − × ÷ √, so the bits are the machine's IEEE arithmetic alone.
    Jacobi is at least as accurate as LAPACK's tridiagonal QR for the small eigenvalue a normal needs.
    An eigenvector's sign is arbitrary (as LAPACK's). 3×3 stacks take :func:`sym3_eigh`.
    """
    A = np.array(a, dtype=float, copy=True)
    n = A.shape[-1]
    if n == 3:
        return sym3_eigh(A)
    V = np.broadcast_to(np.eye(n), A.shape).copy()
    pairs = [(p, q) for p in range(n) for q in range(p + 1, n)]
    for _ in range(_JACOBI_SWEEPS + 2 * max(0, n - 3)):  # quadratic convergence: a few more sweeps for larger n
        for p, q in pairs:
            _jacobi_rotate(A, V, p, q)
    return _sorted_eigenpairs(np.stack([A[..., i, i] for i in range(n)], axis=-1), V)


def _sorted_eigenpairs(w: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    order = np.argsort(w, axis=-1, kind="stable")
    return np.take_along_axis(w, order, axis=-1), np.take_along_axis(V, order[..., None, :], axis=-1)


def _rotation(app: np.ndarray, aqq: np.ndarray, apq: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, c, s) of the Jacobi rotation zeroing apq (Numerical Recipes 11.1): t = 0 where apq is 0 or negligible."""
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):  # apq -> 0: theta -> inf, t -> 0
        theta = (aqq - app) / (2.0 * apq)
        t = np.where(theta >= 0.0, 1.0, -1.0) / (np.abs(theta) + np.sqrt(theta * theta + 1.0))
    t = np.where((apq != 0.0) & np.isfinite(theta), t, 0.0)
    c = 1.0 / np.sqrt(t * t + 1.0)
    return t, c, t * c


def sym3_eigh(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`symmetric_eigh` of 3×3 matrices (…, 3, 3) (a neighbourhood's scatter: a normal), on the six
    distinct entries as flat arrays: faster than LAPACK on 100 000 matrices (85 against 131 ms)."""
    a = np.asarray(a, float)
    A = {(i, j): a[..., i, j].copy() for i in range(3) for j in range(i, 3)}
    one, zero = np.ones(a.shape[:-2]), np.zeros(a.shape[:-2])
    V = [[one.copy() if i == j else zero.copy() for j in range(3)] for i in range(3)]  # V[row][column]
    for _ in range(_JACOBI_SWEEPS):
        for p, q, r in ((0, 1, 2), (0, 2, 1), (1, 2, 0)):
            apq = A[(p, q)]
            t, c, s = _rotation(A[(p, p)], A[(q, q)], apq)
            A[(p, p)], A[(q, q)], A[(p, q)] = A[(p, p)] - t * apq, A[(q, q)] + t * apq, np.zeros_like(apq)
            rp, rq = (min(r, p), max(r, p)), (min(r, q), max(r, q))
            arp, arq = A[rp], A[rq]
            A[rp], A[rq] = c * arp - s * arq, s * arp + c * arq
            for row in V:
                vp, vq = row[p], row[q]
                row[p], row[q] = c * vp - s * vq, s * vp + c * vq
    w = np.stack([A[(0, 0)], A[(1, 1)], A[(2, 2)]], axis=-1)
    return _sorted_eigenpairs(w, np.stack([np.stack(row, axis=-1) for row in V], axis=-2))


def _jacobi_rotate(A: np.ndarray, V: np.ndarray, p: int, q: int) -> None:
    """One Jacobi rotation zeroing A[p, q] in place: A ← JᵀAJ, V ← VJ (Golub & Van Loan, Alg. 8.5.1)."""
    _, c, s = _rotation(A[..., p, p], A[..., q, q], A[..., p, q])
    c_, s_ = c[..., None], s[..., None]
    for M in (A, V):  # columns: M J
        mp, mq = M[..., :, p].copy(), M[..., :, q].copy()
        M[..., :, p] = c_ * mp - s_ * mq
        M[..., :, q] = s_ * mp + c_ * mq
    ap, aq = A[..., p, :].copy(), A[..., q, :].copy()  # rows: Jᵀ (A J)
    A[..., p, :] = c_ * ap - s_ * aq
    A[..., q, :] = s_ * ap + c_ * aq


def smallest_principal_axis(points: np.ndarray) -> np.ndarray:
    """Unit direction of least spread of points (N, 3) about their mean: a fitted plane's normal.

    The last right-singular vector of the centred points (``np.linalg.svd``'s ``vt[-1]``), taken as the
    smallest eigenvector of their scatter matrix with fixed-order sums.
    """
    X = np.asarray(points, float)
    X = X - np.mean(X, axis=0)
    S = np.empty((3, 3))
    for i in range(3):
        for j in range(i, 3):
            S[i, j] = S[j, i] = np.sum(X[:, i] * X[:, j])
    _, vecs = sym3_eigh(S)
    return vecs[:, 0]


def inv3(M: np.ndarray) -> np.ndarray:
    """Inverse of 3×3 matrices (…, 3, 3) by the adjugate (a camera matrix, a homography); singular → inf/NaN."""
    M = np.asarray(M, float)
    a, b, c = M[..., 0, 0], M[..., 0, 1], M[..., 0, 2]
    d, e, f = M[..., 1, 0], M[..., 1, 1], M[..., 1, 2]
    g, h, i = M[..., 2, 0], M[..., 2, 1], M[..., 2, 2]
    co = np.stack([np.stack([e * i - f * h, c * h - b * i, b * f - c * e], -1),
                   np.stack([f * g - d * i, a * i - c * g, c * d - a * f], -1),
                   np.stack([d * h - e * g, b * g - a * h, a * e - b * d], -1)], -2)
    det = a * co[..., 0, 0] + b * co[..., 1, 0] + c * co[..., 2, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        return co / np.asarray(det)[..., None, None]


def solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with A x = b for one small square A (n, n) and b (n,) or (n, k): Gaussian elimination with
    partial pivoting (``np.linalg.solve`` is LAPACK ``dgesv``). Raises ``np.linalg.LinAlgError`` when
    A is singular to working precision, as numpy does."""
    A = np.array(A, dtype=float, copy=True)
    x = np.array(b, dtype=float, copy=True)
    vec = x.ndim == 1
    if vec:
        x = x[:, None]
    n = A.shape[0]
    scale = float(np.max(np.abs(A))) if A.size else 0.0
    for k in range(n):
        piv = k + int(np.argmax(np.abs(A[k:, k])))
        if not abs(A[piv, k]) > scale * n * np.finfo(float).eps:
            raise np.linalg.LinAlgError("Singular matrix")
        if piv != k:
            A[[k, piv]], x[[k, piv]] = A[[piv, k]], x[[piv, k]]
        f = A[k + 1:, k] / A[k, k]
        A[k + 1:, k:] -= f[:, None] * A[k, k:]
        x[k + 1:] -= f[:, None] * x[k]
    x = _back_substitute(A, x)  # the pivots passed the check above
    return x[:, 0] if vec else x


def lstsq(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Least-squares x of A x ≈ b, A (m, n) of full column rank, m >= n small n: Householder QR with
    fixed-order sums (``np.linalg.lstsq`` is LAPACK ``dgelsd``). Raises ``np.linalg.LinAlgError`` when
    A is rank-deficient."""
    R = np.array(A, dtype=float, copy=True)
    y = np.array(b, dtype=float, copy=True)
    vec = y.ndim == 1
    if vec:
        y = y[:, None]
    n = R.shape[1]
    for k in range(n):
        v = R[k:, k].copy()
        alpha = -norm(v) if v[0] >= 0 else norm(v)
        v[0] -= alpha
        vv = float(np.sum(v * v))
        if vv == 0.0:
            continue
        R[k:, k:] -= np.outer(v, np.sum(v[:, None] * R[k:, k:], axis=0) * (2.0 / vv))
        y[k:] -= np.outer(v, np.sum(v[:, None] * y[k:], axis=0) * (2.0 / vv))
    x = solve_upper(R[:n, :n], y[:n])
    return x[:, 0] if vec else x


def solve_upper(U: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Back substitution with an upper-triangular U (n, n); b (n, k). LinAlgError if a pivot is ~0."""
    n = U.shape[0]
    scale = float(np.max(np.abs(U))) if U.size else 0.0
    if not all(abs(U[k, k]) > scale * n * np.finfo(float).eps for k in range(n)):
        raise np.linalg.LinAlgError("rank-deficient least-squares problem")
    return _back_substitute(U, np.array(b, dtype=float, copy=True))


def _back_substitute(U: np.ndarray, x: np.ndarray) -> np.ndarray:
    """x ← U⁻¹x in place for an upper-triangular U (n, n) whose pivots are nonzero; x (n, k)."""
    n = U.shape[0]
    for k in range(n - 1, -1, -1):
        acc = x[k].copy()
        for j in range(k + 1, n):
            acc = acc - U[k, j] * x[j]
        x[k] = acc / U[k, k]
    return x


def rotation_between(M: np.ndarray) -> tuple[np.ndarray, float]:
    """The rotation R maximising trace(Rᵀ M) for a 3×3 cross-covariance M = Σ b aᵀ, and that maximum.

    Umeyama/Kabsch (``R = U D Vᵀ`` from ``np.linalg.svd(M)``, the maximum trace(S D)), by Horn's
    quaternion method instead: the eigenvector of the largest eigenvalue of a symmetric 4×4 matrix
    (:func:`symmetric_eigh`), and that eigenvalue. Always a proper rotation.
    """
    H = np.asarray(M, float).T  # Horn's S = Σ a bᵀ
    sxx, sxy, sxz = H[0]
    syx, syy, syz = H[1]
    szx, szy, szz = H[2]
    Nm = np.array([[sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
                   [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
                   [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
                   [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz]])
    w, V = symmetric_eigh(Nm)
    return quat_to_matrix(V[:, -1]), float(w[-1])


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a quaternion (w, x, y, z) (normalised here)."""
    w, x, y, z = np.asarray(q, float) / norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])

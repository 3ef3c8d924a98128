"""Per-interval quadrature of the learning integrals dxx, Ixx, Ixu (Ix, Iw) for (19)-(21).

U[k] is held over [t_k, t_k+1) (zero-order hold).  Integrals are per-frame trapezoids (x u^T as
h/2 (x_k + x_k+1) u_k^T); ``quadrature="corrected"`` adds the Euler-Maclaurin O(h^2) terms (end
terms by finite differences, input-jump terms, one nuisance regressor P A B), leaving O(h^4).
``window="smooth"`` modulates each interval by sin^2 instead of taking x(t_b), x(t_a).
"""

from __future__ import annotations

import numpy as np

from aftc_jsb.learning.svec import phi

# The rows of (19)-(21): dxx, Ixx, Ixu, then Ix (None unless affine) and Iw (None unless
# corrected).
Rows = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]


def _cum(f: np.ndarray) -> np.ndarray:
    """Cumulative sums along axis 0 with a leading zero row."""
    return np.concatenate([np.zeros((1,) + f.shape[1:]), np.cumsum(f, axis=0)])


def _frame_sums(f: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sum per-frame quantities f[k] (frame k = [t_k, t_k+1)) over frames a..b-1."""
    c = _cum(f)
    return c[b] - c[a]


def _node_sums(f: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Trapezoid-weighted node sums: f[a]/2 + f[a+1] + ... + f[b-1] + f[b]/2."""
    c = _cum(f)
    return c[b + 1] - c[a] - 0.5 * (f[a] + f[b])


def outer(x: np.ndarray, y: np.ndarray | None = None) -> np.ndarray:
    """Row-wise outer products x_k y_k^T (y defaults to x)."""
    return x[:, :, None] * (x if y is None else y)[:, None, :]


def box_rows(
    X: np.ndarray,
    U: np.ndarray,
    XX: np.ndarray,
    h: np.ndarray,
    dt: float,
    intervals: tuple[np.ndarray, np.ndarray],
    affine: bool,
    quadrature: str,
) -> Rows:
    """Interval rows with sharp ends: dxx from x(t_b), x(t_a), integrals by frame quadrature.

    ``h``: the frame steps; ``dt``: their median; ``intervals``: (a, b), every interval's
    first and last frame."""
    a, b = intervals
    xs = 0.5 * h[:, None] * (X[:-1] + X[1:])
    ixx = _frame_sums(0.5 * h[:, None, None] * (XX[:-1] + XX[1:]), a, b)
    ixu = _frame_sums(outer(xs, U[:-1]), a, b)
    ix = _frame_sums(xs, a, b) if affine else None
    dxx = phi(XX[b] - XX[a])
    iw = None
    if quadrature == "corrected":
        dxx, ixu, iw = _corrections(X, U, XX, dt, a, b, dxx, ixu)
    return dxx, ixx, ixu, ix, iw


def smooth_rows(
    X: np.ndarray, U: np.ndarray, XX: np.ndarray, h: float, L: int, a: np.ndarray, quadrature: str
) -> Rows:
    """Modulated rows: int w d(x^T P x) = -int w' x^T P x, w = sin^2(pi tau) zero at both ends.

    Endpoint noise is averaged over the window instead of entering through two samples.  The
    trapezoid error (h^2/12) sum [(w V')']_frame has, for this w, only node jumps:
    -2 w'_j x_j^T P B du_j - 4 w_j c_j^T P B du_j - 2 w_j x_j^T (P A B) du_j, and the left side
    -int w' V has the end term (h^2/12) w''(ends) (V_b - V_a); ``"corrected"`` removes them.
    """
    tau = np.arange(L + 1) / L
    T = L * h
    w = np.sin(np.pi * tau) ** 2
    dw = (np.pi / T) * np.sin(2.0 * np.pi * tau)  # w'(t)
    ubar = np.zeros_like(U)
    ubar[1:] = 0.5 * (U[1:] + U[:-1])
    stride = int(a[1] - a[0]) if a.size > 1 else 1
    first = int(a[0])

    def wsum(f: np.ndarray, wts: np.ndarray) -> np.ndarray:
        """Weighted sums of f over each window (wts: L + 1 node weights)."""
        view = np.lib.stride_tricks.sliding_window_view(f, L + 1, axis=0)
        view = view[first::stride][: a.size]
        return np.tensordot(view, wts, axes=([-1], [0]))

    ixx = wsum(XX, h * w)
    dxx = -phi(wsum(XX, h * dw))
    ixu = wsum(outer(X, ubar), h * w)
    ix = wsum(X, h * w)
    iw = None
    if quadrature == "corrected":
        k2 = h * h / 12.0
        b = a + L
        dxx = dxx + k2 * (2.0 * np.pi**2 / T**2) * phi(XX[b] - XX[a])
        du = np.zeros_like(U)
        du[1:] = U[1:] - U[:-1]
        c = np.zeros_like(X)
        c[1:-1] = (X[2:] - X[:-2]) / (2.0 * h)
        ixu = ixu + 2.0 * k2 * (wsum(outer(X, du), dw) + wsum(outer(c, du), w))
        iw = k2 * wsum(outer(X, du), w)
    return dxx, ixx, ixu, ix, iw


def _corrections(
    X: np.ndarray,
    U: np.ndarray,
    XX: np.ndarray,
    h: float,
    a: np.ndarray,
    b: np.ndarray,
    dxx: np.ndarray,
    ixu: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Remove the O(h^2) per-frame trapezoid error (Euler-Maclaurin with held inputs).

    Per frame, trapezoid - exact = h^2/12 [V'']_frame with V = x^T P x.  Summed over an interval
    [a, b] this is the end difference [V'']_a^b, estimated from second differences of x x^T less
    the 2 x^T P B u' they contain, plus the jumps of V'' where u steps by du_j:
    -4 c_j^T P B du_j - 2 x_j^T (P A B) du_j, c_j the central difference of x (interior nodes
    in full, the two end nodes by half).  Terms in P go to dxx, in P B to Ixu; P A B is a nuisance
    unknown with regressor Iw.  What is left is O(h^4) per unit time.
    """
    k2 = h * h / 12.0
    d2a = (XX[a + 1] - 2.0 * XX[a] + XX[a - 1]) / (h * h)
    d2b = (XX[b + 1] - 2.0 * XX[b] + XX[b - 1]) / (h * h)
    dxx = dxx + k2 * phi(d2b - d2a)
    du = np.zeros_like(U)
    du[1:] = U[1:] - U[:-1]  # du[j] = u_j - u_j-1
    c = np.zeros_like(X)
    c[1:-1] = (X[2:] - X[:-2]) / (2.0 * h)
    end = (outer(X[b], du[b]) - outer(X[a], du[a])) / h
    ixu = ixu + k2 * (end + 2.0 * _node_sums(outer(c, du), a, b))
    return dxx, ixu, k2 * _node_sums(outer(X, du), a, b)

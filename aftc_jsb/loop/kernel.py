"""Compiled per-frame arithmetic of the closed loop (numba): the law, eq. 17, the linear step.

The same equations as :mod:`aftc_jsb.loop.law` (the reference implementation, where the
errata are cited), :mod:`aftc_jsb.scenario.faults`, :mod:`aftc_jsb.plant.coords` and
:mod:`aftc_jsb.plant.linear_plant`, in a form numba compiles, so that a closed-loop frame
costs little more than JSBSim's own ``run()``. Everything that depends on time only
(fault schedule, gamma(t), F w(t), the R/K_t segment) is tabulated per frame before
the loop. Tests check this path against the reference classes frame by frame.

Packed arrays keep the calls short (n = 5 states, m inputs):

- per-plant work vector ``S``: x[0:5], u, u_c, d (G(x)), then st = [k4_hat, k5_hat,
  diverged, ||R K_t x||], then the trim-schedule offsets ox[5], ou[m];
- per-plant log ``L`` (frames, C): x, u commanded, u applied, disturbance, k4_hat,
  k5_hat, ||R K_t x||, then (6-DOF) raw positions and saturation flags;
- fault/disturbance tables ``F`` (7, frames, m): rho, sigma, u_d, F w(t), then for the
  linear plant's emulation of JSBSim-only faults: lower and upper position limits and the
  rate limit (deviations from trim; infinite when no such fault acts);
- 6-DOF constants ``C``: trim offsets [vt0, alpha0, theta0, h0, tan gamma0], limits
  [|dv|, |dalpha|, -, |dtheta|, |dh|, alpha_max, min AGL], schedule step, command-path
  flag, then per input: command scale, position scale, trim position, fault reference.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

LAW_NONE, LAW_LQR, LAW_ADAPTIVE, LAW_EXTERNAL = 0, 1, 2, 3  # external: u set from Python
N_STATES = 5
C_OFF, C_LIM, C_DS, C_PATH, C_INPUTS = 0, 5, 12, 13, 14  # offsets into the constants vector


def work_size(m: int) -> int:
    """Length of a per-plant work vector."""
    return N_STATES + 3 * m + 4 + N_STATES + m


def log_columns(m: int, with_positions: bool) -> int:
    """Columns of a per-plant log."""
    return N_STATES + 3 * m + 3 + (2 * m if with_positions else 0)


@njit(cache=True)
def _one_minus_exp_over(a: float) -> float:
    """(1 - e^-a) / a, with its series for tiny a."""
    if a < 1e-6:
        return 1.0 - 0.5 * a + a * a / 6.0
    return -math.expm1(-a) / a


@njit(cache=True)
def _control(kind, M, gamma, eps, S, m) -> None:  # noqa: ANN001
    """u (S[5:5+m]) from x (S[0:5]): (23) with (26)-(28) and erratum 1; LQR; none."""
    st = N_STATES + 3 * m
    if kind == LAW_EXTERNAL:  # a Python ControlLaw already wrote u (and its estimates)
        return
    if kind == LAW_NONE:
        for j in range(m):
            S[N_STATES + j] = 0.0
        S[st + 3] = math.nan
        return
    s2 = 0.0
    if kind == LAW_ADAPTIVE:
        for j in range(m):
            rkx = 0.0
            for i in range(N_STATES):
                rkx += M[m + j, i] * S[i]
            s2 += rkx * rkx
    s = math.sqrt(s2)
    k4, k5 = S[st], S[st + 1]
    c1 = -eps if kind == LAW_ADAPTIVE else -1.0  # (26) or LQR
    c2 = -(k4 * k4) / (k4 * s + gamma) if kind == LAW_ADAPTIVE else 0.0  # (27), erratum 1
    c3 = -0.5 * k5 if kind == LAW_ADAPTIVE else 0.0  # (28)
    total = 0.0
    for j in range(m):
        kx = 0.0
        rkx = 0.0
        for i in range(N_STATES):
            kx += M[j, i] * S[i]
            rkx += M[m + j, i] * S[i]
        u = c1 * kx + (c2 + c3) * rkx  # (23)
        S[N_STATES + j] = u
        total += u * u
    S[st + 3] = s if kind == LAW_ADAPTIVE else math.nan
    if not math.isfinite(total):
        for j in range(m):
            S[N_STATES + j] = 0.0
        S[st + 2] = 1.0


@njit(cache=True)
def _advance(kind, r4, r5, bound, gamma, dt, S, m) -> None:  # noqa: ANN001
    """(30)-(31), errata 2-3: exact for x and gamma held over the frame; freeze on overflow."""
    st = N_STATES + 3 * m
    if kind != LAW_ADAPTIVE or S[st + 2] != 0.0:
        return
    s = S[st + 3]
    a4 = r4 * gamma * dt
    a5 = r5 * gamma * dt
    k4 = S[st] * math.exp(-a4) + 2.0 * r4 * s * dt * _one_minus_exp_over(a4)
    k5 = S[st + 1] * math.exp(-a5) + r5 * s * s * dt * _one_minus_exp_over(a5)
    if not (math.isfinite(k4) and k4 <= bound and math.isfinite(k5) and k5 <= bound):
        S[st + 2] = 1.0
    if math.isfinite(k4):
        S[st] = k4
    if math.isfinite(k5):
        S[st + 1] = k5


@njit(cache=True)
def _faulted(k, F, ref, S, m) -> None:  # noqa: ANN001
    """u_c = ref + rho (u - ref) + sigma u_d (eq. 17) + G(x) + F w(t), into S[u_c]."""
    for j in range(m):
        u = S[N_STATES + j]
        S[N_STATES + m + j] = (
            ref[j]
            + F[0, k, j] * (u - ref[j])
            + F[1, k, j] * F[2, k, j]
            + F[3, k, j]
            + S[N_STATES + 2 * m + j]
        )


@njit(cache=True)
def _log_common(k, F, S, L, m) -> None:  # noqa: ANN001
    st = N_STATES + 3 * m
    for i in range(N_STATES):
        L[k, i] = S[i]
    for j in range(m):
        L[k, N_STATES + j] = S[N_STATES + j]
        L[k, N_STATES + 3 * m - m + j] = F[3, k, j] + S[N_STATES + 2 * m + j]
    L[k, N_STATES + 3 * m] = S[st]
    L[k, N_STATES + 3 * m + 1] = S[st + 1]
    L[k, N_STATES + 3 * m + 2] = S[st + 3]


@njit(cache=True)
def linear_frame(k, kind, M_tab, seg, gam, lp, Phi, Gamma, ref, F, S, xn, L) -> float:  # noqa: ANN001
    """One frame of the linear reference: law, eq. 17, disturbance, exact ZOH step, log.

    ``lp`` = [eps, r4, r5, bound, dt]. Returns max |x_{k+1}| (inf if non-finite).
    """
    m = ref.shape[0]
    _control(kind, M_tab[seg[k]], gam[k], lp[0], S, m)
    for j in range(m):
        xn[j] = S[N_STATES + m + j]  # the previous frame's u_c, for the rate limit
    _faulted(k, F, ref, S, m)
    for j in range(m):
        uc = S[N_STATES + m + j]
        if k > 0:
            step = F[6, k, j] * lp[4]
            uc = min(max(uc, xn[j] - step), xn[j] + step)
        S[N_STATES + m + j] = min(max(uc, F[4, k, j]), F[5, k, j])
    _log_common(k, F, S, L, m)
    for j in range(m):
        L[k, N_STATES + m + j] = S[N_STATES + m + j]  # applied = u_c
    for i in range(N_STATES):
        acc = 0.0
        for c in range(N_STATES):
            acc += Phi[i, c] * S[c]
        for j in range(m):
            acc += Gamma[i, j] * S[N_STATES + m + j]
        xn[i] = acc
    _advance(kind, lp[1], lp[2], lp[3], gam[k], lp[4], S, m)
    big = 0.0
    for i in range(N_STATES):
        S[i] = xn[i]
        if not math.isfinite(xn[i]):
            big = math.inf
        elif abs(xn[i]) > big:
            big = abs(xn[i])
    return big


@njit(cache=True)
def six_state(raw, C, tx, tu, S, m) -> int:  # noqa: ANN001
    """x from JSBSim values (as coords.PaperCoordinates.state_from_raw), from the local trim
    when a schedule is set; 0 inside the envelope, else a code for the limit that failed.

    ``raw``: the STATE_PROPERTIES values, AGL (ft), then weight-on-wheels flags.
    """
    o = S.shape[0] - N_STATES - m  # ox, then ou
    S[0] = raw[0] * 0.3048 - C[0]
    S[1] = raw[1] - C[1]
    S[2] = raw[2] * 57.29577951308232
    S[3] = raw[3] - C[2]
    S[4] = raw[4] * 0.3048 - (C[3] + raw[5] * C[4])
    if C[C_DS] > 0.0:
        last = tx.shape[0] - 1
        f = min(max(raw[5] / C[C_DS], 0.0), last - 1e-6)
        i = int(f)
        w = f - i
        for c in range(N_STATES):
            S[o + c] = (1.0 - w) * tx[i, c] + w * tx[i + 1, c]
            S[c] -= S[o + c]
        for c in range(m):
            S[o + N_STATES + c] = (1.0 - w) * tu[i, c] + w * tu[i + 1, c]
    for i in range(N_STATES):
        if not math.isfinite(S[i]):
            return 9
    for i in range(7, raw.shape[0]):
        if raw[i] > 0.5:
            return 8
    if raw[6] < C[C_LIM + 6]:
        return 7
    if raw[1] > C[C_LIM + 5]:
        return 6
    for i in (0, 1, 3, 4):
        if abs(S[i]) > C[C_LIM + i]:
            return i + 1
    if S[N_STATES + 3 * m + 2] != 0.0:
        return 10
    return 0


@njit(cache=True)
def six_command(k, kind, M_tab, seg, gam, lp, F, C, S, cmd) -> None:  # noqa: ANN001
    """The law on the 6-DOF: ``cmd`` (2m) gets the command values' deviation part and the
    disturbance property values (property units).

    On the command path (no FCS fault layer) eq. 17 and the disturbance are applied here;
    otherwise the FCS applies them and the command is the law's u.
    """
    m = cmd.shape[0] // 2
    _control(kind, M_tab[seg[k]], gam[k], lp[0], S, m)
    base = C_INPUTS
    if C[C_PATH] > 0.0:
        _faulted(k, F, C[base + 3 * m : base + 4 * m], S, m)
    else:
        for j in range(m):
            S[N_STATES + m + j] = S[N_STATES + j]
    ou = S.shape[0] - m
    for j in range(m):
        cmd[j] = (S[N_STATES + m + j] + S[ou + j]) * C[base + j]
        # the matched disturbance for the FCS fault layer, in position-property units
        cmd[m + j] = (S[N_STATES + 2 * m + j] + F[3, k, j]) / C[base + m + j]


@njit(cache=True)
def six_after(k, kind, gam, lp, F, C, pos, S, L) -> None:  # noqa: ANN001
    """After JSBSim's step: log the frame (applied u from the local trim) and advance.

    ``pos``: the position properties' values.
    """
    m = pos.shape[0]
    _log_common(k, F, S, L, m)
    ou = S.shape[0] - m
    base = C_INPUTS
    for j in range(m):
        p = pos[j]
        L[k, N_STATES + m + j] = p * C[base + m + j] - C[base + 2 * m + j] - S[ou + j]
        L[k, N_STATES + 3 * m + 3 + j] = p
    _advance(kind, lp[1], lp[2], lp[3], gam[k], lp[4], S, m)


# --- G(x) as a compiled stack program -------------------------------------------------------
# The validated expressions of aftc_jsb.scenario.disturbances become postfix programs that the frame
# kernels evaluate in place (no Python call per frame, no per-scenario compilation).
OP_CONST, OP_VAR, OP_ADD, OP_SUB, OP_MUL, OP_DIV, OP_POW, OP_NEG = range(8)
OP_FUNCS = {
    "sin": 8,
    "cos": 9,
    "tan": 10,
    "exp": 11,
    "sqrt": 12,
    "abs": 13,
    "tanh": 14,
    "atan": 15,
    "sign": 16,
    "min": 17,
    "max": 18,
}
_BINOPS = {"Add": OP_ADD, "Sub": OP_SUB, "Mult": OP_MUL, "Div": OP_DIV, "Pow": OP_POW}
_VARIABLES = {"x1": 0, "x2": 1, "x3": 2, "x4": 3, "x5": 4, "t": 5}
_CONSTANTS = {"pi": math.pi, "e": math.e}
_BINARY = {OP_ADD, OP_SUB, OP_MUL, OP_DIV, OP_POW, 17, 18}
STACK_DEPTH = 32


def compile_program(sources: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # noqa: E501
    """Postfix programs for expressions over x1..x5 and t (already validated):
    (ops, operands, start offsets with one extra end offset)."""
    import ast

    ops: list[int] = []
    vals: list[float] = []
    starts = [0]

    def emit(node: ast.AST) -> None:
        if isinstance(node, ast.Constant):
            ops.append(OP_CONST), vals.append(float(node.value))
        elif isinstance(node, ast.Name) and node.id in _VARIABLES:
            ops.append(OP_VAR), vals.append(float(_VARIABLES[node.id]))
        elif isinstance(node, ast.Name):
            ops.append(OP_CONST), vals.append(_CONSTANTS[node.id])
        elif isinstance(node, ast.UnaryOp):
            emit(node.operand)
            if isinstance(node.op, ast.USub):
                ops.append(OP_NEG), vals.append(0.0)
        elif isinstance(node, ast.BinOp):
            emit(node.left)
            emit(node.right)
            ops.append(_BINOPS[type(node.op).__name__]), vals.append(0.0)
        elif isinstance(node, ast.Call):
            name = node.func.id  # type: ignore[attr-defined]
            emit(node.args[0])
            for arg in node.args[1:]:  # min/max of several: fold pairwise
                emit(arg)
                ops.append(OP_FUNCS[name]), vals.append(0.0)
            if name not in ("min", "max"):
                ops.append(OP_FUNCS[name]), vals.append(0.0)
        else:
            raise ValueError(f"unsupported expression node {type(node).__name__}")

    for src in sources:
        emit(ast.parse(src, mode="eval").body)
        starts.append(len(ops))
        depth = peak = 0
        for op in ops[starts[-2] :]:
            depth += 1 if op in (OP_CONST, OP_VAR) else (-1 if op in _BINARY else 0)
            peak = max(peak, depth)
        if peak > STACK_DEPTH:
            raise ValueError(f"expression {src!r} nests deeper than {STACK_DEPTH}")
    return (
        np.array(ops, dtype=np.int64),
        np.array(vals, dtype=np.float64),
        np.array(starts, dtype=np.int64),
    )


@njit(cache=True)
def _run_program(ops, vals, a, b, x, t) -> float:  # noqa: ANN001
    stack = np.empty(STACK_DEPTH)
    sp = 0
    for i in range(a, b):
        op = ops[i]
        if op == OP_CONST:
            stack[sp] = vals[i]
            sp += 1
        elif op == OP_VAR:
            v = int(vals[i])
            stack[sp] = x[v] if v < 5 else t
            sp += 1
        elif op <= OP_POW:
            sp -= 1
            r, l_ = stack[sp], stack[sp - 1]
            if op == OP_ADD:
                stack[sp - 1] = l_ + r
            elif op == OP_SUB:
                stack[sp - 1] = l_ - r
            elif op == OP_MUL:
                stack[sp - 1] = l_ * r
            elif op == OP_DIV:
                stack[sp - 1] = l_ / r if r != 0.0 else math.copysign(math.inf, l_) * (l_ != 0)
            else:
                stack[sp - 1] = l_**r
        elif op == OP_NEG:
            stack[sp - 1] = -stack[sp - 1]
        elif op >= 17:  # min, max
            sp -= 1
            r, l_ = stack[sp], stack[sp - 1]
            stack[sp - 1] = min(l_, r) if op == 17 else max(l_, r)
        else:
            v = stack[sp - 1]
            if op == 8:
                v = math.sin(v)
            elif op == 9:
                v = math.cos(v)
            elif op == 10:
                v = math.tan(v)
            elif op == 11:
                v = math.exp(v)
            elif op == 12:
                v = math.sqrt(v) if v >= 0.0 else math.nan
            elif op == 13:
                v = abs(v)
            elif op == 14:
                v = math.tanh(v)
            elif op == 15:
                v = math.atan(v)
            else:
                v = math.copysign(1.0, v) if v != 0.0 else 0.0
            stack[sp - 1] = v
    return stack[0]


@njit(cache=True)
def frame(k, flags, kind, M_tab, seg, gam, FT, C, IO, TT, W, LL, PG, G):  # noqa: ANN001, ANN201
    """Everything of frame k between JSBSim's steps, in one call: the 6-DOF's log and
    estimates for frame k-1 (positions read after the step), its state, stop check, G(x)
    and command for frame k; the linear reference's frame k with its own G(x).

    Packed arguments (fewer arrays to pass from Python each frame): ``flags`` bit 0 the
    6-DOF flies, bit 1 the linear reference; ``FT`` = [eq.-17 tables of the 6-DOF, of the
    linear plant]; ``C`` = 6-DOF constants, then [eps, r4, r5, bound, dt], the fault
    reference and the terrain elevation (ft); ``IO`` = [6 raw state values, AGL (set here),
    m positions, 2m command outputs]; ``TT`` =
    [trim-schedule x | u]; ``W`` = work vectors (row 0 6-DOF, row 1 linear, with scratch);
    ``LL`` = logs; ``PG`` = [Phi | Gamma]; ``G`` = :func:`pack_program`.
    Returns (6-DOF stop code, max |x_lin| after the step).
    """
    m = FT.shape[3]
    n = N_STATES
    nc = C_INPUTS + 4 * m
    lp, ref = C[nc : nc + 5], C[nc + 5 : nc + 5 + m]
    raw, pos, cmd = IO[:7], IO[7 : 7 + m], IO[7 + m : 7 + 3 * m]
    raw[6] = raw[4] - C[nc + 5 + m]  # height above the (flat) terrain, ft
    size = W.shape[1] - n
    S6, Sl, xn = W[0, :size], W[1, :size], W[1, size:]
    d = n + 2 * m
    t = k * lp[4]
    code = 0
    big = 0.0
    if flags & 1:
        if k > 0:
            six_after(k - 1, kind, gam, lp, FT[0], C, pos, S6, LL[0])
        code = six_state(raw, C, TT[:, :n], TT[:, n:], S6, m)
        if code == 0:
            eval_G_packed(G, S6, t, S6[d : d + m])
            six_command(k, kind, M_tab, seg, gam, lp, FT[0], C, S6, cmd)
    if flags & 2:
        eval_G_packed(G, Sl, t, Sl[d : d + m])
        big = linear_frame(
            k, kind, M_tab, seg, gam, lp, PG[:, :n], PG[:, n:], ref, FT[1], Sl, xn, LL[1]
        )
    return code, big


@njit(cache=True)
def eval_G_packed(G, x, t, out) -> None:  # noqa: ANN001
    """out[j] = G_j(x, t) for the programs packed by :func:`pack_program`."""
    nprog = int(G[0])
    total = int(G[nprog + 1])
    o = nprog + 2
    ops = G[o : o + total].astype(np.int64)
    vals = G[o + total : o + 2 * total]
    for j in range(nprog):
        out[j] = _run_program(ops, vals, int(G[1 + j]), int(G[2 + j]), x, t)


def pack_program(sources: tuple[str, ...]) -> np.ndarray:
    """G(x) programs in one float vector: [count, starts..., end, ops..., operands...]."""
    ops, vals, starts = compile_program(sources)
    return np.concatenate([[len(sources)], starts, ops, vals]).astype(np.float64)


def warm_up(m: int = 3) -> None:
    """Compile (or load from numba's cache) the frame kernel with the types the loop uses."""
    n = N_STATES
    C = np.zeros(C_INPUTS + 4 * m + 5 + m + 1)
    C[C_INPUTS : C_INPUTS + 2 * m] = 1.0
    C[C_INPUTS + 4 * m + 4] = 0.01
    size = work_size(m)
    for flags in (3, 1, 2):
        frame(
            1,
            flags,
            LAW_ADAPTIVE,
            np.zeros((1, 2 * m, n)),
            np.zeros(2, dtype=np.int64),
            np.full(2, 0.02),
            np.ones((2, 7, 2, m)),
            C,
            np.zeros(7 + 3 * m),
            np.zeros((2, n + m)),
            np.zeros((2, size + n)),
            np.zeros((2, 2, log_columns(m, True))),
            np.zeros((n, n + m)),
            pack_program(("0",) * m),
        )


@njit(cache=True)
def frame_external(k, flags, M_tab, seg, gam, FT, C, IO, TT, W, LL, PG, G):  # noqa: ANN001, ANN201
    """:func:`frame` for a law evaluated in Python: the caller has already logged frame k-1
    (:func:`six_after`), set the 6-DOF state (:func:`six_state`) and written each plant's u
    and estimates into the work vectors; this applies G(x), eq. 17, the linear step, logs."""
    m = FT.shape[3]
    n = N_STATES
    nc = C_INPUTS + 4 * m
    lp, ref = C[nc : nc + 5], C[nc + 5 : nc + 5 + m]
    cmd = IO[7 + m : 7 + 3 * m]
    size = W.shape[1] - n
    S6, Sl, xn = W[0, :size], W[1, :size], W[1, size:]
    d = n + 2 * m
    t = k * lp[4]
    big = 0.0
    if flags & 1:
        eval_G_packed(G, S6, t, S6[d : d + m])
        six_command(k, LAW_EXTERNAL, M_tab, seg, gam, lp, FT[0], C, S6, cmd)
    if flags & 2:
        eval_G_packed(G, Sl, t, Sl[d : d + m])
        big = linear_frame(
            k, LAW_EXTERNAL, M_tab, seg, gam, lp, PG[:, :n], PG[:, n:], ref, FT[1], Sl, xn, LL[1]
        )
    return big

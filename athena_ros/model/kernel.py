"""The compiled step of the string model (model.md §2–§5): flat arrays, numba, no allocation per step.

:class:`~athena_ros.model.engine.Engine` sets the model up in Python and
keeps its whole state in a few preallocated arrays that this module's
functions update in place (``nogil``, so a forecast thread can step a second
engine beside the live loop):

* ``nodes`` (float, ``(ROWS, n+1)``): per-node rows, named by the ``R_*``
  constants: the model (mass, stiffness bands, contact terms, …), the state
  (displacement and rotation history in a ring of :data:`RING` rows, stuck
  flags, stick positions, sliding directions, tension, torque, normal force)
  and the scratch of the step (assembled bands, right-hand sides and the
  factorisations of the two matrices);
* ``pieces`` (float, ``(P, 6)``) with ``index[I_PIECES + i]`` the first piece
  of node i: the per-piece contact vectors of :mod:`athena_ros.model.contact`;
* ``index`` (int): the history rings (``I_RING_U``, ``I_RING_T``: logical row
  k = u_{j−1−k}) and the piece offsets;
* ``scalars`` (float): scalar state ``S_*``, parameters ``P_*`` and the event
  list of the last step ``S_EVENTS``;
* ``weights`` (float, 8): the scheme's (c₀…c₃, d₀…d₃) of this step.

One step (:func:`step`) is, with c, d the scheme weights (schemes.py):

1. :func:`history_terms`: ``Σ_{k≥1} c_k·u_{j−k}``, ``Σ_{k≥1} d_k·u_{j−k}`` (and θ);
2. :func:`assemble_static`: ``A = K + c₀·M + d₀·B`` (+ β·K bands, bottom spring) and
   ``R = W − M·Σc_k·u − B·Σd_k·u`` (torsion: ``J``, ``B_r``, no weight);
3. iterate (:func:`iterate`): normal force N(T) (:func:`normal_force`), friction,
   the holds (:func:`assemble_axial`, :func:`assemble_torsion`), one solve of each
   system (:func:`solve`), tension and torque, then the discrete modes
   (:func:`jar_adjust`, :func:`accelerator_mode`, the top-drive limit, a
   ``stuck_until`` bottom) and stick-slip (:func:`stick_slip`), until nothing
   changed and the displacement moved less than the tolerance (a linear model:
   one solve);
4. :func:`after_step`: surface reactions, jar fire/impact/re-cock, top drive
   back to speed control, new sliding directions, nodes that stick.

The physics is that of ``Engine`` as documented in engine.py; each function
carries its equations.  Factorisations are kept between iterations and steps:
an assembled matrix is compared with the factored one and re-factored only from
its first changed row (a stuck/slip change or a jar/accelerator mode change is
a local update; with a fixed dt and no change the step only substitutes).

Arithmetic.  By default every quantity is evaluated in the floating-point
order of the numpy engine of version 1 (the serial Thomas solve with its
divisions, ``hypot``, numpy's order of the 3-vector norm), so the golden
outputs are reproduced bit for bit: the hook load is a hold-spring reaction
``K_hold·(u₀ − u_surface)`` (a difference of nearly equal displacements times
~1e12 N/m) and stick-slip decisions are thresholds, so any re-association
moves the hook load by ~1e-7 of its range and makes stick-slip runs diverge in
detail (measured: O(1) differences in ``topdrive_stall_l_well``); 1e-9 of range
is only reachable with the same arithmetic.  ``P_FAST = 1`` (``Engine(...,
fast_arithmetic=True)``) runs the Thomas recurrences as :data:`CHUNKS`
independent chains joined by their products (:func:`solve`) with products by
stored reciprocals instead of divisions, and ``sqrt(a² + b²)`` for hypot: the
same model to rounding, meant for forecasts and ensembles; a serial Thomas
solve is a dependency chain of ~30 cycles per node (multiply, subtract,
divide, then multiply, subtract back), which bounds the exact path.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: The Thomas recurrences run as this many independent chains (latency hiding); fewer for short strings.
CHUNKS = 8
#: Rows in each history ring: u_{j−1}, u_{j−2}, u_{j−3} and two iterates of u_j.
RING = 5
#: Room for this many events per step (a step has at most a handful).
MAX_EVENTS = 32

# ---------------------------------------------------------------- per-node rows (``nodes``)
_rows = iter(range(1000))
# model
R_MASS = next(_rows)
R_INERTIA = next(_rows)
R_GRAVITY = next(_rows)
R_DAMP_AX = next(_rows)
R_DAMP_TO = next(_rows)
R_RADIUS = next(_rows)
R_ACTIVE = next(_rows)
R_INACTIVE = next(_rows)
R_K_AX = next(_rows)  # element springs k_e at column e (column n unused)
R_K_TO = next(_rows)
R_KL_AX = next(_rows)  # stiffness bands (lower, diag, upper)
R_KD_AX = next(_rows)
R_KU_AX = next(_rows)
R_KL_TO = next(_rows)
R_KD_TO = next(_rows)
R_KU_TO = next(_rows)
R_BL_AX = next(_rows)  # β·K bands (jar and accelerator left out)
R_BD_AX = next(_rows)
R_BU_AX = next(_rows)
R_BL_TO = next(_rows)
R_BD_TO = next(_rows)
R_BU_TO = next(_rows)
R_NODE_LEN = next(_rows)
R_EI = next(_rows)
R_CLEAR = next(_rows)
R_F_S = next(_rows)
R_F_H = next(_rows)
R_TOOL = next(_rows)
# state
R_U = next(_rows)  # RING rows
for _ in range(RING - 1):
    next(_rows)
R_T = next(_rows)  # RING rows
for _ in range(RING - 1):
    next(_rows)
R_STICK_U = next(_rows)
R_STICK_T = next(_rows)
R_DIR_AX = next(_rows)
R_DIR_TAN = next(_rows)
R_STUCK = next(_rows)  # 1.0 stuck, 0.0 sliding
R_NORMAL = next(_rows)
R_TENSION = next(_rows)  # element tension at column e
R_TORQUE = next(_rows)
# work of one step
R_HA_U = next(_rows)
R_HV_U = next(_rows)
R_HA_T = next(_rows)
R_HV_T = next(_rows)
R_A_L = next(_rows)
R_A_D = next(_rows)
R_A_U = next(_rows)
R_RHS_U = next(_rows)
R_T_L = next(_rows)
R_T_D = next(_rows)
R_T_U = next(_rows)
R_RHS_T = next(_rows)
R_LO = next(_rows)  # the iteration's axial system
R_DI = next(_rows)
R_UP = next(_rows)
R_RHS = next(_rows)
R_DI_T = next(_rows)  # the iteration's torsional diagonal and right-hand side
R_RHS_R = next(_rows)
R_STUCK_NOW = next(_rows)
R_SLIDING = next(_rows)  # 1.0 where the node slid at the start of the iteration
R_RADD = next(_rows)  # jar/accelerator loads r0 (only their nodes are used)
# factorisations: the factored matrix (lower, diag, upper) and its factors
FACTOR_ROWS = 8
F_L, F_D, F_U, F_IB, F_H, F_G, F_HP, F_GP = range(FACTOR_ROWS)
R_FAX = next(_rows)
for _ in range(FACTOR_ROWS - 1):
    next(_rows)
R_FTO = next(_rows)
for _ in range(FACTOR_ROWS - 1):
    next(_rows)
ROWS = next(_rows)
del _rows

# ---------------------------------------------------------------- integer index (``index``)
I_RING_U = 0
I_RING_T = RING
I_PIECES = 2 * RING  # n+2 entries: piece offsets of each node and the end

# ---------------------------------------------------------------- scalars
S_TIME = 0
S_DT1 = 1  # dt_{j−1}: the last step's size
S_DT2 = 2
S_SURF_POS = 3
S_SURF_ANG = 4
S_TD_LIMIT = 5  # 1.0 while the top drive is in torque limit
S_TD_SIGN = 6
S_BOT_AX = 7  # NaN: the bottom is not held axially
S_BOT_ANG = 8  # NaN: not held in rotation
S_JAR_STATE = 9  # JAR_* code
S_JAR_DIR = 10
S_JAR_FREE = 11
S_JAR_STOP = 12
S_ACCEL = 13
S_HOOK = 14
S_SURF_TQ = 15
S_ITER = 16
S_CONV = 17
S_NEV = 18
S_BAD_NODE = 19  # node where the solution became non-finite (−1: none)
S_BOT_F = 51  # the bottom condition's force on the bottom node, N (+ downhole)
S_BOT_TQ = 52  # its torque resisting the bottom node's rotation, N·m
P_HOLD_AX = 20
P_HOLD_TO = 21
P_MU_D = 22
P_MU_S = 23
P_VSTICK = 24
P_FRICTION = 25
P_LINEAR = 26
P_ROTATION = 27
P_BETA = 28
P_SPRING_K = 29
P_U0_BOTTOM = 30
P_BIT_TORQUE = 31
P_LIMIT = 32  # NaN: no torque limit
P_STUCK_UNTIL = 33
P_RELEASE = 34
P_STICK_AT = 35  # NaN: no bit stick
P_STICK_RELEASE = 36  # NaN: never released
P_BOTTOM_STUCK = 37  # bottom condition stuck or stuck_until
P_TOL = 38
P_MAXIT = 39
P_JAR_E = 40  # −1: no jar
P_JAR_K = 41
P_JAR_STROKE = 42
P_JAR_UP = 43
P_JAR_DOWN = 44
P_ACC_E = 45  # −1: no accelerator
P_ACC_KS = 46
P_ACC_KA = 47
P_ACC_STROKE = 48
P_BIT_REF = 49
P_FAST = 50
P_CONTACT_FLOOR = 53  # N: a node touches the wall above this normal force
S_EVENTS = 64  # MAX_EVENTS × (code, time, value)
SCALARS = S_EVENTS + 3 * MAX_EVENTS

# jar states (codes of elements.JarState)
JAR_NONE, JAR_LATCHED, JAR_FIRING, JAR_OPEN, JAR_CLOSED = 0, 1, 2, 3, 4
# event codes; a jar event is EV_JAR + its new state
EV_BIT_STICK, EV_BIT_RELEASE, EV_TORQUE_LIMIT, EV_BOTTOM_RELEASE, EV_SPEED_CONTROL, EV_JAR = 1, 2, 3, 4, 5, 10


@numba.njit(cache=True, nogil=True)
def _event(s: FloatArray, code: int, time: float, value: float) -> None:
    k = int(s[S_NEV])
    if k < MAX_EVENTS:
        s[S_EVENTS + 3 * k] = code
        s[S_EVENTS + 3 * k + 1] = time
        s[S_EVENTS + 3 * k + 2] = value
        s[S_NEV] = k + 1


# ================================================================ special elements (elements.py)


@numba.njit(cache=True, nogil=True)
def jar_linearisation(s: FloatArray) -> tuple[float, float]:
    """(k_mode, r0) of the jar: r = k·e + r0; latched k; free travel 0; on a stop k·(e − stop)."""
    k = s[P_JAR_K]
    if s[S_JAR_STATE] == JAR_LATCHED:
        return k, 0.0
    if s[S_JAR_FREE] != 0.0:
        return 0.0, 0.0
    return k, -k * s[S_JAR_STOP]


@numba.njit(cache=True, nogil=True)
def accelerator_linearisation(s: FloatArray, mode: float) -> tuple[float, float]:
    """(k_mode, r0): closed (e < 0) k_s; on its spring (0 ≤ e ≤ stroke) k_a; beyond k_s·e + (k_a − k_s)·stroke."""
    if mode == 0.0:
        return s[P_ACC_KS], 0.0
    if mode == 1.0:
        return s[P_ACC_KA], 0.0
    return s[P_ACC_KS], (s[P_ACC_KA] - s[P_ACC_KS]) * s[P_ACC_STROKE]


@numba.njit(cache=True, nogil=True)
def accelerator_mode(s: FloatArray, extension: float) -> float:
    """0 closed (e < 0), 1 on the spring (e ≤ stroke), 2 beyond the stroke."""
    if extension < 0.0:
        return 0.0
    return 1.0 if extension <= s[P_ACC_STROKE] else 2.0


@numba.njit(cache=True, nogil=True)
def jar_adjust(s: FloatArray, extension: float) -> bool:
    """Fit the jar's mode to ``extension`` within the step; True if it changed (elements.jar_adjust).

    Firing up travels over (0, stroke), down over (−stroke, 0); reaching an end
    puts the mandrel on that stop (stiff about it); on the far stop it comes off
    again when the force ``k·(e − stop)`` pulls away from the stop; at the latch
    (0) it stays.
    """
    if s[S_JAR_STATE] == JAR_LATCHED:
        return False
    stroke = s[P_JAR_STROKE]
    if s[S_JAR_DIR] > 0:
        low, high = 0.0, stroke
    else:
        low, high = -stroke, 0.0
    if s[S_JAR_FREE] != 0.0:
        if extension >= high:
            s[S_JAR_FREE] = 0.0
            s[S_JAR_STOP] = high
            return True
        if extension <= low:
            s[S_JAR_FREE] = 0.0
            s[S_JAR_STOP] = low
            return True
        return False
    stop = s[S_JAR_STOP]
    force = s[P_JAR_K] * (extension - stop)
    pulling_off = force < 0.0 if stop == high else force > 0.0
    if stop == 0.0:
        return False
    if pulling_off:
        s[S_JAR_FREE] = 1.0
        return True
    return False


@numba.njit(cache=True, nogil=True)
def jar_after_step(s: FloatArray, force: float) -> None:
    """Events of a converged step (elements.jar_after_step): a latched jar fires up when its tension
    exceeds the up-release force, down when its compression exceeds the down-release force; on the
    latch stop it re-cocks (latched); on the far stop it is ``open`` (after an up-fire) or ``closed``."""
    state = s[S_JAR_STATE]
    if state == JAR_LATCHED:
        if force > s[P_JAR_UP]:
            s[S_JAR_STATE], s[S_JAR_DIR], s[S_JAR_FREE], s[S_JAR_STOP] = JAR_FIRING, 1.0, 1.0, 0.0
        elif -force > s[P_JAR_DOWN]:
            s[S_JAR_STATE], s[S_JAR_DIR], s[S_JAR_FREE], s[S_JAR_STOP] = JAR_FIRING, -1.0, 1.0, 0.0
        return
    if s[S_JAR_FREE] == 0.0 and s[S_JAR_STOP] == 0.0:
        s[S_JAR_STATE], s[S_JAR_DIR], s[S_JAR_FREE], s[S_JAR_STOP] = JAR_LATCHED, 0.0, 0.0, 0.0
        return
    if s[S_JAR_FREE] == 0.0:
        s[S_JAR_STATE] = JAR_OPEN if s[S_JAR_DIR] > 0 else JAR_CLOSED


@numba.njit(cache=True, nogil=True)
def _special_patch(s: FloatArray, lo: FloatArray, di: FloatArray, up: FloatArray, rhs: FloatArray,
                   r_add: FloatArray) -> None:
    """Patch the axial system for the jar's and the accelerator's modes (jar first, as version 1).

    A mode ``r = k_mode·e + r0`` replaces the steel spring k: ``Δk = k_mode − k`` on the
    element's 2×2 block, ``(+r0, −r0)`` on (node e, node e+1) in R.
    """
    elements = (int(s[P_JAR_E]) if s[S_JAR_STATE] != JAR_NONE else -1, int(s[P_ACC_E]))
    for e in elements:
        if e >= 0:
            r_add[e] = 0.0
            r_add[e + 1] = 0.0
    for which in range(2):
        e = elements[which]
        if e < 0:
            continue
        if which == 0:
            k_base = s[P_JAR_K]
            k_mode, r0 = jar_linearisation(s)
        else:
            k_base = s[P_ACC_KS]
            k_mode, r0 = accelerator_linearisation(s, s[S_ACCEL])
        dk = k_mode - k_base
        di[e] += dk
        di[e + 1] += dk
        up[e] -= dk
        lo[e + 1] -= dk
        r_add[e] += r0
        r_add[e + 1] -= r0
    for e in elements:
        if e >= 0:
            rhs[e] = rhs[e] + r_add[e] if r_add[e] != 0.0 else rhs[e]
            rhs[e + 1] = rhs[e + 1] + r_add[e + 1] if r_add[e + 1] != 0.0 else rhs[e + 1]
            r_add[e] = 0.0
            r_add[e + 1] = 0.0


@numba.njit(cache=True, nogil=True)
def element_tension(nodes: FloatArray, s: FloatArray, u: FloatArray) -> None:
    """``r_e = k_e·(u_{e+1} − u_e)``; the jar and the accelerator by their mode: ``k_mode·e + r0``."""
    k = nodes[R_K_AX]
    tension = nodes[R_TENSION]
    n = u.size - 1
    for e in range(n):
        tension[e] = k[e] * (u[e + 1] - u[e])
    e = int(s[P_JAR_E])
    if e >= 0 and s[S_JAR_STATE] != JAR_NONE:
        k_mode, r0 = jar_linearisation(s)
        tension[e] = k_mode * (u[e + 1] - u[e]) + r0
    e = int(s[P_ACC_E])
    if e >= 0:
        k_mode, r0 = accelerator_linearisation(s, s[S_ACCEL])
        tension[e] = k_mode * (u[e + 1] - u[e]) + r0


# ================================================================ contact (contact.py)


@numba.njit(cache=True, nogil=True, inline="always")
def normal_force(nodes: FloatArray, pieces: FloatArray, index: IntArray, i: int, tension: float) -> float:
    """N_i at node tension T (contact.py): ``Σ_p |a_p + T·Δt̂_p| + ΔL·n_b(F) + N_tool``.

    ``a_p`` the weight's normal share and ``Δt̂_p`` the turn of piece p of the
    node's hole (the quadrature of ``∫|T·κ⃗ + w·ĝ⊥| ds`` over its share);
    buckling with F = max(0, −T): ``n_b = share·r_c·F²/EI``, share 0.125 past
    the sinusoidal load F_s, 0.25 past the helical F_h.  The arithmetic of
    contact.node_normal_force.
    """
    normal = 0.0
    for p in range(index[I_PIECES + i], index[I_PIECES + i + 1]):
        vx = pieces[p, 0] + tension * pieces[p, 3]
        vy = pieces[p, 1] + tension * pieces[p, 4]
        vz = pieces[p, 2] + tension * pieces[p, 5]
        normal += math.sqrt(vx * vx + vy * vy + vz * vz)
    compression = max(-tension, 0.0)
    if compression > nodes[R_F_S, i]:
        share = 0.25 if compression > nodes[R_F_H, i] else 0.125
        per_length = share * nodes[R_CLEAR, i] / nodes[R_EI, i]
        normal += per_length * compression * compression * nodes[R_NODE_LEN, i]
    return normal + nodes[R_TOOL, i]


# ================================================================ tri-diagonal factor and solve


@numba.njit(cache=True, nogil=True)
def _chunking(n: int) -> tuple[int, int]:
    """(chunks, chunk length) for n unknowns."""
    chunks = CHUNKS if n >= 4 * CHUNKS else 1
    return chunks, (n + chunks - 1) // chunks


@numba.njit(cache=True, nogil=True)
def factorize(f: FloatArray, lo: FloatArray, di: FloatArray, up: FloatArray) -> None:
    """LU of the tri-diagonal (lo, di, up) into ``f`` (rows F_*), re-using rows before the first change.

    Thomas: ``β₀ = d₀``, ``β_i = d_i − l_i·c_{i−1}``, ``c_i = u_i/β_i``.  The solve's
    recurrences are ``y_i = r_i/β_i + h_i·y_{i−1}`` (h_i = −l_i/β_i) and
    ``x_i = y_i + g_i·x_{i+1}`` (g_i = −c_i); per chunk of :data:`CHUNKS` the
    running products of h (from the chunk's top) and g (from its bottom) are
    kept, which join the chunks in :func:`solve`.
    """
    n = di.size
    first = n
    for i in range(n):
        if lo[i] != f[F_L, i] or di[i] != f[F_D, i] or up[i] != f[F_U, i]:
            first = i
            break
    if first == n:
        return
    chunks, m = _chunking(n)
    first = (first // m) * m  # re-factor whole chunks (their products)
    for i in range(first, n):
        f[F_L, i] = lo[i]
        f[F_D, i] = di[i]
        f[F_U, i] = up[i]
    c_prev = -f[F_G, first - 1] if first > 0 else 0.0
    for i in range(first, n):
        beta = di[i] - lo[i] * c_prev if i > 0 else di[0]
        c = up[i] / beta
        f[F_IB, i] = 1.0 / beta
        f[F_H, i] = -lo[i] / beta
        f[F_G, i] = -c
        c_prev = c
    for j in range(first // m, chunks):
        start, stop = j * m, min((j + 1) * m, n)
        product = 1.0
        for i in range(start, stop):
            product *= f[F_H, i]
            f[F_HP, i] = product
        product = 1.0
        for i in range(stop - 1, start - 1, -1):
            product *= f[F_G, i]
            f[F_GP, i] = product


@numba.njit(cache=True, nogil=True)
def solve(f: FloatArray, rhs: FloatArray, x: FloatArray) -> None:
    """x with A·x = rhs for the matrix factored in ``f``: the Thomas substitutions in chunks.

    Forward ``y_i = r_i/β_i + h_i·y_{i−1}``: each chunk runs from y = 0 above it
    (independent chains), then ``y_i += H_i·y_{top−1}`` with H_i the product of
    h from the chunk's top to i joins them.  Backward ``x_i = y_i + g_i·x_{i+1}``
    likewise from the bottom of each chunk, joined by the products of g.
    """
    n = rhs.size
    chunks, m = _chunking(n)
    ib, h, g, hp, gp = f[F_IB], f[F_H], f[F_G], f[F_HP], f[F_GP]
    # forward, chunk-local
    for j in range(chunks):
        i = j * m
        if i < n:
            x[i] = rhs[i] * ib[i]
    for k in range(1, m):
        for j in range(chunks):
            i = j * m + k
            if i < n:
                x[i] = rhs[i] * ib[i] + h[i] * x[i - 1]
    # join: the last y of each chunk, top to bottom
    carry = 0.0
    for j in range(chunks):
        last = min((j + 1) * m, n) - 1
        x[last] += hp[last] * carry
        carry = x[last]
    # correct the rest of each chunk (by the true y above it) and run the backward chains
    for j in range(chunks):
        start, stop = j * m, min((j + 1) * m, n)
        above = x[start - 1] if j > 0 else 0.0
        for i in range(start, stop - 1):
            x[i] += hp[i] * above
    for k in range(m - 2, -1, -1):
        for j in range(chunks):
            i = j * m + k
            stop = min((j + 1) * m, n)
            if i < stop - 1:
                x[i] += g[i] * x[i + 1]
    carry = 0.0
    for j in range(chunks - 1, -1, -1):
        start, stop = j * m, min((j + 1) * m, n)
        if start < n:
            x[start] += gp[start] * carry
            carry = x[start]
    for j in range(chunks):
        start, stop = j * m, min((j + 1) * m, n)
        below = x[stop] if stop < n else 0.0
        for i in range(start + 1, stop):
            x[i] += gp[i] * below


@numba.njit(cache=True, nogil=True)
def factorize_exact(f: FloatArray, lo: FloatArray, di: FloatArray, up: FloatArray) -> None:
    """Thomas LU in version 1's arithmetic (tridiag._thomas): ``β_i`` in F_IB, ``c_i`` in F_G.

    Rows before the first changed one keep their factors (β_i depends only on rows ≤ i,
    so a partial re-factorisation gives bit-identical factors).
    """
    n = di.size
    first = n
    for i in range(n):
        if lo[i] != f[F_L, i] or di[i] != f[F_D, i] or up[i] != f[F_U, i]:
            first = i
            break
    if first == n:
        return
    for i in range(first, n):
        f[F_L, i] = lo[i]
        f[F_D, i] = di[i]
        f[F_U, i] = up[i]
    beta, c = f[F_IB], f[F_G]
    if first == 0:
        beta[0] = di[0]
        c[0] = up[0] / beta[0]
        first = 1
    for i in range(first, n):
        beta[i] = di[i] - lo[i] * c[i - 1]
        c[i] = up[i] / beta[i]


@numba.njit(cache=True, nogil=True)
def solve_exact(fa: FloatArray, rhs_a: FloatArray, xa: FloatArray, ft: FloatArray, rhs_t: FloatArray,
                xt: FloatArray, both: bool) -> None:
    """Thomas substitutions with divisions (version 1's arithmetic) of one or two factored systems.

    ``x_i = (r_i − l_i·x_{i−1})/β_i`` then ``x_i −= c_i·x_{i+1}``; with ``both`` the
    axial and torsional systems run in one loop (two independent chains).
    """
    n = rhs_a.size
    la, ba, ca = fa[F_L], fa[F_IB], fa[F_G]
    lt, bt, ct = ft[F_L], ft[F_IB], ft[F_G]
    xa[0] = rhs_a[0] / ba[0]
    if both:
        xt[0] = rhs_t[0] / bt[0]
        for i in range(1, n):
            xa[i] = (rhs_a[i] - la[i] * xa[i - 1]) / ba[i]
            xt[i] = (rhs_t[i] - lt[i] * xt[i - 1]) / bt[i]
        for i in range(n - 2, -1, -1):
            xa[i] -= ca[i] * xa[i + 1]
            xt[i] -= ct[i] * xt[i + 1]
        return
    for i in range(1, n):
        xa[i] = (rhs_a[i] - la[i] * xa[i - 1]) / ba[i]
    for i in range(n - 2, -1, -1):
        xa[i] -= ca[i] * xa[i + 1]


@numba.njit(cache=True, nogil=True, inline="always")
def _hypot(a: float, b: float, reference: bool) -> float:
    if reference:
        return math.hypot(a, b)
    return math.sqrt(a * a + b * b)


# ================================================================ the step pieces


@numba.njit(cache=True, nogil=True)
def history_terms(nodes: FloatArray, index: IntArray, w: FloatArray) -> None:
    """``Σ_{k≥1} c_k·u_{j−k}`` and ``Σ_{k≥1} d_k·u_{j−k}`` for u and θ (the scheme's history)."""
    c1, c2, c3, d1, d2, d3 = w[1], w[2], w[3], w[5], w[6], w[7]
    for ring, ha, hv in ((I_RING_U, R_HA_U, R_HV_U), (I_RING_T, R_HA_T, R_HV_T)):
        r = R_U if ring == I_RING_U else R_T
        x1 = nodes[r + index[ring]]
        x2 = nodes[r + index[ring + 1]]
        x3 = nodes[r + index[ring + 2]]
        a = nodes[ha]
        v = nodes[hv]
        for i in range(x1.size):
            a[i] = c1 * x1[i] + c2 * x2[i] + c3 * x3[i]
            v[i] = d1 * x1[i] + d2 * x2[i] + d3 * x3[i]


@numba.njit(cache=True, nogil=True)
def _band_product(lower: FloatArray, diag: FloatArray, upper: FloatArray, x: FloatArray, i: int) -> float:
    y = diag[i] * x[i]
    if i > 0:
        y += lower[i] * x[i - 1]
    if i < x.size - 1:
        y += upper[i] * x[i + 1]
    return y


@numba.njit(cache=True, nogil=True)
def assemble_static(nodes: FloatArray, s: FloatArray, c0: float, d0: float) -> None:
    """The step's fixed parts: ``A = K + c₀·M + d₀·B`` and ``R = W − M·Σc_k·u − B·Σd_k·u``.

    Axial B is the viscous ``b·ΔL`` per node plus, with β > 0, β·K (bands
    without the jar and accelerator); a spring bottom adds k_s to the last
    diagonal and ``k_s·u_bottom(0)`` to R.  Torsion likewise with J, ``b·ΔL·r²``
    and a unit diagonal at nodes that carry no torque (cable).
    """
    m, j = nodes[R_MASS], nodes[R_INERTIA]
    ba, bt = nodes[R_DAMP_AX], nodes[R_DAMP_TO]
    ha_u, hv_u, ha_t, hv_t = nodes[R_HA_U], nodes[R_HV_U], nodes[R_HA_T], nodes[R_HV_T]
    a_l, a_d, a_u, rhs_u = nodes[R_A_L], nodes[R_A_D], nodes[R_A_U], nodes[R_RHS_U]
    t_l, t_d, t_u, rhs_t = nodes[R_T_L], nodes[R_T_D], nodes[R_T_U], nodes[R_RHS_T]
    kl, kd, ku = nodes[R_KL_AX], nodes[R_KD_AX], nodes[R_KU_AX]
    rl, rd, ru = nodes[R_KL_TO], nodes[R_KD_TO], nodes[R_KU_TO]
    gravity, inactive = nodes[R_GRAVITY], nodes[R_INACTIVE]
    beta = s[P_BETA] != 0.0
    rotation = s[P_ROTATION] != 0.0
    n1 = m.size
    for i in range(n1):
        a_d[i] = kd[i] + c0 * m[i] + d0 * ba[i]
        a_l[i] = kl[i]
        a_u[i] = ku[i]
        rhs_u[i] = gravity[i] - m[i] * ha_u[i] - ba[i] * hv_u[i]
        if rotation:
            t_d[i] = rd[i] + c0 * j[i] + d0 * bt[i] + inactive[i]
            t_l[i] = rl[i]
            t_u[i] = ru[i]
            rhs_t[i] = -j[i] * ha_t[i] - bt[i] * hv_t[i]
    if beta:
        bl, bd, bu = nodes[R_BL_AX], nodes[R_BD_AX], nodes[R_BU_AX]
        for i in range(n1):
            a_d[i] = a_d[i] + d0 * bd[i]
            a_l[i] = kl[i] + d0 * bl[i]
            a_u[i] = ku[i] + d0 * bu[i]
            rhs_u[i] = rhs_u[i] - _band_product(bl, bd, bu, hv_u, i)
        if rotation:
            bl, bd, bu = nodes[R_BL_TO], nodes[R_BD_TO], nodes[R_BU_TO]
            for i in range(n1):
                t_d[i] = t_d[i] + d0 * bd[i]
                t_l[i] = rl[i] + d0 * bl[i]
                t_u[i] = ru[i] + d0 * bu[i]
                rhs_t[i] = rhs_t[i] - _band_product(bl, bd, bu, hv_t, i)
    k_spring = s[P_SPRING_K]
    if k_spring != 0.0:
        a_d[n1 - 1] += k_spring
        rhs_u[n1 - 1] += k_spring * s[P_U0_BOTTOM]


@numba.njit(cache=True, nogil=True)
def assemble_axial(nodes: FloatArray, s: FloatArray, surface_position: float) -> None:
    """The iteration's axial system: static parts, jar/accelerator modes, friction and holds.

    ``R −= μ_d·N·d_ax`` at sliding nodes (friction against the sliding
    direction); a hold adds ``K_hold`` to the diagonal and ``K_hold·u_hold`` to
    R: node 0 at the surface position, stuck nodes at their stick position, a
    held bottom at its hold.
    """
    lo, di, up, rhs = nodes[R_LO], nodes[R_DI], nodes[R_UP], nodes[R_RHS]
    a_l, a_d, a_u, rhs_u = nodes[R_A_L], nodes[R_A_D], nodes[R_A_U], nodes[R_RHS_U]
    stuck, stick_u, direction, normal = nodes[R_STUCK], nodes[R_STICK_U], nodes[R_DIR_AX], nodes[R_NORMAL]
    hold = s[P_HOLD_AX]
    mu = s[P_MU_D]
    friction = s[P_FRICTION] != 0.0
    n1 = di.size
    for i in range(n1):
        lo[i] = a_l[i]
        di[i] = a_d[i]
        up[i] = a_u[i]
        rhs[i] = rhs_u[i]
    _special_patch(s, lo, di, up, rhs, nodes[R_RADD])
    for i in range(n1):
        r = rhs[i]
        if friction and stuck[i] == 0.0:
            r = r - mu * normal[i] * direction[i]
        if stuck[i] != 0.0 and i > 0 and not (i == n1 - 1 and not math.isnan(s[S_BOT_AX])):
            di[i] += hold
            r = r + hold * stick_u[i]
        rhs[i] = r
    di[0] += hold
    rhs[0] = rhs[0] + hold * surface_position
    if not math.isnan(s[S_BOT_AX]):
        di[n1 - 1] += hold
        rhs[n1 - 1] = rhs[n1 - 1] + hold * s[S_BOT_AX]


@numba.njit(cache=True, nogil=True)
def assemble_torsion(nodes: FloatArray, s: FloatArray, d0: float, bit_damping: float) -> None:
    """The iteration's torsional system (diagonal and R; the bands are the static ones).

    ``R_r −= μ_d·N·r·d_tan`` at sliding nodes; holds at stuck torque-carrying
    nodes (their stick angle), node 0 in speed control (the surface angle),
    a held bit (its hold angle).  In torque limit node 0 carries the limit
    torque instead; a free bit with a bit torque adds ``T_bit/max(|ω|, ω_ref)``
    as a dashpot.  R is zeroed at nodes that carry no torque.
    """
    di, rhs = nodes[R_DI_T], nodes[R_RHS_R]
    t_d, rhs_t, hv_t = nodes[R_T_D], nodes[R_RHS_T], nodes[R_HV_T]
    stuck, stick_t, direction, normal = nodes[R_STUCK], nodes[R_STICK_T], nodes[R_DIR_TAN], nodes[R_NORMAL]
    radius, active = nodes[R_RADIUS], nodes[R_ACTIVE]
    hold = s[P_HOLD_TO]
    mu = s[P_MU_D]
    friction = s[P_FRICTION] != 0.0
    n1 = di.size
    last = n1 - 1
    bottom_held = not math.isnan(s[S_BOT_ANG])
    for i in range(n1):
        di[i] = t_d[i]
        r = rhs_t[i]
        if friction and stuck[i] == 0.0:
            r = r - mu * normal[i] * radius[i] * direction[i]
        rhs[i] = r
    if s[S_TD_LIMIT] != 0.0:
        rhs[0] += s[S_TD_SIGN] * s[P_LIMIT]
    if not bottom_held:
        di[last] += d0 * bit_damping
        rhs[last] -= bit_damping * hv_t[last]
    for i in range(n1):
        h = 0.0
        target = 0.0
        if stuck[i] != 0.0 and active[i] != 0.0:
            h = hold
            target = stick_t[i]
        if i == 0 and s[S_TD_LIMIT] == 0.0:
            h = hold
            target = s[S_SURF_ANG]
        if i == last and bottom_held:
            h = hold
            target = s[S_BOT_ANG]
        if h != 0.0:
            di[i] += h
            rhs[i] += h * target
        rhs[i] = rhs[i] * active[i]


@numba.njit(cache=True, nogil=True)
def stick_slip(nodes: FloatArray, s: FloatArray, u: FloatArray, theta: FloatArray, u1: FloatArray,
               th1: FloatArray, dt: float, sliding: FloatArray) -> bool:
    """Stick-slip within the iteration (model.md §4); True if a node changed state.

    A sliding node in contact (``N > P_CONTACT_FLOOR``) whose velocity along its
    sliding direction, ``v·d_ax + ω·r·d_tan`` with ``v = (u − u_{j−1})/dt``, turned
    negative (it would reverse within the step) sticks at its start-of-step
    position.  Nodes stuck before this step are tested by runs
    (:func:`slipping_runs`).  Node 0 (the surface) never sticks.
    """
    stuck, stuck_now = nodes[R_STUCK], nodes[R_STUCK_NOW]
    stick_u, stick_t = nodes[R_STICK_U], nodes[R_STICK_T]
    d_ax, d_tan, normal = nodes[R_DIR_AX], nodes[R_DIR_TAN], nodes[R_NORMAL]
    radius, active = nodes[R_RADIUS], nodes[R_ACTIVE]
    floor = s[P_CONTACT_FLOOR]
    changed = False
    any_old = False
    for i in range(1, u.size):
        if sliding[i] != 0.0 and normal[i] > floor and abs(d_ax[i]) + abs(d_tan[i]) > 0:
            v = (u[i] - u1[i]) / dt
            vt = (theta[i] - th1[i]) / dt * radius[i] * active[i]
            if v * d_ax[i] + vt * d_tan[i] < 0.0:
                stuck[i] = 1.0
                stuck_now[i] = 1.0
                stick_u[i] = u1[i]
                stick_t[i] = th1[i]
                changed = True
        if stuck[i] != 0.0 and stuck_now[i] == 0.0:
            any_old = True
    if not any_old:
        return changed
    if slipping_runs(nodes, s, u, theta):
        changed = True
    return changed


@numba.njit(cache=True, nogil=True)
def slipping_runs(nodes: FloatArray, s: FloatArray, u: FloatArray, theta: FloatArray) -> bool:
    """Breakaway of stuck runs (model.md §4 "Mesh independence", engine.py docstring); True if one slipped.

    A run is a maximal set of consecutive nodes stuck before this step that the
    string holds together: every element between them, except a jar in free
    travel or an accelerator on its spring.  It is loaded by the sums of its
    hold reactions ``F = Σ K_hold·(u_stick − u)``, ``T = Σ K_hold,r·(θ_stick − θ)``
    and holds them by static friction μ_s·N_i at radius r_i; as one body it slips when

        sqrt(F² + (T/r̄)²) > μ_s·Σ N_i,    r̄ = Σ N_i·r_i / Σ N_i

    (r̄ the plain mean radius where ΣN = 0), and each of its nodes then slides
    in the direction ``−(F, T·r_i/r̄²)`` normalised.  Sums run in node order
    from 0 (the arithmetic of numpy's bincount in version 1).
    """
    stuck, stuck_now = nodes[R_STUCK], nodes[R_STUCK_NOW]
    stick_u, stick_t = nodes[R_STICK_U], nodes[R_STICK_T]
    d_ax, d_tan, normal = nodes[R_DIR_AX], nodes[R_DIR_TAN], nodes[R_NORMAL]
    radius, active = nodes[R_RADIUS], nodes[R_ACTIVE]
    hold, hold_t, mu_s = s[P_HOLD_AX], s[P_HOLD_TO], s[P_MU_S]
    reference = s[P_FAST] == 0.0
    n1 = u.size
    cut_jar = -1
    if s[P_JAR_E] >= 0 and s[S_JAR_STATE] != JAR_NONE and s[S_JAR_STATE] != JAR_LATCHED \
            and s[S_JAR_FREE] != 0.0:
        cut_jar = int(s[P_JAR_E])
    cut_acc = int(s[P_ACC_E]) if s[P_ACC_E] >= 0 and s[S_ACCEL] == 1.0 else -1
    changed = False
    i = 1
    while i < n1:
        if stuck[i] == 0.0 or stuck_now[i] != 0.0:
            i += 1
            continue
        first = i
        force = 0.0
        torque = 0.0
        total_normal = 0.0
        moment = 0.0
        radii = 0.0
        while True:
            force += hold * (stick_u[i] - u[i])
            torque += hold_t * (stick_t[i] - theta[i]) * active[i]
            total_normal += normal[i]
            moment += normal[i] * radius[i]
            radii += radius[i]
            nxt = i + 1
            if nxt >= n1 or stuck[nxt] == 0.0 or stuck_now[nxt] != 0.0 or i == cut_jar or i == cut_acc:
                break
            i = nxt
        last = i
        i += 1
        r_mean = moment / total_normal if total_normal > 0 else 0.0
        if not r_mean > 0.0:
            r_mean = radii / (last - first + 1)
        tangential = torque / r_mean if r_mean > 0 else 0.0
        if not _hypot(force, tangential, reference) > mu_s * total_normal:
            continue
        changed = True
        for k in range(first, last + 1):
            axial = -force
            tan = -(tangential * radius[k] / r_mean) if r_mean > 0 else -0.0
            norm = _hypot(axial, tan, reference)
            safe = norm if norm > 0.0 else 1.0
            stuck[k] = 0.0
            d_ax[k] = axial / safe
            d_tan[k] = tan / safe
    return changed


@numba.njit(cache=True, nogil=True)
def solve_systems(nodes: FloatArray, u_next: FloatArray, th_next: FloatArray, rotation: bool,
                  fast: bool) -> None:
    """Factor (where changed) and solve the axial and, with rotation, the torsional system."""
    fa = nodes[R_FAX:R_FAX + FACTOR_ROWS]
    ft = nodes[R_FTO:R_FTO + FACTOR_ROWS]
    if fast:
        factorize(fa, nodes[R_LO], nodes[R_DI], nodes[R_UP])
        solve(fa, nodes[R_RHS], u_next)
        if rotation:
            factorize(ft, nodes[R_T_L], nodes[R_DI_T], nodes[R_T_U])
            solve(ft, nodes[R_RHS_R], th_next)
        return
    factorize_exact(fa, nodes[R_LO], nodes[R_DI], nodes[R_UP])
    if rotation:
        factorize_exact(ft, nodes[R_T_L], nodes[R_DI_T], nodes[R_T_U])
    solve_exact(fa, nodes[R_RHS], u_next, ft, nodes[R_RHS_R], th_next, rotation)


@numba.njit(cache=True, nogil=True)
def iterate(nodes: FloatArray, pieces: FloatArray, index: IntArray, s: FloatArray, w: FloatArray,
            dt: float, t: float, surface_position: float, bit_damping: float) -> tuple[int, int, int, int]:
    """The fixed-point and mode iteration of one step; returns (iterations, converged, u row, θ row).

    Each iteration: N from the node tensions (the element above each node),
    friction μ_d·N, assemble and solve both systems, new tension and torque,
    then modes and stick-slip; it ends when nothing changed and
    ``max|Δu|, max|Δθ| < tol`` (a linear model: after one solve).  The iterates
    go to the two free rows of each history ring, alternately; the row of the
    last one is returned (θ without rotation: a copy of θ_{j−1}).
    """
    n1 = nodes.shape[1]
    n = n1 - 1
    d0 = w[4]
    rotation = s[P_ROTATION] != 0.0
    friction = s[P_FRICTION] != 0.0
    linear = s[P_LINEAR] != 0.0
    fast = s[P_FAST] != 0.0
    tol = s[P_TOL]
    limit = s[P_LIMIT]
    u1 = nodes[R_U + index[I_RING_U]]
    th1 = nodes[R_T + index[I_RING_T]]
    free_u = (index[I_RING_U + 3], index[I_RING_U + 4])
    free_t = (index[I_RING_T + 3], index[I_RING_T + 4])
    tension, torque, normal = nodes[R_TENSION], nodes[R_TORQUE], nodes[R_NORMAL]
    stuck, stuck_now, sliding = nodes[R_STUCK], nodes[R_STUCK_NOW], nodes[R_SLIDING]
    k_to = nodes[R_K_TO]
    stuck_now[:] = 0.0
    u = u1
    theta = th1
    row_u = free_u[0]
    row_t = free_t[0]
    if not rotation:
        nodes[R_T + row_t, :] = th1
        theta = nodes[R_T + row_t]
    converged = 0
    iterations = 0
    for iterations in range(1, int(s[P_MAXIT]) + 1):
        if friction:
            for i in range(n1):
                normal[i] = normal_force(nodes, pieces, index, i, tension[i - 1] if i > 0 else tension[0])
        for i in range(n1):
            sliding[i] = 1.0 - stuck[i]
        row_u = free_u[(iterations - 1) % 2]
        u_next = nodes[R_U + row_u]
        assemble_axial(nodes, s, surface_position)
        th_next = theta
        if rotation:
            row_t = free_t[(iterations - 1) % 2]
            th_next = nodes[R_T + row_t]
            assemble_torsion(nodes, s, d0, bit_damping)
        solve_systems(nodes, u_next, th_next, rotation, fast)
        change = 0.0
        for i in range(n1):
            change = max(change, abs(u_next[i] - u[i]))
        if rotation:
            for i in range(n1):
                change = max(change, abs(th_next[i] - theta[i]))
        u = u_next
        theta = th_next
        element_tension(nodes, s, u)
        for e in range(n):
            torque[e] = k_to[e] * (theta[e] - theta[e + 1])
        for i in range(n1):
            if not (math.isfinite(u[i]) and math.isfinite(theta[i])):
                s[S_BAD_NODE] = i
                return iterations, 0, row_u, row_t

        changed = False
        e = int(s[P_JAR_E])
        if e >= 0 and s[S_JAR_STATE] != JAR_NONE:
            if jar_adjust(s, u[e + 1] - u[e]):
                changed = True
        e = int(s[P_ACC_E])
        if e >= 0:
            mode = accelerator_mode(s, u[e + 1] - u[e])
            if mode != s[S_ACCEL]:
                s[S_ACCEL] = mode
                changed = True
        if rotation and not math.isnan(limit) and s[S_TD_LIMIT] == 0.0 and abs(torque[0]) > limit:
            s[S_TD_LIMIT] = 1.0
            s[S_TD_SIGN] = 1.0 if torque[0] > 0 else -1.0
            changed = True
            _event(s, EV_TORQUE_LIMIT, t, limit)
        if s[P_STUCK_UNTIL] != 0.0 and not math.isnan(s[S_BOT_AX]):
            reaction = s[P_HOLD_AX] * (s[S_BOT_AX] - u[n])
            if abs(reaction) > s[P_RELEASE]:
                s[S_BOT_AX] = math.nan
                if math.isnan(s[P_STICK_AT]):
                    s[S_BOT_ANG] = math.nan
                changed = True
                _event(s, EV_BOTTOM_RELEASE, t, abs(reaction))
        if friction:
            if stick_slip(nodes, s, u, theta, u1, th1, dt, sliding):
                changed = True
        if not changed and (change < tol or linear):
            converged = 1
            break
    return iterations, converged, row_u, row_t


@numba.njit(cache=True, nogil=True)
def after_step(nodes: FloatArray, s: FloatArray, u: FloatArray, theta: FloatArray, u1: FloatArray,
               th1: FloatArray, dt: float, t: float, surface_position: float, rotary_command: float) -> None:
    """The converged step's reactions and events (model.md §4–§5).

    Hook load ``K_hold·(u₀ − u_surface)``; surface torque ``K_hold·(θ_surface − θ₀)``
    in speed control, the limit torque in torque limit, 0 if node 0 carries
    none.  The jar fires, strikes or re-cocks on the step's tension; the top
    drive returns to speed control once the surface turns at the commanded
    speed again (and follows θ₀ while limited).  Sliding nodes take their
    direction of motion ``(v, ω·r)/|·|``; a sliding node slower than the
    sticking velocity (two-point difference) sticks where it is.
    """
    n1 = u.size
    rotation = s[P_ROTATION] != 0.0
    s[S_HOOK] = s[P_HOLD_AX] * (u[0] - surface_position)
    if not (rotation and nodes[R_ACTIVE, 0] != 0.0):
        s[S_SURF_TQ] = 0.0
    elif s[S_TD_LIMIT] != 0.0:
        s[S_SURF_TQ] = s[S_TD_SIGN] * s[P_LIMIT]
    else:
        s[S_SURF_TQ] = s[P_HOLD_TO] * (s[S_SURF_ANG] - theta[0])
    e = int(s[P_JAR_E])
    if e >= 0 and s[S_JAR_STATE] != JAR_NONE:
        before = s[S_JAR_STATE]
        force = nodes[R_TENSION, e]
        jar_after_step(s, force)
        if s[S_JAR_STATE] != before:
            _event(s, EV_JAR + int(s[S_JAR_STATE]), t, force)
    if rotation and s[S_TD_LIMIT] != 0.0:
        omega0 = (theta[0] - th1[0]) / dt
        if (rotary_command - omega0) * s[S_TD_SIGN] <= 0.0:
            s[S_TD_LIMIT] = 0.0
            s[S_SURF_ANG] = theta[0]
            _event(s, EV_SPEED_CONTROL, t, 0.0)
    if rotation and s[S_TD_LIMIT] != 0.0:
        s[S_SURF_ANG] = theta[0]
    if s[P_FRICTION] == 0.0:
        return
    stuck, stick_u, stick_t = nodes[R_STUCK], nodes[R_STICK_U], nodes[R_STICK_T]
    d_ax, d_tan, normal = nodes[R_DIR_AX], nodes[R_DIR_TAN], nodes[R_NORMAL]
    radius, active = nodes[R_RADIUS], nodes[R_ACTIVE]
    vstick = s[P_VSTICK]
    reference = s[P_FAST] == 0.0
    for i in range(n1):
        if stuck[i] != 0.0:
            continue
        v = (u[i] - u1[i]) / dt
        vt = (theta[i] - th1[i]) / dt * radius[i] * active[i]
        speed = _hypot(v, vt, reference)
        if speed > 0:
            d_ax[i] = v / speed
            d_tan[i] = vt / speed
        if vstick > 0 and i > 0 and speed < vstick and normal[i] > s[P_CONTACT_FLOOR]:
            stuck[i] = 1.0
            stick_u[i] = u[i]
            stick_t[i] = theta[i]


@numba.njit(cache=True, nogil=True)
def bottom_loads(nodes: FloatArray, s: FloatArray, u: FloatArray, theta: FloatArray, d0: float,
                 bit_damping: float) -> None:
    """The bottom's applied load (model.md §5), for the bottom probe.

    Force: the hold reaction ``K_hold·(u_hold − u_n)`` of a held bottom, the
    formation spring ``k_s·(u_n(0) − u_n)``, else 0.  Torque: the hold reaction
    ``K_hold·(θ_n − θ_hold)`` of a held bit, else the bit law's
    ``T_bit/max(|ω|, ω_ref)·ω`` with ω the scheme's velocity ``d₀·θ_n + Σd_k·θ``.
    """
    last = u.size - 1
    if not math.isnan(s[S_BOT_AX]):
        s[S_BOT_F] = s[P_HOLD_AX] * (s[S_BOT_AX] - u[last])
    elif s[P_SPRING_K] != 0.0:
        s[S_BOT_F] = s[P_SPRING_K] * (s[P_U0_BOTTOM] - u[last])
    else:
        s[S_BOT_F] = 0.0
    if s[P_ROTATION] == 0.0:
        s[S_BOT_TQ] = 0.0
    elif not math.isnan(s[S_BOT_ANG]):
        s[S_BOT_TQ] = s[P_HOLD_TO] * (theta[last] - s[S_BOT_ANG])
    else:
        s[S_BOT_TQ] = bit_damping * (d0 * theta[last] + nodes[R_HV_T, last])


@numba.njit(cache=True, nogil=True)
def step(nodes: FloatArray, pieces: FloatArray, index: IntArray, s: FloatArray, w: FloatArray,
         dt: float, surface_position: float, rotary_command: float) -> int:
    """Advance the model by dt in place; returns 0, or 1 if the solution became non-finite.

    ``surface_position`` is node 0's hold position for this step, ``rotary_command``
    the commanded surface speed (rad/s); the surface angle advances by it·dt.
    """
    s[S_NEV] = 0.0
    s[S_BAD_NODE] = -1.0
    t = s[S_TIME] + dt
    n1 = nodes.shape[1]
    last = n1 - 1
    s[S_SURF_ANG] = s[S_SURF_ANG] + rotary_command * dt
    th1 = nodes[R_T + index[I_RING_T]]
    u1 = nodes[R_U + index[I_RING_U]]
    th2 = nodes[R_T + index[I_RING_T + 1]]

    # Bit stick and release (model.md §5).
    stick_at, release_at = s[P_STICK_AT], s[P_STICK_RELEASE]
    if not math.isnan(stick_at):
        if stick_at <= t and (math.isnan(release_at) or t < release_at):
            if math.isnan(s[S_BOT_ANG]):
                s[S_BOT_ANG] = th1[last]
                _event(s, EV_BIT_STICK, t, 0.0)
        elif not math.isnan(release_at) and t >= release_at and not math.isnan(s[S_BOT_ANG]) \
                and s[P_BOTTOM_STUCK] == 0.0:
            s[S_BOT_ANG] = math.nan
            _event(s, EV_BIT_RELEASE, t, 0.0)

    history_terms(nodes, index, w)
    assemble_static(nodes, s, w[0], w[4])
    bit_damping = 0.0
    if s[P_ROTATION] != 0.0 and s[P_BIT_TORQUE] != 0.0:
        omega_bottom = (th1[last] - th2[last]) / s[S_DT1]
        bit_damping = s[P_BIT_TORQUE] / max(abs(omega_bottom), s[P_BIT_REF])

    iterations, converged, cur_u, cur_t = iterate(nodes, pieces, index, s, w, dt, t, surface_position,
                                                  bit_damping)
    s[S_ITER] = iterations
    s[S_CONV] = converged
    if s[S_BAD_NODE] >= 0:
        return 1
    u = nodes[R_U + cur_u]
    theta = nodes[R_T + cur_t]
    after_step(nodes, s, u, theta, u1, th1, dt, t, surface_position, rotary_command)
    bottom_loads(nodes, s, u, theta, w[4], bit_damping)

    # Commit: the final iterate becomes u_j; the ring shifts (u_{j−3} and the other spare become free).
    for ring, final in ((I_RING_U, cur_u), (I_RING_T, cur_t)):
        old0, old1, old2, old3, old4 = (index[ring], index[ring + 1], index[ring + 2], index[ring + 3],
                                        index[ring + 4])
        index[ring] = final
        index[ring + 1] = old0
        index[ring + 2] = old1
        index[ring + 3] = old2
        index[ring + 4] = old3 if old3 != final else old4
    s[S_TIME] = t
    s[S_DT2] = s[S_DT1]
    s[S_DT1] = dt
    s[S_SURF_POS] = surface_position
    return 0

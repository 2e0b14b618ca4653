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
   system (:func:`solve_systems`), tension and torque, then the discrete modes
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

Arithmetic.  Two step functions compute the same model.  :func:`step` (``P_FAST =
0``, ``Engine(..., fast_arithmetic=False)``) evaluates every quantity in the
floating-point order of the numpy engine of version 1 (the serial Thomas solve
with its divisions, ``hypot``, numpy's order of the 3-vector norm), so main's
pure-Python engine's golden outputs are reproduced to 1e-9 of range: the proof
that the port is faithful.  The hook load is a hold-spring reaction
``K_hold·(u₀ − u_surface)`` (a difference of nearly equal displacements times
~1e12 N/m) and stick-slip decisions are thresholds, so any re-association
moves the hook load by ~1e-7 of its range and makes stick-slip runs diverge in
detail (measured: O(1) differences in ``topdrive_stall_l_well``, and the exact
path itself diverges as much when dt changes by 1e-12).

:func:`step_fast`, the default (lead's decision, issue 9: the speed targets need
it), is arranged for speed and keeps its own golden outputs
(test/data/golden/fast; test_golden.py also checks it against the exact path:
sample by sample on smooth cases, statistics on stick-slip ones):

* the static diagonal, bands and history coefficients ``α_k = M·c_k + B·d_k``
  are cached per step history (:func:`prepare_static`); holds and modes enter
  the matrices only when they change (``S_DIRTY``: a stick, slip, mode or top
  drive change, a new dt), and only then is anything factored
  (:func:`prepare_matrices`, re-using the rows above the first change);
* an iteration is one vectorised right-hand side (:func:`rhs_fast`, already
  times the reciprocal pivots; friction from per-node rows ``(1 − stuck)·d``,
  :func:`friction_rows`), the substitutions of both systems in the same loops
  (:func:`substitute`: one multiply-add per row, no divisions; a lone axial system
  is split in two blocks coupled by two spikes, :func:`factorize_split`, so that
  four recurrences run instead of two), the forces and the counts of the
  convergence and reversal tests (:func:`forces_fast`; none without friction, where
  nothing reads them); the hold rows are read only while some inner node holds
  (``S_HC_INNER``), elsewhere they are 0;
* the normal force is one branch-free pass over each node's first contact piece,
  its buckling and tool terms, plus a short list of further pieces (:func:`normal_fast`);
* after the step one pass computes the new sliding directions, their friction
  rows and the stuck and sticking counts (:func:`directions_fast`);
* the redundant iteration is skipped: when nothing changed, no node is stuck
  and no threshold is within reach, the next iteration is bound to move less
  than the tolerance (:func:`iterate_fast`), so the step ends and the new N
  it computed for that bound is what the next step starts from;
* ``sqrt`` of a sum of squares for hypot, ``fastmath`` contraction and
  re-association in the loops (never ``nnan`` where finiteness is checked).

Compilation (both paths): no NRT (:data:`NO_NRT`: reference counting of array
views was most of a small step's cost); substitution loops index with unsigned
integers (no wrap-around fix for indices counted down); loops keep each pass's
reads and writes at the same index where they must vectorise (a pass that writes
``tension[e]`` while reading ``u[e + 1]`` of the same buffer does not).  Rows as
arguments: a loop that writes back rows it also reads (the sliding directions, kept
where a node does not slide) takes them as arguments of a loop function
(:func:`_directions_rows`), not as ``nodes[R_*]`` views made inside it: LLVM vectorises
both, but the one on views of ``nodes`` ran at the speed of its scalar copy (4× slower,
measured).  Reductions are sums of counts, never numba's ``max``/``min`` (NaN-aware
selects that stay scalar).  How the fast step was measured and what each change
bought: docs/performance.md.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Every kernel function is compiled without numba's reference-counting runtime (NRT): none allocates,
#: and with it each array view (``nodes[R_X]``) and each call that passes arrays costs an atomic
#: increment and decrement of the buffer's count, which measured 60% of a small step (kernel.py
#: "Arithmetic", docs/performance.md).  A function that allocates fails to compile ("NRT required").
NO_NRT: dict[str, Any] = {"_nrt": False}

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
# the fast path (:func:`step_fast`): per-dt static parts, per-matrix hold terms, scratch
R_SD_A = next(_rows)  # static axial diagonal K + c₀·M + d₀·B (+ β·K, spring), per weights
R_SL_A = next(_rows)  # static axial lower/upper bands (K + d₀·β·K)
R_SU_A = next(_rows)
R_SD_T = next(_rows)  # static torsional diagonal and bands
R_SL_T = next(_rows)
R_SU_T = next(_rows)
R_AL1 = next(_rows)  # axial history coefficients α_k = m·c_k + b·d_k (k = 1..3)
R_AL2 = next(_rows)
R_AL3 = next(_rows)
R_TA1 = next(_rows)  # torsional (J·c_k + b_r·d_k)·active
R_TA2 = next(_rows)
R_TA3 = next(_rows)
R_HC_A = next(_rows)  # hold terms K_hold·u_stick of the current matrix (axial)
R_HC_T = next(_rows)  # (torsional, times active)
R_HIST_A = next(_rows)  # the step's fixed right-hand side W − Σα_k·u_{j−k} (axial)
R_HIST_T = next(_rows)  # (torsional)
R_BQ = next(_rows)  # buckling factor r_c·ΔL/EI (contact.py)
R_NSCR = next(_rows)  # scratch of the normal-force pass
R_MU_D = next(_rows)  # μ_d of each node (friction.intervals; the scalar everywhere without them)
R_SRATIO = next(_rows)  # μ_s,i / P_MU_S (exactly 1.0 with one factor)
R_RIGID = next(_rows)  # L_e²·c_e/δ per element at column e (engine._rigid_measure)
R_GEO_REF = next(_rows)  # u at the last geometry refresh (geometry_update.py, :func:`geometry_due`)
R_RA = next(_rows)  # fast path: radius·active, the tangential lever arm (0 where no torque; :func:`friction_rows`)
R_FC_A = next(_rows)  # fast path: the friction direction of each node (1 − stuck)·d_ax (0 without friction)
R_FC_T = next(_rows)  # fast path: (1 − stuck)·r·active·d_tan (:func:`friction_rows`)
R_SPIKE = next(_rows)  # fast path: the spikes S₁ (rows < p), S₂ (rows ≥ p) of the split axial system
# factorisations: the factored matrix (lower, diag, upper) and its factors
FACTOR_ROWS = 6
F_L, F_D, F_U, F_IB, F_H, F_G = range(FACTOR_ROWS)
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
P_MU_D = 22  # unused: μ_d is per node (R_MU_D)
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
S_DIRTY = 54  # fast path: 1.0 when the matrices must be re-assembled (holds, modes, dt changed)
S_NCUR = 55  # fast path: 1.0 when R_NORMAL is N of the stored tension (the last prediction)
S_MARGIN_A = 56  # fast path: min_i(d_i − |l_i| − |u_i|) of the factored axial matrix (≤ 0: no bound)
S_MARGIN_T = 57
S_BITD = 58  # fast path: the bit damping the torsional matrix was assembled with
S_NSTUCK = 59  # fast path: nodes stuck at the start of the step
S_HCT_LAST = 60  # fast path: the bottom node's torsional hold term of the factored matrix
P_RMAX1 = 61  # 1 + the largest contact radius, m (how far a change of u, θ by δ moves v·d·dt: ≤ δ·(1 + r))
S_SPLIT_Q = 62  # fast path, split axial system (:func:`factorize_split`): 1/(1 − S₁[p−1]·S₂[p])
S_EVENTS = 64  # MAX_EVENTS × (code, time, value)
S_WKEY = S_EVENTS + 3 * MAX_EVENTS  # fast path: the 8 scheme weights of R_SD_* (NaN: none)
# the hole bottom (:func:`hole_bottom`)
P_TD_U = S_WKEY + 8  # the bottom node's displacement at TD, m (NaN: no hole bottom)
S_TD_DOWN = S_WKEY + 9  # 1.0 while the bottom node stands on TD (held there through S_BOT_AX)
S_TD_TIME = S_WKEY + 10  # the step (its end time) whose set-down / lift-off changes S_TD_FLIPS counts
S_TD_FLIPS = S_WKEY + 11
S_TD_TAG_T = S_WKEY + 14  # the time of the last set-down
# the geometry that follows the nodes (:func:`geometry_due`)
P_GEO_LIMIT = S_WKEY + 12  # m: a refresh is due when a node moved further since the last one (NaN: never)
S_GEO_DUE = S_WKEY + 13  # 1.0 after a step that left a refresh due
S_HC_INNER = S_WKEY + 15  # fast path: 1.0 when a hold term R_HC_A/R_HC_T is non-zero at an inner node (:func:`rhs_fast`)
SCALARS = S_WKEY + 16

# jar states (codes of elements.JarState)
JAR_NONE, JAR_LATCHED, JAR_FIRING, JAR_OPEN, JAR_CLOSED = 0, 1, 2, 3, 4
# event codes; a jar event is EV_JAR + its new state
EV_BIT_STICK, EV_BIT_RELEASE, EV_TORQUE_LIMIT, EV_BOTTOM_RELEASE, EV_SPEED_CONTROL, EV_JAR = 1, 2, 3, 4, 5, 10
EV_TD_TAG, EV_TD_LIFT_OFF = 6, 7
#: Set-down / lift-off changes one step's iterations may make (then the state holds until the next step).
TD_FLIPS = 2
#: Steps after a set-down in which the node does not lift off: the scheme's history (three steps of
#: ``forward``) still carries the impact, and a lift-off inside it is the scheme's ringing (measured: forward
#: lifts the node off the step after it tags and re-tags the next), not the string's (a real rebound takes the
#: wave's travel time up the string and back, hundreds of steps).
TD_DWELL_STEPS = 3
#: m: a free bottom node sets down on TD when it is this far below it (1 µm: the solve's round-off of a
#: bottom node hanging exactly at TD, ~1e-8 m, does not make a contact; the hold then puts it at TD).
TD_TOLERANCE = 1e-6


@numba.njit(cache=True, nogil=True, **NO_NRT)
def _event(s: FloatArray, code: int, time: float, value: float) -> None:
    k = int(s[S_NEV])
    if k < MAX_EVENTS:
        s[S_EVENTS + 3 * k] = code
        s[S_EVENTS + 3 * k + 1] = time
        s[S_EVENTS + 3 * k + 2] = value
        s[S_NEV] = k + 1


# ================================================================ special elements (elements.py)


@numba.njit(cache=True, nogil=True, **NO_NRT)
def jar_linearisation(s: FloatArray) -> tuple[float, float]:
    """(k_mode, r0) of the jar: r = k·e + r0; latched k; free travel 0; on a stop k·(e − stop)."""
    k = s[P_JAR_K]
    if s[S_JAR_STATE] == JAR_LATCHED:
        return k, 0.0
    if s[S_JAR_FREE] != 0.0:
        return 0.0, 0.0
    return k, -k * s[S_JAR_STOP]


@numba.njit(cache=True, nogil=True, **NO_NRT)
def accelerator_linearisation(s: FloatArray, mode: float) -> tuple[float, float]:
    """(k_mode, r0): closed (e < 0) k_s; on its spring (0 ≤ e ≤ stroke) k_a; beyond k_s·e + (k_a − k_s)·stroke."""
    if mode == 0.0:
        return s[P_ACC_KS], 0.0
    if mode == 1.0:
        return s[P_ACC_KA], 0.0
    return s[P_ACC_KS], (s[P_ACC_KA] - s[P_ACC_KS]) * s[P_ACC_STROKE]


@numba.njit(cache=True, nogil=True, **NO_NRT)
def accelerator_mode(s: FloatArray, extension: float) -> float:
    """0 closed (e < 0), 1 on the spring (e ≤ stroke), 2 beyond the stroke."""
    if extension < 0.0:
        return 0.0
    return 1.0 if extension <= s[P_ACC_STROKE] else 2.0


@numba.njit(cache=True, nogil=True, **NO_NRT)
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


@numba.njit(cache=True, nogil=True, **NO_NRT)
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


@numba.njit(cache=True, nogil=True, **NO_NRT)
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


@numba.njit(cache=True, nogil=True, **NO_NRT)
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


@numba.njit(cache=True, nogil=True, **NO_NRT, inline="always")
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


@numba.njit(cache=True, nogil=True, **NO_NRT)
def factorize(f: FloatArray, lo: FloatArray, di: FloatArray, up: FloatArray) -> None:
    """Twisted LU of the tri-diagonal (lo, di, up) into ``f`` (rows F_*) for :func:`substitute`.

    Eliminated from both ends towards the middle row k = n//2 (two independent
    recurrences, so the substitutions run two chains per system).  Top rows
    i < k: ``β₀ = d₀``, ``β_i = d_i − l_i·c_{i−1}``, ``c_i = u_i/β_i``; bottom rows
    i > k: ``γ_{n−1} = d_{n−1}``, ``γ_i = d_i − u_i·e_{i+1}``, ``e_i = l_i/γ_i``; the middle
    ``β_k = d_k − l_k·c_{k−1} − u_k·e_{k+1}``.  Stored as reciprocals and negated ratios
    (F_IB = 1/β or 1/γ; F_H = −l/β above, −u/γ below; F_G = −c above, −e below; at k
    F_H = −l_k/β_k, F_G = −u_k/β_k), so the substitutions are multiply-adds.  A top
    pivot depends only on the rows above it and a bottom one on the rows below:
    only the rows between the first and the last change and the middle are redone.
    """
    _factor_block(f, lo, di, up, 0, di.size)


@numba.njit(cache=True, nogil=True, **NO_NRT)
def _factor_block(f: FloatArray, lo: FloatArray, di: FloatArray, up: FloatArray, a: int, b: int) -> bool:
    """:func:`factorize` of the diagonal block of rows [a, b) alone (its l_a and u_{b−1} left out); True if it changed."""
    first = b
    for i in range(a, b):
        if lo[i] != f[F_L, i] or di[i] != f[F_D, i] or up[i] != f[F_U, i]:
            first = i
            break
    if first == b:
        return False
    final = first
    for i in range(b - 1, first, -1):
        if lo[i] != f[F_L, i] or di[i] != f[F_D, i] or up[i] != f[F_U, i]:
            final = i
            break
    for i in range(first, final + 1):
        f[F_L, i] = lo[i]
        f[F_D, i] = di[i]
        f[F_U, i] = up[i]
    k = a + (b - a) // 2
    ib, h, g = f[F_IB], f[F_H], f[F_G]
    for i in range(first, k):  # top: c_{i−1} = −g_{i−1}
        beta = di[i] + lo[i] * g[i - 1] if i > a else di[a]
        ib[i] = 1.0 / beta
        h[i] = -lo[i] * ib[i]
        g[i] = -up[i] * ib[i]
    for i in range(final, k, -1):  # bottom: e_{i+1} = −g_{i+1}
        gamma = di[i] + up[i] * g[i + 1] if i < b - 1 else di[b - 1]
        ib[i] = 1.0 / gamma
        h[i] = -up[i] * ib[i]
        g[i] = -lo[i] * ib[i]
    beta = di[k]
    if k > a:
        beta += lo[k] * g[k - 1]
    if k < b - 1:
        beta += up[k] * g[k + 1]
    ib[k] = 1.0 / beta
    h[k] = -lo[k] * ib[k]
    g[k] = -up[k] * ib[k]
    return True


#: Below this many nodes a single system is solved whole (:func:`split_point`).
SPLIT_MIN = 64


@numba.njit(cache=True, nogil=True, **NO_NRT)
def split_point(s: FloatArray, n1: int) -> int:
    """Where the axial system is split into two blocks (:func:`factorize_split`), 0 for not at all.

    Only a lone axial system is split: its twisted substitution is two dependent
    chains of multiply-adds, latency-bound; two blocks run four.  With rotation the
    two systems' four chains already overlap (:func:`_twisted_two`).
    """
    if s[P_ROTATION] != 0.0 or n1 < SPLIT_MIN:
        return 0
    return n1 // 2


@numba.njit(cache=True, nogil=True, **NO_NRT)
def factorize_split(f: FloatArray, lo: FloatArray, di: FloatArray, up: FloatArray, p: int, spike: FloatArray,
                    scratch: FloatArray, s: FloatArray) -> None:
    """Factor the blocks A₁ (rows < p) and A₂ (rows ≥ p) of A separately, and the coupling (a SPIKE partition).

    With ``A = [A₁ u_{p−1}·e_{p−1}e_pᵀ; l_p·e_pe_{p−1}ᵀ A₂]`` the spikes
    ``S₁ = A₁⁻¹·u_{p−1}·e_{p−1}`` and ``S₂ = A₂⁻¹·l_p·e_p`` (R_SPIKE) and
    ``q = 1/(1 − S₁[p−1]·S₂[p])`` (S_SPLIT_Q) turn the block solutions y = A_b⁻¹·R
    into the solution of A (:func:`substitute_split`).  Redone only when a block changed.
    """
    n = di.size
    top = _factor_block(f, lo, di, up, 0, p)
    bottom = _factor_block(f, lo, di, up, p, n)
    if not (top or bottom):
        return
    for i in range(n):
        scratch[i] = 0.0
    ib, h, g = f[F_IB], f[F_H], f[F_G]
    scratch[p - 1] = up[p - 1] * ib[p - 1]  # right-hand sides times ib (:func:`_twisted_pair`)
    scratch[p] = lo[p] * ib[p]
    _twisted_pair(h[:p], g[:p], scratch[:p], spike[:p], h[p:], g[p:], scratch[p:], spike[p:])
    s[S_SPLIT_Q] = 1.0 / (1.0 - spike[p - 1] * spike[p])


@numba.njit(cache=True, nogil=True, **NO_NRT)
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


@numba.njit(cache=True, nogil=True, **NO_NRT)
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


@numba.njit(cache=True, nogil=True, **NO_NRT, inline="always")
def _hypot(a: float, b: float, reference: bool) -> float:
    if reference:
        return math.hypot(a, b)
    return math.sqrt(a * a + b * b)


# ================================================================ the step pieces


@numba.njit(cache=True, nogil=True, **NO_NRT)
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


@numba.njit(cache=True, nogil=True, **NO_NRT)
def _band_product(lower: FloatArray, diag: FloatArray, upper: FloatArray, x: FloatArray, i: int) -> float:
    y = diag[i] * x[i]
    if i > 0:
        y += lower[i] * x[i - 1]
    if i < x.size - 1:
        y += upper[i] * x[i + 1]
    return y


@numba.njit(cache=True, nogil=True, **NO_NRT)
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


@numba.njit(cache=True, nogil=True, **NO_NRT)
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
    mu = nodes[R_MU_D]
    friction = s[P_FRICTION] != 0.0
    n1 = di.size
    for i in range(n1):
        lo[i] = a_l[i]
        di[i] = a_d[i]
        up[i] = a_u[i]
        rhs[i] = rhs_u[i]
    _special_patch(s, lo, di, up, rhs, nodes[R_RADD])
    if friction:  # friction of the sliding nodes, then the holds (the order of version 1)
        for i in range(n1):
            if stuck[i] == 0.0:
                rhs[i] = rhs[i] - mu[i] * normal[i] * direction[i]
    for i in range(n1):
        r = rhs[i]
        if stuck[i] != 0.0 and i > 0 and not (i == n1 - 1 and not math.isnan(s[S_BOT_AX])):
            di[i] += hold
            r = r + hold * stick_u[i]
        rhs[i] = r
    di[0] += hold
    rhs[0] = rhs[0] + hold * surface_position
    if not math.isnan(s[S_BOT_AX]):
        di[n1 - 1] += hold
        rhs[n1 - 1] = rhs[n1 - 1] + hold * s[S_BOT_AX]


@numba.njit(cache=True, nogil=True, **NO_NRT)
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
    mu = nodes[R_MU_D]
    friction = s[P_FRICTION] != 0.0
    n1 = di.size
    last = n1 - 1
    bottom_held = not math.isnan(s[S_BOT_ANG])
    for i in range(n1):
        di[i] = t_d[i]
        r = rhs_t[i]
        if friction and stuck[i] == 0.0:
            r = r - mu[i] * normal[i] * radius[i] * direction[i]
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


@numba.njit(cache=True, nogil=True, **NO_NRT)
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


@numba.njit(cache=True, nogil=True, **NO_NRT)
def slipping_runs(nodes: FloatArray, s: FloatArray, u: FloatArray, theta: FloatArray) -> bool:
    """Breakaway of stuck runs cut into rigid pieces (model.md §4 "Mesh independence", engine.py); True if one slipped.

    A run is a maximal set of consecutive nodes stuck before this step that the
    string holds together: every element between them, except a jar in free
    travel or an accelerator on its spring.  It is cut, from its top, into
    pieces no longer than the transfer length of its contacts: a new piece
    starts where ``Σ_e sqrt(μ_s·n_e·L_e²·c_e/δ)`` (R_RIGID; n_e the mean held
    normal force per length of the element's two nodes) passes a whole number.
    A piece is loaded by the sums of its hold reactions ``F = Σ K_hold·(u_stick − u)``,
    ``T = Σ K_hold,r·(θ_stick − θ)`` and slips when

        sqrt(F² + (T/r̄)²) > μ_s·Σ ρ_i·N_i,    r̄ = Σ ρ_i·N_i·r_i / Σ ρ_i·N_i

    (ρ_i = μ_s,i/μ_s, R_SRATIO; r̄ the plain mean radius where Σρ·N = 0); its
    nodes then slide in the direction ``−(F, T·r_i/r̄²)`` normalised (none if
    that is zero).  The arithmetic of the pure-Python engine's stuck-run test
    (the golden reference outputs), without its allocations: a piece is decided when it ends.
    """
    stuck, stuck_now = nodes[R_STUCK], nodes[R_STUCK_NOW]
    stick_u, stick_t = nodes[R_STICK_U], nodes[R_STICK_T]
    d_ax, d_tan, normal = nodes[R_DIR_AX], nodes[R_DIR_TAN], nodes[R_NORMAL]
    radius, active = nodes[R_RADIUS], nodes[R_ACTIVE]
    ratio, rigid, node_length = nodes[R_SRATIO], nodes[R_RIGID], nodes[R_NODE_LEN]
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
        along = 0.0  # a new run
        piece = 0.0
        while True:  # the pieces of this run
            first = i
            force = 0.0
            torque = 0.0
            held_normal = 0.0
            moment = 0.0
            radii = 0.0
            ends_run = False
            while True:
                force += hold * (stick_u[i] - u[i])
                torque += hold_t * (stick_t[i] - theta[i]) * active[i]
                held = ratio[i] * normal[i]
                held_normal += held
                moment += held * radius[i]
                radii += radius[i]
                nxt = i + 1
                if nxt >= n1 or stuck[nxt] == 0.0 or stuck_now[nxt] != 0.0 or i == cut_jar or i == cut_acc:
                    ends_run = True
                    break
                per_length_above = held / node_length[i] if node_length[i] > 0.0 else 0.0
                held_next = ratio[nxt] * normal[nxt]
                per_length = held_next / node_length[nxt] if node_length[nxt] > 0.0 else 0.0
                n_element = max(0.5 * (per_length_above + per_length), 0.0)
                along += math.sqrt(mu_s * n_element * rigid[i])
                i = nxt
                if math.floor(along) != piece:
                    piece = math.floor(along)
                    break  # node nxt starts the next piece of the same run
            last = i if ends_run else i - 1
            if ends_run:
                i += 1
            if held_normal > 0.0:
                r_mean = moment / held_normal
            else:
                r_mean = radii / (last - first + 1)
            tangential = torque / r_mean if r_mean > 0.0 else 0.0
            if _hypot(force, tangential, reference) > mu_s * held_normal:
                changed = True
                for k in range(first, last + 1):
                    axial = -force
                    tan = -tangential * radius[k] / r_mean if r_mean > 0.0 else 0.0
                    norm = _hypot(axial, tan, reference)
                    stuck[k] = 0.0
                    d_ax[k] = axial / norm if norm > 0.0 else 0.0
                    d_tan[k] = tan / norm if norm > 0.0 else 0.0
            if ends_run:
                break
    return changed


@numba.njit(cache=True, nogil=True, **NO_NRT)
def solve_systems(nodes: FloatArray, u_next: FloatArray, th_next: FloatArray, rotation: bool) -> None:
    """Factor (where changed) and solve the axial and, with rotation, the torsional system (exact path)."""
    fa = nodes[R_FAX:R_FAX + FACTOR_ROWS]
    ft = nodes[R_FTO:R_FTO + FACTOR_ROWS]
    factorize_exact(fa, nodes[R_LO], nodes[R_DI], nodes[R_UP])
    if rotation:
        factorize_exact(ft, nodes[R_T_L], nodes[R_DI_T], nodes[R_T_U])
    solve_exact(fa, nodes[R_RHS], u_next, ft, nodes[R_RHS_R], th_next, rotation)


@numba.njit(cache=True, nogil=True, **NO_NRT)
def hole_bottom(nodes: FloatArray, s: FloatArray, u_bottom: float, t: float) -> bool:
    """The hole bottom (TD) as a compression-only contact of the bottom node (model.md §8); True if it changed.

    Called once per iteration of both steps with the iterate's bottom displacement.
    Not on TD, not otherwise held (``S_BOT_AX`` NaN) and below TD (``u_n > P_TD_U`` + :data:`TD_TOLERANCE`):
    the node sets down, held at TD by the bottom hold spring (``S_BOT_AX = P_TD_U``,
    the same hold as a stuck bottom: K_hold on the diagonal, so it penetrates by
    reaction/K_hold, round-off), event ``EV_TD_TAG``.  On TD, when the hold would
    pull the node down (``K_hold·(P_TD_U − u_n) > 0``: the string lifts it) it lifts
    off (``S_BOT_AX`` NaN again), event ``EV_TD_LIFT_OFF``.  The reaction is the
    bottom force ``S_BOT_F`` (:func:`bottom_loads`, ≤ 0: the bottom pushes up), the
    bottom probe's tension.  No lift-off in the :data:`TD_DWELL_STEPS` steps after a
    set-down.  While it stands on TD the bottom node's stick position follows it: if
    it is also stuck (slow, in contact), its hold reaction is TD's, not static friction,
    and must not count in the stuck-run breakaway (:func:`slipping_runs`; measured: it
    made a pick-up off bottom cycle slip/stick for 40 iterations).  Axial only (no torque
    from the bottom).  An active set
    can cycle inside one step's iterations when friction changes with the hold; after
    :data:`TD_FLIPS` changes in one step the contact keeps its state to the end of
    that step and the next step decides again.
    """
    if math.isnan(s[P_TD_U]):
        return False
    if s[S_TD_DOWN] != 0.0:
        nodes[R_STICK_U, nodes.shape[1] - 1] = u_bottom
    if s[S_TD_TIME] != t:
        s[S_TD_TIME] = t
        s[S_TD_FLIPS] = 0.0
    if s[S_TD_FLIPS] >= TD_FLIPS:
        return False
    if s[S_TD_DOWN] != 0.0:
        dwell = t - s[S_TD_TAG_T] <= (TD_DWELL_STEPS + 0.5) * s[S_DT1]
        if not dwell and s[P_HOLD_AX] * (s[P_TD_U] - u_bottom) > 0.0:
            s[S_TD_DOWN] = 0.0
            s[S_BOT_AX] = math.nan
            s[S_TD_FLIPS] += 1.0
            _event(s, EV_TD_LIFT_OFF, t, 0.0)
            return True
        return False
    if math.isnan(s[S_BOT_AX]) and u_bottom > s[P_TD_U] + TD_TOLERANCE:
        s[S_TD_DOWN] = 1.0
        s[S_BOT_AX] = s[P_TD_U]
        s[S_TD_TAG_T] = t
        s[S_TD_FLIPS] += 1.0
        _event(s, EV_TD_TAG, t, 0.0)
        return True
    return False


@numba.njit(cache=True, nogil=True, **NO_NRT)
def geometry_due(nodes: FloatArray, s: FloatArray, u: FloatArray) -> None:
    """``S_GEO_DUE = max_i |u_i − u_ref,i| > P_GEO_LIMIT``: some node has moved far enough since the last
    geometry refresh for the engine to refresh it (geometry_update.py "The refresh rule"); one pass, no branch."""
    s[S_GEO_DUE] = 1.0 if _count_beyond(u, nodes[R_GEO_REF], s[P_GEO_LIMIT]) > 0.0 else 0.0


@numba.njit(cache=True, nogil=True, **NO_NRT, fastmath={"reassoc", "nsz"})  # a sum of counts: vectorised
def _count_beyond(u: FloatArray, ref: FloatArray, limit: float) -> float:
    """How many ``|u_i − ref_i| > limit``: more than none exactly when ``max_i |u_i − ref_i| > limit`` (limit ≥ 0;
    none for a NaN limit).  A count, not the max: numba's ``max`` (NaN-aware selects) stays scalar."""
    count = 0.0
    for i in range(u.size):
        count += 1.0 if abs(u[i] - ref[i]) > limit else 0.0
    return count


@numba.njit(cache=True, nogil=True, **NO_NRT)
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
        for i in range(n1):  # a copy (no temporary: these functions run without NRT)
            nodes[R_T + row_t, i] = th1[i]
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
        solve_systems(nodes, u_next, th_next, rotation)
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
        if s[P_STUCK_UNTIL] != 0.0 and not math.isnan(s[S_BOT_AX]) and s[S_TD_DOWN] == 0.0:
            reaction = s[P_HOLD_AX] * (s[S_BOT_AX] - u[n])
            if abs(reaction) > s[P_RELEASE]:
                s[S_BOT_AX] = math.nan
                if math.isnan(s[P_STICK_AT]):
                    s[S_BOT_ANG] = math.nan
                changed = True
                _event(s, EV_BOTTOM_RELEASE, t, abs(reaction))
        if hole_bottom(nodes, s, u[n], t):
            changed = True
        if friction:
            if stick_slip(nodes, s, u, theta, u1, th1, dt, sliding):
                changed = True
        if not changed and (change < tol or linear):
            converged = 1
            break
    return iterations, converged, row_u, row_t


@numba.njit(cache=True, nogil=True, **NO_NRT)
def surface_events(nodes: FloatArray, s: FloatArray, u: FloatArray, theta: FloatArray, th1: FloatArray,
                   dt: float, t: float, surface_position: float, rotary_command: float) -> None:
    """Surface reactions, jar events and the top drive's return to speed control (:func:`after_step`)."""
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


@numba.njit(cache=True, nogil=True, **NO_NRT)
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
    surface_events(nodes, s, u, theta, th1, dt, t, surface_position, rotary_command)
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


@numba.njit(cache=True, nogil=True, **NO_NRT)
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


@numba.njit(cache=True, nogil=True, **NO_NRT)
def bit_stick_events(s: FloatArray, t: float, theta_bottom: float) -> None:
    """Bit stick and release (model.md §5): from ``at`` the bit is held at its angle, until ``release_at``."""
    stick_at, release_at = s[P_STICK_AT], s[P_STICK_RELEASE]
    if not math.isnan(stick_at):
        if stick_at <= t and (math.isnan(release_at) or t < release_at):
            if math.isnan(s[S_BOT_ANG]):
                s[S_BOT_ANG] = theta_bottom
                _event(s, EV_BIT_STICK, t, 0.0)
        elif not math.isnan(release_at) and t >= release_at and not math.isnan(s[S_BOT_ANG]) \
                and s[P_BOTTOM_STUCK] == 0.0:
            s[S_BOT_ANG] = math.nan
            _event(s, EV_BIT_RELEASE, t, 0.0)


@numba.njit(cache=True, nogil=True, **NO_NRT)
def _commit(index: IntArray, s: FloatArray, cur_u: int, cur_t: int, t: float, dt: float,
            surface_position: float) -> None:
    """The final iterate becomes u_j; the ring shifts (u_{j−3} and the other spare become free)."""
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


@numba.njit(cache=True, nogil=True, **NO_NRT)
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

    bit_stick_events(s, t, th1[last])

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
    geometry_due(nodes, s, u)

    _commit(index, s, cur_u, cur_t, t, dt, surface_position)
    return 0


# ================================================================ the fast step (the default arithmetic)
#
# The same model as :func:`step`, arranged for speed (module docstring "Arithmetic", "The fast step"):
# the static diagonal, bands and history coefficients are cached per step history (dt); the holds and
# modes go into the matrices only when they change (S_DIRTY), so in a step without a stuck/slip or
# mode change nothing is factored and each iteration is one right-hand side and the two substitutions;
# the normal force is a branch-free pass over padded contact pieces (``slots``).

#: LLVM flags of the fast loops: contraction (FMA), re-association (vectorised reductions), reciprocals.
#: No ``nnan``/``ninf`` where the result is checked for finiteness.
FAST_MATH = {"contract", "reassoc", "arcp", "nsz"}
#: For the normal-force pass, whose inputs are finite (checked after each solve).
FAST_MATH_FINITE = {"contract", "reassoc", "arcp", "nsz", "nnan", "ninf"}


@numba.njit(cache=True, nogil=True, **NO_NRT, fastmath=FAST_MATH)
def prepare_static(nodes: FloatArray, s: FloatArray, w: FloatArray) -> None:
    """Per step history: ``A₀ = K + c₀·M + d₀·B`` (+ β·K bands, spring) and ``α_k = M·c_k + B·d_k``.

    The right-hand side's history part is then ``W − Σ_k α_k·u_{j−k}`` (torsion:
    ``−Σ_k (J·c_k + B_r·d_k)·θ_{j−k}``, times ``active``), the same sums as
    :func:`assemble_static` re-associated.
    """
    c0, c1, c2, c3, d0, d1, d2, d3 = w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7]
    m, j = nodes[R_MASS], nodes[R_INERTIA]
    ba, bt = nodes[R_DAMP_AX], nodes[R_DAMP_TO]
    beta = s[P_BETA] != 0.0
    n1 = m.size
    sd, sl, su = nodes[R_SD_A], nodes[R_SL_A], nodes[R_SU_A]
    kl, kd, ku = nodes[R_KL_AX], nodes[R_KD_AX], nodes[R_KU_AX]
    bl, bd, bu = nodes[R_BL_AX], nodes[R_BD_AX], nodes[R_BU_AX]
    b = d0 if beta else 0.0
    for i in range(n1):
        sd[i] = kd[i] + c0 * m[i] + d0 * ba[i] + b * bd[i]
        sl[i] = kl[i] + b * bl[i]
        su[i] = ku[i] + b * bu[i]
    a1, a2, a3 = nodes[R_AL1], nodes[R_AL2], nodes[R_AL3]
    for i in range(n1):
        a1[i] = m[i] * c1 + ba[i] * d1
        a2[i] = m[i] * c2 + ba[i] * d2
        a3[i] = m[i] * c3 + ba[i] * d3
    sd[n1 - 1] += s[P_SPRING_K]
    if s[P_ROTATION] != 0.0:
        td, tl, tu = nodes[R_SD_T], nodes[R_SL_T], nodes[R_SU_T]
        rl, rd, ru = nodes[R_KL_TO], nodes[R_KD_TO], nodes[R_KU_TO]
        bl, bd, bu = nodes[R_BL_TO], nodes[R_BD_TO], nodes[R_BU_TO]
        inactive, active = nodes[R_INACTIVE], nodes[R_ACTIVE]
        for i in range(n1):
            td[i] = rd[i] + c0 * j[i] + d0 * bt[i] + inactive[i] + b * bd[i]
            tl[i] = rl[i] + b * bl[i]
            tu[i] = ru[i] + b * bu[i]
        t1, t2, t3 = nodes[R_TA1], nodes[R_TA2], nodes[R_TA3]
        for i in range(n1):
            t1[i] = (j[i] * c1 + bt[i] * d1) * active[i]
            t2[i] = (j[i] * c2 + bt[i] * d2) * active[i]
            t3[i] = (j[i] * c3 + bt[i] * d3) * active[i]
    for k in range(8):
        s[S_WKEY + k] = w[k]
    s[S_DIRTY] = 1.0


@numba.njit(cache=True, nogil=True, **NO_NRT)
def _margin(lo: FloatArray, di: FloatArray, up: FloatArray) -> float:
    """``min_i(d_i − |l_i| − |u_i|)``: with it > 0, ``‖A⁻¹‖_∞ ≤ 1/margin`` (Varah's bound)."""
    margin = math.inf
    for i in range(di.size):
        margin = min(margin, di[i] - abs(lo[i]) - abs(up[i]))
    return margin


@numba.njit(cache=True, nogil=True, **NO_NRT)
def prepare_matrices(nodes: FloatArray, s: FloatArray, w: FloatArray, bit_damping: float) -> None:
    """Assemble and factor both matrices for the current holds and modes (only when S_DIRTY).

    Axial: ``A₀ + H`` with the jar/accelerator patch (:func:`_special_patch`),
    holds K_hold at stuck nodes, node 0 and a held bottom; their ``K_hold·u_hold``
    go to R_HC_A (node 0's, which moves every step, is added per iteration), a
    spring bottom's ``k_s·u_n(0)`` and the jar/accelerator r0 too.  Torsion:
    holds at stuck torque-carrying nodes, node 0 in speed control, a held bit;
    a free bit's dashpot ``d₀·T_bit/max(|ω|, ω_ref)``.  The factorisation
    re-uses its rows before the first changed one.
    """
    n1 = nodes.shape[1]
    last = n1 - 1
    hold, hold_t = s[P_HOLD_AX], s[P_HOLD_TO]
    stuck, stick_u, stick_t = nodes[R_STUCK], nodes[R_STICK_U], nodes[R_STICK_T]
    active = nodes[R_ACTIVE]
    lo, di, up, hc = nodes[R_LO], nodes[R_DI], nodes[R_UP], nodes[R_HC_A]
    sd, sl, su = nodes[R_SD_A], nodes[R_SL_A], nodes[R_SU_A]
    bottom_held = not math.isnan(s[S_BOT_AX])
    for i in range(n1):
        h = hold * stuck[i]
        lo[i] = sl[i]
        up[i] = su[i]
        di[i] = sd[i] + h
        hc[i] = h * stick_u[i]
    di[0] = sd[0] + hold
    hc[0] = 0.0
    if bottom_held:
        di[last] = sd[last] + hold
        hc[last] = hold * s[S_BOT_AX]
    hc[last] += s[P_SPRING_K] * s[P_U0_BOTTOM]
    _special_patch(s, lo, di, up, hc, nodes[R_RADD])
    fa = nodes[R_FAX:R_FAX + FACTOR_ROWS]
    p = split_point(s, n1)
    if p > 0:
        factorize_split(fa, lo, di, up, p, nodes[R_SPIKE], nodes[R_HV_U], s)
    else:
        factorize(fa, lo, di, up)
    s[S_MARGIN_A] = _margin(lo, di, up)
    if s[P_ROTATION] != 0.0:
        dt_, hct = nodes[R_DI_T], nodes[R_HC_T]
        td, tl, tu = nodes[R_SD_T], nodes[R_SL_T], nodes[R_SU_T]
        for i in range(n1):
            h = hold_t * stuck[i] * active[i]
            dt_[i] = td[i] + h
            hct[i] = h * stick_t[i]
        if s[S_TD_LIMIT] == 0.0:
            dt_[0] = td[0] + hold_t  # node 0 never sticks; its target (the surface angle) moves: rhs_fast
        if not math.isnan(s[S_BOT_ANG]):
            dt_[last] = td[last] + hold_t
            hct[last] = hold_t * s[S_BOT_ANG] * active[last]
        else:
            dt_[last] += w[4] * bit_damping
        s[S_HCT_LAST] = hct[last]
        s[S_BITD] = bit_damping
        ft = nodes[R_FTO:R_FTO + FACTOR_ROWS]
        factorize(ft, tl, dt_, tu)
        s[S_MARGIN_T] = _margin(tl, dt_, tu)
    inner = 0.0  # hold terms inside (stuck nodes, the jar's and accelerator's r0): rhs_fast reads R_HC_* then
    hct = nodes[R_HC_T]
    rotation = s[P_ROTATION] != 0.0
    for i in range(1, last):
        inner += 1.0 if hc[i] != 0.0 or (rotation and hct[i] != 0.0) else 0.0
    s[S_HC_INNER] = inner
    friction_rows(nodes, s)
    s[S_DIRTY] = 0.0


@numba.njit(cache=True, nogil=True, **NO_NRT)
def history_fast(nodes: FloatArray, index: IntArray, s: FloatArray) -> None:
    """The step's fixed right-hand sides: ``W − Σ_k α_k·u_{j−k}`` and ``−Σ_k τ_k·θ_{j−k}`` (with β·K damping).

    Not ``fastmath``: it calls :func:`_band_product`, which the exact path shares (numba would keep
    the first caller's flags for it, see :func:`element_tension_special`).
    """
    x1 = nodes[R_U + index[I_RING_U]]
    x2 = nodes[R_U + index[I_RING_U + 1]]
    x3 = nodes[R_U + index[I_RING_U + 2]]
    a1, a2, a3, g, ha = nodes[R_AL1], nodes[R_AL2], nodes[R_AL3], nodes[R_GRAVITY], nodes[R_HIST_A]
    n1 = x1.size
    for i in range(n1):
        ha[i] = g[i] - (a1[i] * x1[i] + a2[i] * x2[i] + a3[i] * x3[i])
    if s[P_BETA] != 0.0:
        _beta_history(nodes, x1, x2, x3, s, R_BL_AX, ha)
    if s[P_ROTATION] != 0.0:
        y1 = nodes[R_T + index[I_RING_T]]
        y2 = nodes[R_T + index[I_RING_T + 1]]
        y3 = nodes[R_T + index[I_RING_T + 2]]
        t1, t2, t3, ht = nodes[R_TA1], nodes[R_TA2], nodes[R_TA3], nodes[R_HIST_T]
        for i in range(n1):
            ht[i] = -(t1[i] * y1[i] + t2[i] * y2[i] + t3[i] * y3[i])
        if s[P_BETA] != 0.0:
            _beta_history(nodes, y1, y2, y3, s, R_BL_TO, ht)
            active = nodes[R_ACTIVE]
            for i in range(n1):
                ht[i] *= active[i]


@numba.njit(cache=True, nogil=True, **NO_NRT)
def _beta_history(nodes: FloatArray, x1: FloatArray, x2: FloatArray, x3: FloatArray, s: FloatArray,
                  band: int, out: FloatArray) -> None:
    """``out −= (β·K)·Σ_k d_k·x_{j−k}`` (stiffness-proportional damping of the history velocity)."""
    d1, d2, d3 = s[S_WKEY + 5], s[S_WKEY + 6], s[S_WKEY + 7]
    hv = nodes[R_HV_U] if band == R_BL_AX else nodes[R_HV_T]
    for i in range(x1.size):
        hv[i] = d1 * x1[i] + d2 * x2[i] + d3 * x3[i]
    for i in range(x1.size):
        out[i] -= _band_product(nodes[band], nodes[band + 1], nodes[band + 2], hv, i)


@numba.njit(cache=True, nogil=True, **NO_NRT, fastmath=FAST_MATH_FINITE)
def normal_fast(nodes: FloatArray, slots: FloatArray, extra: FloatArray, s: FloatArray, tol: float) -> float:
    """N_i from the node tensions (:func:`normal_force`'s arithmetic re-associated) into R_NORMAL.

    ``slots`` (6, n+1) holds each node's first contact piece (a, Δt̂; zeros where
    a node has none: |0| = 0) and ``extra`` (E, 7) the further pieces as rows
    (node, a, Δt̂): a node's share of hole splits only at survey stations and
    segment ends, so most nodes have one piece.  One pass over the first pieces,
    the buckling term and the tool, then the few further pieces.  With ``tol > 0``
    it also returns how many rows' friction change ``ΔR = μ_d·ΔN·(f_a, f_t)``
    (R_FC_A, R_FC_T) reaches ``tol·margin``: when none, ``‖ΔR‖_∞/margin < tol``
    bounds how far the next iteration would move (:func:`iterate_fast`); counts,
    so that the loops vectorise.
    """
    tension = nodes[R_TENSION]
    normal = nodes[R_NORMAL]
    bound = tol > 0.0
    acc = nodes[R_NSCR] if bound else normal
    n1 = acc.size
    ax, ay, az = slots[0], slots[1], slots[2]
    bx, by, bz = slots[3], slots[4], slots[5]
    fs, fh, bq, tool = nodes[R_F_S], nodes[R_F_H], nodes[R_BQ], nodes[R_TOOL]
    for i in range(n1):
        t = tension[i - 1] if i > 0 else tension[0]
        vx = ax[i] + t * bx[i]
        vy = ay[i] + t * by[i]
        vz = az[i] + t * bz[i]
        c = max(-t, 0.0)
        share = 0.25 if c > fh[i] else 0.125
        acc[i] = math.sqrt(vx * vx + vy * vy + vz * vz) + ((share * bq[i] * c * c if c > fs[i] else 0.0) + tool[i])
    for k in range(extra.shape[0]):
        i = int(extra[k, 0])
        t = tension[i - 1] if i > 0 else tension[0]
        vx = extra[k, 1] + t * extra[k, 4]
        vy = extra[k, 2] + t * extra[k, 5]
        vz = extra[k, 3] + t * extra[k, 6]
        acc[i] += math.sqrt(vx * vx + vy * vy + vz * vz)
    if not bound:
        return 0.0
    ma, mt = s[S_MARGIN_A], s[S_MARGIN_T]
    if not (ma > 0.0 and (mt > 0.0 or s[P_ROTATION] == 0.0)):
        for i in range(n1):
            normal[i] = acc[i]
        return 1.0
    fa, ft, mu = nodes[R_FC_A], nodes[R_FC_T], nodes[R_MU_D]
    limit_a = tol * ma  # |μ_d·ΔN·f_a| below this moves u by less than tol
    limit_t = tol * mt if s[P_ROTATION] != 0.0 else math.inf
    beyond = 0.0
    for i in range(n1):
        dn = mu[i] * (acc[i] - normal[i])
        beyond += 1.0 if abs(dn * fa[i]) >= limit_a else 0.0
        beyond += 1.0 if abs(dn * ft[i]) >= limit_t else 0.0
        normal[i] = acc[i]
    return beyond


@numba.njit(cache=True, nogil=True, **NO_NRT, fastmath=FAST_MATH)
def rhs_fast(nodes: FloatArray, index: IntArray, s: FloatArray, inline_history: bool) -> None:
    """The iteration's right-hand sides (vectorised): the step's history part, the holds, friction.

    ``R = W − Σ_k α_k·u_{j−k} + H·u_hold − μ_d·N·f_a`` (torsion: ``−Σ_k τ_k·θ_{j−k} +
    H_r·θ_hold − μ_d·N·f_t``) with the friction directions ``f_a = (1 − stuck)·d_ax``,
    ``f_t = (1 − stuck)·r·active·d_tan`` (R_FC_A, R_FC_T, :func:`friction_rows`; μ_d
    is read here, so that a change of it between steps, a new friction or a
    geometry that follows the nodes, needs no refresh of those rows); the history part from R_HIST_* where β·K damping
    needs its band product (``inline_history`` False, :func:`history_fast`).  The
    moving hold targets (node 0, the bit's dashpot) are in R_HC_* (:func:`iterate_fast`).
    Stored times the factorisation's reciprocal pivots F_IB (``R·ib``, what the
    substitutions' first recurrence adds: :func:`substitute`), here where it vectorises.
    A two-step scheme (``simple``: c₃ = d₃ = 0, so α₃ = τ₃ = 0) skips u_{j−3}; each
    variant is one loop over the rows it needs.  While no node but the ends holds
    (S_HC_INNER 0, :func:`prepare_matrices`) the hold rows are 0 inside and are not read
    there: the inner rows ``1 … n−1`` leave the term out (adding 0 is exact) and the two
    end rows are computed with it (:func:`_rhs_rows` over ranges).
    """
    n1 = nodes.shape[1]
    if s[S_HC_INNER] == 0.0 and n1 > 2:
        _rhs_rows(nodes, index, s, inline_history, 1, n1 - 1, False)
        _rhs_rows(nodes, index, s, inline_history, 0, 1, True)
        _rhs_rows(nodes, index, s, inline_history, n1 - 1, n1, True)
    else:
        _rhs_rows(nodes, index, s, inline_history, 0, n1, True)


@numba.njit(cache=True, nogil=True, **NO_NRT, fastmath=FAST_MATH)
def _rhs_rows(nodes: FloatArray, index: IntArray, s: FloatArray, inline_history: bool, a: int, b: int,
              holds: bool) -> None:
    """:func:`rhs_fast` over the rows [a, b), with the hold rows R_HC_* (``holds``) or without (where they are 0)."""
    x1 = nodes[R_U + index[I_RING_U]]
    x2 = nodes[R_U + index[I_RING_U + 1]]
    x3 = nodes[R_U + index[I_RING_U + 2]]
    a1, a2, a3, g, hist = nodes[R_AL1], nodes[R_AL2], nodes[R_AL3], nodes[R_GRAVITY], nodes[R_HIST_A]
    hc, rhs, normal, fa, mu = nodes[R_HC_A], nodes[R_RHS], nodes[R_NORMAL], nodes[R_FC_A], nodes[R_MU_D]
    ia = nodes[R_FAX + F_IB]
    friction = s[P_FRICTION] != 0.0
    three = s[S_WKEY + 3] != 0.0 or s[S_WKEY + 7] != 0.0
    if not inline_history:
        if friction:
            if holds:
                for i in range(a, b):
                    rhs[i] = (hist[i] + hc[i] - mu[i] * normal[i] * fa[i]) * ia[i]
            else:
                for i in range(a, b):
                    rhs[i] = (hist[i] - mu[i] * normal[i] * fa[i]) * ia[i]
        elif holds:
            for i in range(a, b):
                rhs[i] = (hist[i] + hc[i]) * ia[i]
        else:
            for i in range(a, b):
                rhs[i] = hist[i] * ia[i]
    elif three:
        if friction:
            if holds:
                for i in range(a, b):
                    rhs[i] = (g[i] - (a1[i] * x1[i] + a2[i] * x2[i] + a3[i] * x3[i]) + hc[i]
                              - mu[i] * normal[i] * fa[i]) * ia[i]
            else:
                for i in range(a, b):
                    rhs[i] = (g[i] - (a1[i] * x1[i] + a2[i] * x2[i] + a3[i] * x3[i])
                              - mu[i] * normal[i] * fa[i]) * ia[i]
        elif holds:
            for i in range(a, b):
                rhs[i] = (g[i] - (a1[i] * x1[i] + a2[i] * x2[i] + a3[i] * x3[i]) + hc[i]) * ia[i]
        else:
            for i in range(a, b):
                rhs[i] = (g[i] - (a1[i] * x1[i] + a2[i] * x2[i] + a3[i] * x3[i])) * ia[i]
    elif friction:
        if holds:
            for i in range(a, b):
                rhs[i] = (g[i] - (a1[i] * x1[i] + a2[i] * x2[i]) + hc[i] - mu[i] * normal[i] * fa[i]) * ia[i]
        else:
            for i in range(a, b):
                rhs[i] = (g[i] - (a1[i] * x1[i] + a2[i] * x2[i]) - mu[i] * normal[i] * fa[i]) * ia[i]
    elif holds:
        for i in range(a, b):
            rhs[i] = (g[i] - (a1[i] * x1[i] + a2[i] * x2[i]) + hc[i]) * ia[i]
    else:
        for i in range(a, b):
            rhs[i] = (g[i] - (a1[i] * x1[i] + a2[i] * x2[i])) * ia[i]
    if s[P_ROTATION] == 0.0:
        return
    y1 = nodes[R_T + index[I_RING_T]]
    y2 = nodes[R_T + index[I_RING_T + 1]]
    y3 = nodes[R_T + index[I_RING_T + 2]]
    t1, t2, t3, hist_t = nodes[R_TA1], nodes[R_TA2], nodes[R_TA3], nodes[R_HIST_T]
    hct, rr, ft = nodes[R_HC_T], nodes[R_RHS_R], nodes[R_FC_T]
    it = nodes[R_FTO + F_IB]
    if not inline_history:
        if friction:
            if holds:
                for i in range(a, b):
                    rr[i] = (hist_t[i] + hct[i] - mu[i] * normal[i] * ft[i]) * it[i]
            else:
                for i in range(a, b):
                    rr[i] = (hist_t[i] - mu[i] * normal[i] * ft[i]) * it[i]
        elif holds:
            for i in range(a, b):
                rr[i] = (hist_t[i] + hct[i]) * it[i]
        else:
            for i in range(a, b):
                rr[i] = hist_t[i] * it[i]
    elif three:
        if friction:
            if holds:
                for i in range(a, b):
                    rr[i] = (hct[i] - (t1[i] * y1[i] + t2[i] * y2[i] + t3[i] * y3[i]) - mu[i] * normal[i] * ft[i]) * it[i]
            else:
                for i in range(a, b):
                    rr[i] = (-(t1[i] * y1[i] + t2[i] * y2[i] + t3[i] * y3[i]) - mu[i] * normal[i] * ft[i]) * it[i]
        elif holds:
            for i in range(a, b):
                rr[i] = (hct[i] - (t1[i] * y1[i] + t2[i] * y2[i] + t3[i] * y3[i])) * it[i]
        else:
            for i in range(a, b):
                rr[i] = -(t1[i] * y1[i] + t2[i] * y2[i] + t3[i] * y3[i]) * it[i]
    elif friction:
        if holds:
            for i in range(a, b):
                rr[i] = (hct[i] - (t1[i] * y1[i] + t2[i] * y2[i]) - mu[i] * normal[i] * ft[i]) * it[i]
        else:
            for i in range(a, b):
                rr[i] = (-(t1[i] * y1[i] + t2[i] * y2[i]) - mu[i] * normal[i] * ft[i]) * it[i]
    elif holds:
        for i in range(a, b):
            rr[i] = (hct[i] - (t1[i] * y1[i] + t2[i] * y2[i])) * it[i]
    else:
        for i in range(a, b):
            rr[i] = -(t1[i] * y1[i] + t2[i] * y2[i]) * it[i]


@numba.njit(cache=True, nogil=True, **NO_NRT, fastmath=FAST_MATH)
def friction_rows(nodes: FloatArray, s: FloatArray) -> None:
    """R_FC_A, R_FC_T: the friction direction of each node, ``(1 − stuck)·(d_ax, r·active·d_tan)``; R_RA = r·active.

    Refreshed wherever the sliding directions or the stuck flags change: every step
    (:func:`directions_fast`, which computes the same products) and with the matrices
    (:func:`prepare_matrices`, which runs after any stick, slip, state load or change
    of the mesh).  Zero without friction.
    """
    stuck, d_ax, d_tan = nodes[R_STUCK], nodes[R_DIR_AX], nodes[R_DIR_TAN]
    radius, active, ra = nodes[R_RADIUS], nodes[R_ACTIVE], nodes[R_RA]
    fa, ft = nodes[R_FC_A], nodes[R_FC_T]
    on = 1.0 if s[P_FRICTION] != 0.0 else 0.0
    for i in range(stuck.size):
        ra[i] = radius[i] * active[i]
        m = (1.0 - stuck[i]) * on
        fa[i] = m * d_ax[i]
        ft[i] = m * ra[i] * d_tan[i]


#: Indices of the substitution loops as unsigned: numba then emits no wrap-around fix for a negative
#: index (an index counted down, ``k − j``, is not provably ≥ 0), which otherwise costs more than the
#: multiply-add itself.
_u = numba.uint64


@numba.njit(cache=True, nogil=True, **NO_NRT, fastmath=FAST_MATH)
def _twisted_one(f: FloatArray, r: FloatArray, x: FloatArray) -> None:
    """:func:`substitute` for one system."""
    n = r.size
    k = n // 2
    top, bottom = k, n - 1 - k
    h, g = f[F_H], f[F_G]
    common = min(top, bottom)
    y = 0.0
    z = 0.0
    for j in range(common):
        m = n - 1 - j
        y = r[_u(j)] + h[_u(j)] * y
        x[_u(j)] = y
        z = r[_u(m)] + h[_u(m)] * z
        x[_u(m)] = z
    for i in range(common, top):
        y = r[_u(i)] + h[_u(i)] * y
        x[_u(i)] = y
    for j in range(common, bottom):
        m = n - 1 - j
        z = r[_u(m)] + h[_u(m)] * z
        x[_u(m)] = z
    xk = r[_u(k)] + (h[_u(k)] * y if top > 0 else 0.0) + (g[_u(k)] * z if bottom > 0 else 0.0)
    x[_u(k)] = xk
    up = xk
    down = xk
    for j in range(1, common + 1):
        i = k - j
        m = k + j
        up = x[_u(i)] + g[_u(i)] * up
        x[_u(i)] = up
        down = x[_u(m)] + g[_u(m)] * down
        x[_u(m)] = down
    for j in range(common + 1, top + 1):
        i = k - j
        up = x[_u(i)] + g[_u(i)] * up
        x[_u(i)] = up
    for j in range(common + 1, bottom + 1):
        m = k + j
        down = x[_u(m)] + g[_u(m)] * down
        x[_u(m)] = down


@numba.njit(cache=True, nogil=True, **NO_NRT, fastmath=FAST_MATH)
def _twisted_two(fa: FloatArray, ra: FloatArray, xa: FloatArray, ft: FloatArray, rt: FloatArray,
                 xt: FloatArray) -> None:
    """:func:`substitute` for two systems in the same loops (four recurrences)."""
    _twisted_pair(fa[F_H], fa[F_G], ra, xa, ft[F_H], ft[F_G], rt, xt)


@numba.njit(cache=True, nogil=True, **NO_NRT, fastmath=FAST_MATH)
def _twisted_pair(ha: FloatArray, ga: FloatArray, ra: FloatArray, xa: FloatArray,
                  ht: FloatArray, gt: FloatArray, rt: FloatArray, xt: FloatArray) -> None:
    """The twisted substitutions of two systems (sizes may differ) in the same loops: four recurrences.

    Each system by its factors (F_IB, F_H, F_G rows, :func:`factorize`): inwards ``y_i = R_i·ib_i + h_i·y_{i−1}``
    from the top and ``z_i = R_i·ib_i + h_i·z_{i+1}`` from the bottom, the middle row, then
    outwards ``x_i = y_i + g_i·x_{i+1}`` and ``x_i = z_i + g_i·x_{i−1}``; the chains run
    together over their common length, then each on its own.
    """
    na = ra.size
    nt = rt.size
    ka = na // 2
    kt = nt // 2
    top_a, bottom_a = ka, na - 1 - ka
    top_t, bottom_t = kt, nt - 1 - kt
    common = min(min(top_a, bottom_a), min(top_t, bottom_t))
    ya = 0.0
    za = 0.0
    yt = 0.0
    zt = 0.0
    for j in range(common):
        ma = na - 1 - j
        mt = nt - 1 - j
        ya = ra[_u(j)] + ha[_u(j)] * ya
        xa[_u(j)] = ya
        za = ra[_u(ma)] + ha[_u(ma)] * za
        xa[_u(ma)] = za
        yt = rt[_u(j)] + ht[_u(j)] * yt
        xt[_u(j)] = yt
        zt = rt[_u(mt)] + ht[_u(mt)] * zt
        xt[_u(mt)] = zt
    for i in range(common, top_a):
        ya = ra[_u(i)] + ha[_u(i)] * ya
        xa[_u(i)] = ya
    for j in range(common, bottom_a):
        ma = na - 1 - j
        za = ra[_u(ma)] + ha[_u(ma)] * za
        xa[_u(ma)] = za
    for i in range(common, top_t):
        yt = rt[_u(i)] + ht[_u(i)] * yt
        xt[_u(i)] = yt
    for j in range(common, bottom_t):
        mt = nt - 1 - j
        zt = rt[_u(mt)] + ht[_u(mt)] * zt
        xt[_u(mt)] = zt
    xa[_u(ka)] = ra[_u(ka)] + (ha[_u(ka)] * ya if top_a > 0 else 0.0) + (ga[_u(ka)] * za if bottom_a > 0 else 0.0)
    xt[_u(kt)] = rt[_u(kt)] + (ht[_u(kt)] * yt if top_t > 0 else 0.0) + (gt[_u(kt)] * zt if bottom_t > 0 else 0.0)
    ua = xa[_u(ka)]
    da = xa[_u(ka)]
    ut = xt[_u(kt)]
    dt_ = xt[_u(kt)]
    for j in range(1, common + 1):
        i = ka - j
        m = ka + j
        ua = xa[_u(i)] + ga[_u(i)] * ua
        xa[_u(i)] = ua
        da = xa[_u(m)] + ga[_u(m)] * da
        xa[_u(m)] = da
        i = kt - j
        m = kt + j
        ut = xt[_u(i)] + gt[_u(i)] * ut
        xt[_u(i)] = ut
        dt_ = xt[_u(m)] + gt[_u(m)] * dt_
        xt[_u(m)] = dt_
    for j in range(common + 1, top_a + 1):
        i = ka - j
        ua = xa[_u(i)] + ga[_u(i)] * ua
        xa[_u(i)] = ua
    for j in range(common + 1, bottom_a + 1):
        m = ka + j
        da = xa[_u(m)] + ga[_u(m)] * da
        xa[_u(m)] = da
    for j in range(common + 1, top_t + 1):
        i = kt - j
        ut = xt[_u(i)] + gt[_u(i)] * ut
        xt[_u(i)] = ut
    for j in range(common + 1, bottom_t + 1):
        m = kt + j
        dt_ = xt[_u(m)] + gt[_u(m)] * dt_
        xt[_u(m)] = dt_


@numba.njit(cache=True, nogil=True, **NO_NRT, fastmath=FAST_MATH)
def substitute_split(f: FloatArray, r: FloatArray, x: FloatArray, p: int, spike: FloatArray, q: float) -> None:
    """Solve the split axial system (:func:`factorize_split`): both blocks' substitutions in the same loops
    (four chains), then ``a = x_{p−1} = (y₁[p−1] − y₂[p]·S₁[p−1])·q``, ``b = x_p = y₂[p] − a·S₂[p]`` and
    ``x = y − b·S₁`` above p, ``x = y − a·S₂`` from p on (one vectorised pass)."""
    h, g = f[F_H], f[F_G]
    n = r.size
    _twisted_pair(h[:p], g[:p], r[:p], x[:p], h[p:], g[p:], r[p:], x[p:])
    a = (x[_u(p - 1)] - x[_u(p)] * spike[_u(p - 1)]) * q
    b = x[_u(p)] - a * spike[_u(p)]
    for i in range(p):
        x[_u(i)] -= b * spike[_u(i)]
    for i in range(p, n):
        x[_u(i)] -= a * spike[_u(i)]


@numba.njit(cache=True, nogil=True, **NO_NRT)
def substitute(fa: FloatArray, ra: FloatArray, xa: FloatArray, ft: FloatArray, rt: FloatArray,
               xt: FloatArray, both: bool) -> None:
    """The substitutions of the twisted factorisation (:func:`factorize`) of one system or (``both``) two.

    Inwards: ``y_i = R_i/β_i − (l_i/β_i)·y_{i−1}`` from the top and ``z_i = R_i/γ_i −
    (u_i/γ_i)·z_{i+1}`` from the bottom, then the middle row, then outwards ``x_i =
    y_i − c_i·x_{i+1}`` and ``x_i = z_i − e_i·x_{i−1}``: one multiply-add per row on each
    recurrence's critical path, two recurrences per system in flight (four for
    two systems), so their latencies overlap; three loads per row.
    """
    if both:
        _twisted_two(fa, ra, xa, ft, rt, xt)
    else:
        _twisted_one(fa, ra, xa)


@numba.njit(cache=True, nogil=True, **NO_NRT)
def element_tension_special(nodes: FloatArray, s: FloatArray, u: FloatArray) -> None:
    """The jar's and the accelerator's tension by their mode, ``k_mode·e + r0`` (after :func:`forces_fast`).

    Not inside a ``fastmath`` function: numba compiles a callee with its first
    caller's flags and keeps that version, so jar_linearisation called from a
    fast loop would hand the exact path a contracted (FMA) version.
    """
    tension = nodes[R_TENSION]
    e = int(s[P_JAR_E])
    if e >= 0 and s[S_JAR_STATE] != JAR_NONE:
        k_mode, r0 = jar_linearisation(s)
        tension[e] = k_mode * (u[e + 1] - u[e]) + r0
    e = int(s[P_ACC_E])
    if e >= 0:
        k_mode, r0 = accelerator_linearisation(s, s[S_ACCEL])
        tension[e] = k_mode * (u[e + 1] - u[e]) + r0


@numba.njit(cache=True, nogil=True, **NO_NRT, fastmath=FAST_MATH)
def forces_fast(nodes: FloatArray, s: FloatArray, u: FloatArray, theta: FloatArray, u_prev: FloatArray,
                th_prev: FloatArray, u1: FloatArray, th1: FloatArray, tol: float, near: float,
                rotation: bool) -> tuple[float, float, float, float]:
    """Element tension and torque of the new iterate, and the iteration's counts, in one pass.

    ``r_e = k_e·(u_{e+1} − u_e)``, ``τ_e = k_r,e·(θ_e − θ_{e+1})`` (the jar and
    accelerator: :func:`element_tension_special`).  Returns (check, moved,
    reversals, close): NaN if any u or θ is not finite, else 0; how
    many ``|u − u_prev| ≥ tol`` or ``|θ − θ_prev| ≥ tol`` (the convergence test);
    how many sliding nodes in contact would reverse within the step
    (``Δu·d_ax + Δθ·r·d_tan < 0``, Δ from the start of the step) and how many are
    within ``near`` of it (``v·d·dt < near``, m; :func:`iterate_fast`).  Counts, so
    that the loops vectorise; the reversal counts only with friction (``near`` ≥ 0).
    Without friction nothing reads the counts (:func:`iterate_fast` converges on the
    first iteration that changed no mode), so there is no node loop and moved is 0:
    the finiteness check rides in the element loops, which read u and θ anyway.
    """
    k, tension = nodes[R_K_AX], nodes[R_TENSION]
    n = u.size - 1
    # Non-finite entries counted by a comparison (False for NaN): ``Σ(u − u)`` would be NaN too, but
    # under ``reassoc`` LLVM cancels x − x to 0 in the loops (measured: a NaN at an inner node went unseen).
    bad = 0.0 if abs(u[n]) < math.inf else 1.0
    moved = 0.0
    count = 0.0
    close = 0.0
    # Two loops: the element loop writes (tension, torque), the node loop only reads; fused, the
    # vectoriser cannot order the writes at e against the reads at e + 1 of the same buffer.
    for e in range(n):
        bad += 0.0 if abs(u[e]) < math.inf else 1.0
        tension[e] = k[e] * (u[e + 1] - u[e])
    if rotation:
        kt, torque = nodes[R_K_TO], nodes[R_TORQUE]
        bad += 0.0 if abs(theta[n]) < math.inf else 1.0
        for e in range(n):
            bad += 0.0 if abs(theta[e]) < math.inf else 1.0
            torque[e] = kt[e] * (theta[e] - theta[e + 1])
        if near >= 0.0:
            stuck, d_ax, d_tan, normal, ra = (nodes[R_STUCK], nodes[R_DIR_AX], nodes[R_DIR_TAN], nodes[R_NORMAL],
                                              nodes[R_RA])
            floor = s[P_CONTACT_FLOOR]
            for i in range(n + 1):
                moved += (1.0 if abs(u[i] - u_prev[i]) >= tol else 0.0) \
                    + (1.0 if abs(theta[i] - th_prev[i]) >= tol else 0.0)
                along = (u[i] - u1[i]) * d_ax[i] + (theta[i] - th1[i]) * ra[i] * d_tan[i]
                candidate = (stuck[i] == 0.0) & (normal[i] > floor) & (abs(d_ax[i]) + abs(d_tan[i]) > 0) & (i > 0)
                count += 1.0 if candidate & (along < 0.0) else 0.0
                close += 1.0 if candidate & (along < near) else 0.0
    elif near >= 0.0:
        stuck, d_ax, d_tan, normal = nodes[R_STUCK], nodes[R_DIR_AX], nodes[R_DIR_TAN], nodes[R_NORMAL]
        floor = s[P_CONTACT_FLOOR]
        for i in range(n + 1):  # θ is θ_{j−1} (a copy): no tangential motion
            moved += 1.0 if abs(u[i] - u_prev[i]) >= tol else 0.0
            along = (u[i] - u1[i]) * d_ax[i]
            candidate = (stuck[i] == 0.0) & (normal[i] > floor) & (abs(d_ax[i]) + abs(d_tan[i]) > 0) & (i > 0)
            count += 1.0 if candidate & (along < 0.0) else 0.0
            close += 1.0 if candidate & (along < near) else 0.0
    return (math.nan if bad > 0.0 else 0.0), moved, count, close


@numba.njit(cache=True, nogil=True, **NO_NRT)
def iterate_fast(nodes: FloatArray, slots: FloatArray, extra: FloatArray, index: IntArray, s: FloatArray, w: FloatArray,
                 dt: float, t: float, surface_position: float, bit_damping: float,
                 hv_t_last: float) -> tuple[int, int, int, int]:
    """:func:`iterate` arranged for speed; the same modes, stick-slip and tolerance.

    Convergence: nothing changed and either ``max|Δu|, max|Δθ| < tol`` over the
    last iteration (as :func:`iterate`), or, after the first iteration of a
    model whose only nonlinearity left is N(T), the *next* iteration is bound
    to move less than tol and cannot change a decision (no node is stuck, so
    no hold reaction, K_hold·Δu, can cross its breakaway; no jar, accelerator,
    torque limit or held stuck_until bottom; every sliding node in contact is
    further from reversing, ``v·d·dt``, than ``2·tol·(1 + r_max)``, more than a
    change of u, θ by tol can move it): with the modes fixed, it would solve the same
    matrix with R changed only by the friction of the new normal force,
    ``ΔR = −μ_d·(N(T_new) − N)·(d_ax, r·d_tan)``, so ``‖Δu‖_∞ ≤ ‖A⁻¹‖_∞·‖ΔR‖_∞ ≤
    ‖ΔR‖_∞/min_i(d_i − |l_i| − |u_i|)`` (the matrices are strictly diagonally
    dominant by c₀·M + d₀·B).  That iteration is then skipped: the result is
    within tol of the converged one, as any converged step is, and the new N
    (what the next step starts from) is kept.  Without friction ΔR = 0: the
    second solve would repeat the first exactly.
    """
    n1 = nodes.shape[1]
    rotation = s[P_ROTATION] != 0.0
    friction = s[P_FRICTION] != 0.0
    linear = s[P_LINEAR] != 0.0
    tol = s[P_TOL]
    limit = s[P_LIMIT]
    u1 = nodes[R_U + index[I_RING_U]]
    th1 = nodes[R_T + index[I_RING_T]]
    free_u = (index[I_RING_U + 3], index[I_RING_U + 4])
    free_t = (index[I_RING_T + 3], index[I_RING_T + 4])
    torque, stuck_now, sliding, stuck = nodes[R_TORQUE], nodes[R_STUCK_NOW], nodes[R_SLIDING], nodes[R_STUCK]
    inline_history = s[P_BETA] == 0.0
    split = split_point(s, n1)
    if not inline_history:
        history_fast(nodes, index, s)
    any_old = s[S_NSTUCK] > 0.0
    if any_old:
        stuck_now[:] = 0.0
    u = u1
    theta = th1
    row_u = free_u[0]
    row_t = free_t[0]
    if not rotation:
        for i in range(n1):  # a copy (no temporary: these functions run without NRT)
            nodes[R_T + row_t, i] = th1[i]
        theta = nodes[R_T + row_t]
    converged = 0
    iterations = 0
    for iterations in range(1, int(s[P_MAXIT]) + 1):
        if friction and s[S_NCUR] == 0.0:
            normal_fast(nodes, slots, extra, s, -1.0)
        s[S_NCUR] = 0.0
        if s[S_DIRTY] != 0.0 or (rotation and bit_damping != s[S_BITD]):
            prepare_matrices(nodes, s, w, bit_damping)
        # The moving hold targets and the bit's dashpot, on top of the holds of the factored matrix.
        hc_a, hc_t = nodes[R_HC_A], nodes[R_HC_T]
        hc_a[0] = s[P_HOLD_AX] * surface_position
        if rotation:
            top = s[P_HOLD_TO] * s[S_SURF_ANG] if s[S_TD_LIMIT] == 0.0 else s[S_TD_SIGN] * limit
            hc_t[0] = top * nodes[R_ACTIVE, 0]
            hc_t[n1 - 1] = s[S_HCT_LAST]
            if math.isnan(s[S_BOT_ANG]):
                hc_t[n1 - 1] -= bit_damping * hv_t_last * nodes[R_ACTIVE, n1 - 1]
        row_u = free_u[(iterations - 1) % 2]
        u_next = nodes[R_U + row_u]
        th_next = theta
        if rotation:
            row_t = free_t[(iterations - 1) % 2]
            th_next = nodes[R_T + row_t]
        rhs_fast(nodes, index, s, inline_history)
        if split > 0:
            substitute_split(nodes[R_FAX:R_FAX + FACTOR_ROWS], nodes[R_RHS], u_next, split, nodes[R_SPIKE],
                             s[S_SPLIT_Q])
        else:
            substitute(nodes[R_FAX:R_FAX + FACTOR_ROWS], nodes[R_RHS], u_next,
                       nodes[R_FTO:R_FTO + FACTOR_ROWS], nodes[R_RHS_R], th_next, rotation)
        near = 2.0 * tol * s[P_RMAX1] if friction else -1.0
        check, moved, reversals, close = forces_fast(nodes, s, u_next, th_next, u, theta, u1, th1, tol, near,
                                                     rotation)
        if s[P_JAR_E] >= 0 or s[P_ACC_E] >= 0:
            element_tension_special(nodes, s, u_next)
        if not math.isfinite(check):
            for i in range(n1):
                if not (math.isfinite(u_next[i]) and math.isfinite(th_next[i])):
                    s[S_BAD_NODE] = i
                    return iterations, 0, row_u, row_t
        u = u_next
        theta = th_next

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
        if s[P_STUCK_UNTIL] != 0.0 and not math.isnan(s[S_BOT_AX]) and s[S_TD_DOWN] == 0.0:
            reaction = s[P_HOLD_AX] * (s[S_BOT_AX] - u[n1 - 1])
            if abs(reaction) > s[P_RELEASE]:
                s[S_BOT_AX] = math.nan
                if math.isnan(s[P_STICK_AT]):
                    s[S_BOT_ANG] = math.nan
                changed = True
                _event(s, EV_BOTTOM_RELEASE, t, abs(reaction))
        if hole_bottom(nodes, s, u[n1 - 1], t):
            changed = True
        if friction and (any_old or reversals > 0.0):
            for i in range(n1):
                sliding[i] = 1.0 - stuck[i]
            if not any_old:
                stuck_now[:] = 0.0
                any_old = True  # stuck_now is kept from here on
            if stick_slip(nodes, s, u, theta, u1, th1, dt, sliding):
                changed = True
        if changed:
            s[S_DIRTY] = 1.0
            continue
        if linear or moved == 0.0:
            converged = 1
            break
        if not friction:
            converged = 1
            break
        beyond = normal_fast(nodes, slots, extra, s, tol)
        s[S_NCUR] = 1.0
        if beyond == 0.0 and not any_old and s[P_JAR_E] < 0 and s[P_ACC_E] < 0 \
                and math.isnan(limit) and math.isnan(s[S_BOT_AX]) and close == 0.0:
            converged = 1
            break
    return iterations, converged, row_u, row_t


@numba.njit(cache=True, nogil=True, **NO_NRT)
def directions_fast(nodes: FloatArray, s: FloatArray, u: FloatArray, theta: FloatArray, u1: FloatArray,
                    th1: FloatArray, dt: float) -> tuple[float, float]:
    """Sliding nodes take their direction of motion ``(Δu, Δθ·r)/|·|``; returns (how many would stick, how many are stuck).

    One pass (:func:`_directions_rows`): the directions, the friction rows of
    :func:`friction_rows` for them, the count of the stuck nodes (S_NSTUCK of the
    next step) and that of the sliding nodes in contact slower than the sticking
    velocity (two-point difference, ``|Δ| < v_stick·dt``), which
    :func:`stick_slow_nodes` then sticks (|Δ| is left in R_NSCR for it).
    """
    return _directions_rows(nodes[R_STUCK], nodes[R_DIR_AX], nodes[R_DIR_TAN], nodes[R_NORMAL], nodes[R_RA],
                            nodes[R_FC_A], nodes[R_FC_T], nodes[R_NSCR], u, theta, u1, th1,
                            s[P_VSTICK] * dt, s[P_CONTACT_FLOOR])


@numba.njit(cache=True, nogil=True, **NO_NRT, fastmath=FAST_MATH, error_model="numpy")
def _directions_rows(stuck: FloatArray, d_ax: FloatArray, d_tan: FloatArray, normal: FloatArray, ra: FloatArray,
                     fa: FloatArray, ft: FloatArray, size_out: FloatArray, u: FloatArray, theta: FloatArray,
                     u1: FloatArray, th1: FloatArray, limit: float, floor: float) -> tuple[float, float]:
    """The loop of :func:`directions_fast`, on rows passed in (module docstring, "Rows as arguments").

    Per node: ``Δ = (u − u₁, (θ − θ₁)·r·active)``, ``|Δ|`` into ``size_out``; a
    sliding node with ``|Δ| > 0`` takes ``d = Δ/|Δ|`` (one reciprocal, two
    products), then ``f_a = (1 − stuck)·d_ax``, ``f_t = (1 − stuck)·r·active·d_tan``.
    ``error_model="numpy"``: the one division is by a positive |Δ| (selected away
    elsewhere), so no zero check is needed, and none blocks the vectoriser.
    """
    count = 0.0
    held = 0.0
    for i in range(u.size):
        held += stuck[i]
        da = u[i] - u1[i]
        dtn = (theta[i] - th1[i]) * ra[i]
        size = math.sqrt(da * da + dtn * dtn)
        size_out[i] = size
        sliding = stuck[i] == 0.0
        new = sliding & (size > 0.0)
        inverse = 1.0 / size if new else 0.0
        ax = da * inverse if new else d_ax[i]
        tn = dtn * inverse if new else d_tan[i]
        d_ax[i] = ax
        d_tan[i] = tn
        m = 1.0 if sliding else 0.0
        fa[i] = m * ax
        ft[i] = m * ra[i] * tn
        count += 1.0 if sliding & (size < limit) & (normal[i] > floor) & (i > 0) else 0.0
    return count, held


@numba.njit(cache=True, nogil=True, **NO_NRT)
def stick_slow_nodes(nodes: FloatArray, s: FloatArray, u: FloatArray, theta: FloatArray, dt: float) -> None:
    """Stick the nodes :func:`directions_fast` counted, where they are."""
    stuck, stick_u, stick_t, normal = nodes[R_STUCK], nodes[R_STICK_U], nodes[R_STICK_T], nodes[R_NORMAL]
    scratch = nodes[R_NSCR]
    limit = s[P_VSTICK] * dt
    floor = s[P_CONTACT_FLOOR]
    for i in range(1, u.size):
        if stuck[i] == 0.0 and scratch[i] < limit and normal[i] > floor:
            stuck[i] = 1.0
            stick_u[i] = u[i]
            stick_t[i] = theta[i]


@numba.njit(cache=True, nogil=True, **NO_NRT)
def step_fast(nodes: FloatArray, slots: FloatArray, extra: FloatArray, index: IntArray, s: FloatArray,
              w: FloatArray, dt: float, surface_position: float, rotary_command: float) -> int:
    """:func:`step` in the fast arithmetic (the default); ``slots``, ``extra`` (:func:`normal_fast`) for ``pieces``."""
    s[S_NEV] = 0.0
    s[S_BAD_NODE] = -1.0
    t = s[S_TIME] + dt
    n1 = nodes.shape[1]
    last = n1 - 1
    s[S_SURF_ANG] = s[S_SURF_ANG] + rotary_command * dt
    th1 = nodes[R_T + index[I_RING_T]]
    u1 = nodes[R_U + index[I_RING_U]]
    th2 = nodes[R_T + index[I_RING_T + 1]]
    th3 = nodes[R_T + index[I_RING_T + 2]]
    bottom_angle_before = s[S_BOT_ANG]
    bit_stick_events(s, t, th1[last])
    if not (bottom_angle_before == s[S_BOT_ANG] or (math.isnan(bottom_angle_before) and math.isnan(s[S_BOT_ANG]))):
        s[S_DIRTY] = 1.0
    for k in range(8):
        if w[k] != s[S_WKEY + k]:
            prepare_static(nodes, s, w)
            break
    bit_damping = 0.0
    hv_t_last = 0.0
    if s[P_ROTATION] != 0.0:
        hv_t_last = w[5] * th1[last] + w[6] * th2[last] + w[7] * th3[last]
        if s[P_BIT_TORQUE] != 0.0:
            omega_bottom = (th1[last] - th2[last]) / s[S_DT1]
            bit_damping = s[P_BIT_TORQUE] / max(abs(omega_bottom), s[P_BIT_REF])
    if s[P_FRICTION] == 0.0:
        s[S_NSTUCK] = 0.0
    elif s[S_DIRTY] != 0.0:  # a state load or a stick/slip since the count of after_step_fast
        stuck = nodes[R_STUCK]
        count = 0.0
        for i in range(n1):
            count += stuck[i]
        s[S_NSTUCK] = count
    td_before = s[S_TD_LIMIT]
    iterations, converged, cur_u, cur_t = iterate_fast(nodes, slots, extra, index, s, w, dt, t, surface_position,
                                                       bit_damping, hv_t_last)
    s[S_ITER] = iterations
    s[S_CONV] = converged
    if s[S_BAD_NODE] >= 0:
        return 1
    u = nodes[R_U + cur_u]
    theta = nodes[R_T + cur_t]
    jar_before = (s[S_JAR_STATE], s[S_JAR_FREE], s[S_JAR_STOP])
    after_step_fast(nodes, s, u, theta, u1, th1, dt, t, surface_position, rotary_command)
    if s[S_TD_LIMIT] != td_before or jar_before != (s[S_JAR_STATE], s[S_JAR_FREE], s[S_JAR_STOP]):
        s[S_DIRTY] = 1.0
    nodes[R_HV_T, last] = hv_t_last
    bottom_loads(nodes, s, u, theta, w[4], bit_damping)
    if s[P_GEO_LIMIT] < math.inf:
        geometry_due(nodes, s, u)
    else:  # no limit (NaN, or ∞ where nothing depends on the depth): never due, no pass over the nodes
        s[S_GEO_DUE] = 0.0
    _commit(index, s, cur_u, cur_t, t, dt, surface_position)
    return 0


@numba.njit(cache=True, nogil=True, **NO_NRT)
def after_step_fast(nodes: FloatArray, s: FloatArray, u: FloatArray, theta: FloatArray, u1: FloatArray,
                    th1: FloatArray, dt: float, t: float, surface_position: float, rotary_command: float) -> None:
    """:func:`after_step` with the per-node work in :func:`directions_fast` (no division by dt)."""
    surface_events(nodes, s, u, theta, th1, dt, t, surface_position, rotary_command)
    if s[P_FRICTION] == 0.0:
        return
    sticking, stuck = directions_fast(nodes, s, u, theta, u1, th1, dt)
    s[S_NSTUCK] = stuck
    if sticking > 0.0:
        stick_slow_nodes(nodes, s, u, theta, dt)
        s[S_DIRTY] = 1.0  # and the next step counts the stuck nodes again


# ============================================================================ many steps in one call
#
# ``Engine.advance`` (engine.py): the steps of one fixed dt under per-step commands, in one compiled
# call, so that the per-step Python of ``Engine.step`` (the payout target, the stub, the numba dispatch
# of nine arguments: ~2.5 µs, as much as a whole linear step of 1,000 elements) is paid once per call.
# Each step is exactly what ``Engine.step`` does (the same functions in the same order: the results are
# the same bit for bit, test_advance.py); the loop stops after any step that needs Python: events to
# collect, a geometry refresh due, a split or merge at the surface, a non-finite solution, or before a
# step that would pull the string out.

# The payout state of the surface (payout.Spool.state; payout.py for what each means).
SP_TRAVEL = 0  # m, the surface's travel since t = 0 (+ into the hole), as the depth counter measures it
SP_PAYOUT = 1  # m, rest length paid in since t = 0
SP_STUB = 2  # m, rest length between the surface and node 0
SP_TOP_LENGTH = 3  # m, the top (spooled) section's length at t = 0
SP_W_STUB = 4  # N/m, the along-hole weight per length of the stub
SP_COMPLIANCE = 5  # 1/N, 1/EA of the top section
SP_H = 6  # m, the split length (the scenario's element length)
SP_MERGE_AT = 7  # m, the stub at which the top element merges (−inf: it may not)
SP_PULLED = 8  # m, the payout the refused step would have made (pulled out)
SP_SIZE = 9

# Why ``advance`` stopped.
ADV_DONE, ADV_PYTHON, ADV_DIVERGED, ADV_PULLED_OUT, ADV_SCREEN = 0, 1, 2, 3, 4

# Columns of ``advance``'s per-step record.
REC_HOOK, REC_ITER, REC_CONV, REC_FLAGS, REC_DOWN, REC_MAX_T, REC_MAX_T_E = 0, 1, 2, 3, 4, 5, 6
REC_SECTION, REC_TORQUE, REC_TORQUE_E, REC_CABLE, REC_BOTTOM = 7, 8, 9, 10, 11
REC_SCREEN, REC_RATIO = 12, 13  # the twin's load screen (screen_step): its bits and the load ratio
REC_COLUMNS = 14

# The twin's per-step load screen (:func:`screen_step`, twin/fastcheck.py): ``screen_i`` = (cablehead
# node (< 1: none), sections k, first element of each section with a make-up torque…, its end…),
# ``screen_f`` = (breaking-load factor, safe working load (NaN: off), make-up torque of each section…,
# then 1/breaking load of every element).  Empty arrays: no screen.
SI_CABLE, SI_SECTIONS, SI_FIRST = 0, 1, 2
SF_FACTOR, SF_SWL, SF_LIMIT = 0, 1, 2

# Bits of :func:`screen_loads`' answer (what may hold; the twin's full checks decide).
SCREEN_IMPLAUSIBLE, SCREEN_MAKEUP, SCREEN_CABLE_COMPRESSION, SCREEN_SAFE_WORKING_LOAD = 1, 2, 4, 8
#: Above this |torque| (N·m) the screen leaves the finiteness of Σ torque to the full check.
SCREEN_TORQUE_SANE = 1e300

# The load watch of a step (:func:`watch_loads`): ``watch_i`` = (node, cablehead element, sections k,
# first element of each section…, its end…), ``watch_f`` = (share, safe working load, make-up torque
# of each section…).  Empty arrays: no watch.
WI_NODE, WI_CABLE, WI_SECTIONS, WI_FIRST = 0, 1, 2, 3
WF_SHARE, WF_SWL, WF_LIMIT = 0, 1, 2


@numba.njit(cache=True, nogil=True, **NO_NRT)
def payout_target(nodes: FloatArray, s: FloatArray, sp: FloatArray, dt: float, position: float,
                  velocity: float) -> float:
    """Node 0's hold target for this step, and the payout it makes (payout.py, ``Spool.target``).

    ``position``: the travel at the sheave commanded for the end of the step (NaN: none); else
    ``velocity`` (m/s; NaN or 0: no motion).  The rest length paid in is the travel divided by the
    stretch at the surface, ``ΔX/(1 + T_s/EA)``, with ``T_s`` = the top element's tension + node 0's
    weight + the stub's (the static hook load; the hold reaction carries ~0.1 N of rounding).  Returns
    NaN, leaving the state as it was, when the step would pull the top section out of the hole
    (``sp[SP_PULLED]`` = the payout it would have made).
    """
    if math.isnan(position):
        if math.isnan(velocity) or velocity == 0.0:
            return s[S_SURF_POS]
        travel = sp[SP_TRAVEL] + velocity * dt
    else:
        travel = position
    change = travel - sp[SP_TRAVEL]
    if change == 0.0:
        return s[S_SURF_POS]
    tension = nodes[R_TENSION, 0] + nodes[R_GRAVITY, 0] + sp[SP_W_STUB] * sp[SP_STUB]
    rest = change / (1.0 + tension * sp[SP_COMPLIANCE])
    payout = sp[SP_PAYOUT] + rest
    if sp[SP_TOP_LENGTH] + payout < 0.0:
        sp[SP_PULLED] = payout
        return math.nan
    sp[SP_TRAVEL] = travel
    sp[SP_PAYOUT] = payout
    sp[SP_STUB] = sp[SP_STUB] + rest
    return s[S_SURF_POS] + change


@numba.njit(cache=True, nogil=True, **NO_NRT)
def stub_after_step(s: FloatArray, sp: FloatArray) -> bool:
    """The stub's weight onto the hook load; True when a split or merge is due (the stub out of its range)."""
    stub = sp[SP_STUB]
    if stub == 0.0:
        return False
    s[S_HOOK] = s[S_HOOK] + sp[SP_W_STUB] * stub
    return not (sp[SP_MERGE_AT] < stub < sp[SP_H])


@numba.njit(cache=True, nogil=True, **NO_NRT)
def watch_loads(nodes: FloatArray, watch_i: IntArray, watch_f: FloatArray, record: FloatArray, k: int) -> None:
    """One step's downhole tension and load limits into ``record[k]``; ``REC_FLAGS`` a bit mask:
    1 safe working load passed, 2 a section's make-up torque, 4 cable compression at the cablehead.

    The tension at interior node ``node``'s own point is ``T_below + s·(T_above − T_below)`` (as
    Engine.point_values); then the largest element tension and its element, the first section over
    its make-up torque with the torque and element, and the cablehead tension.
    """
    n_e = nodes.shape[1] - 1
    tension = nodes[R_TENSION]
    torque = nodes[R_TORQUE]
    node = watch_i[WI_NODE]
    flags = 0
    if 0 < node < n_e:
        record[k, REC_DOWN] = tension[node] + watch_f[WF_SHARE] * (tension[node - 1] - tension[node])
    swl = watch_f[WF_SWL]
    if swl > 0.0:
        e_max = 0
        for e in range(n_e):
            if tension[e] > tension[e_max]:
                e_max = e
        record[k, REC_MAX_T] = tension[e_max]
        record[k, REC_MAX_T_E] = e_max
        if tension[e_max] > swl:
            flags |= 1
    sections = watch_i[WI_SECTIONS]
    for j in range(sections):
        first = watch_i[WI_FIRST + j]
        worst = first
        for e in range(first, watch_i[WI_FIRST + sections + j]):
            if abs(torque[e]) > abs(torque[worst]):
                worst = e
        if abs(torque[worst]) > watch_f[WF_LIMIT + j]:
            record[k, REC_SECTION] = j
            record[k, REC_TORQUE] = abs(torque[worst])
            record[k, REC_TORQUE_E] = worst
            flags |= 2
            break
    cable = watch_i[WI_CABLE]
    if cable >= 0:
        record[k, REC_CABLE] = tension[cable]
        if tension[cable] < 0.0:
            flags |= 4
    record[k, REC_FLAGS] = flags


@numba.njit(cache=True, **NO_NRT)
def screen_loads(tension: FloatArray, torque: FloatArray, hookload: float, inverse_breaking: FloatArray,
                 factor: float, makeup_first: IntArray, makeup_last: IntArray, makeup_limit: FloatArray,
                 cablehead: int, swl: float) -> tuple[int, float]:
    """(bits, load ratio) of one step's element ``tension`` (N) and ``torque`` (N·m): twin/fastcheck.py.

    Bit ``SCREEN_IMPLAUSIBLE``: some ``|T|·inverse_breaking`` beyond ``factor`` or NaN, a torque not
    finite or beyond ``SCREEN_TORQUE_SANE``, or the hook load not finite; ``SCREEN_MAKEUP``: a section
    ``[makeup_first, makeup_last)`` over its ``makeup_limit``; ``SCREEN_CABLE_COMPRESSION``: the element
    above node ``cablehead`` (< 1: none) in compression; ``SCREEN_SAFE_WORKING_LOAD``: a tension above
    ``swl`` (NaN: off).  The ratio is the largest ``|T|·inverse_breaking`` (NaN if one is).  Not ``nogil``
    (fastcheck.py: the live tick would only wait to get the GIL back).
    """
    bits = 0
    ratio = 0.0
    n = tension.size
    for e in range(n):
        r = abs(tension[e]) * inverse_breaking[e]
        if not r <= factor:  # beyond the limit, or NaN
            bits |= SCREEN_IMPLAUSIBLE
        if r > ratio or r != r:
            ratio = r
        if not abs(torque[e]) <= SCREEN_TORQUE_SANE:  # infinite, NaN or absurd
            bits |= SCREEN_IMPLAUSIBLE
    if not math.isfinite(hookload):
        bits |= SCREEN_IMPLAUSIBLE
    for j in range(makeup_limit.size):
        limit = makeup_limit[j]
        for e in range(makeup_first[j], makeup_last[j]):
            if abs(torque[e]) > limit:
                bits |= SCREEN_MAKEUP
                break
    if cablehead > 0 and tension[cablehead - 1] < 0.0:
        bits |= SCREEN_CABLE_COMPRESSION
    if swl == swl:
        for e in range(n):
            if tension[e] > swl:
                bits |= SCREEN_SAFE_WORKING_LOAD
                break
    return bits, ratio


@numba.njit(cache=True, **NO_NRT)
def screen_step(nodes: FloatArray, s: FloatArray, screen_i: IntArray, screen_f: FloatArray, record: FloatArray,
                k: int) -> bool:
    """:func:`screen_loads` on the state after a step into ``record[k]`` (``REC_SCREEN``, ``REC_RATIO``);
    True when the twin must look at this step in Python: a bit set, or the step did not converge."""
    n_e = nodes.shape[1] - 1
    sections = screen_i[SI_SECTIONS]
    bits, ratio = screen_loads(nodes[R_TENSION, :n_e], nodes[R_TORQUE, :n_e], s[S_HOOK],
                               screen_f[SF_LIMIT + sections:SF_LIMIT + sections + n_e], screen_f[SF_FACTOR],
                               screen_i[SI_FIRST:SI_FIRST + sections],
                               screen_i[SI_FIRST + sections:SI_FIRST + 2 * sections],
                               screen_f[SF_LIMIT:SF_LIMIT + sections], screen_i[SI_CABLE], screen_f[SF_SWL])
    record[k, REC_SCREEN] = bits
    record[k, REC_RATIO] = ratio
    return bits != 0 or s[S_CONV] == 0.0


@numba.njit(cache=True, nogil=True, **NO_NRT)
def advance(fast: bool, nodes: FloatArray, slots: FloatArray, extra: FloatArray, pieces: FloatArray,
            index: IntArray, s: FloatArray, w: FloatArray, sp: FloatArray, dt: float, position: FloatArray,
            velocity: FloatArray, rotary: FloatArray, watch_i: IntArray, watch_f: FloatArray,
            screen_i: IntArray, screen_f: FloatArray, record: FloatArray) -> tuple[int, int]:
    """Up to ``position.size`` steps of ``dt`` (the k-th under ``position[k]``, ``velocity[k]``,
    ``rotary[k]``: :func:`payout_target`), in the fast or the exact arithmetic; ``w`` must be the
    weights of this dt after two steps of it (``S_DT1 = S_DT2 = dt``), the same for every step.

    Per step, ``record[k]``: the hook load (with the stub's weight), the bottom force, iterations,
    convergence and, with
    a watch (``watch_i.size > 0``), :func:`watch_loads`; with a screen (``screen_i.size > 0``),
    :func:`screen_step`.  Returns (steps done, why it stopped: ``ADV_DONE``; ``ADV_PYTHON`` after a
    step with events, a geometry refresh due or a split/merge due; ``ADV_SCREEN`` after a step the
    screen flags or that did not converge (checked before ``ADV_PYTHON``'s reasons, which the caller
    then handles too); ``ADV_DIVERGED`` after a non-finite step (counted); ``ADV_PULLED_OUT`` before
    the step that would pull the string out, not counted).
    """
    watching = watch_i.size > 0
    screening = screen_i.size > 0
    for k in range(position.size):
        target = payout_target(nodes, s, sp, dt, position[k], velocity[k])
        if math.isnan(target):
            return k, ADV_PULLED_OUT
        if fast:
            bad = step_fast(nodes, slots, extra, index, s, w, dt, target, rotary[k])
        else:
            bad = step(nodes, pieces, index, s, w, dt, target, rotary[k])
        if bad:
            record[k, REC_ITER] = s[S_ITER]
            record[k, REC_CONV] = 0.0
            return k + 1, ADV_DIVERGED
        topology = stub_after_step(s, sp)
        record[k, REC_HOOK] = s[S_HOOK]
        record[k, REC_BOTTOM] = s[S_BOT_F]
        record[k, REC_ITER] = s[S_ITER]
        record[k, REC_CONV] = s[S_CONV]
        if watching:
            watch_loads(nodes, watch_i, watch_f, record, k)
        if screening and screen_step(nodes, s, screen_i, screen_f, record, k):
            return k + 1, ADV_SCREEN
        if topology or s[S_GEO_DUE] != 0.0 or s[S_NEV] != 0.0:
            return k + 1, ADV_PYTHON
    return position.size, ADV_DONE

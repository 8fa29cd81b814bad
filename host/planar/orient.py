"""Orientation optimisation (Schwartzburg & Pauly §4.1, eq. 2–5) with nlopt's SLSQP and analytic gradients,
and the relaxation loop that drops the worst non-hinge angle constraint until the problem is feasible.

Unknowns: the plane normals n_1…n_N and one auxiliary unit vector s_k per cut set S_k.

    min  Σ ω_i ‖n_i − n'_i‖²                                   (eq. 4)
    s.t. c_angle(e_ij) = (n_i·n_j)² − sin² t_α ≤ 0    for every constrained edge   (eq. 2)
         c_slit(e_ij, s_k) = ‖(n_i × n_j) × s_k‖² = 0  for every e_ij ∈ S_k           (eq. 3)
         ‖n_i‖² = 1,  ‖s_k‖² = 1

Reading choices (written here as the brief asks):
* c_slit is never negative, so "= 0" is posed to SLSQP as the equivalent inequality c_slit ≤ 0
  (up to the solver tolerance).  Dense graphs (an orthogonal grid: every x-slice meets every y- and
  z-slice) have far more slit equations than unknowns, all consistent; SLSQP rejects more equality
  constraints than variables, and the inequality form has the same feasible set.
* An edge whose angle constraint was dropped by the relaxation still keeps
  α_ij ≥ MIN_ANGLE_DEG, so the two planes keep an intersection line (otherwise
  n_i ∥ n_j satisfies c_slit trivially and the slit would vanish).
* `optimise_orientations` tries the forms in FORMS in turn.  The first ones hand the two constraints
  to SLSQP in forms with the same feasible sets whose gradients do not vanish on the boundary: |n_i·n_j| ≤ sin t_α as two inequalities, and
  c_slit = 0 as n_i·s_k = 0 for every piece i touching an edge of S_k (for non-parallel n_i, n_j,
  (n_i × n_j) × s_k = 0 ⇔ s_k ⊥ n_i and s_k ⊥ n_j), each as ± inequalities.  Pieces shared by
  several edges of a set give one condition, not one per edge, which keeps the problem small
  ("perp-eq": as equalities when SLSQP's m_eq ≤ n allows; "linear": as ± inequalities).  With t_α = 0 the squared forms
  make every feasible point a degenerate one (c = 0 and ∇c = 0 together): SLSQP's linearised
  subproblems then become inconsistent and the line search gives up on designs of a few dozen
  pieces (measured: a 12-piece hull fails in the squared form and solves in the linear one).
  The printed squared forms stay available (form="squared"); the relaxation loop ranks edges by
  c_angle of eq. 2 in both.
* Speed: `optimise_orientations` first tries the "reduced" form (solve_normals_reduced): 2 unknowns per
  normal in a tangent chart (no norm equalities) and s_k eliminated as n_a × n_b of one edge of S_k, so
  SLSQP's dense subproblems shrink from 3N + 3M unknowns to 2N (60-piece hull: 348 → 120 unknowns,
  8.6 s → 0.3–0.4 s).  Same feasible set, same objective, same relaxation loop; the 3-vector forms below
  are the fallback when it fails (e.g. a t_α = 0 crate, whose angle constraints are linearly dependent).
* Feasibility after a solve is judged on angles, not on raw constraint values: every constrained
  edge within ANGLE_TOL_DEG of π/2 − t_α and every cut-set edge within SLIT_TOL_DEG of s_k.
"""
import time

import nlopt
import numpy as np

from host.planar.graph import hinge_edges

MIN_ANGLE_DEG = 10.0
ANGLE_TOL_DEG = 0.01
SLIT_TOL_DEG = 0.01
# Solver tolerance on c_angle and c_slit: both are squares of sines, so 1e-9 is an angle error of
# about 0.002°, well inside the feasibility tolerances above; SLSQP converges linearly on squared
# constraints, so a tighter value only costs iterations.
CTOL = 1e-9
LTOL = 1e-6  # the same for the linear forms (a sine of about 0.00006°)


def _unpack(x, N, M):
    return x[:3 * N].reshape(N, 3), x[3 * N:].reshape(M, 3)


def c_angle(n_i, n_j, t_alpha):
    return float(np.dot(n_i, n_j)) ** 2 - np.sin(t_alpha) ** 2


def _track(last, x, f, feasible):
    """Keep the last iterate; at a feasible one whose objective no longer improves, stop SLSQP
    (nlopt.ForcedStop; the caller returns last["x"])."""
    if feasible:
        if last["f"] is not None and abs(last["f"] - f) <= 1e-7 * max(f, 1e-12):
            last["x"] = np.array(x)
            raise nlopt.ForcedStop
        last["f"] = f
    last["x"] = np.array(x)


def solve_normals(n0, weights, edges, angle_edges, sets, t_alpha, x_start=None, maxeval=400, fixed=None,
                  form="linear"):
    """One SLSQP solve of eq. 5.  Returns (normals, s vectors, nlopt result code)."""
    if form == "reduced":
        return solve_normals_reduced(n0, weights, edges, angle_edges, sets, t_alpha, maxeval=maxeval, fixed=fixed)
    N, M = len(n0), len(sets)
    n0 = np.asarray(n0, float)
    w = np.asarray(weights, float)
    slit_rows = [(e[0], e[1], k) for k, S in enumerate(sets) for e in S]
    A = np.array([[e[0], e[1]] for e in angle_edges], int).reshape(-1, 2)
    loose = [e for e in edges if e not in set(angle_edges)]
    L = np.array([[e[0], e[1]] for e in loose], int).reshape(-1, 2)
    S = np.array(slit_rows, int).reshape(-1, 3)
    s2 = np.sin(t_alpha) ** 2
    c2min = np.cos(np.radians(MIN_ANGLE_DEG)) ** 2

    last = {"x": None, "f": None}
    sin_ok = np.sin(np.radians(ANGLE_TOL_DEG)) / 4
    cos_need = np.sin(t_alpha)

    def feasible_enough(n, s):
        """All constraints well inside the feasibility tolerances (a quarter of them)."""
        ok = np.abs(np.linalg.norm(n, axis=1) - 1).max() < 1e-7 if N else True
        if M:
            ok = ok and np.abs(np.linalg.norm(s, axis=1) - 1).max() < 1e-7
        if ok and len(A):
            dots = np.abs((n[A[:, 0]] * n[A[:, 1]]).sum(axis=1))
            ok = dots.max() <= cos_need + sin_ok
        if ok and len(P):
            ok = np.abs((n[P[:, 0]] * s[P[:, 1]]).sum(axis=1)).max() <= sin_ok
        if ok and len(L):
            ok = ((n[L[:, 0]] * n[L[:, 1]]).sum(axis=1) ** 2).max() <= c2min
        return ok

    def objective(x, grad):
        n, s = _unpack(x, N, M)
        r = n - n0
        if grad.size:
            grad[:] = 0
            grad[:3 * N] = (2 * w[:, None] * r).ravel()
        f = float((w * (r * r).sum(axis=1)).sum())
        # SLSQP's own tests (ftol, xtol) are met only long after the point is feasible to well within the
        # tolerances the caller checks; stop as soon as a feasible point no longer improves
        _track(last, x, f, form != "squared" and feasible_enough(n, s))
        return f

    def dot_squared_le(pairs, bound):
        """The constraint (n_i·n_j)² − bound ≤ 0 over `pairs`, with its gradient (eq. 2 when bound = sin² t_α)."""
        def c(result, x, grad):
            n, _ = _unpack(x, N, M)
            dots = (n[pairs[:, 0]] * n[pairs[:, 1]]).sum(axis=1)
            result[:] = dots ** 2 - bound
            if grad.size:
                grad[:] = 0
                rows = np.arange(len(pairs))
                for k in range(3):
                    grad[rows, 3 * pairs[:, 0] + k] = 2 * dots * n[pairs[:, 1], k]
                    grad[rows, 3 * pairs[:, 1] + k] = 2 * dots * n[pairs[:, 0], k]
        return c

    angle_c = dot_squared_le(A, s2)
    loose_c = dot_squared_le(L, c2min)

    def slit_c(result, x, grad):
        n, s = _unpack(x, N, M)
        ni, nj, sk = n[S[:, 0]], n[S[:, 1]], s[S[:, 2]]
        a = np.cross(ni, nj)
        r = np.cross(a, sk)
        result[:] = (r * r).sum(axis=1)
        if grad.size:
            grad[:] = 0
            sr = np.cross(sk, r)
            g_i = 2 * np.cross(nj, sr)
            g_j = 2 * np.cross(sr, ni)
            g_s = 2 * np.cross(r, a)
            rows = np.arange(len(S))
            for k in range(3):
                grad[rows, 3 * S[:, 0] + k] += g_i[:, k]
                grad[rows, 3 * S[:, 1] + k] += g_j[:, k]
                grad[rows, 3 * N + 3 * S[:, 2] + k] += g_s[:, k]

    def angle_lin(result, x, grad):
        # |n_i·n_j| ≤ sin t_α as two inequalities (the same feasible set as eq. 2)
        n, _ = _unpack(x, N, M)
        dots = (n[A[:, 0]] * n[A[:, 1]]).sum(axis=1)
        st = np.sin(t_alpha)
        result[:] = np.concatenate([dots - st, -dots - st])
        if grad.size:
            grad[:] = 0
            rows = np.arange(len(A))
            for sgn, off in ((1, 0), (-1, len(A))):
                for k in range(3):
                    grad[off + rows, 3 * A[:, 0] + k] = sgn * n[A[:, 1], k]
                    grad[off + rows, 3 * A[:, 1] + k] = sgn * n[A[:, 0], k]

    # pieces touching each cut set: (n_i × n_j) × s_k = 0 ⇔ n_i·s_k = 0 and n_j·s_k = 0 (n_i ∦ n_j)
    P = np.array(sorted({(v, k) for (i, j, k) in slit_rows for v in (i, j)}), int).reshape(-1, 2)

    def slit_perp(result, x, grad):
        n, s = _unpack(x, N, M)
        dots = (n[P[:, 0]] * s[P[:, 1]]).sum(axis=1)
        result[:] = np.concatenate([dots, -dots])
        if grad.size:
            grad[:] = 0
            rows = np.arange(len(P))
            for sgn, off in ((1, 0), (-1, len(P))):
                for k in range(3):
                    grad[off + rows, 3 * P[:, 0] + k] = sgn * s[P[:, 1], k]
                    grad[off + rows, 3 * N + 3 * P[:, 1] + k] = sgn * n[P[:, 0], k]

    def slit_perp_eq(result, x, grad):
        n, s = _unpack(x, N, M)
        result[:] = (n[P[:, 0]] * s[P[:, 1]]).sum(axis=1)
        if grad.size:
            grad[:] = 0
            rows = np.arange(len(P))
            for k in range(3):
                grad[rows, 3 * P[:, 0] + k] = s[P[:, 1], k]
                grad[rows, 3 * N + 3 * P[:, 1] + k] = n[P[:, 0], k]

    def norm_c(result, x, grad):
        v = x.reshape(N + M, 3)
        result[:] = (v * v).sum(axis=1) - 1
        if grad.size:
            grad[:] = 0
            rows = np.arange(N + M)
            for k in range(3):
                grad[rows, 3 * rows + k] = 2 * v[:, k]

    if x_start is None:
        s0 = [_principal([np.cross(n0[i], n0[j]) for i, j in Sk]) for Sk in sets]
        x_start = np.concatenate([n0.ravel(), np.asarray(s0, float).ravel()])
    opt = nlopt.opt(nlopt.LD_SLSQP, len(x_start))
    if fixed is not None and any(fixed):
        lb, ub = np.full(len(x_start), -2.0), np.full(len(x_start), 2.0)
        # a fixed piece ("fixed": true in the design) keeps its normal exactly: bounds lb = ub = n'_i
        for i in np.flatnonzero(fixed):
            ni = n0[i] / np.linalg.norm(n0[i])
            lb[3 * i:3 * i + 3] = ni - 1e-12
            ub[3 * i:3 * i + 3] = ni + 1e-12
            x_start[3 * i:3 * i + 3] = ni
        opt.set_lower_bounds(lb)
        opt.set_upper_bounds(ub)
    opt.set_min_objective(objective)
    if form == "perp-eq" and len(P) + N + M > len(x_start):
        return np.asarray(n0, float), np.zeros((M, 3)), nlopt.INVALID_ARGS  # SLSQP needs m_eq ≤ n
    if form == "squared":
        if len(A):
            opt.add_inequality_mconstraint(angle_c, [CTOL] * len(A))
        if len(S):
            opt.add_inequality_mconstraint(slit_c, [CTOL] * len(S))
    else:
        if len(A):
            opt.add_inequality_mconstraint(angle_lin, [LTOL] * (2 * len(A)))
        if len(P) and form == "perp-eq":
            # as equalities when there are enough unknowns (SLSQP needs m_eq ≤ n): better conditioned
            opt.add_equality_mconstraint(slit_perp_eq, [LTOL] * len(P))
        elif len(P):
            opt.add_inequality_mconstraint(slit_perp, [LTOL] * (2 * len(P)))
    if len(L):
        opt.add_inequality_mconstraint(loose_c, [CTOL] * len(L))
    opt.add_equality_mconstraint(norm_c, [1e-10] * (N + M))
    opt.set_ftol_rel(1e-10)
    opt.set_xtol_rel(1e-8)
    opt.set_maxeval(maxeval)
    try:
        x = opt.optimize(np.asarray(x_start, float))
        code = opt.last_optimize_result()
    except nlopt.ForcedStop:
        x, code = last["x"], nlopt.FORCED_STOP
    except nlopt.RoundoffLimited:
        # SLSQP's line search gave up: keep the last point it evaluated (it is judged by the caller)
        x, code = (last["x"] if last["x"] is not None else x_start), nlopt.ROUNDOFF_LIMITED
    except Exception:  # nlopt raises its own runtime_error (not a RuntimeError) on internal failures
        x, code = np.asarray(x_start, float), nlopt.FAILURE
    n, s = _unpack(np.asarray(x, float), N, M)
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    s = s / np.maximum(np.linalg.norm(s, axis=1, keepdims=True), 1e-300)
    return n, s, code


def _tangent_bases(n0):
    """Two orthonormal tangent vectors per unit normal (3×2 per row): the chart of the 2-variable form."""
    T = np.zeros((len(n0), 3, 2))
    for i, n in enumerate(n0):
        a = np.eye(3)[int(np.argmin(np.abs(n)))]
        t1 = np.cross(n, a)
        t1 /= np.linalg.norm(t1)
        T[i, :, 0], T[i, :, 1] = t1, np.cross(n, t1)
    return T


def solve_normals_reduced(n0, weights, edges, angle_edges, sets, t_alpha, maxeval=400, fixed=None):
    """One SLSQP solve of eq. 5 in the reduced form ("reduced" in FORMS): the same feasible set with
    about a third of the unknowns and no equality for the unit norms.

    * Each free normal has 2 unknowns u_i in the tangent plane at its input normal n'_i:
      n_i = (n'_i + T_i u_i) / ‖n'_i + T_i u_i‖ (a gnomonic chart; it covers every normal within 90° of
      n'_i, far more than the few degrees eq. 4 lets a normal move).  ‖n_i‖ = 1 holds by construction,
      so the N norm equalities disappear.  A fixed piece has no unknowns at all.
    * The auxiliary s_k is eliminated: for an edge (a, b) of S_k with n_a ∦ n_b (kept apart by the angle
      or the MIN_ANGLE_DEG constraint), (n_i × n_j) × s_k = 0 for all e_ij ∈ S_k ⇔ s_k ∥ n_a × n_b and
      every other piece v touching S_k has n_v·(n_a × n_b) = 0.  A set with one edge then carries no
      constraint; a set over p pieces carries p − 2 equalities instead of p + 1 and 3 unknowns.
    Returns (normals, s vectors, nlopt result code) like solve_normals."""
    N, M = len(n0), len(sets)
    n0 = np.asarray(n0, float)
    n0 = n0 / np.linalg.norm(n0, axis=1, keepdims=True)
    w = np.asarray(weights, float)
    free = np.array([not (fixed is not None and fixed[i]) for i in range(N)], bool)
    col = np.full(N, -1)
    col[free] = 2 * np.arange(int(free.sum()))
    T = _tangent_bases(n0)
    A = np.array([[e[0], e[1]] for e in angle_edges], int).reshape(-1, 2)
    aset = set(angle_edges)
    L = np.array([[e[0], e[1]] for e in edges if e not in aset], int).reshape(-1, 2)
    base = [tuple(Sk[0]) for Sk in sets]
    # rows of the slit equalities: (v, a, b) with n_v·(n_a × n_b) = 0
    R = np.array([(v, a, b) for (a, b), Sk in zip(base, sets)
                  for v in sorted({p for e in Sk for p in e} - {a, b})], int).reshape(-1, 3)
    nvar = 2 * int(free.sum())
    c2min = np.cos(np.radians(MIN_ANGLE_DEG)) ** 2
    st = np.sin(t_alpha)
    # stop early only once every constraint holds to well inside is_tight's 1e-6 rad (graph.py), so an edge at
    # π/2 − t_α is still classed tight afterwards
    sin_ok = 1e-7

    def normals(x):
        v = n0.copy()
        v[free] += np.einsum("ikl,il->ik", T[free], x.reshape(-1, 2))
        r = np.linalg.norm(v, axis=1)
        n = v / r[:, None]
        # dn_i/du_i = (I − n nᵀ) T_i / ‖v_i‖
        J = (T - n[:, :, None] * np.einsum("ik,ikl->il", n, T)[:, None, :]) / r[:, None, None]
        return n, J

    def scatter(grad, rows, piece, g3, J, sign=1.0):
        """grad[row, cols of piece] += sign · g3 · J_piece (chain rule through the chart)."""
        f = free[piece]
        g2 = np.einsum("rk,rkl->rl", g3[f], J[piece[f]])
        c = col[piece[f]]
        grad[rows[f], c] += sign * g2[:, 0]
        grad[rows[f], c + 1] += sign * g2[:, 1]

    last = {"x": None, "f": None}

    def feasible_enough(n):
        ok = True
        if len(A):
            ok = np.abs((n[A[:, 0]] * n[A[:, 1]]).sum(axis=1)).max() <= st + sin_ok
        if ok and len(R):
            ok = np.abs(np.einsum("rk,rk->r", n[R[:, 0]], np.cross(n[R[:, 1]], n[R[:, 2]]))).max() <= sin_ok
        if ok and len(L):
            ok = ((n[L[:, 0]] * n[L[:, 1]]).sum(axis=1) ** 2).max() <= c2min
        return ok

    def objective(x, grad):
        n, J = normals(x)
        r = n - n0
        f = float((w * (r * r).sum(axis=1)).sum())
        if grad.size:
            g3 = 2 * w[:, None] * r
            grad[:] = np.einsum("ik,ikl->il", g3, J)[free].ravel()
        # stop as soon as a feasible point no longer improves (SLSQP's own ftol/xtol tests come much later)
        _track(last, x, f, feasible_enough(n))
        return f

    def angle_lin(result, x, grad):
        # |n_i·n_j| ≤ sin t_α as two inequalities (the same feasible set as eq. 2)
        n, J = normals(x)
        dots = (n[A[:, 0]] * n[A[:, 1]]).sum(axis=1)
        result[:] = np.concatenate([dots - st, -dots - st])
        if grad.size:
            grad[:] = 0
            rows = np.arange(len(A))
            for sgn, off in ((1.0, 0), (-1.0, len(A))):
                scatter(grad, off + rows, A[:, 0], n[A[:, 1]], J, sgn)
                scatter(grad, off + rows, A[:, 1], n[A[:, 0]], J, sgn)

    def loose_c(result, x, grad):
        # (n_i·n_j)² ≤ cos² MIN_ANGLE_DEG for edges whose angle constraint was dropped
        n, J = normals(x)
        dots = (n[L[:, 0]] * n[L[:, 1]]).sum(axis=1)
        result[:] = dots ** 2 - c2min
        if grad.size:
            grad[:] = 0
            rows = np.arange(len(L))
            scatter(grad, rows, L[:, 0], 2 * dots[:, None] * n[L[:, 1]], J)
            scatter(grad, rows, L[:, 1], 2 * dots[:, None] * n[L[:, 0]], J)

    def slit_eq(result, x, grad):
        n, J = normals(x)
        nv, na, nb = n[R[:, 0]], n[R[:, 1]], n[R[:, 2]]
        result[:] = np.einsum("rk,rk->r", nv, np.cross(na, nb))
        if grad.size:
            grad[:] = 0
            rows = np.arange(len(R))
            scatter(grad, rows, R[:, 0], np.cross(na, nb), J)
            scatter(grad, rows, R[:, 1], np.cross(nb, nv), J)
            scatter(grad, rows, R[:, 2], np.cross(nv, na), J)

    def s_vectors(n):
        s = np.array([np.cross(n[a], n[b]) for a, b in base]).reshape(-1, 3)
        return s / np.maximum(np.linalg.norm(s, axis=1, keepdims=True), 1e-300)

    if nvar == 0:
        return n0, s_vectors(n0), nlopt.SUCCESS
    if len(R) > nvar:
        return n0, s_vectors(n0), nlopt.INVALID_ARGS  # SLSQP needs m_eq ≤ n
    opt = nlopt.opt(nlopt.LD_SLSQP, nvar)
    opt.set_min_objective(objective)
    if len(A):
        opt.add_inequality_mconstraint(angle_lin, [LTOL] * (2 * len(A)))
    if len(L):
        opt.add_inequality_mconstraint(loose_c, [CTOL] * len(L))
    if len(R):
        opt.add_equality_mconstraint(slit_eq, [LTOL] * len(R))
    # the chart is valid within 90° of n'_i; ±1 (45°) is far beyond any change eq. 4 accepts
    opt.set_lower_bounds(np.full(nvar, -1.0))
    opt.set_upper_bounds(np.full(nvar, 1.0))
    opt.set_ftol_rel(1e-10)
    opt.set_xtol_rel(1e-8)
    opt.set_maxeval(maxeval)
    x0 = np.zeros(nvar)
    try:
        x = opt.optimize(x0)
        code = opt.last_optimize_result()
    except (nlopt.ForcedStop, nlopt.RoundoffLimited) as stop:
        # a forced stop (feasible, no longer improving) or SLSQP's line search gave up: keep the last point
        # evaluated (it is judged by the caller)
        x = last["x"] if last["x"] is not None else x0
        code = nlopt.FORCED_STOP if isinstance(stop, nlopt.ForcedStop) else nlopt.ROUNDOFF_LIMITED
    except Exception:  # nlopt raises its own runtime_error (not a RuntimeError) on internal failures
        x, code = x0, nlopt.FAILURE
    n, _ = normals(np.asarray(x, float))
    return n, s_vectors(n), code


def _principal(vectors):
    V = np.asarray(vectors, float).reshape(-1, 3)
    V = V / np.maximum(np.linalg.norm(V, axis=1, keepdims=True), 1e-300)
    w, vecs = np.linalg.eigh(V.T @ V)
    return vecs[:, -1]


def violations(normals, edges, angle_edges, sets, s, t_alpha):
    """Worst angle shortfall (deg, over constrained edges) and worst slit misalignment (deg, over cut sets)."""
    worst_angle = 0.0
    for i, j in angle_edges:
        alpha = np.degrees(np.arccos(min(1.0, abs(float(normals[i] @ normals[j])))))
        worst_angle = max(worst_angle, (90 - np.degrees(t_alpha)) - alpha)
    worst_slit = 0.0
    for k, S in enumerate(sets):
        for i, j in S:
            d = np.cross(normals[i], normals[j])
            nd = np.linalg.norm(d)
            if nd < 1e-9:
                worst_slit = max(worst_slit, 90.0)
                continue
            worst_slit = max(worst_slit, np.degrees(np.arcsin(min(1.0, np.linalg.norm(np.cross(d / nd, s[k]))))))
    return worst_angle, worst_slit


# Forms tried in turn for one set of constraints, until one gives a feasible point: the reduced form
# (2 unknowns per normal, s_k eliminated; see solve_normals_reduced), the slit condition as
# equalities n_i·s_k = 0 (when SLSQP's m_eq ≤ n allows), as ± inequalities, the same from a slightly
# turned start (an exactly symmetric input is a stationary point), and the printed squared forms.
FORMS = [("reduced", False), ("perp-eq", False), ("linear", False), ("linear", True), ("squared", True)]


def jittered_start(n0, sets, seed, scale=1e-3):
    """A start point near the input normals, turned by ~scale rad at random (seeded): an input that is
    exactly symmetric (say three mutually orthogonal planes) is a stationary point of the squared
    constraints, where SLSQP's first step goes nowhere."""
    rng = np.random.default_rng(seed)
    n = np.asarray(n0, float) + scale * rng.normal(size=np.shape(n0))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    s0 = [_principal([np.cross(n[i], n[j]) for i, j in Sk]) for Sk in sets]
    return np.concatenate([n.ravel(), np.asarray(s0, float).reshape(-1)])


def optimise_orientations(nodes, edges, n0, weights, sets, t_alpha, fixed=None, seed=0):
    """Eq. 5 with the relaxation loop of §4.1 ("Rigidity").

    First every edge carries its angle constraint (strong rigidity).  While the solve is infeasible,
    the non-hinge edge with the highest c_angle at the last solution loses its angle constraint and
    the problem is solved again from the input normals.  Hinge edges always keep theirs (local
    rigidity).  Returns a dict with normals, s, the edges whose angle constraint was dropped, the
    worst violations after, the number of solves and the seconds spent."""
    t0 = time.perf_counter()
    hinges = hinge_edges(nodes, edges)
    angle_edges = list(edges)
    dropped = []
    solves = 0
    full_solves = 0  # solves in the 3-vector forms: the jitter seed counts these only (the reduced form came later)
    while True:
        best = None
        for form, jitter in FORMS:
            x0 = jittered_start(n0, sets, seed + full_solves) if jitter else None
            n, s, code = solve_normals(n0, weights, edges, angle_edges, sets, t_alpha, fixed=fixed, form=form,
                                       x_start=x0)
            if code == nlopt.INVALID_ARGS:
                continue
            solves += 1
            full_solves += form != "reduced"
            wa, ws = violations(n, edges, angle_edges, sets, s, t_alpha)
            if best is None or max(wa, ws) < max(best[2], best[3]):
                best = (n, s, wa, ws)
            if wa <= ANGLE_TOL_DEG and ws <= SLIT_TOL_DEG:
                break
        n, s, wa, ws = best
        if wa <= ANGLE_TOL_DEG and ws <= SLIT_TOL_DEG:
            break
        candidates = [e for e in angle_edges if e not in hinges]
        if not candidates:
            break
        worst = max(candidates, key=lambda e: (c_angle(n[e[0]], n[e[1]], t_alpha), e))
        angle_edges.remove(worst)
        dropped.append(worst)
    return {"normals": n, "s": s, "dropped": dropped, "angle_edges": angle_edges, "worst_angle_deg": wa,
            "worst_slit_deg": ws, "solves": solves, "seconds": time.perf_counter() - t0,
            "feasible": wa <= ANGLE_TOL_DEG and ws <= SLIT_TOL_DEG,
            "max_normal_change_deg": float(np.degrees(np.max(np.arccos(np.clip((n * np.asarray(n0)).sum(axis=1), -1, 1))))) if len(n) else 0.0}

"""The geometry problems: eq. 1 (evaluation), eq. 3 (orientation MIP), eq. 4–5 (partial solutions), §7 (refinement).

All work in units of the low-resolution segment length (targets have length ≈ 1), so
λ = 0.01 weighs the squared edge error against the max angular error the same way for
any drawing size (the paper gives λ without units; this is the reading that makes it
scale-free).

A *term* is one dissection edge vector b = s·R(C·angles)·M_x^mir·E[j]: the edge row j
of the global E array, sign s (-1 under a reversal), mirror flag and a row of the
coefficient matrix C over the angle variables (pieces' θ, then the free θ̂ of
constraints not yet placed, eq. 4's G̃).  Objective terms carry their target t;
closure terms carry their piece.
"""
import contextlib
import math
import os
import sys

import nlopt
import numpy as np
from scipy.optimize import Bounds, LinearConstraint, linprog, milp

LAMBDA = 0.01


@contextlib.contextmanager
def _stdout_silenced():
    """HiGHS (inside scipy's milp) prints some MIP diagnostics straight to file descriptor 1
    whatever its output options say ("HighsMipSolverData::transformNewIntegerFeasibleSolution
    tmpSolver.run();"); kerf's stdout carries its own result lines, so fd 1 points at
    /dev/null for the call.  The search processes are single-threaded."""
    sys.stdout.flush()
    saved = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(null)
        os.close(saved)


def form_rows(form, off, L):
    """Rows (E row index, sign) of G = N(R(.)M^mir E) for the L edges in order."""
    rev = form[0]
    if rev:
        return [(off + L - 1 - i, -1.0) for i in range(L)]
    return [(off + i, 1.0) for i in range(L)]


def build_terms(problem, node, edges=None, scale=1, partial=True, weights=None):
    """Objective and closure terms of a (partial) node, at resolution `scale` × the search's.

    edges: per-shape target edge arrays at that resolution (default: the problem's).
    Returns a dict of arrays describing the optimisation problem."""
    edges = problem["edges"] if edges is None else edges
    n_theta = problem["n_theta"]
    cons = problem["constraints"]
    ivs = problem["intervals"]
    offs, off = [], 0
    for con in cons:
        offs.append(off)
        off += con["len"] * scale
    nE = off
    placed = {problem["order"][d] for d in range(node["depth"])}
    # eq. 4's G̃: every member of an unplaced group but its root gets a free angle θ̂
    free = [(c, m) for c in range(len(cons)) if c not in placed for m in cons[c]["members"][1:]] if partial else []
    ang_of_free = {m: n_theta + i for i, (_, m) in enumerate(free)}
    unplaced = {c for c, _ in free}
    n_ang = n_theta + len(free)
    ext = {}  # (alpha, interval) -> form
    for bi in range(len(node["betas"])):
        for alpha, cn in enumerate(node["conn"][bi]):
            if cn is not None and cn[0] == "e":
                ext[(alpha, cn[1])] = node["form"][bi][alpha]
    rows, signs, mirs, coefs, targets, wts, alphas = [], [], [], [], [], [], []
    for iv_id, iv in enumerate(ivs):
        alpha, c = iv["shape"], iv["constraint"]
        L = iv["len"] * scale
        if c in placed:
            form = ext[(alpha, iv_id)]
            coef = list(form[2]) + [0] * (n_ang - n_theta)
        elif c in unplaced:
            coef = [0] * n_ang
            if iv_id == cons[c]["I"]:
                form = (False, False, ())
            elif iv["either"]:
                continue  # its form is open until placed: no term (a relaxation, still a lower bound)
            else:  # N_m(R(θ̂) M^mir E): the member's flags (two shapes: -Rev on the same shape)
                form = (iv["rev"], iv["mir"], ())
                coef[ang_of_free[iv_id]] = 1
        else:
            continue
        n_a = len(edges[alpha])
        for i, (j, s) in enumerate(form_rows(form, offs[c], L)):
            rows.append(j)
            signs.append(s)
            mirs.append(form[1])
            coefs.append(coef)
            targets.append(edges[alpha][(iv["start"] * scale + i) % n_a])
            alphas.append(alpha)
            wts.append(1.0 if weights is None else weights[alpha][(iv["start"] * scale + i) % n_a])
    crow, csign, cmir, ccoef, cpiece = [], [], [], [], []
    for k, plist in enumerate(node["pieces"]):
        for bi in plist:
            c = node["betas"][bi][0]
            form = node["form"][bi][0]
            for j, s in form_rows(form, offs[c], cons[c]["len"] * scale):
                crow.append(j)
                csign.append(s)
                cmir.append(form[1])
                ccoef.append(list(form[2]) + [0] * (n_ang - n_theta))
                cpiece.append(k)
    gaps = []
    if partial and node["depth"] < problem["M"]:
        for k, plist in enumerate(node["pieces"]):
            gaps.extend([k] * len(plist))
    return {"nE": nE, "n_ang": n_ang, "offs": offs, "scale": scale,
            "row": np.array(rows, int), "sign": np.array(signs), "mir": np.array(mirs, bool),
            "C": np.array(coefs, float).reshape(len(rows), n_ang), "target": np.array(targets, float).reshape(-1, 2),
            "w": np.array(wts), "alpha": np.array(alphas, int),
            "crow": np.array(crow, int), "csign": np.array(csign), "cmir": np.array(cmir, bool),
            "cC": np.array(ccoef, float).reshape(len(crow), n_ang), "cpiece": np.array(cpiece, int),
            "pieces": [k for k in range(len(node["pieces"]))], "gaps": np.array(gaps, int),
            "free_angles": free}


def _apply(E, ang, row, sign, mir, C):
    """b = s·R(φ)·M^mir·E[row] for all terms; also returns φ and the pre-rotation vectors."""
    v = E[row].copy()
    v[mir, 0] *= -1
    phi = C @ ang if C.shape[1] else np.zeros(len(row))
    c, s = np.cos(phi), np.sin(phi)
    b = np.column_stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]]) * sign[:, None]
    return b, phi


def _back_E(g_b, phi, sign, mir):
    """Pull a gradient w.r.t. b back to E rows: (s R M)^T g."""
    c, s = np.cos(phi), np.sin(phi)
    gx = c * g_b[:, 0] + s * g_b[:, 1]
    gy = -s * g_b[:, 0] + c * g_b[:, 1]
    g = np.column_stack([gx, gy]) * sign[:, None]
    g[mir, 0] *= -1
    return g


def _layout(T):
    nE, n_ang, ng = T["nE"], T["n_ang"], len(T["gaps"])
    iE = 0
    iA = 2 * nE
    iG = iA + n_ang
    it = iG + 2 * ng
    return iE, iA, iG, it, it + 1


def _unpack(x, T):
    iE, iA, iG, it, n = _layout(T)
    return x[:iA].reshape(-1, 2), x[iA:iG], x[iG:it].reshape(-1, 2), x[it]


def solve_geometry(T, x0=None, mode="max", S_left=0, L_max=None, max_eval=400, tol=1e-7, stop_below=None,
                   max_time=None):
    """Solve eq. 1 (mode 'max', complete), eq. 1 with 4–5 (mode 'max' with gaps), or §7 (mode 'lsq').

    The max angular error is the epigraph variable t with constraints ±angle(b_i, t_i) ≤ t;
    each piece's edges (plus its potential intervals p̂) sum to zero; Σ|p̂| ≤ (S−S')·L_max.
    Analytic gradients throughout; nlopt SLSQP.  `stop_below`: stop as soon as the objective
    (≥ t) is below this value — enough for a pruning test, which only asks whether the
    bound is below the threshold.  `max_time`: seconds (None or inf: no limit), after which nlopt stops where it is.  Returns
    (objective, max angle, x)."""
    iE, iA, iG, it, n = _layout(T)
    row, sign, mir, C, tgt, w = T["row"], T["sign"], T["mir"], T["C"], T["target"], T["w"]
    nt = len(row)
    pieces = sorted(set(T["cpiece"].tolist()))
    pidx = {k: i for i, k in enumerate(pieces)}
    cp = np.array([pidx[k] for k in T["cpiece"]], int)
    gp = np.array([pidx.get(k, -1) for k in T["gaps"]], int)
    nP = len(pieces)
    J = np.array([[0.0, -1.0], [1.0, 0.0]])
    if x0 is None:
        x0 = initial_x(T)
    x0 = np.asarray(x0, float).copy()
    # t starts feasible but within its bounds [0, π] (nlopt refuses a start outside them)
    x0[it] = min(math.pi, max(x0[it], float(np.max(np.abs(angles_of(T, x0)))) + 1e-6)) if nt else 0.0

    last = {"x": x0}

    def objective(x, grad):
        last["x"] = np.array(x)
        E, ang, G, t = _unpack(x, T)
        b, phi = _apply(E, ang, row, sign, mir, C)
        d = b - tgt
        lam = LAMBDA if mode == "max" else 1.0
        f = lam * float((w * (d * d).sum(1)).sum()) + (t if mode == "max" else 0.0)
        if grad.size:
            grad[:] = 0
            gb = 2 * lam * w[:, None] * d
            gE = np.zeros((T["nE"], 2))
            np.add.at(gE, row, _back_E(gb, phi, sign, mir))
            grad[:iA] = gE.ravel()
            dphi = (gb * (b @ J.T)).sum(1)
            grad[iA:iG] = C.T @ dphi
            grad[it] = 1.0 if mode == "max" else 0.0
        return f

    def angle_cons(result, x, grad):
        E, ang, G, t = _unpack(x, T)
        b, phi = _apply(E, ang, row, sign, mir, C)
        cr = b[:, 0] * tgt[:, 1] - b[:, 1] * tgt[:, 0]
        dt = (b * tgt).sum(1)
        a = np.arctan2(cr, dt)
        result[:nt] = a - t
        result[nt:] = -a - t
        if grad.size:
            grad[:] = 0
            nb2 = np.maximum((b * b).sum(1), 1e-12)
            dadb = np.column_stack([b[:, 1], -b[:, 0]]) / nb2[:, None]
            gE = _back_E(dadb, phi, sign, mir)
            ii = np.arange(nt)
            grad[ii, 2 * row] = gE[:, 0]
            grad[ii, 2 * row + 1] = gE[:, 1]
            grad[nt + ii, 2 * row] = -gE[:, 0]
            grad[nt + ii, 2 * row + 1] = -gE[:, 1]
            grad[:nt, iA:iG] = -C
            grad[nt:, iA:iG] = C
            grad[:, it] = -1.0

    def closure(result, x, grad):
        E, ang, G, t = _unpack(x, T)
        b, phi = _apply(E, ang, T["crow"], T["csign"], T["cmir"], T["cC"])
        s = np.zeros((nP, 2))
        np.add.at(s, cp, b)
        if len(gp):
            np.add.at(s, gp, G)
        result[:] = s.ravel()
        if grad.size:
            grad[:] = 0
            cs, sn = np.cos(phi), np.sin(phi)
            jb = b @ J.T
            sg = T["csign"]
            mx = np.where(T["cmir"], -1.0, 1.0)
            r = T["crow"]
            # d b / d E[r] = s R(φ) diag(mx, 1)
            np.add.at(grad, (2 * cp, 2 * r), sg * cs * mx)
            np.add.at(grad, (2 * cp, 2 * r + 1), -sg * sn)
            np.add.at(grad, (2 * cp + 1, 2 * r), sg * sn * mx)
            np.add.at(grad, (2 * cp + 1, 2 * r + 1), sg * cs)
            gx = np.zeros((nP, T["cC"].shape[1]))
            gy = np.zeros((nP, T["cC"].shape[1]))
            np.add.at(gx, cp, jb[:, :1] * T["cC"])
            np.add.at(gy, cp, jb[:, 1:] * T["cC"])
            grad[0::2, iA:iG] += gx
            grad[1::2, iA:iG] += gy
            gi = np.arange(len(gp))
            np.add.at(grad, (2 * gp, iG + 2 * gi), 1.0)
            np.add.at(grad, (2 * gp + 1, iG + 2 * gi + 1), 1.0)

    def length_bound(x, grad):
        E, ang, G, t = _unpack(x, T)
        nrm = np.sqrt((G * G).sum(1) + 1e-10)
        if grad.size:
            grad[:] = 0
            grad[iG:it] = (G / nrm[:, None]).ravel()
        return float(nrm.sum() - S_left * L_max)

    opt = nlopt.opt(nlopt.LD_SLSQP, n)
    opt.set_min_objective(objective)
    if mode == "max" and nt:
        opt.add_inequality_mconstraint(angle_cons, [1e-9] * (2 * nt))
    if nP:
        opt.add_equality_mconstraint(closure, [1e-8] * (2 * nP))
    if len(gp) and L_max is not None:
        opt.add_inequality_constraint(length_bound, 1e-8)
    lb = np.full(n, -np.inf)
    ub = np.full(n, np.inf)
    lb[it], ub[it] = 0.0, math.pi
    opt.set_lower_bounds(lb)
    opt.set_upper_bounds(ub)
    opt.set_ftol_rel(tol)
    opt.set_xtol_rel(tol)
    opt.set_maxeval(max_eval)
    if stop_below is not None:
        opt.set_stopval(stop_below)
    if max_time is not None and math.isfinite(max_time):
        opt.set_maxtime(max(max_time, 1e-3))
    try:
        x = opt.optimize(x0)
    except (nlopt.RoundoffLimited, ValueError, RuntimeError):
        x = last["x"]  # SLSQP stopped on round-off: keep the last iterate it evaluated
    err = float(np.max(np.abs(angles_of(T, x)))) if nt else 0.0
    return float(objective(x, np.zeros(0))), err, x


def angles_of(T, x):
    E, ang, G, t = _unpack(x, T)
    b, _ = _apply(E, ang, T["row"], T["sign"], T["mir"], T["C"])
    cr = b[:, 0] * T["target"][:, 1] - b[:, 1] * T["target"][:, 0]
    return np.arctan2(cr, (b * T["target"]).sum(1))


def initial_x(T, angles=None, E=None, directions=None):
    """Warm start: E from the targets of each constraint's first interval, given angles or zeros.

    `directions`: eq. 3's θE per E row (NaN where undetermined) — each E row then keeps its
    length and takes eq. 3's direction, which halves the disagreement of the constraint's two
    intervals; from the first interval's directions the start's max angular error is up to twice
    eq. 3's bound, and 60 SLSQP evaluations often stopped there (dog ↔ bone at M/2: 4 of 6 nodes
    at 25.6° whose bound is 12.8°, which 300 evaluations bring down to 12.8°)."""
    iE, iA, iG, it, n = _layout(T)
    x = np.zeros(n)
    if E is None:
        E = np.zeros((T["nE"], 2))
        done = np.zeros(T["nE"], bool)
        # terms whose form is the identity (the root intervals) give E directly; others by inversion
        for i in range(len(T["row"])):
            r = T["row"][i]
            if done[r]:
                continue
            ang = np.zeros(T["n_ang"])
            if angles is not None:
                ang[:len(angles)] = angles
            phi = T["C"][i] @ ang if T["n_ang"] else 0.0
            v = T["target"][i] * T["sign"][i]
            c, s = math.cos(-phi), math.sin(-phi)
            v = np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])
            if T["mir"][i]:
                v[0] = -v[0]
            E[r] = v
            done[r] = True
        E[~done] = [1.0, 0.0]
        if directions is not None:
            d = np.asarray(directions, float)
            ok = np.isfinite(d) & done
            L = np.linalg.norm(E[ok], axis=1)
            E[ok] = L[:, None] * np.column_stack([np.cos(d[ok]), np.sin(d[ok])])
    x[:iA] = np.asarray(E, float).ravel()
    if angles is not None:
        x[iA:iA + len(angles)] = angles
    # free θ̂ of unplaced constraints: the closed-form best rotation between the two intervals
    K = T["n_ang"] - len(T["free_angles"])
    for col in range(K, T["n_ang"]):
        sel = T["C"][:, col] != 0
        if not sel.any():
            continue
        v = np.asarray(E, float)[T["row"][sel]] * T["sign"][sel][:, None]
        v[T["mir"][sel], 0] *= -1
        tz = T["target"][sel, 0] + 1j * T["target"][sel, 1]
        vz = v[:, 0] + 1j * v[:, 1]
        x[iA + col] = float(np.angle(np.sum(tz * np.conj(vz))))
    # potential intervals p̂ share each open piece's closure residual: a feasible start, without
    # which SLSQP's first steps can leave the basin and a pruning test stop far above the bound
    if len(T["gaps"]):
        Ex, ang, _, _ = _unpack(x, T)
        b, _ = _apply(Ex, ang, T["crow"], T["csign"], T["cmir"], T["cC"])
        res = np.zeros((int(max(T["cpiece"].max(initial=-1), T["gaps"].max())) + 1, 2))
        np.add.at(res, T["cpiece"], b)
        share = np.bincount(T["gaps"], minlength=len(res))
        x[iG:it] = (-res[T["gaps"]] / share[T["gaps"]][:, None]).ravel()
    return x


def orientation_bound(T, time_limit=5.0, above=None):
    """Eq. 3: min t s.t. |φ_i - ψ_i + 2πn_i| ≤ t — in closed form (_cycle_bound) or as a MIP
    (HiGHS through scipy.optimize.milp).

    ψ_i = π·[rev] + (π - θE_j if mirrored else θE_j) + C_i·θ; θE one angle per E row.
    Only placed constraints' terms are used (the free θ̂ columns are dropped), as in §6.1.
    Each E row of a placed constraint appears in exactly two terms (its intervals on both
    shapes), so θE is eliminated in closed form: the best θE halves the two terms'
    disagreement D_r = δ_r - g_c·θ, which leaves one wrap integer per constraint instead of
    one per term (K + M + 1 variables instead of ~3 per edge, the same optimum):
    t ≥ spread_c/4 + |mid_c - g_c·θ + 2πm_c|/2, with mid_c and spread_c the centre and
    width of the smallest arc holding constraint c's δ_r.  This equals eq. 3's bound
    whenever that is below 45° and is never smaller, so the pruning decisions at
    thresholds ≤ 15° are exactly eq. 3's.  Rows g_c that agree up to sign are one condition
    (the arc covering both sets of δ), which keeps these properties.
    With two or more cycles in the rows, _cycles_lower_bound (each cycle on its own) is
    tried first against `above` (the pruning threshold), then the exact optimum over the
    wrap lattice (_lattice_bound, angles by _angles_for_wraps); above the threshold a bound
    is returned with no angles (θE None), which is all a pruning test needs.  The MIP runs
    only when the lattice box is too large.
    Returns (lower bound on the max angular error, piece angles, θE per E row — NaN for
    rows of unplaced constraints — or None)."""
    K = T["n_ang"] - len(T["free_angles"])
    pairs = _placed_term_pairs(T, K)
    if pairs is None:
        return 0.0, np.zeros(K), None
    a, u, g, con = pairs
    first = np.unique(con, return_index=True)[1]
    lbv, theta = _bound_of_gaps([(u[con == con[i]], g[i], None) for i in first], K, above, time_limit)
    if theta is None:
        return lbv, np.zeros(K), None
    return lbv, theta, _theta_E(T, a, u, g, theta)


def orientation_bound_of(problem, node, above=None, time_limit=5.0):
    """orientation_bound(build_terms(problem, node), above)'s bound alone, for a pruning test.

    The pairs' gaps u - g·θ come from per-member tables of σ(φ - c) (one per member and rev/mir
    flags, cached in the problem) instead of per-edge terms: a pruning test needs no angles, and
    building the terms was most of its cost (on 1 500 nodes of exact_pair(5, 0)'s tree 0.32 ms a
    call against 1.08 ms).  The pairs' covering arcs are cached too (_pair_phase), and no angles are
    solved for (want_theta): 0.14 ms a call on the same nodes.  The same bound: placed constraints
    only, pairs in member order, as _placed_term_pairs."""
    groups = _node_pair_groups(problem, node)
    if not groups:
        return 0.0
    return _bound_of_gaps(groups, problem["n_theta"], above, time_limit, want_theta=False)[0]


def orientation_angles_of(problem, node, above=None, time_limit=5.0):
    """orientation_bound_of's bound with piece angles attaining it: (bound, θ or None, rotation rows G)."""
    groups = _node_pair_groups(problem, node)
    K = problem["n_theta"]
    if not groups:
        return 0.0, None, np.zeros((0, K))
    lb, theta = _bound_of_gaps(groups, K, above, time_limit)
    return lb, theta, np.array([g for _, g, _ in groups]).reshape(len(groups), K)


def _node_pair_groups(problem, node):
    """The (u, g, covering arc) pair groups of a node's placed constraints (_bound_of_gaps's input)."""
    ext = {}
    for b, conns in enumerate(node["conn"]):
        for alpha, cn in enumerate(conns):
            if cn is not None and cn[0] == "e":
                ext[cn[1]] = node["form"][b][alpha]
    groups = []
    for c in problem["order"][:node["depth"]]:
        members = problem["constraints"][c]["members"]
        for j in range(len(members)):
            rj, mj, cj = ext[members[j]]
            gj = (1.0 if mj else -1.0) * np.asarray(cj, float)
            for k in range(j + 1, len(members)):
                rk, mk, ck = ext[members[k]]
                u, arc = _pair_phase(problem, (members[j], rj, mj), (members[k], rk, mk))
                groups.append((u, gj - (1.0 if mk else -1.0) * np.asarray(ck, float), arc))
    return groups


def closure_gaps_of(problem, node, theta, G):
    """Per piece: its closure gap as a complex number (the sum of its edge vectors in arrangement 0's
    frame, each interval taken as its constraint's root targets under its form, for piece angles θ),
    NaN where the rotation rows G leave it undetermined; the pieces' arc lengths; and whether G fixes
    every angle.

    Undetermined: θ may move along G's null space without changing eq. 3's bound, and a gap that
    moves with it (a piece whose angle no row ties yet) says nothing.  Several discrete optima (wrap
    solutions of index > 1) are not looked for: the gap is the returned optimum's."""
    K = len(node["pieces"])
    piece = np.array([k for _, k in node["betas"]], int)
    roots = [problem["constraints"][c]["I"] for c, _ in node["betas"]]
    forms = [f[0] for f in node["form"]]
    # M_x takes x + iy to -conj; -Rev negates the net vector
    vec = np.array([(-1 if rev else 1) * (-np.conj(z) if mir else z)
                    for z, (rev, mir, _) in zip((interval_chord(problem, i)[0] for i in roots), forms)], complex)
    coef = np.array([f[2] for f in forms], float).reshape(len(forms), -1)
    total = np.bincount(piece, weights=[interval_chord(problem, i)[1] for i in roots], minlength=K)

    def gaps_at(th):
        v = np.zeros(K, complex)
        np.add.at(v, piece, vec * np.exp(1j * (coef @ th)))
        return v

    theta = np.asarray(theta, float)
    gaps = gaps_at(theta)
    _, sv, vt = np.linalg.svd(G, full_matrices=True)
    rank = int(np.sum(sv > 1e-9))
    for n in vt[rank:]:
        gaps[np.abs(gaps_at(theta + 0.7 * n) - gaps) > 1e-6] = np.nan
    return gaps, total, rank == len(theta)


def interval_targets(problem, i):
    """Input interval i's target edge vectors, in boundary order."""
    iv = problem["intervals"][i]
    e = problem["edges"][iv["shape"]]
    return e[(iv["start"] + np.arange(iv["len"])) % len(e)]


def interval_chord(problem, i):
    """(net vector as a complex number, arc length) of input interval i's targets (cached in the problem)."""
    chords = problem.get("_chords")
    if chords is None:
        chords = []
        for j in range(len(problem["intervals"])):
            t = interval_targets(problem, j)
            net = t.sum(0)
            chords.append((complex(net[0], net[1]), float(np.linalg.norm(t, axis=1).sum())))
        problem["_chords"] = chords
    return chords[i]


def _pair_phase(problem, one, other):
    """(u, its covering arc) of a pair of members with given form flags: σ(φ - c) of `one` minus
    that of `other` (_member_phase), cached in the problem like the members' tables."""
    cache = problem.setdefault("_pair_phase", {})
    key = (one, other)
    if key not in cache:
        u = _member_phase(problem, *one) - _member_phase(problem, *other)
        cache[key] = (u, _covering_arc(u))
    return cache[key]


def _member_phase(problem, m, rev, mir):
    """σ(φ - c) of member m's terms (_term_phase) in its constraint's row order, for form flags rev, mir."""
    cache = problem.setdefault("_member_phase", {})
    key = (m, rev, mir)
    if key not in cache:
        t = interval_targets(problem, m)
        ph = np.arctan2(t[:, 1], t[:, 0]) - math.pi * (float(rev) + float(mir))
        ph = (1.0 if mir else -1.0) * ph
        cache[key] = ph[::-1].copy() if rev else ph
    return cache[key]


def _bound_of_gaps(groups, K, above, time_limit, want_theta=True):
    """Eq. 3's optimum over θ for pair groups (u, g, arc), whose rows' gaps are u_r - g·θ (arc: u's
    _covering_arc when known, else None): (bound, θ attaining it, or None when the bound was only
    established, above `above`, the MIP gave no point, or not `want_theta` and the bound is closed-form)."""
    # pair groups whose gaps turn with ±the same g are one condition on g·θ: the arc covering
    # all their u (-u for -g) — the same bound below 45°, fewer wrap integers, and often no
    # cycle left (_cycle_bound)
    keys = {}
    for u, g, arc in groups:
        nz = np.flatnonzero(g)
        f = -1.0 if len(nz) and g[nz[0]] < 0 else 1.0
        keys.setdefault(tuple(f * g), []).append((f, u, arc))
    mids, spreads, gs = [], [], []
    for row, us in keys.items():
        if len(us) == 1 and us[0][2] is not None:
            f, _, (mid, spread) = us[0]
            mid = f * mid
        else:
            mid, spread = _covering_arc(np.concatenate([f * u for f, u, _ in us]))
        mids.append(mid)
        spreads.append(spread)
        gs.append(row)
    mids, spreads, G = np.array(mids), np.array(spreads), np.array(gs, dtype=float).reshape(len(gs), K)
    m = len(gs)
    closed = _cycle_bound(mids, spreads, G, want_theta)
    if closed is not None:
        return closed
    if above is not None:
        relaxed = _cycles_lower_bound(mids, spreads, G)
        if relaxed > above:
            return relaxed, None
    lattice = _lattice_bound(mids, spreads, G)
    if lattice is not None:
        lbv, n = lattice
        if (above is not None and lbv > above) or not want_theta:
            return lbv, None
        theta = _angles_for_wraps(mids, spreads, G, n, lbv)
        if theta is not None:
            return lbv, theta
    nv = K + m + 1  # θ, m_c, t
    it = nv - 1
    # ±(mid_c - g_c·θ + 2πm_c)/2 ≤ t - spread_c/4
    core = np.hstack([-G, 2 * math.pi * np.eye(m), np.zeros((m, 1))]) / 2
    A = np.vstack([core, -core])
    A[:, it] = -1.0
    hi = np.concatenate([-mids / 2 - spreads / 4, mids / 2 - spreads / 4])
    wrap = np.abs(G).sum(1) / 2 + 2
    c = np.zeros(nv)
    c[it] = 1.0
    lb = np.concatenate([np.full(K, -math.pi), -wrap, [0]])
    ub = np.concatenate([np.full(K, math.pi), wrap, [math.pi]])
    integrality = np.concatenate([np.zeros(K), np.ones(m), [0]])
    with _stdout_silenced():
        res = milp(c, constraints=LinearConstraint(A, -np.inf, hi), integrality=integrality, bounds=Bounds(lb, ub),
                   options={"time_limit": time_limit, "disp": False})
    bound = getattr(res, "mip_dual_bound", None)
    if res.x is None:
        return (float(bound) if bound is not None and np.isfinite(bound) else 0.0), None
    lbv = float(res.x[it]) if res.status == 0 else float(bound if bound is not None else 0.0)
    return lbv, res.x[:K]


def _cycle_bound(mids, spreads, G, want_theta=True):
    """The MIP's optimum in closed form when the constraints' rotation rows G (integer, one per
    pair group) leave at most one cycle, else None.

    The residuals r_c = mid_c - g_c·θ + 2πn_c can be any vector whose components along the
    integer left null space Y of G (Y·G = 0) are Y·mid modulo 2π·Y·Z^m.  No cycle (G of full
    row rank): every r_c = 0 is reachable and the bound is max spread_c/4.  One cycle, y
    primitive: y·r = b with b = y·mid wrapped to (-π, π], and the least max of spread_c/4 +
    |r_c|/2 has the cycle's constraints share |b| in proportion to |y_c| as evenly as their
    spreads allow.  Returns (bound, θ) with θ in [-π, π] (None unless want_theta)."""
    m, K = G.shape
    rank = np.linalg.matrix_rank(G) if m else 0
    r = np.zeros(m)
    base = spreads.max() / 4 if m else 0.0
    n = np.zeros(m)
    if m - rank == 1:
        y = _integer_left_null(G)
        if y is None:
            return None
        unit = np.flatnonzero(np.abs(y) == 1)
        if len(unit) == 0:
            return None  # y·n = k has integer solutions, but finding one needs more than one ±1 entry
        yb = float(y @ mids)
        b = math.remainder(yb, 2 * math.pi)
        k = round((yb - b) / (2 * math.pi))
        w = np.abs(y)
        on = w > 0
        bound = max(base, (abs(b) + float(w[on] @ spreads[on]) / 2) / (2 * w[on].sum()))
        cap = np.where(on, 2 * bound - spreads / 2, 0.0)
        r = np.sign(y) * math.copysign(1.0, b) * np.minimum(cap, _water_level(cap[on], w[on], abs(b)))
        n[unit[0]] = -k * y[unit[0]]
    elif m - rank == 0:
        bound = base
    else:
        return None
    if not want_theta:
        return float(bound), None
    # G·θ = mid - r + 2πn is consistent by construction: least squares solves it exactly
    theta = np.linalg.lstsq(G, mids - r + 2 * math.pi * n, rcond=None)[0] if m else np.zeros(K)
    return float(bound), _to_pi(theta)


def _cycles_lower_bound(mids, spreads, G):
    """A lower bound on the eq. 3 optimum for rows G with any number of cycles: the largest
    single-cycle bound over a basis of the integer left null space and the sums and
    differences of two basis vectors.  Any integer y with y·G = 0 fixes y·r to y·mid modulo
    2π, so |y·r| ≥ |b| (b = y·mid wrapped), and |r_c| ≤ 2t - spread_c/2 gives
    t ≥ (|b| + Σ|y_c|·spread_c/2) / (2Σ|y_c|); dropping the other cycles only enlarges the
    feasible set.  Why: complete dog ↔ bone solutions have two or more cycles, 75 % of them
    are pruned, and their MIPs took 52 of 76 s of an expansion (82 ms each)."""
    base = float(spreads.max()) / 4 if len(spreads) else 0.0
    Y = _integer_left_null_basis(G)
    cycles = list(Y) + [a + s * b for i, a in enumerate(Y) for b in Y[i + 1:] for s in (1, -1)]
    best = base
    for y in cycles:  # never zero: basis vectors are independent
        w = np.abs(y)
        b = abs(math.remainder(float(y @ mids), 2 * math.pi))
        best = max(best, (b + float(w @ spreads) / 2) / (2 * float(w.sum())))
    return best


# more cycles than this go to the MIP: the zonotope's facets (pairs of its generators in 3D) and
# the lattice box grow fast with the dimension
MAX_LATTICE_CYCLES = 3
# per rotation-row matrix G: its cycle basis, wrap lattice and zonotope facets (rows recur across siblings)
_LATTICE_CACHE = {}


def _lattice_bound(mids, spreads, G, max_points=4096):
    """The eq. 3 optimum for rows G with one to MAX_LATTICE_CYCLES cycles, without the MIP: (bound,
    wrap integers n of the rows), or None with more cycles or more than max_points lattice points to try.

    With Y the integer left null space (q cycles), the reachable residuals are those with
    Y·r ∈ b + 2π·L, b = Y·mid and L = Y·Z^m (a lattice, basis H from _wrap_lattice); for a
    bound t each |r_c| ≤ w_c = 2t - spread_c/2, so Y·r ranges over the zonotope Σ_c y_c·[-w_c, w_c]
    (y_c the columns of Y).  A point lies in it iff |u·p| ≤ Σ_c w_c·|u·y_c| for every facet
    normal u, which solves for the least t of each lattice point in closed form; the box of
    lattice points that can beat the one nearest -b holds the optimum.  Why: complete K = 4
    exact-pair solutions have two cycles, and the MIP was 54 % of an expansion's time (26 ms a call)."""
    key = (G.shape, G.tobytes())
    got = _LATTICE_CACHE.get(key)
    if got is None:
        Y = np.array(_integer_left_null_basis(G))
        if not 1 <= len(Y) <= MAX_LATTICE_CYCLES:
            return None
        H, V = _wrap_lattice(Y)
        U = _facet_normals(Y)
        W = np.abs(U @ Y)  # |u·y_c|
        if len(_LATTICE_CACHE) > 50_000:
            _LATTICE_CACHE.clear()
        got = _LATTICE_CACHE[key] = (Y, H, V, U, W, 2 * W.sum(1))
    Y, H, V, U, W, den = got
    off = W @ spreads / 2
    base = float(spreads.max()) / 4
    bm = Y @ mids

    def least_t(P):
        return np.maximum(base, ((np.abs(P @ U.T) + off) / den).max(1))

    k0 = np.round(np.linalg.solve(H, -bm / (2 * math.pi)))
    t_ub = float(least_t((bm + 2 * math.pi * (H @ k0))[None])[0])
    reach = np.abs(Y) @ np.maximum(0.0, 2 * t_ub - spreads / 2)
    ks = _lattice_box(H, (-reach - bm) / (2 * math.pi), (reach - bm) / (2 * math.pi), max_points)
    if ks is None:
        return None
    ks = np.vstack([ks, k0[None]]) if len(ks) else k0[None]
    t = least_t(bm + 2 * math.pi * (ks @ H.T))
    i = int(np.argmin(t))
    return float(t[i]), V @ ks[i]


def _wrap_lattice(Y):
    """(H, V): a lower-triangular basis H of the lattice Y·Z^m (columns) and integer V with Y·V = H."""
    q, m = Y.shape
    A = [[int(round(v)) for v in row] for row in Y]
    Vm = [[int(i == j) for j in range(m)] for i in range(m)]

    def colop(dst, src, f):  # column dst -= f * column src
        for row in A:
            row[dst] -= f * row[src]
        for row in Vm:
            row[dst] -= f * row[src]

    def swap(i, j):
        for row in A:
            row[i], row[j] = row[j], row[i]
        for row in Vm:
            row[i], row[j] = row[j], row[i]

    for i in range(q):
        for j in range(i + 1, m):
            while A[i][j] != 0:
                if A[i][i] == 0 or abs(A[i][j]) < abs(A[i][i]):
                    swap(i, j)
                    continue
                colop(j, i, A[i][j] // A[i][i])
        if A[i][i] < 0:
            for row in A + Vm:
                row[i] = -row[i]
    H = np.array([row[:q] for row in A], dtype=float)
    V = np.array([row[:q] for row in Vm], dtype=float)
    return H, V


def _facet_normals(Y):
    """Unit normals of the facets of the zonotope spanned by Y's columns (q ≤ 3 rows; one per pair ±u)."""
    q, m = Y.shape
    if q == 1:
        return np.ones((1, 1))
    C = Y.T[np.any(Y != 0, axis=0)]
    if q == 2:
        N = np.column_stack([-C[:, 1], C[:, 0]])
    else:
        i, j = np.triu_indices(len(C), 1)
        N = np.cross(C[i], C[j])
    N = N[np.linalg.norm(N, axis=1) > 1e-9]
    N = N / np.linalg.norm(N, axis=1)[:, None]
    lead = N[np.arange(len(N)), np.argmax(np.abs(N) > 1e-9, axis=1)]
    return np.unique(np.round(N * np.sign(lead)[:, None], 12), axis=0)


def _lattice_box(H, lo, hi, limit):
    """Integer k with lo ≤ H·k ≤ hi (H lower triangular, positive diagonal), or None past `limit`."""
    q = len(H)
    out = []

    def rec(i, k, partial):
        if i == q:
            out.append(list(k))
            return len(out) <= limit
        a = math.ceil((lo[i] - partial[i]) / H[i, i] - 1e-9)
        b = math.floor((hi[i] - partial[i]) / H[i, i] + 1e-9)
        for v in range(a, b + 1):
            if not rec(i + 1, k + [v], partial + H[:, i] * v):
                return False
        return True

    if not rec(0, [], np.zeros(q)):
        return None
    return np.array(out, dtype=float).reshape(len(out), q)


def _angles_for_wraps(mids, spreads, G, n, bound):
    """Piece angles θ with max_c spread_c/4 + |mid_c - g_c·θ + 2πn_c|/2 at `bound` (the least for
    wraps n): residuals in the box |r_c| ≤ 2·bound - spread_c/2 with Y·r fixed (_box_residuals), else an LP."""
    rhs = mids + 2 * math.pi * n
    Y = np.array(_integer_left_null_basis(G))
    r = _box_residuals(Y, Y @ rhs, np.maximum(0.0, 2 * (bound + 1e-9) - spreads / 2))
    if r is not None:
        theta = np.linalg.lstsq(G, rhs - r, rcond=None)[0]
        if np.max(spreads / 4 + np.abs(rhs - G @ theta) / 2) <= bound + 1e-7:
            return _to_pi(theta)
    return _angles_lp(mids, spreads, G, n)


def _box_residuals(Y, b, w):
    """Some r with Y·r = b and |r| ≤ w, or None: least w-weighted norm, components past their
    bound clamped to it and the rest solved again (a few steps; None when that does not settle)."""
    m = Y.shape[1]
    free = w > 0
    r = np.zeros(m)
    for _ in range(m + 1):
        Yf, D = Y[:, free], w[free] ** 2
        try:
            lam = np.linalg.solve((Yf * D) @ Yf.T, b - Y[:, ~free] @ r[~free])
        except np.linalg.LinAlgError:
            return None
        rf = D * (Yf.T @ lam)
        over = np.abs(rf) > w[free] * (1 + 1e-12)
        if not over.any():
            r[free] = rf
            return r
        idx = np.flatnonzero(free)[over]
        r[idx] = np.sign(rf[over]) * w[idx]
        free[idx] = False
        if not free.any():
            return r if np.allclose(Y @ r, b, atol=1e-9) else None
    return None


def _angles_lp(mids, spreads, G, n):
    """Piece angles θ minimising max_c spread_c/4 + |mid_c - g_c·θ + 2πn_c|/2 for fixed wraps n (an LP)."""
    m, K = G.shape
    # variables θ, t: ±(mid_c + 2πn_c - g_c·θ) ≤ 2t - spread_c/2
    rhs = mids + 2 * math.pi * n
    A = np.vstack([np.hstack([-G, -2 * np.ones((m, 1))]), np.hstack([G, -2 * np.ones((m, 1))])])
    hi = np.concatenate([-rhs - spreads / 2, rhs - spreads / 2])
    res = linprog(np.r_[np.zeros(K), 1.0], A_ub=A, b_ub=hi, bounds=[(None, None)] * K + [(0, None)], method="highs")
    if res.status != 0:
        return None
    return _to_pi(res.x[:K])


def _to_pi(x):
    """Angles wrapped to [-π, π)."""
    return np.remainder(x + math.pi, 2 * math.pi) - math.pi


def _water_level(cap, w, total):
    """α with Σ w·min(cap, α) = total (total ≤ Σ w·cap): the residuals as even as the caps allow."""
    filled, rest = 0.0, float(w.sum())
    for c, wc in sorted(zip(cap.tolist(), w.tolist())):
        alpha = (total - filled) / rest
        if alpha <= c:
            return alpha
        filled += wc * c
        rest -= wc
    return float(cap.max())


def _integer_left_null(G):
    """The primitive integer y with y·G = 0 when G's left null space is one line, else None."""
    Y = _integer_left_null_basis(G)
    return Y[0] if len(Y) == 1 else None


def _integer_left_null_basis(G):
    """Primitive integer vectors y (y·G = 0), one per free column of Gᵀ's reduced echelon form:
    a basis of G's left null space (cached: sibling nodes share their rows)."""
    key = (G.shape, G.tobytes())
    got = _NULL_CACHE.get(key)
    if got is None:
        if len(_NULL_CACHE) > 50_000:
            _NULL_CACHE.clear()
        got = _NULL_CACHE[key] = _left_null_rref(G)
    return got


_NULL_CACHE = {}


def _left_null_rref(G):
    """The basis from Gᵀ's reduced row echelon form (unique), by fraction-free integer elimination."""
    m, K = G.shape
    rows = [[int(round(v)) for v in G[:, j]] for j in range(K)]  # Gᵀ, one equation per piece
    piv, r0 = [], 0
    for c in range(m):
        p = next((i for i in range(r0, K) if rows[i][c] != 0), None)
        if p is None:
            continue
        rows[r0], rows[p] = rows[p], rows[r0]
        top = rows[r0]
        pv = top[c]
        for i in range(K):
            f = rows[i][c]
            if i != r0 and f != 0:
                row = [a * pv - f * b for a, b in zip(rows[i], top)]
                g = math.gcd(*row)
                rows[i] = [v // g for v in row] if g > 1 else row
        piv.append(c)
        r0 += 1
        if r0 == K:
            break
    out = []
    for f in (c for c in range(m) if c not in piv):
        L = math.lcm(*(abs(rows[i][c]) for i, c in enumerate(piv) if rows[i][f] != 0)) if piv else 1
        ints = [0] * m
        ints[f] = L
        for i, c in enumerate(piv):
            ints[c] = -rows[i][f] * (L // rows[i][c])
        g = math.gcd(*ints)
        y = np.array([v // g for v in ints], dtype=float)
        assert np.all(y @ np.rint(G) == 0)
        out.append(y)
    return out


def _term_phase(T):
    """Per term: (σ, φ - c) of eq. 3 — σ = +1 mirrored, -1 not; φ the target's direction; c = π·([rev] + [mirrored])."""
    sig = np.where(T["mir"], 1.0, -1.0)
    phase = np.arctan2(T["target"][:, 1], T["target"][:, 0]) - math.pi * ((T["sign"] < 0).astype(float) + T["mir"])
    return sig, phase


def _placed_term_pairs(T, K):
    """Every pair of terms sharing an E row of a placed constraint: (first term, u, g, pair group).

    u_r = σ_j(φ_j - c_j) - σ_k(φ_k - c_k) and g_r = σ_j C_j - σ_k C_k, so the pair's
    disagreement is u_r - g_r·θ.  Two shapes give one pair per row (its intervals I and J);
    a group of m corresponding intervals (three or more shapes) gives m(m-1)/2, and a row's
    least max error is half the largest pairwise disagreement, so the bound stays eq. 3's.
    Members keep one order on every row of a constraint (terms are built interval by
    interval), so a pair group (constraint, j, k) has one g.  None when no constraint is placed."""
    keep = np.isin(T["row"], np.unique(T["crow"]))
    if T["C"].shape[1] > K:
        keep &= ~np.any(T["C"][:, K:] != 0, axis=1)
    idx = np.nonzero(keep)[0]
    if len(idx) == 0:
        return None
    idx = idx[np.argsort(T["row"][idx], kind="stable")]  # per row: its intervals' terms in interval order
    rows = T["row"][idx]
    starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
    ends = np.r_[starts[1:], len(idx)]
    con_of_row = np.searchsorted(np.asarray(T["offs"]), rows[starts], side="right") - 1
    a, b, key = [], [], []
    for s0, e0, c in zip(starts, ends, con_of_row):
        m = e0 - s0
        for j in range(m):
            for k in range(j + 1, m):
                a.append(idx[s0 + j])
                b.append(idx[s0 + k])
                key.append((int(c), j, k))
    a, b = np.array(a, int), np.array(b, int)
    sig, phase = _term_phase(T)
    u = sig[a] * phase[a] - sig[b] * phase[b]
    g = sig[a, None] * T["C"][a, :K] - sig[b, None] * T["C"][b, :K]
    ids = {k: i for i, k in enumerate(sorted(set(key)))}
    con = np.array([ids[k] for k in key], int)
    return a, u, g, con


def _covering_arc(angles):
    """(centre, width) of the smallest arc of the circle holding all angles."""
    a = np.sort(np.mod(angles, 2 * math.pi))
    gaps = np.diff(np.concatenate([a, [a[0] + 2 * math.pi]]))
    k = int(np.argmax(gaps))  # the arc starts after the largest gap
    width = 2 * math.pi - gaps[k]
    return a[(k + 1) % len(a)] + width / 2, width


def _theta_E(T, a, u, g, theta):
    """θE of eq. 3 for piece angles θ: each row's angle halfway between what its two terms ask for.

    σ_I R_I = p + θE with p = σ_I(φ_I - c_I - C_I·θ) and the pair's gap D = u - g·θ, so θE = -p + D/2."""
    sig, phase = _term_phase(T)
    K = len(theta)
    p = sig[a] * (phase[a] - T["C"][a, :K] @ theta)
    gap = _to_pi(u - g @ theta)
    out = np.full(T["nE"], np.nan)
    out[T["row"][a]] = _to_pi(-p + gap / 2)
    return out


def implausible_pieces(T, theta, thE, margin):
    """Pieces of a complete solution that cannot be simple counter-clockwise polygons, judged
    with eq. 3's edge directions and the targets' edge lengths.

    Connectivities whose pieces wind 0, -1 or twice, or enclose negative area, can still
    solve eq. 1 to zero error (closure and directions are met by a loop that overlaps
    itself); they were rejected only after the costly solve, and on constructed pairs they
    outnumber the valid leaves below the threshold about 100 to 1.  Turning number: any
    solution within `margin`/2 of eq. 3's directions per edge (margin = twice the pruning
    threshold) has every turn within `margin` of eq. 3's, so the number is decided unless a
    turn comes within `margin` of ±π (a spike); such a piece is not judged by it.  Signed
    area: the polygon of the edges |target|·(cos ψ, sin ψ), closed by its small closure gap.
    Both are the same in every arrangement (rigid motions keep them; a mirror also reverses
    the boundary).  Returns the list of implausible pieces ([] when eq. 3 gave no directions)."""
    if thE is None:
        return []
    K = len(theta)
    length = np.zeros(T["nE"])
    length[T["row"]] = np.linalg.norm(T["target"], axis=1)
    d = np.where(T["cmir"], math.pi - thE[T["crow"]], thE[T["crow"]])
    psi = d + T["cC"][:, :K] @ theta + math.pi * (T["csign"] < 0)
    out = []
    for k in np.unique(T["cpiece"]):
        sel = T["cpiece"] == k
        p = psi[sel]
        if not np.all(np.isfinite(p)):
            continue
        turn = _to_pi(np.diff(np.r_[p, p[:1]]))
        winds_once = round(turn.sum() / (2 * math.pi)) == 1 or np.any(np.abs(turn) >= math.pi - margin)
        v = length[T["crow"][sel]][:, None] * np.column_stack([np.cos(p), np.sin(p)])
        q = np.vstack([[0.0, 0.0], np.cumsum(v, axis=0)])
        area = 0.5 * float(np.sum(q[:-1, 0] * q[1:, 1] - q[1:, 0] * q[:-1, 1]))
        if not winds_once or area <= 0:
            out.append(int(k))
    return out

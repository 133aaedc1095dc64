"""
Muscle force allocation: tensions that produce a joint torque, within each muscle's reach.

Eq. 8's (J^T)^-1 does not exist for 4 or 6 muscles on 3 degrees of freedom, and muscles only
pull. Per hinge h (torque tau_h = A_h F_h with A_h = -J_h^T, 3 x n_h) this solves

    min_F  1/2 |F - F_pre|^2 + 1/(2 eps_h) |A_h F - tau_h|^2     s.t.  F_min <= F <= F_max(L)

a strictly convex box-constrained QP. The torque term is a heavy penalty (a slack with weight
1/eps): when tau_h is reachable the solution meets it to within about 1e-9 of its size and is the
reachable tension set closest to the pretension; when it is not, the solution gives (up to the
same tiny bias) the closest reachable torque, the hinge is flagged saturated, and nothing raises.
The two hinges are independent (A = diag(A_1, A_2), 6 x 10): each is solved on its own.

Two solvers, verified against each other and against independent references in the tests:
- `ActiveSetQP` (default): an exact primal active-set method. With the bounds of the working set
  fixed, the free tensions are F_f = F_pre,f + A_f^T lam with (A_f A_f^T + eps I) lam =
  tau - A_w F_w - A_f F_pre,f: one 3x3 solve per hinge (cofactors; LU when fewer than three
  muscles of a hinge are free and the block is nearly singular). It first tries every muscle
  free (within the bounds, that is the solution), else starts from the previous step's working
  set, so a control step usually takes one iteration. In the control step the all-free
  system's sums come with the muscle evaluation (MuscleEvaluator.evaluate_step: the same sums).
- `ProxsuiteHinge`: proxsuite's dense QP on the slack form (x = [F; s], A_h F + s = tau_h, weight
  1/eps_p on |s|^2 with eps_p = 1e-6 for proxsuite's conditioning), warm-started from its
  previous result, its iterations capped, then polished by the exact active-set method from the
  active set it found (usually one iteration).
"""

from dataclasses import dataclass
from operator import lt, mul

import numpy as np

#: Relative weight of the torque equality: eps = EPS_REL * trace(A A^T) / 3.
EPS_REL = 1e-9
#: A hinge is saturated when the unreached torque exceeds this (N m).
SATURATION_TOL_NM = 1e-6
_TOL2 = SATURATION_TOL_NM ** 2


@dataclass
class QPResult:
    tensions: np.ndarray       # (n,) N
    residual: np.ndarray       # (m,) tau - A F: torque not reached, N m
    iterations: int
    converged: bool

    @property
    def saturated(self) -> bool:
        return bool(self.residual @ self.residual > SATURATION_TOL_NM ** 2)


def _solve3(a11, a12, a13, a22, a23, a33, x, y, z):
    """
    Solve a symmetric positive definite 3x3 system by cofactors.

    The system is [[a11 a12 a13] [. a22 a23] [. . a33]] (x y z)^T, solved by cofactors (a
    quarter of np.linalg.solve's cost at this size); LU with pivoting when it is nearly
    singular.
    """
    c11 = a22 * a33 - a23 * a23
    c12 = a13 * a23 - a12 * a33
    c13 = a12 * a23 - a13 * a22
    det = a11 * c11 + a12 * c12 + a13 * c13
    if not det > 1e-9 * a11 * a22 * a33:
        m = np.array([[a11, a12, a13], [a12, a22, a23], [a13, a23, a33]])
        return tuple(np.linalg.solve(m, np.array([x, y, z])).tolist())
    c22 = a11 * a33 - a13 * a13
    c23 = a12 * a13 - a11 * a23
    c33 = a11 * a22 - a12 * a12
    inv = 1.0 / det
    return ((c11 * x + c12 * y + c13 * z) * inv, (c12 * x + c22 * y + c23 * z) * inv,
            (c13 * x + c23 * y + c33 * z) * inv)


class ActiveSetQP:
    """
    Exact primal active-set solver of one hinge's allocation QP (A: 3 rows).

    It is warm-started from the previous working set.

    The loop works on Python floats: with at most six muscles a numpy call costs more than the
    arithmetic it would vectorize (about 2 us per call on the project's machine).
    """

    def __init__(self, n: int, eps_rows, max_iter: int = None):
        self.n = n
        self.eps = np.asarray(eps_rows, dtype=float)
        if self.eps.shape != (3,):
            raise ValueError('one hinge: 3 rows, one weight each')
        self._eps = tuple(self.eps.tolist())
        self.max_iter = max_iter or 4 * n + 8
        self.state = [0] * n                        # -1 at lower, +1 at upper, 0 free

    def reset(self) -> None:
        self.state = [0] * self.n

    def solve(self, a, tau, lower, upper, target, state=None) -> QPResult:
        """
        Solve the QP for A (3, n), tau (3,), bounds and target (n,) as arrays.

        state: a working set to start from (-1 / 0 / +1 per muscle), else the previous one.
        """
        x, residual, it, converged = self.solve_lists(
            np.asarray(a, dtype=float).tolist(), np.asarray(tau, dtype=float).tolist(),
            np.asarray(lower, dtype=float).tolist(), np.asarray(upper, dtype=float).tolist(),
            np.asarray(target, dtype=float).tolist(),
            None if state is None else np.asarray(state).tolist())
        return QPResult(np.array(x), np.array(residual), it, converged)

    def _dual_free(self, rows, tau, target):
        """_dual with every muscle free: sums in C (map) instead of a Python loop."""
        a0, a1, a2 = rows
        e0, e1, e2 = self._eps
        return _solve3(e0 + sum(map(mul, a0, a0)), sum(map(mul, a0, a1)), sum(map(mul, a0, a2)),
                       e1 + sum(map(mul, a1, a1)), sum(map(mul, a1, a2)),
                       e2 + sum(map(mul, a2, a2)), tau[0] - sum(map(mul, a0, target)),
                       tau[1] - sum(map(mul, a1, target)), tau[2] - sum(map(mul, a2, target)))

    def _dual(self, rows, tau, lower, upper, target, s):
        """
        Return lam for working set s.

        (A_f A_f^T + E) lam = tau - A_w F_w - A_f F_pre,f with the working set's tensions F_w
        at their bounds.
        """
        a0, a1, a2 = rows
        g00, g11, g22 = self._eps
        g01 = g02 = g12 = 0.0
        b0, b1, b2 = tau
        for j, sj in enumerate(s):
            c0, c1, c2 = a0[j], a1[j], a2[j]
            if sj:
                f = lower[j] if sj < 0 else upper[j]
            else:
                f = target[j]
                g00 += c0 * c0
                g01 += c0 * c1
                g02 += c0 * c2
                g11 += c1 * c1
                g12 += c1 * c2
                g22 += c2 * c2
            b0 -= c0 * f
            b1 -= c1 * f
            b2 -= c2 * f
        return _solve3(g00, g01, g02, g11, g12, g22, b0, b1, b2)

    def solve_lists(self, rows, tau, lower, upper, target, state=None, gram=None):
        """
        Solve on lists of floats (rows: A's 3 rows).

        Returns (tensions, residual, iterations, converged), the first two as lists. A control
        step usually takes one iteration: the previous working set is still the solution's.
        gram: (G00, G01, G02, G11, G12, G22, T0, T1, T2) with G = A A^T and T = A target, each
        sum in the muscles' order (MuscleEvaluator.evaluate_step), or None: computed here (the
        same sums, so the same result to the last bit).

        The unconstrained minimum (every muscle free, one 3x3 solve) comes first: within the
        bounds it is the QP's solution (strictly convex), whatever the working set was. Else the
        active set starts from the previous working set (or the given state), and from an empty
        one with nothing pinned its first iteration is this same solve.
        """
        a0, a1, a2 = rows
        s = self.state if state is None else [int(v) for v in state]
        # every muscle free: the unconstrained minimum, one 3x3 solve
        e0, e1, e2 = self._eps
        if gram is None:
            l0, l1, l2 = self._dual_free(rows, tau, target)
        else:
            g00, g01, g02, g11, g12, g22, t0, t1, t2 = gram
            l0, l1, l2 = _solve3(e0 + g00, g01, g02, e1 + g11, g12, e2 + g22,
                                 tau[0] - t0, tau[1] - t1, tau[2] - t2)
        # its tensions, each within its bounds? (a loop: cheaper than a list and two min()s)
        x = []
        for t, c0, c1, c2, lo, hi in zip(target, a0, a1, a2, lower, upper):
            v = t + c0 * l0 + c1 * l1 + c2 * l2
            if not lo <= v <= hi:
                break
            x.append(v)
        else:
            self.state = s if not any(s) else [0] * self.n
            # tau - A x = eps lam: the penalty's slack (the objective's stationarity), to
            # rounding (_residual's sums would add theirs)
            return x, [e0 * l0, e1 * l1, e2 * l2], 1, True
        first = None if any(s) else (
            (l0, l1, l2), [t + c0 * l0 + c1 * l1 + c2 * l2 for t, c0, c1, c2 in
                           zip(target, a0, a1, a2)])
        n = self.n
        everyone = range(n)
        pinned = [] if all(map(lt, lower, upper)) else \
            [i for i in everyone if lower[i] >= upper[i]]       # no reach: stays at F_max
        if pinned:
            first = None
        s = list(s)
        for i in pinned:
            s[i] = -1
        # a feasible start: the working set's bounds, the clipped target elsewhere
        x = [lo if si < 0 else hi if si > 0 else lo if t < lo else hi if t > hi else t
             for si, t, lo, hi in zip(s, target, lower, upper)]
        converged = False
        it = 0
        while it < self.max_iter:
            it += 1
            if first is not None:                   # every muscle free: solved above
                (l0, l1, l2), cand = first
                first, free = None, list(everyone)
            else:
                l0, l1, l2 = self._dual(rows, tau, lower, upper, target, s)
                free = [i for i in everyone if not s[i]]
                cand = [target[i] + a0[i] * l0 + a1[i] * l1 + a2[i] * l2 for i in free]
            if all(lower[i] <= c <= upper[i] for i, c in zip(free, cand)):
                for i, c in zip(free, cand):
                    x[i] = c
                if len(free) == n:                  # nothing at a bound
                    converged = True
                    break
                # the most violated bound: > 0 where it holds the muscle back (gradient sign)
                j, worst, grad_j = -1, -np.inf, 0.0
                for i in everyone:
                    if s[i] and i not in pinned:
                        grad = x[i] - target[i] - (a0[i] * l0 + a1[i] * l1 + a2[i] * l2)
                        if grad * s[i] > worst:
                            j, worst, grad_j = i, grad * s[i], grad
                if j < 0 or worst <= 1e-9 * (1.0 + abs(grad_j)):
                    converged = True
                    break
                s[j] = 0                            # release the most violated bound
            else:
                # Walk from x towards the candidate up to the first bound it crosses.
                k, alpha, step_k = free[0], np.inf, 0.0
                for i, c in zip(free, cand):
                    step = c - x[i]
                    if step < 0.0:
                        ratio = (lower[i] - x[i]) / step
                    elif step > 0.0:
                        ratio = (upper[i] - x[i]) / step
                    else:
                        continue
                    if ratio < alpha:
                        k, alpha, step_k = i, ratio, step
                alpha = 0.0 if alpha < 0.0 else 1.0 if alpha > 1.0 else alpha
                for i, c in zip(free, cand):
                    x[i] += alpha * (c - x[i])
                if step_k < 0.0:
                    s[k], x[k] = -1, lower[k]
                else:
                    s[k], x[k] = 1, upper[k]
        self.state = s
        return x, _residual(rows, tau, x), it, converged


def _residual(rows, tau, x):
    """Tau - A x (3 floats, a list)."""
    a0, a1, a2 = rows
    return [tau[0] - sum(map(mul, a0, x)), tau[1] - sum(map(mul, a1, x)),
            tau[2] - sum(map(mul, a2, x))]


class ProxsuiteHinge:
    """
    The same QP of one hinge through proxsuite (dense, slack form).

    Its solution's working set, which the exact active-set method then polishes (usually in
    one iteration).
    """

    EPS_P = 1e-6    # proxsuite's own slack weight 1/EPS_P: kept moderate for its conditioning
    MAX_ITER = 100
    MAX_ITER_IN = 50

    def __init__(self, n: int, eps: float):
        import proxsuite
        self._proxsuite = proxsuite
        self.n = n
        self._qp = None
        self._polish = ActiveSetQP(n, [eps] * 3)
        self._h = np.eye(n + 3)
        self._h[n:, n:] *= 1.0 / self.EPS_P
        self._g = np.zeros(n + 3)
        self._aeq = np.zeros((3, n + 3))
        self._aeq[:, n:] = np.eye(3)
        self._l = np.full(n + 3, -1e20)
        self._u = np.full(n + 3, 1e20)

    def reset(self) -> None:
        self._qp = None
        self._polish.reset()

    def working_set(self, a, tau, lower, upper, target) -> np.ndarray:
        """-1 / 0 / +1 per muscle (at lower / free / at upper) from proxsuite's solution."""
        n = self.n
        self._g[:n] = -target
        self._aeq[:, :n] = a
        self._l[:n], self._u[:n] = lower, upper
        try:
            if self._qp is None:
                qp = self._proxsuite.proxqp.dense.QP(n + 3, 3, 0, True)
                qp.settings.eps_abs = 1e-9
                qp.settings.eps_rel = 0.0
                qp.settings.verbose = False
                # bounded work per step: far beyond reach proxsuite can take millions of inner
                # iterations; the polish finishes exactly from whatever it reached
                qp.settings.max_iter = self.MAX_ITER
                qp.settings.max_iter_in = self.MAX_ITER_IN
                qp.settings.initial_guess = \
                    self._proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
                qp.init(self._h, self._g, self._aeq, tau, None, None, None, self._l, self._u)
                self._qp = qp
            else:
                self._qp.update(g=self._g, A=self._aeq, b=tau, l_box=self._l, u_box=self._u)
            self._qp.solve()
            f = np.asarray(self._qp.results.x[:n])
            span = 1e-6 * (1.0 + np.abs(upper))
            return np.where(f <= lower + span, -1, np.where(f >= upper - span, 1, 0)) \
                .astype(np.int8)
        except Exception:          # never raise in the loop: the polish starts cold
            self._qp = None
            return np.zeros(n, dtype=np.int8)

    def solve(self, a, tau, lower, upper, target) -> QPResult:
        state = self.working_set(a, tau, lower, upper, target)
        return self._polish.solve(a, tau, lower, upper, target, state)


class Allocation:
    """The tensions of one step; the per-muscle bound flags are computed when asked for."""

    __slots__ = ('tensions', 'residual', 'saturated', 'converged', '_lower', '_upper')

    def __init__(self, tensions, residual, saturated, converged, lower, upper):
        self.tensions = tensions   # (10,) N
        self.residual = residual   # (6,) demanded - produced torque, N m
        self.saturated = saturated  # (2,) per hinge: residual above SATURATION_TOL_NM
        self.converged = converged
        self._lower, self._upper = lower, upper     # (10,) each, any sequence

    def torque(self, demanded):
        return demanded - self.residual

    @property
    def at_max(self) -> np.ndarray:
        upper = np.asarray(self._upper)
        return self.tensions >= upper - 1e-9 * (1.0 + upper)

    @property
    def at_min(self) -> np.ndarray:
        upper = np.asarray(self._upper)
        return self.tensions <= np.asarray(self._lower) + 1e-9 * (1.0 + upper)


def penalty_eps(torque_map_block) -> float:
    """Return the torque-equality weight 1/eps of one hinge: eps = EPS_REL * trace(A A^T) / 3."""
    return EPS_REL * max(float(np.sum(np.square(torque_map_block))) / 3.0, 1e-30)


class MuscleAllocator:
    """
    Both hinges: torque (6) + MuscleState -> tensions (10). Never raises on finite input.

    The penalty weights are fixed from a reference configuration (`home`, a MuscleState), so
    the objective does not change with q.
    """

    SOLVERS = ('active_set', 'proxsuite')

    def __init__(self, hinge_slices, f_min: float, f_pre, home, solver: str = 'active_set'):
        if solver not in self.SOLVERS:
            raise ValueError(f'allocation solver {solver!r}: must be one of {self.SOLVERS}')
        self.hinge_slices = tuple(hinge_slices)
        self.f_min = float(f_min)
        self.f_pre = np.asarray(f_pre, dtype=float)
        self.n = self.f_pre.size
        self._f_pre = self.f_pre.tolist()
        if len(self.hinge_slices) != 2 or self.hinge_slices[0].start != 0 \
                or self.hinge_slices[0].stop != self.hinge_slices[1].start \
                or self.hinge_slices[1].stop != self.n:
            raise ValueError("allocation: two hinges, the first one's muscles first")
        self._split = k = self.hinge_slices[0].stop
        self._f_pre_hinges = self._f_pre[:k], self._f_pre[k:]
        # the lower bounds where every muscle reaches F_min (never changed: shared by the steps)
        self._lower = [self.f_min] * self.n
        self._lower_hinges = self._lower[:k], self._lower[k:]
        eps = [penalty_eps(block) for block in home.torque_maps]
        self.qps = [ActiveSetQP(sl.stop - sl.start, [e] * 3)
                    for sl, e in zip(self.hinge_slices, eps)]
        self.hinges = [ProxsuiteHinge(sl.stop - sl.start, e)
                       for sl, e in zip(self.hinge_slices, eps)] if solver == 'proxsuite' \
            else []
        self.solver = solver

    def bounds(self, f_max):
        """
        Return the bounds F_min <= F <= F_max(L) (>= 0: the force law's shape is).

        Where F_max < F_min the muscle is pinned at F_max.
        """
        return np.minimum(self.f_min, f_max), f_max

    def allocate(self, tau, state) -> Allocation:
        """tau: the 6 joint torques; state: a MuscleState."""
        return self.allocate_lists(np.asarray(tau, dtype=float).tolist(),
                                   [a.tolist() for a in state.torque_maps],
                                   state.f_max.tolist())

    def allocate_lists(self, tau, blocks, f_max, grams=None, target=None) -> Allocation:
        """
        Allocate in the loop form, on lists of floats.

        tau (6), each hinge's torque map A_h as its 3 rows, F_max (10); grams: per hinge
        (A_h A_h^T, A_h target) as MuscleEvaluator.evaluate_step gives them with the same
        target (ActiveSetQP.solve_lists), or None. target: the tensions aimed at (10, a list),
        None: this allocator's f_pre (a co-contraction excitation varies it).
        """
        f_min = self.f_min
        # bounds() on floats
        if min(f_max) > f_min:
            lower, (lo1, lo2) = self._lower, self._lower_hinges
        else:
            lower = [f if f < f_min else f_min for f in f_max]
            lo1, lo2 = lower[:self._split], lower[self._split:]
        k = self._split
        tau1, tau2, hi1, hi2 = tau[:3], tau[3:], f_max[:k], f_max[k:]
        pre1, pre2 = self._f_pre_hinges if target is None else (target[:k], target[k:])
        start1 = start2 = None
        if self.hinges:             # proxsuite finds the working set, the exact QP polishes
            h1, h2 = self.hinges
            start1 = h1.working_set(np.array(blocks[0]), np.array(tau1), np.array(lo1),
                                    np.array(hi1), np.array(pre1))
            start2 = h2.working_set(np.array(blocks[1]), np.array(tau2), np.array(lo2),
                                    np.array(hi2), np.array(pre2))
        gram1, gram2 = (None, None) if grams is None else grams
        qp1, qp2 = self.qps
        x1, r1, _, ok1 = qp1.solve_lists(blocks[0], tau1, lo1, hi1, pre1, start1, gram1)
        x2, r2, _, ok2 = qp2.solve_lists(blocks[1], tau2, lo2, hi2, pre2, start2, gram2)
        a, b, c = r1
        d, e, f = r2
        both = np.array(x1 + x2 + r1 + r2)         # one array, two views: one numpy call
        return Allocation(both[:self.n], both[self.n:],
                          (a * a + b * b + c * c > _TOL2, d * d + e * e + f * f > _TOL2),
                          ok1 and ok2, lower, f_max)

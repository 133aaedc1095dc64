"""Muscle force allocation: tensions that produce a joint torque, within each muscle's reach.

Eq. 8's (J^T)^-1 does not exist for 4 or 6 muscles on 3 degrees of freedom, and muscles only
pull. Per hinge h (torque tau_h = A_h F_h with A_h = -J_h^T, 3 x n_h) this solves

    min_F  1/2 |F - F_pre|^2 + 1/(2 eps_h) |A_h F - tau_h|^2     s.t.  F_min <= F <= F_max(L)

a strictly convex box-constrained QP. The torque term is a heavy penalty (a slack with weight
1/eps): when tau_h is reachable the solution meets it to within about 1e-9 of its size and is the
reachable tension set closest to the pretension; when it is not, the solution gives (up to the
same tiny bias) the closest reachable torque, the hinge is flagged saturated, and nothing raises.
The two hinges are independent; A = diag(A_1, A_2) (6 x 10) solves both at once.

Two solvers, verified against each other and against independent references in the tests:
- `ActiveSetQP` (default): an exact primal active-set method. With the bounds of the working set
  fixed, the free tensions are F_f = F_pre,f + A_f^T lam with (A_f A_f^T + eps I) lam =
  tau - A_w F_w - A_f F_pre,f: one 3x3 solve per hinge (cofactors; LU when fewer than three
  muscles of a hinge are free and the block is nearly singular). It starts from the previous
  step's working set, so a control step usually takes one iteration.
- `ProxsuiteHinge`: proxsuite's dense QP on the slack form (x = [F; s], A_h F + s = tau_h, weight
  1/eps_p on |s|^2 with eps_p = 1e-6 for proxsuite's conditioning), warm-started from its
  previous result, its iterations capped, then polished by the exact active-set method from the
  active set it found (usually one iteration).
"""

from dataclasses import dataclass

import numpy as np

#: Relative weight of the torque equality: eps = EPS_REL * trace(A A^T) / 3.
EPS_REL = 1e-9
#: A hinge is saturated when the unreached torque exceeds this (N m).
SATURATION_TOL_NM = 1e-6


@dataclass
class QPResult:
    tensions: np.ndarray       # (n,) N
    residual: np.ndarray       # (m,) tau - A F: torque not reached, N m
    iterations: int
    converged: bool

    @property
    def saturated(self) -> bool:
        return bool(self.residual @ self.residual > SATURATION_TOL_NM ** 2)


def _solve3(m, b, i=0, rows=None, vec=None):
    """Solve the symmetric positive definite 3x3 block m[i:i+3, i:i+3] x = b[i:i+3] by
    cofactors (a quarter of np.linalg.solve's cost at this size) as a tuple; LU with pivoting
    when the block is nearly singular. rows, vec: m.tolist() and b.tolist() if at hand."""
    if rows is None:
        rows, vec, i0 = m[i:i + 3, i:i + 3].tolist(), b[i:i + 3].tolist(), 0
    else:
        i0 = i
    r0, r1, r2 = rows[i0], rows[i0 + 1], rows[i0 + 2]
    a11, a12, a13 = r0[i0], r0[i0 + 1], r0[i0 + 2]
    a22, a23, a33 = r1[i0 + 1], r1[i0 + 2], r2[i0 + 2]
    c11 = a22 * a33 - a23 * a23
    c12 = a13 * a23 - a12 * a33
    c13 = a12 * a23 - a13 * a22
    det = a11 * c11 + a12 * c12 + a13 * c13
    if not det > 1e-9 * a11 * a22 * a33:
        return tuple(np.linalg.solve(m[i:i + 3, i:i + 3], b[i:i + 3]).tolist())
    c22 = a11 * a33 - a13 * a13
    c23 = a12 * a13 - a11 * a23
    c33 = a11 * a22 - a12 * a12
    x, y, z = vec[i0], vec[i0 + 1], vec[i0 + 2]
    inv = 1.0 / det
    return ((c11 * x + c12 * y + c13 * z) * inv, (c12 * x + c22 * y + c23 * z) * inv,
            (c13 * x + c23 * y + c33 * z) * inv)


class ActiveSetQP:
    """Exact primal active-set solver of the allocation QP for a block-diagonal A whose blocks
    are 3 rows each (one hinge, or both), warm-started from the previous working set."""

    def __init__(self, n: int, eps_rows, max_iter: int = None):
        self.n = n
        self.eps = np.asarray(eps_rows, dtype=float)
        self.m = self.eps.size
        if self.m % 3:
            raise ValueError("rows come in blocks of 3 (one hinge each)")
        self._eps_diag = np.diag(self.eps)
        self.max_iter = max_iter or 4 * n + 8
        self.state = np.zeros(n, dtype=np.int8)     # -1 at lower, +1 at upper, 0 free
        self._at_bound = False                      # self.state.any()

    def reset(self) -> None:
        self.state[:] = 0
        self._at_bound = False

    def _dual(self, mat, rhs):
        rows, vec = mat.tolist(), rhs.tolist()
        out = []
        for i in range(0, self.m, 3):
            out.extend(_solve3(mat, rhs, i, rows, vec))
        return np.array(out)

    def solve(self, a, tau, lower, upper, target, state=None) -> QPResult:
        pinned = lower >= upper                     # a muscle without reach stays at F_max
        any_pinned = bool(np.logical_or.reduce(pinned))
        if state is None and not any_pinned and not self._at_bound:
            # the usual control step: nothing was at a bound; if nothing is now, one solve
            lam = self._dual(a @ a.T + self._eps_diag, tau - a @ target)
            x = target + a.T @ lam
            if (x >= lower).all() and (x <= upper).all():
                return QPResult(x, tau - a @ x, 1, True)
        s = self.state.copy() if state is None else np.array(state, dtype=np.int8)
        if any_pinned:
            s[pinned] = -1
        # a feasible start: the working set's bounds, the clipped target elsewhere
        x = np.minimum(np.maximum(target, lower), upper)
        if s.any():
            x = np.where(s < 0, lower, np.where(s > 0, upper, x))
        converged = False
        it = 0
        while it < self.max_iter:
            it += 1
            free = s == 0
            all_free = bool(free.all())
            if all_free:                            # nothing at a bound (the usual step)
                af, r, tf, xf, lo, hi = a, tau, target, x, lower, upper
            else:
                af, tf, xf = a[:, free], target[free], x[free]
                lo, hi = lower[free], upper[free]
                r = tau - a @ np.where(free, 0.0, x)
            lam = self._dual(af @ af.T + self._eps_diag, r - af @ tf)
            cand = tf + af.T @ lam
            if (cand >= lo).all() and (cand <= hi).all():
                if all_free:
                    x = cand
                    converged = True
                    break
                x[free] = cand
                grad = x - target - a.T @ lam       # gradient of the objective
                viol = grad * s                     # > 0: the bound holds the muscle back
                if any_pinned:
                    viol[pinned] = 0.0
                j = int(np.argmax(viol))
                if viol[j] <= 1e-9 * (1.0 + abs(grad[j])):
                    converged = True
                    break
                s[j] = 0                            # release the most violated bound
            else:
                # Walk from x towards the candidate up to the first bound it crosses.
                step = cand - xf
                with np.errstate(divide="ignore", invalid="ignore"):
                    ratio = np.where(step < 0, (lo - xf) / step,
                                     np.where(step > 0, (hi - xf) / step, np.inf))
                k = int(np.argmin(ratio))
                alpha = min(max(float(ratio[k]), 0.0), 1.0)
                x[free] = xf + alpha * step
                idx = np.flatnonzero(free)[k]
                if step[k] < 0:
                    s[idx], x[idx] = -1, lower[idx]
                else:
                    s[idx], x[idx] = 1, upper[idx]
        self.state = s
        self._at_bound = bool(s.any())
        return QPResult(x, tau - a @ x, it, converged)


class ProxsuiteHinge:
    """The same QP of one hinge through proxsuite (dense, slack form): its solution's working
    set, which the exact active-set method then polishes (usually in one iteration)."""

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

    __slots__ = ("tensions", "residual", "saturated", "converged", "_lower", "_upper")

    def __init__(self, tensions, residual, saturated, converged, lower, upper):
        self.tensions = tensions   # (10,) N
        self.residual = residual   # (6,) demanded - produced torque, N m
        self.saturated = saturated  # (2,) per hinge: residual above SATURATION_TOL_NM
        self.converged = converged
        self._lower, self._upper = lower, upper

    def torque(self, demanded):
        return demanded - self.residual

    @property
    def at_max(self) -> np.ndarray:
        return self.tensions >= self._upper - 1e-9 * (1.0 + self._upper)

    @property
    def at_min(self) -> np.ndarray:
        return self.tensions <= self._lower + 1e-9 * (1.0 + self._upper)


def penalty_eps(torque_map_block) -> float:
    """The torque-equality weight 1/eps of one hinge: eps = EPS_REL * trace(A A^T) / 3."""
    return EPS_REL * max(float(np.sum(np.square(torque_map_block))) / 3.0, 1e-30)


class MuscleAllocator:
    """Both hinges: torque (6) + MuscleState -> tensions (10). Never raises on finite input.

    The penalty weights are fixed from a reference configuration (`home`, a MuscleState), so
    the objective does not change with q.
    """

    SOLVERS = ("active_set", "proxsuite")

    def __init__(self, hinge_slices, f_min: float, f_pre, home, solver: str = "active_set"):
        if solver not in self.SOLVERS:
            raise ValueError(f"allocation solver {solver!r}: must be one of {self.SOLVERS}")
        self.hinge_slices = tuple(hinge_slices)
        self.f_min = float(f_min)
        self.f_pre = np.asarray(f_pre, dtype=float)
        self.n = self.f_pre.size
        eps = [penalty_eps(block) for block in home.torque_maps]
        self.qp = ActiveSetQP(self.n, np.repeat(eps, 3))
        self.hinges = [ProxsuiteHinge(sl.stop - sl.start, e)
                       for sl, e in zip(self.hinge_slices, eps)] if solver == "proxsuite" \
            else []
        self.solver = solver

    def bounds(self, f_max):
        """F_min <= F <= F_max(L) (>= 0: the force law's shape is); where F_max < F_min the
        muscle is pinned at F_max."""
        return np.minimum(self.f_min, f_max), f_max

    def allocate(self, tau, state) -> Allocation:
        lower, upper = self.bounds(state.f_max)
        start = None
        if self.hinges:                 # proxsuite finds the working set, the exact QP polishes
            start = np.concatenate([
                hinge.working_set(block, tau[h:h + 3], lower[sl], upper[sl], self.f_pre[sl])
                for hinge, block, sl, h in zip(self.hinges, state.torque_maps,
                                               self.hinge_slices, (0, 3))])
        res = self.qp.solve(state.torque_map, tau, lower, upper, self.f_pre, start)
        r2 = (res.residual * res.residual).tolist()
        tol2 = SATURATION_TOL_NM ** 2
        saturated = (r2[0] + r2[1] + r2[2] > tol2, r2[3] + r2[4] + r2[5] > tol2)
        return Allocation(res.tensions, res.residual, saturated, res.converged, lower, upper)

"""Muscle force allocation: tensions that produce a joint torque, within each muscle's reach.

Eq. 8's (J^T)^-1 does not exist for 4 or 6 muscles on 3 degrees of freedom, and muscles only
pull. Per hinge h (torque tau_h = A_h F_h with A_h = -J_h^T, 3 x n_h) this solves

    min_F  1/2 |F - F_pre|^2 + 1/(2 eps) |A_h F - tau_h|^2     s.t.  F_min <= F <= F_max(L)

a strictly convex box-constrained QP. The torque term is a heavy penalty (a slack with weight
1/eps): when tau_h is reachable the solution meets it to within about 1e-9 of its size and is the
reachable tension set closest to the pretension; when it is not, the solution gives (up to the
same tiny bias) the closest reachable torque, the hinge is flagged saturated, and nothing raises.

Two solvers, verified against each other and against an independent reference in the tests:
- `ActiveSetHinge` (default): an exact primal active-set method. With the bounds of the working
  set fixed, the free tensions are F_f = F_pre,f + A_f^T lam with (A_f A_f^T + eps I) lam =
  tau - A_w F_w - A_f F_pre,f: a 3x3 solve (or the |f| x |f| primal system when fewer than three
  muscles are free). It starts from the previous step's working set, so a control step usually
  takes one iteration.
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
class HingeResult:
    tensions: np.ndarray       # (n_h,) N
    residual: np.ndarray       # (3,) tau_h - A_h F: torque not reached, N m
    saturated: bool            # residual above SATURATION_TOL_NM
    iterations: int
    converged: bool


def _solve3(m, b):
    """Solve a symmetric positive definite 3x3 system by cofactors (a quarter of
    np.linalg.solve's cost at this size); LU with pivoting when it is nearly singular."""
    (a11, a12, a13), (_, a22, a23), (_, _, a33) = m.tolist()
    c11 = a22 * a33 - a23 * a23
    c12 = a13 * a23 - a12 * a33
    c13 = a12 * a23 - a13 * a22
    det = a11 * c11 + a12 * c12 + a13 * c13
    if not det > 1e-9 * a11 * a22 * a33:
        return np.linalg.solve(m, b)
    c22 = a11 * a33 - a13 * a13
    c23 = a12 * a13 - a11 * a23
    c33 = a11 * a22 - a12 * a12
    x, y, z = b.tolist()
    inv = 1.0 / det
    return np.array(((c11 * x + c12 * y + c13 * z) * inv,
                     (c12 * x + c22 * y + c23 * z) * inv,
                     (c13 * x + c23 * y + c33 * z) * inv))


class ActiveSetHinge:
    """Exact primal active-set solver of one hinge's allocation QP, warm-started."""

    def __init__(self, n: int, eps: float, max_iter: int = None):
        self.n = n
        self.eps = float(eps)
        self.max_iter = max_iter or 4 * n + 8
        self.state = np.zeros(n, dtype=np.int8)     # -1 at lower, +1 at upper, 0 free
        self._eye3 = np.eye(3)

    def reset(self) -> None:
        self.state[:] = 0

    def solve(self, a, tau, lower, upper, target, state=None) -> HingeResult:
        eps = self.eps
        s = self.state.copy() if state is None else np.array(state, dtype=np.int8)
        pinned = lower >= upper                     # a muscle without reach stays at F_max
        if pinned.any():
            s[pinned] = -1
        x = np.where(s < 0, lower, np.where(s > 0, upper,
                                            np.minimum(np.maximum(target, lower), upper)))
        converged = False
        it = 0
        while it < self.max_iter:
            it += 1
            free = np.flatnonzero(s == 0)
            nf = free.size
            if nf == self.n:                        # nothing at a bound (the usual case)
                af, r, tf, xf, lo, hi = a, tau, target, x, lower, upper
            else:
                fixed = np.flatnonzero(s)
                af, tf, xf = a[:, free], target[free], x[free]
                lo, hi = lower[free], upper[free]
                r = tau - a[:, fixed] @ x[fixed]
            if nf > 3:
                lam = _solve3(af @ af.T + eps * self._eye3, r - af @ tf)
                cand = tf + af.T @ lam
            elif nf > 0:
                cand = np.linalg.solve(af.T @ af + eps * np.eye(nf), eps * tf + af.T @ r)
                lam = (r - af @ cand) / eps
            else:
                cand = tf
                lam = r / eps
            if (cand >= lo).all() and (cand <= hi).all():
                x[free] = cand
                if nf == self.n:
                    converged = True
                    break
                grad = x - target - a.T @ lam       # gradient of the objective
                viol = grad * s                     # > 0: the bound holds the muscle back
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
                idx = free[k]
                if step[k] < 0:
                    s[idx], x[idx] = -1, lower[idx]
                else:
                    s[idx], x[idx] = 1, upper[idx]
        self.state = s
        residual = tau - a @ x
        return HingeResult(x, residual, bool(residual @ residual > SATURATION_TOL_NM ** 2),
                           it, converged)


class ProxsuiteHinge:
    """The same QP through proxsuite (dense, slack form), polished by one exact active-set pass."""

    EPS_P = 1e-6    # proxsuite's own slack weight 1/EPS_P: kept moderate for its conditioning
    MAX_ITER = 100
    MAX_ITER_IN = 50

    def __init__(self, n: int, eps: float):
        import proxsuite
        self._proxsuite = proxsuite
        self.n = n
        self._qp = None
        self._polish = ActiveSetHinge(n, eps)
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

    def solve(self, a, tau, lower, upper, target) -> HingeResult:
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
                # iterations; the polish below finishes exactly from whatever it reached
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
            state = np.where(f <= lower + span, -1, np.where(f >= upper - span, 1, 0))
        except Exception:          # never raise in the loop: polish from the previous state
            self._qp = None
            state = None
        res = self._polish.solve(a, tau, lower, upper, target, state)
        return res


@dataclass
class Allocation:
    tensions: np.ndarray       # (10,) N
    torque: np.ndarray         # (6,) produced by the tensions, N m
    residual: np.ndarray       # (6,) demanded - produced, N m
    saturated: np.ndarray      # (2,) per hinge
    at_max: np.ndarray         # (10,) bool: tension at F_max(L)
    at_min: np.ndarray         # (10,) bool: tension at F_min
    converged: bool


def penalty_eps(torque_map_block) -> float:
    """The torque-equality weight 1/eps of one hinge: eps = EPS_REL * trace(A A^T) / 3."""
    return EPS_REL * max(float(np.sum(np.square(torque_map_block))) / 3.0, 1e-30)


class MuscleAllocator:
    """Both hinges: torque (6) + MuscleState -> tensions (10). Never raises on finite input.

    The penalty weights are fixed from a reference configuration (`home`, a MuscleState), so
    the objective does not change with q. A control step first tries the previous step's working
    sets of both hinges in one block-diagonal 6x6 solve (the usual case: done); when that is not
    optimal, each hinge runs its own active-set iterations.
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
        self._eps6 = np.repeat(eps, 3) * np.eye(6)
        cls = ActiveSetHinge if solver == "active_set" else ProxsuiteHinge
        self.hinges = [cls(sl.stop - sl.start, e) for sl, e in zip(self.hinge_slices, eps)]
        self.solver = solver
        self.fast_path = solver == "active_set"

    def bounds(self, f_max):
        """F_min <= F <= F_max(L); where F_max < F_min the muscle is pinned at F_max."""
        upper = np.maximum(f_max, 0.0)
        return np.minimum(self.f_min, upper), upper

    def allocate(self, tau, state) -> Allocation:
        lower, upper = self.bounds(state.f_max)
        tensions = self._warm_solve(tau, state.torque_map, lower, upper) \
            if self.fast_path else None
        converged = True
        if tensions is None:
            tensions = np.empty(self.n)
            for sl, hinge, block, h in zip(self.hinge_slices, self.hinges, state.torque_maps,
                                           (0, 3)):
                res = hinge.solve(block, tau[h:h + 3], lower[sl], upper[sl], self.f_pre[sl])
                tensions[sl] = res.tensions
                converged = converged and res.converged
        residual = tau - state.torque_map @ tensions
        saturated = np.array([residual[:3] @ residual[:3], residual[3:] @ residual[3:]]) \
            > SATURATION_TOL_NM ** 2
        tol = 1e-9 * (1.0 + upper)
        return Allocation(tensions, tau - residual, residual, saturated,
                          tensions >= upper - tol, tensions <= lower + tol, converged)

    def _warm_solve(self, tau, a, lower, upper):
        """Both hinges with the previous working sets, if that is optimal; else None."""
        s = np.concatenate([h.state for h in self.hinges])
        free = s == 0
        k = self.hinge_slices[0].stop
        if np.count_nonzero(free[:k]) <= 3 or np.count_nonzero(free[k:]) <= 3 \
                or (lower >= upper).any():
            return None
        target = self.f_pre
        x = np.where(s < 0, lower, np.where(s > 0, upper, target))
        af = a[:, free]
        tf = target[free]
        rhs = tau - a @ np.where(free, 0.0, x) - af @ tf
        lam = np.linalg.solve(af @ af.T + self._eps6, rhs)
        cand = tf + af.T @ lam
        if not ((cand >= lower[free]).all() and (cand <= upper[free]).all()):
            return None
        x[free] = cand
        if not free.all():
            grad = x - target - a.T @ lam
            if (grad * s).max() > 1e-9 * (1.0 + np.abs(grad).max()):
                return None
        return x

"""
The paper's Mamdani fuzzy system for the gain changes dKp, dKd (Sec. 3.2.2, Tables 2-3).

Definition (exactly the paper's):
- Inputs E (error) and EC (error rate) on [-6, 6]; outputs dKp and dKd on [-3, 3].
- Seven triangular sets NB NM NS ZO PS PM PB per variable with evenly spaced peaks (-6, -4, ..., 6
  for the inputs, -3, -2, ..., 3 for the outputs); each set's feet are its neighbours' peaks; the
  two end sets are half triangles peaking at the universe's ends.
- Rules: Table 2 (dKp) and Table 3 (dKd), rows E, columns EC.
- min for AND and for implication, max aggregation, centroid defuzzification.
- Inputs saturate at the universe's ends.

Evaluation is exact and closed form, not sampled. Two adjacent output sets overlap only on the
unit interval between their peaks, so the aggregated set is max(a, b) = a + b - min(a, b) there and

    area   = sum_k A(c_k) - sum_k O(c_k, c_k+1)
    moment = sum_k p_k A(c_k) + end corrections - sum_k (p_k + 1/2) O(c_k, c_k+1)

with c_k the clip level of output set k, A(c) = c (2 - c) the area of a unit triangle clipped at c
(half of it for the end sets), and O = m (1 - m), m = min(c_k, c_k+1, 1/2), the area of the two
clipped sets' common part, which is symmetric about the midpoint of the interval. An end set's
moment about its own peak is -+(1 - (1 - c)^3) / 6. All of it is polynomial in c and m, so one
matmul of [c, c^2, c^3, m, m^2] gives area and moment: no output grid, and a few dozen numpy
operations for all joints at once.

The control loop reads the surfaces from a table instead (`FuzzyTable`, from
`PaperFuzzySystem.table()`), as MATLAB's deployment of a fuzzy system does: fixed sets, rules and
defuzzification make dKp, dKd fixed functions of (E, EC). With the peaks 2 apart, in each unit
square between the lines E, EC = -6, -5, ..., 6 the memberships of E and EC are fixed linear
functions whose order (which min, which max, which clip level is below 1/2) changes only on the
square's diagonal (E - EC or E + EC constant). So on each of the square's two triangles every
clip level and overlap is an affine function of E alone or of EC alone, the area and moment
above are a quadratic and a cubic (sums of one-variable ones), and each output is their ratio:
the table holds those polynomials' coefficients, 288 triangles, and a lookup is the inference
itself, evaluated in another order (within TABLE_ERROR_BOUND = 1e-12 fuzzy units: rounding;
test_fuzzy.py checks it at random and adversarial points, and the closed loop on the
benchmark plant runs the same with either). A lookup is a loop over plain floats: on this
machine one numpy call on six numbers costs about what the loop spends on one joint.
"""

import numpy as np

SET_NAMES = ('NB', 'NM', 'NS', 'ZO', 'PS', 'PM', 'PB')
INPUT_RANGE = 6.0
OUTPUT_RANGE = 3.0
#: max |table - exact inference| of either output, fuzzy units (test_fuzzy.py): rounding
TABLE_ERROR_BOUND = 1e-12
_TABLES = {}            # rules -> FuzzyTable: built once per process

# Table 2 (dKp) and Table 3 (dKd): rows E = NB..PB, columns EC = NB..PB.
TABLE_KP = (
    'PB PB PM PM PS ZO ZO',
    'PB PB PM PS PS ZO NS',
    'PM PM PM PS ZO NS NS',
    'PM PM PS ZO NS NM NM',
    'PS PS ZO NS NS NM NM',
    'PS ZO NS NM NM NM NB',
    'ZO ZO NM NM NM NB NB',
)
TABLE_KD = (
    'PS NS NB NB NB NM PS',
    'PS NS NB NM NM NS ZO',
    'ZO NS NM NM NS NS ZO',
    'ZO NS NS NS NS NS ZO',
    'ZO ZO ZO ZO ZO ZO ZO',
    'PB NS PS PS PS PS PB',
    'PB PM PM PM PS PS PB',
)


def rule_matrix(table) -> np.ndarray:
    """Return a rule table as a 7x7 array of output-set indices (0 = NB ... 6 = PB)."""
    rows = [row.split() for row in table]
    if len(rows) != 7 or any(len(r) != 7 for r in rows):
        raise ValueError('a rule table must be 7 rows of 7 set names')
    return np.array([[SET_NAMES.index(name) for name in row] for row in rows])


class PaperFuzzySystem:
    """The two-input two-output Mamdani system; `infer` is vectorized over any number of points."""

    def __init__(self, table_kp=TABLE_KP, table_kd=TABLE_KD):
        self.rules = np.stack([rule_matrix(table_kp), rule_matrix(table_kd)])   # (2, 7, 7)
        self.input_peaks = np.linspace(-INPUT_RANGE, INPUT_RANGE, 7)
        self.output_peaks = np.linspace(-OUTPUT_RANGE, OUTPUT_RANGE, 7)
        # Rule strengths W (n, 49) are gathered per output so that one maximum.reduceat over
        # consecutive groups gives every clip level c_k of both outputs: (n, 14).
        flat = self.rules.reshape(2, 49)
        order, starts = [], []
        for out in range(2):
            for k in range(7):
                idx = np.flatnonzero(flat[out] == k)
                if idx.size == 0:
                    raise ValueError(f'output set {SET_NAMES[k]} has no rule; reduceat needs one')
                starts.append(len(order))
                order.extend(idx.tolist())
        self._order = np.array(order)
        self._starts = np.array(starts)
        # Memberships as max(0, 1 - |x/2 - p/2|) (feet at the neighbouring peaks, 2 apart).
        self._half_peaks = self.input_peaks / (self.input_peaks[1] - self.input_peaks[0])
        self._half_range = INPUT_RANGE / (self.input_peaks[1] - self.input_peaks[0])
        self._sums = self._centroid_matrix()

    def table(self) -> 'FuzzyTable':
        """
        Return the table of this system's surfaces (exact: `FuzzyTable`).

        It is built once per process and rule base.
        """
        key = self.rules.tobytes()
        if key not in _TABLES:
            _TABLES[key] = FuzzyTable(self)
        return _TABLES[key]

    def _centroid_matrix(self) -> np.ndarray:
        """
        (33, 2) matrix turning [c, c^2, c^3, m, m^2] into (area, moment) of the aggregate.

        Clipped unit triangle at level c about its peak p: area 2c - c^2, moment p (2c - c^2).
        End sets (half triangles): area c - c^2/2 and moment p (c - c^2/2) +- (3c - 3c^2 + c^3)/6
        (+ for NB at the left end, - for PB). Common part of neighbours k, k+1 at
        m = min(c_k, c_k+1, 1/2): area m - m^2, moment (p_k + 1/2)(m - m^2), subtracted.
        """
        p = self.output_peaks
        weight = np.ones(7)
        weight[[0, -1]] = 0.5
        mat = np.zeros((33, 2))
        mat[0:7, 0], mat[7:14, 0] = 2.0 * weight, -weight
        mat[0:7, 1], mat[7:14, 1] = 2.0 * weight * p, -weight * p
        for col, sign in ((0, 1.0), (6, -1.0)):
            mat[col, 1] += sign * 3.0 / 6.0
            mat[7 + col, 1] -= sign * 3.0 / 6.0
            mat[14 + col, 1] += sign * 1.0 / 6.0
        mid = 0.5 * (p[:-1] + p[1:])
        mat[21:27, 0], mat[27:33, 0] = -1.0, 1.0
        mat[21:27, 1], mat[27:33, 1] = -mid, mid
        return mat

    # ----------------------------------------------------------------------------- fuzzification
    def memberships(self, x) -> np.ndarray:
        """Degrees of membership of (saturated) inputs in NB..PB: shape x.shape + (7,)."""
        h = np.asarray(x, dtype=float) * 0.5
        h = np.minimum(np.maximum(h, -self._half_range), self._half_range)
        return np.maximum(1.0 - np.abs(h[..., None] - self._half_peaks), 0.0)

    def clip_levels(self, e, ec) -> np.ndarray:
        """
        Clip levels of the output sets for 1-D inputs.

        Shape (2n, 7), rows (dKp, dKd) of point 0, then of point 1, ...
        """
        n = len(e)
        h = np.concatenate((e, ec)) * 0.5
        h = np.minimum(np.maximum(h, -self._half_range), self._half_range)
        mu = np.maximum(1.0 - np.abs(h[:, None] - self._half_peaks), 0.0)        # (2n, 7)
        w = np.minimum(mu[:n, :, None], mu[n:, None, :]).reshape(n, 49)   # rule strengths
        c = np.maximum.reduceat(np.take(w, self._order, axis=1), self._starts, axis=1)
        return c.reshape(2 * n, 7)

    # ------------------------------------------------------------------------- defuzzification
    def defuzzify(self, c) -> np.ndarray:
        """Exact centroid of the max-aggregated clipped output sets (c: (m, 7) clip levels)."""
        am = self._area_moment(c)
        return am[:, 1] / am[:, 0]

    def _area_moment(self, c) -> np.ndarray:
        """(m, 2) area and moment of the aggregated output sets of clip levels c (m, 7)."""
        c2 = c * c
        m = np.minimum(np.minimum(c[:, :-1], c[:, 1:]), 0.5)
        return np.concatenate((c, c2, c2 * c, m, m * m), axis=1) @ self._sums

    def aggregate(self, e, ec) -> np.ndarray:
        """
        Area and moment of the aggregated output sets for 1-D inputs of length n.

        Shape (2n, 2): rows (dKp, dKd) of point 0, then of point 1, ...; columns area, moment
        (the centroid is their ratio).
        """
        return self._area_moment(self.clip_levels(np.asarray(e, dtype=float),
                                                  np.asarray(ec, dtype=float)))

    def infer_flat(self, e: np.ndarray, ec: np.ndarray) -> np.ndarray:
        """
        Infer on the fast path for 1-D float arrays of equal length n.

        Returns (2n,) = dKp, dKd of point 0, then of point 1, ...
        """
        return self.defuzzify(self.clip_levels(e, ec))

    def infer(self, e, ec):
        """(dKp, dKd) in fuzzy units for inputs E and EC (same shape; any values, saturated)."""
        shape = np.shape(e)
        e = np.ravel(np.asarray(e, dtype=float))
        ec = np.ravel(np.asarray(ec, dtype=float))
        if e.shape != ec.shape:
            raise ValueError(f'E and EC must have the same shape, got {shape} and {np.shape(ec)}')
        out = self.defuzzify(self.clip_levels(e, ec)).reshape(-1, 2)
        return out[:, 0].reshape(shape), out[:, 1].reshape(shape)

    def surface(self, step: float = 0.1):
        """
        Return the control surfaces on the grid E, EC = -6:step:6 (as MATLAB's gensurf).

        e, ec, dkp, dkd as flat arrays, E varying slowest.
        """
        n = int(round(2 * INPUT_RANGE / step)) + 1
        axis = np.linspace(-INPUT_RANGE, INPUT_RANGE, n)
        e, ec = np.meshgrid(axis, axis, indexing='ij')
        dkp, dkd = self.infer(e.ravel(), ec.ravel())
        return e.ravel(), ec.ravel(), dkp, dkd


class FuzzyTable:
    """
    dKp, dKd of a PaperFuzzySystem in closed form per triangle: the inference, not a fit of it.

    Unit square (i, j) of the universe spans E in [-6 + i, -5 + i], EC in [-6 + j, -5 + j],
    local coordinates u, v in [0, 1]. Its kink runs along u = v where i + j is even ("main"),
    else along u + v = 1, and splits it into two triangles (main: u >= v first; else
    u + v <= 1 first). On each triangle every membership is one affine function of u (E's) or
    of v (EC's), and so is every rule strength (the min of one of each), clip level c_k (a max
    of strengths) and overlap m_k (a min of clip levels and 1/2). The aggregate's area and
    moment are sums over the sets of polynomials of one c_k or m_k (degree 2 and 3: no
    products of two), so on the triangle the area is A(u) + B(v), quadratics, the moment
    M(u) + N(v), cubics, and each output their ratio. Per triangle the table holds 5 + 7
    coefficients of each output, taken from the exact area and moment at 10 points inside the
    triangle and checked at 15 others at build time (the build fails if the surface were not of
    this form). A lookup is the inference up to rounding (TABLE_ERROR_BOUND).

    Per output: area = a0 + u (a1 + u a2) + v (b1 + v b2), moment = m0 + u (m1 + u (m2 + u m3))
    + v (n1 + v (n2 + v n3)); the tuple (a0 a1 a2 b1 b2 m0 m1 m2 m3 n1 n2 n3) of dKp, then dKd's.
    """

    #: interior points of each triangle (barycentric, of its three vertices): 10 to solve (7
    #: unknowns at most), 15 to check
    _SOLVE = np.array([(a, b, 6 - a - b) for a in range(1, 6) for b in range(1, 6 - a)]) / 6.0
    _CHECK = np.array([(a, b, 7 - a - b) for a in range(1, 7) for b in range(1, 7 - a)]) / 7.0
    #: vertices (u, v) of the two triangles of a main and of an anti-diagonal unit square
    _VERTICES = {(True, 0): ((0, 0), (1, 0), (1, 1)), (True, 1): ((0, 0), (0, 1), (1, 1)),
                 (False, 0): ((0, 0), (1, 0), (0, 1)), (False, 1): ((1, 0), (0, 1), (1, 1))}

    def __init__(self, system: PaperFuzzySystem):
        units = int(2 * INPUT_RANGE)
        self._units = units
        main = [(i + j) % 2 == 0 for i in range(units) for j in range(units)]
        tris = [None] * (2 * units * units)
        for (is_main, second), verts in self._VERTICES.items():
            verts = np.array(verts, dtype=float)
            cells = [c for c in range(units * units) if main[c] == is_main]
            origin = np.array([(c // units, c % units) for c in cells], dtype=float) - INPUT_RANGE
            solve, check = self._SOLVE @ verts, self._CHECK @ verts       # (10, 2), (15, 2)
            coef = self._solve(system, origin, solve)                       # (cells, 24)
            self._check(system, origin, check, coef)
            for c, row in zip(cells, coef.tolist()):
                tris[2 * c + second] = tuple(row)
        self._main = main
        self._tris = tris

    #: the monomials of the area (5) and of the moment (7), and where each goes in _monomials
    _AREA = (0, 1, 2, 4, 5)          # 1, u, u^2, v, v^2
    _MOMENT = (0, 1, 2, 3, 4, 5, 6)  # 1, u, u^2, u^3, v, v^2, v^3

    @staticmethod
    def _monomials(uv) -> np.ndarray:
        """1, u, u^2, u^3, v, v^2, v^3 of local points (n, 2): (n, 7)."""
        u, v = uv[..., 0], uv[..., 1]
        return np.stack([np.ones_like(u), u, u * u, u * u * u, v, v * v, v * v * v], axis=-1)

    @classmethod
    def _solve(cls, system, origin, local) -> np.ndarray:
        """(cells, 24) coefficients from the exact area and moment at the local points."""
        x = cls._monomials(local)                                         # (10, 7)
        am = system.aggregate(*_points(origin, local))                    # (cells * 10 * 2, 2)
        am = am.reshape(len(origin), len(local), 2, 2)                    # cell, point, out, a/m
        area, moment = (np.linalg.pinv(x[:, idx]) for idx in (cls._AREA, cls._MOMENT))
        return np.concatenate([part for out in range(2) for part in
                               (am[:, :, out, 0] @ area.T, am[:, :, out, 1] @ moment.T)], axis=1)

    @classmethod
    def _check(cls, system, origin, local, coef) -> None:
        """Check the polynomials against the exact area and moment elsewhere in the triangles."""
        x = cls._monomials(local)                                         # (15, 7)
        am = system.aggregate(*_points(origin, local)).reshape(len(origin), len(local), 2, 2)
        for out in range(2):
            c = coef[:, 12 * out:12 * out + 12]
            for k, (cols, idx) in enumerate(((slice(0, 5), cls._AREA),
                                             (slice(5, 12), cls._MOMENT))):
                fit = c[:, cols] @ x[:, idx].T
                if not np.all(np.abs(fit - am[:, :, out, k]) <= 1e-12 * (1 + np.abs(fit))):
                    raise ValueError('fuzzy table: the surface is not of its closed form on the '
                                     'unit triangles (sets not evenly spaced?)')

    def lookup(self, e, ec, ke, kec):
        """
        Return (dKp list, dKd list) at E = ke e, EC = kec ec.

        Sequences of floats, one per point (E and EC saturate at the universe's ends, as the
        inference's inputs do).
        """
        dkp, dkd = [], []
        for x, y, kx, ky in zip(e, ec, ke, kec):
            a0, a1, a2, b1, b2, m0, m1, m2, m3, n1, n2, n3, \
                c0, c1, c2, d1, d2, p0, p1, p2, p3, r1, r2, r3, u, v = \
                self._coefficients(x * kx, y * ky)
            dkp.append((m0 + u * (m1 + u * (m2 + u * m3)) + v * (n1 + v * (n2 + v * n3)))
                       / (a0 + u * (a1 + u * a2) + v * (b1 + v * b2)))
            dkd.append((p0 + u * (p1 + u * (p2 + u * p3)) + v * (r1 + v * (r2 + v * r3)))
                       / (c0 + u * (c1 + u * c2) + v * (d1 + v * d2)))
        return dkp, dkd

    def _coefficients(self, x, y):
        """Return the triangle's 24 coefficients and (u, v) of the point E = x, EC = y."""
        top = INPUT_RANGE
        u, v = x + top, y + top
        last = self._units - 1
        if not u > 0.0:                 # below the universe, or NaN: never raise in a loop
            i, u = 0, 0.0
        elif u >= 2.0 * top:
            i, u = last, 1.0
        else:
            i = int(u)
            u -= i
        if not v > 0.0:
            j, v = 0, 0.0
        elif v >= 2.0 * top:
            j, v = last, 1.0
        else:
            j = int(v)
            v -= j
        c = i * self._units + j
        c += c + ((u < v) if self._main[c] else (u + v > 1.0))
        return self._tris[c] + (u, v)

    def gains(self, e, ec, ke, kec, kp, sp, kd, sd):
        """
        Return lists Kmp = kp + sp dKp, Kmd = kd + sd dKd (each >= 0) at E = ke e, EC = kec ec.

        FuzzyTuner.gain_lists' gains in one pass (the same operations as lookup, then as the
        tuner's): the control loop's form. The coefficient tuples and the saturation are
        lookup's (_coefficients), inlined: a call per joint costs as much as the arithmetic.
        """
        tris, main, units = self._tris, self._main, self._units
        top, span, last = INPUT_RANGE, 2.0 * INPUT_RANGE, self._units - 1
        kmp, kmd = [], []
        for x, y, kx, ky, p, s_p, d, s_d in zip(e, ec, ke, kec, kp, sp, kd, sd):
            u = x * kx + top
            v = y * ky + top
            if not u > 0.0:
                i, u = 0, 0.0
            elif u >= span:
                i, u = last, 1.0
            else:
                i = int(u)
                u -= i
            if not v > 0.0:
                j, v = 0, 0.0
            elif v >= span:
                j, v = last, 1.0
            else:
                j = int(v)
                v -= j
            c = i * units + j
            c += c + ((u < v) if main[c] else (u + v > 1.0))
            a0, a1, a2, b1, b2, m0, m1, m2, m3, n1, n2, n3, \
                c0, c1, c2, d1, d2, p0, p1, p2, p3, r1, r2, r3 = tris[c]
            g = p + s_p * ((m0 + u * (m1 + u * (m2 + u * m3)) + v * (n1 + v * (n2 + v * n3)))
                           / (a0 + u * (a1 + u * a2) + v * (b1 + v * b2)))
            kmp.append(g if g > 0.0 else 0.0)
            g = d + s_d * ((p0 + u * (p1 + u * (p2 + u * p3)) + v * (r1 + v * (r2 + v * r3)))
                           / (c0 + u * (c1 + u * c2) + v * (d1 + v * d2)))
            kmd.append(g if g > 0.0 else 0.0)
        return kmp, kmd

    def infer(self, e, ec):
        """As PaperFuzzySystem.infer (arrays of one shape, fuzzy units), from the table."""
        shape = np.shape(e)
        e = np.ravel(np.asarray(e, dtype=float)).tolist()
        ec = np.ravel(np.asarray(ec, dtype=float)).tolist()
        if len(e) != len(ec):
            raise ValueError(f'E and EC must have the same shape, got {shape} and {np.shape(ec)}')
        ones = [1.0] * len(e)
        dkp, dkd = self.lookup(e, ec, ones, ones)
        return np.array(dkp).reshape(shape), np.array(dkd).reshape(shape)


def _points(origin, local):
    """E, EC of every local point (n, 2) in every unit square at origin (cells, 2): flat."""
    pts = origin[:, None, :] + local[None, :, :]
    return pts[..., 0].ravel(), pts[..., 1].ravel()

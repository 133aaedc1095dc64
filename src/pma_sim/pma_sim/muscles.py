"""The plant's own copy of the muscle force model, vectorized over the ten muscles.

Force from pressure and tendon length through the model's contraction definition
(active length = tendon length - connector length; eps = (L0 - active) / L0) and each muscle's
Tondu-Lopez coefficients from pma_description, times the plant's pma_force_scale:

    F = P S(L),   S(L) = s pi r0^2 (a (1 - k eps)^2 - b)  below the zero-force contraction
                  S(L) = 0                               beyond it (slack: the muscle only pulls)

eps is affine in the tendon length L, so 1 - k eps = c0 + c1 L with folded coefficients.
`linearize` gives S and dS/dL at a length: MuJoCo applies the force as an affine-gain tendon
actuator, P (S(L0) + S'(L0) (L - L0)), re-linearized by the plant every two physics steps; the
second-order term it leaves out is below 1e-4 of the force at 8 rad/s joint speed (0.2 m/s of
tendon), far inside the model's own uncertainty.
No rclpy import.
"""

import numpy as np


class MuscleForces:
    def __init__(self, model, force_scale: float = 1.0):
        """model: a pma_description ShoulderModel (its muscles, lengths and force models)."""
        self.n = model.n_muscles
        self.nominal_length = np.array(model.nominal_length, dtype=float)
        self.connector_length = np.array(model.connector_length, dtype=float)
        self.force_scale = float(force_scale)
        fms = [m.type.force_model for m in model.params.muscles]
        k = np.array([fm.k for fm in fms])
        area = np.array([fm.area_m2 for fm in fms]) * self.force_scale
        l0, lc = self.nominal_length, self.connector_length
        # 1 - k eps = 1 - k (L0 - L + Lc) / L0 = c0 + c1 L
        self._c1 = k / l0
        self._c0 = 1.0 - k - k * lc / l0
        self._a = area * np.array([fm.a for fm in fms])
        self._b = area * np.array([fm.b for fm in fms])
        self._2ac1 = 2.0 * self._a * self._c1
        # Taut only while 1 - k eps > sqrt(b / a), i.e. below the zero-force contraction: past
        # it the quadratic rises again, a branch with no physical meaning (eps near 1 and
        # beyond, the connectors touching), where the muscle is slack.
        self._x_slack = np.sqrt(self._b / self._a)

    def contractions(self, lengths) -> np.ndarray:
        active = np.asarray(lengths, dtype=float) - self.connector_length
        return (self.nominal_length - active) / self.nominal_length

    def linearize(self, lengths):
        """(S, dS/dL) at the tendon lengths: force per pascal (N/Pa) and its length slope."""
        x = np.multiply(lengths, self._c1)
        x += self._c0
        ds = self._2ac1 * x
        s = self._a * x
        s *= x
        s -= self._b
        taut = x > self._x_slack
        s *= taut
        ds *= taut
        return s, ds

    def tension(self, pressure, lengths) -> np.ndarray:
        """Muscle tensions (N, >= 0) at pressures (Pa) and tendon lengths (m)."""
        return np.asarray(pressure, dtype=float) * self.linearize(lengths)[0]

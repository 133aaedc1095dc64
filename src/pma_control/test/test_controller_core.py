"""ControllerCore: pretension before a reference, tracking, and bad input held and counted."""

import numpy as np
import pytest

from pma_control.controller_core import ControllerConfig, ControllerCore
from pma_control.laws import derive_fuzzy_factors
from rigid_plant import paper_trajectory

KP, KD = np.full(6, 800.0), np.full(6, 68.0)


def _config(law="fuzzy", **kw):
    base = dict(law=law, kp=KP, kd=KD, factors=derive_fuzzy_factors(KP, KD), pretension_n=0.0,
                valve_lag_s=0.03, lag_filter_s=0.005)
    base.update(kw)
    return ControllerConfig(**base)


@pytest.fixture
def core(model):
    return ControllerCore(model, _config())


def test_pretension_before_a_reference(core, model):
    cmd = core.step(0.0, np.zeros(6), np.zeros(6))
    assert cmd.status == "pretension"
    np.testing.assert_allclose(cmd.tensions, model.params.pretension_n)
    np.testing.assert_allclose(cmd.pressures, model.muscle_pressure(cmd.tensions, np.zeros(6)))
    np.testing.assert_allclose(cmd.torque, model.muscle_torque(np.zeros(6), cmd.tensions),
                               atol=1e-12)


def test_pretension_parameter_overrides_the_model(model):
    core = ControllerCore(model, _config(pretension_n=80.0))
    assert np.allclose(core.step(0.0, np.zeros(6), np.zeros(6)).tensions, 80.0)


def test_tracking_command_realizes_the_law_torque(core, model):
    core.set_reference(paper_trajectory(), start_time=None)
    q = np.full(6, 0.01)
    first = core.step(5.0, q, np.zeros(6))            # starts the reference at t = 5
    assert first.status == "track" and core.reference_time(5.5) == pytest.approx(0.5)
    cmd = core.step(5.002, q, np.zeros(6))
    np.testing.assert_allclose(model.muscle_torque(q, cmd.tensions), cmd.torque, atol=1e-6)
    assert not cmd.saturated.any()
    assert np.all(cmd.pressures >= 0) and np.all(cmd.pressures <= model.p_max)
    assert not np.allclose(cmd.kp, KP)                # fuzzy tuning in use


def test_ctc_uses_the_fixed_gains(model):
    core = ControllerCore(model, _config("ctc"))
    core.set_reference(paper_trajectory(), 0.0)
    cmd = core.step(0.1, np.full(6, 0.01), np.zeros(6))
    np.testing.assert_array_equal(cmd.kp, KP)
    np.testing.assert_array_equal(cmd.kd, KD)


@pytest.mark.parametrize("q,qd,reason", [
    (np.full(6, np.nan), np.zeros(6), "non_finite"),
    (np.zeros(6), np.array([0, 0, np.inf, 0, 0, 0]), "non_finite"),
    (np.full(6, 10.0), np.zeros(6), "out_of_range"),
    (np.zeros(6), np.full(6, 1e6), "out_of_range"),
    (np.zeros(5), np.zeros(6), "wrong_size"),
    (np.zeros((6, 1)), np.zeros(6), "wrong_size"),
    (["a"] * 6, np.zeros(6), "wrong_type"),
])
def test_bad_states_hold_the_last_safe_command_and_count(core, q, qd, reason):
    core.set_reference(paper_trajectory(), 0.0)
    good = core.step(0.1, np.full(6, 0.01), np.zeros(6))
    held = core.step(0.102, q, qd)
    assert held.status == "hold" and held.reason == reason and held.t == 0.102
    np.testing.assert_array_equal(held.pressures, good.pressures)
    assert core.rejections[reason] == 1


def test_a_bad_first_state_holds_the_pretension(core, model):
    held = core.step(0.0, np.full(6, np.nan), np.zeros(6))
    assert held.status == "hold"
    np.testing.assert_allclose(held.tensions, model.params.pretension_n)


def test_hostile_states_never_leave_the_pressure_bounds(core, model, rng):
    core.set_reference(paper_trajectory(), 0.0)
    values = [np.nan, np.inf, -np.inf, 1e308, -1e308, 0.0, 3.0, -3.0, 1e-300]
    for k in range(300):
        q = rng.choice(values, 6) if k % 3 else rng.uniform(-0.5, 0.5, 6)
        qd = rng.choice(values, 6) if k % 5 else rng.uniform(-5, 5, 6)
        cmd = core.step(0.002 * k, q, qd)
        assert np.all(cmd.pressures >= 0) and np.all(cmd.pressures <= model.p_max)
        assert np.all(np.isfinite(cmd.pressures))
    assert sum(core.rejections.values()) == core.stats["holds"] > 0


def test_invalid_configuration_is_refused_and_the_old_one_kept(core):
    with pytest.raises(ValueError, match="law"):
        core.configure(_config(law="pid"))
    with pytest.raises(ValueError, match="kp"):
        core.configure(_config(kp=np.full(5, 1.0)))
    with pytest.raises(ValueError, match="lag"):
        core.configure(_config(lag_filter_s=0.0))
    assert core.config.law == "fuzzy"

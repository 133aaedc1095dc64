"""The MuJoCo plant against the controller's model: statics, force scaling, friction, sensing."""

import dataclasses

import numpy as np
from pma_sim.plant import Plant
from pma_sim.plant_file import PlantConfig
import pytest
from scipy.optimize import nnls

EXACT = {'pressure_resolution_pa': 0.0}        # no D/A steps: compare with the model exactly


def gravity_allocation(model, q):
    """
    Tensions holding q against gravity (-J^T F = G), and their pressures.

    Each at least the largest floor that the geometry allows (min_tension_n if it can); pressures
    by the model's inverse.
    """
    a = -model.muscle_jacobian(q).T
    g = model.gravity(q)
    for floor in model.params.min_tension_n * np.array([1.0, 0.5, 0.25, 0.0]):
        x, res = nnls(a, g - a @ np.full(model.n_muscles, floor))
        if res < 1e-9:
            return floor + x, model.muscle_pressure(floor + x, q)
    pytest.fail(f'gravity at q = {q} cannot be held by pulling muscles')


def euler_angles(plant):
    return plant.ground_truth()[0]


def test_gravity_allocation_holds_the_arm_still(params, model):
    q0 = np.zeros(6)
    tensions, pressures = gravity_allocation(model, q0)
    plant = Plant(params, PlantConfig(**EXACT), 1000.0, initial_pressure_pa=pressures)
    assert np.allclose(plant.tension, tensions, rtol=1e-9)
    free = Plant(params, PlantConfig(**EXACT), 1000.0, initial_pressure_pa=0.0)
    plant.forward()
    free.forward()
    # the plant's muscle torques cancel the plant's gravity: no acceleration at the start ...
    assert np.abs(plant.data.qacc).max() < 1e-6 * np.abs(free.data.qacc).max()
    worst = 0.0
    for _ in range(150):                                   # ... and it stays put for 0.3 s
        plant.step(None, 2)
        worst = max(worst, np.abs(euler_angles(plant)).max())
    assert worst < 1e-6
    free.step(None, 300)
    assert np.abs(euler_angles(free)).max() > 1e-2            # unsupported, it falls


def test_d_a_quantization_torque_stays_within_half_a_code(params, model):
    q0 = np.zeros(6)
    _, pressures = gravity_allocation(model, q0)
    plant = Plant(params, PlantConfig(), 1000.0, initial_pressure_pa=pressures)
    plant.forward()
    lsb = plant.p_max / 4095
    assert np.all(np.abs(plant.pressure - pressures) <= lsb / 2 + 1e-9)
    mass = np.zeros((6, 6))
    import mujoco
    mujoco.mj_fullM(plant.mj, plant.data, mass)
    torque_error = mass @ plant.data.qacc                 # the exact pressures give qacc = 0
    shape = plant.muscles.linearize(plant.data.ten_length)[0]
    bound = np.abs(model.muscle_jacobian(q0)).T @ (shape * lsb / 2)   # at q = 0, dofs = Euler
    assert np.all(np.abs(torque_error) <= bound + 1e-12)
    assert np.abs(torque_error).max() > 0                  # the D/A is really there


@pytest.mark.parametrize('scale', [1.0, 0.9])
def test_force_model_and_its_scale(params, model, scale):
    plant = Plant(params, PlantConfig(pma_force_scale=scale, **EXACT), 1000.0,
                  initial_pressure_pa=np.linspace(1e5, 7e5, 10))
    rng = np.random.default_rng(3)
    for q in rng.uniform(-0.15, 0.15, size=(5, 6)):
        plant.set_state(q)
        expected = scale * model.muscle_force(plant.pressure, q)
        assert np.allclose(plant.tension, expected, rtol=1e-10, atol=1e-9)
        # what MuJoCo applies: the same pull on every tendon
        assert np.allclose(-plant.data.actuator_force, expected, rtol=1e-10, atol=1e-9)
        assert np.all(plant.data.actuator_force <= 0.0)


def test_force_linearized_in_length_stays_within_2e_4_of_the_exact_law(params):
    """
    The force MuJoCo applies, linearized up to two steps earlier, is the exact law's.

    After each step, its actuator forces and tendon lengths are those of the step's start; compare
    with the exact law there, mid-motion.
    """
    plant = Plant(params, PlantConfig(**EXACT), 1000.0, initial_pressure_pa=3e5)
    plant.set_state(np.zeros(6), np.array([0.0, 1.0, 0.5, 0.3, -1.0, 1.0]))   # rad/s
    fastest = 0.0
    for _ in range(20):
        plant.step(None, 1)
        applied = -plant.data.actuator_force
        exact = plant.muscles.tension(plant.pressure, plant.data.ten_length)
        assert np.all(np.abs(applied - exact) <= 2e-4 * exact)
        assert np.abs(exact).min() > 1.0                      # the muscles are really pulling
        fastest = max(fastest, np.abs(plant.data.qvel).max())
    assert fastest > 5.0                                      # and fast (rad/s)


def test_mass_inertia_and_com_perturbations(params):
    nominal = Plant(params, PlantConfig())
    cfg = PlantConfig(mass_scale=1.15, inertia_scale=1.2, com_offset_m=(0.0, 0.0, 0.003))
    plant = Plant(params, cfg)
    for body in ('scapula', 'humerus'):
        a, b = nominal.mj.body(body), plant.mj.body(body)
        assert b.mass[0] == pytest.approx(1.15 * a.mass[0])
        assert np.allclose(b.inertia, 1.2 * a.inertia)
        assert np.allclose(b.ipos, a.ipos + [0.0, 0.0, 0.003])


def test_ground_truth_round_trip_and_end_point(params, model):
    plant = Plant(params, PlantConfig())
    rng = np.random.default_rng(7)
    for _ in range(5):
        q, qd = rng.uniform(-0.2, 0.2, 6), rng.uniform(-1, 1, 6)
        plant.set_state(q, qd)
        gq, gqd = plant.ground_truth()
        assert np.allclose(gq, q, atol=1e-12) and np.allclose(gqd, qd, atol=1e-12)
        assert np.allclose(plant.end_point(), model.end_point(q), atol=1e-12)


def zero_gravity(params):
    return dataclasses.replace(params, gravity_m_s2=np.zeros(3))


SPIN = np.array([2.0, -2.0, 2.0, 3.0, -3.0, 3.0])     # Euler rates at q = 0 (rad/s)


def coast(plant, steps, friction_power):
    """
    Kinetic energy lost coasting (vented muscles, no gravity) and the friction's work.

    The work the friction law predicts, integrated with the trapezoid rule over every step.
    """
    plant.set_state(np.zeros(6), SPIN)
    ke0 = plant.kinetic_energy()
    work = 0.0
    for _ in range(steps):
        w = plant.data.qvel.copy()
        plant.step(None, 1)
        work += 0.5 * (friction_power(w) + friction_power(plant.data.qvel)) * plant.dt
    return ke0, ke0 - plant.kinetic_energy(), work


def test_viscous_friction_dissipates_b_w_squared(params):
    b = 0.05
    plant = Plant(zero_gravity(params), PlantConfig(joint_viscous_friction=b, joint_stop_rad=0.0),
                  1000.0, 0.0)
    ke0, lost, work = coast(plant, 200, lambda w: b * w @ w)
    assert lost > 0.1 * ke0                               # it does slow down noticeably
    assert lost == pytest.approx(work, rel=0.02)
    free = Plant(zero_gravity(params), PlantConfig(joint_stop_rad=0.0), 1000.0, 0.0)
    ke0, lost, _ = coast(free, 200, lambda w: 0.0)
    assert abs(lost) < 0.01 * ke0                         # no friction: energy is kept


def test_coulomb_friction_dissipates_c_abs_w_while_sliding(params):
    c = 0.02
    cfg = PlantConfig(joint_coulomb_friction=c, joint_stop_rad=0.0)   # a free coast
    v0 = cfg.joint_coulomb_velocity_rad_s
    plant = Plant(zero_gravity(params), cfg, 1000.0, 0.0)
    ke0, lost, work = coast(plant, 200, lambda w: c * np.sum(w * np.tanh(w / v0)))
    assert lost > 0.1 * ke0
    assert lost == pytest.approx(work, rel=0.02)


def test_coulomb_friction_holds_against_a_smaller_torque(params):
    """Gravity (about 1 N m here) against 5 N m of friction: creeps at most v0 atanh(G/c)."""
    held = Plant(params, PlantConfig(joint_coulomb_friction=5.0), 1000.0, 0.0)
    held.step(None, 500)
    fallen = Plant(params, PlantConfig(), 1000.0, 0.0)
    fallen.step(None, 500)
    assert np.abs(euler_angles(fallen)).max() > 0.3
    assert np.abs(euler_angles(held)).max() < 0.01
    assert np.abs(held.data.qvel).max() < 0.01


def test_observing_the_plant_never_changes_its_motion(params):
    import os

    from pma_sim.plant_file import load_plant
    bench = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', 'pma_bringup',
                         'config', 'plant_benchmark.yaml')
    a, b = (Plant(params, load_plant(bench), 1000.0, 1.5e5) for _ in range(2))
    rng = np.random.default_rng(1)
    for k in range(100):
        cmd = rng.uniform(0.5e5, 3e5, 10)
        a.step(cmd, 2)
        b.step(cmd, 2)
        b.end_point(), b.tension, b.muscle_paths(), b.kinetic_energy()   # look at b only
    assert np.array_equal(a.data.qpos, b.data.qpos) and np.array_equal(a.pressure, b.pressure)


def test_muscle_is_slack_beyond_its_zero_force_contraction(params, model):
    plant = Plant(params, PlantConfig())
    m = plant.muscles
    fm = params.muscles[0].type.force_model
    eps0 = fm.zero_force_contraction()
    l0, lc = m.nominal_length[0], m.connector_length[0]
    for eps in (eps0 - 0.01, eps0 + 0.01, 0.6, 1.0, 1.5):     # 1.0: no active length left
        lengths = np.full(10, lc + l0 * (1 - eps))
        lengths[1:] = plant.data.ten_length[1:]
        f = m.tension(np.full(10, 5e5), lengths)[0]
        assert (f > 0) == (eps < eps0), (eps, f)


def test_joint_stop_bounds_each_ball_rotation(params):
    stop = 0.3
    plant = Plant(params, PlantConfig(joint_stop_rad=stop), 1000.0, initial_pressure_pa=8e5)
    worst = 0.0
    for _ in range(1000):
        plant.step(None, 2)
        w1, w2 = abs(plant.data.qpos[0]), abs(plant.data.qpos[4])
        worst = max(worst, 2 * np.arccos(min(1.0, w1)), 2 * np.arccos(min(1.0, w2)))
    assert stop * 0.9 < worst < stop + 0.03          # reached and held (a stiff soft limit)
    assert plant.instabilities == 0


def test_the_nominal_plant_has_the_ball_joints_stops(params):
    """Check a nominal plant driven at full pressure stops at 0.4 rad, not at 180 deg."""
    config = PlantConfig()
    assert config.joint_stop_rad == 0.4
    plant = Plant(params, config, 1000.0, initial_pressure_pa=8e5)
    pressures = np.r_[8e5, 0.0, 8e5, 0.0, 8e5, 0.0, 0.0, 8e5, 0.0, 8e5]   # one side of each
    worst = 0.0
    for _ in range(1000):
        plant.step(pressures, 2)
        w1, w2 = abs(plant.data.qpos[0]), abs(plant.data.qpos[4])
        worst = max(worst, 2 * np.arccos(min(1.0, w1)), 2 * np.arccos(min(1.0, w2)))
    assert worst < 0.4 * 1.5          # a soft limit: one side at full pressure, 0.50 measured
    assert plant.instabilities == 0

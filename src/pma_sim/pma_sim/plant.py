"""The simulated rig: MuJoCo shoulder with ball joints, valves, muscles, friction and IMUs.

The MJCF comes from pma_description.mjcf.build_mjcf(params, ball_joints=True) with the plant
file's perturbations applied to the link inertias; its ten tendon motors are turned into the
valve-and-muscle actuators. Each physics step (1 kHz by default), inside MuJoCo:
  lag input u (valves.py: clamp, D/A, hysteresis, delay) -> first-order lag (actuator dynamics
  `filterexact`, state = pressure P) -> tension = P S(L) (muscles.py, affine in the tendon length
  L, re-linearized every two steps) -> pull-only tendon force (force range [-max, 0])
plus length-rate damping on the tendons, viscous friction and tanh-smoothed Coulomb friction on
every ball-joint axis. Python runs once per segment of at most two physics steps (a segment ends
where a command takes effect or an IMU sample is due) and renews the force and friction
linearizations every two steps; MuJoCo runs the steps in C.

Ground truth q, qd are X-Y-Z Euler angles and rates from the ball quaternions and body rates;
the end point is the `end_point` site. No rclpy import.
"""

import dataclasses
import math

import mujoco
import numpy as np

from pma_description import ShoulderModel
from pma_description.mjcf import build_mjcf, euler_to_qpos
from pma_description.rotations import (body_rate_to_euler_rate, euler_rate_matrix,
                                       matrix_to_euler_xyz, quat_to_matrix)

from .imu import ImuSample, ImuSampler, joint_states
from .muscles import MuscleForces
from .plant_file import PlantConfig
from .valves import Valves

MAX_SEGMENT_STEPS = 2          # physics steps between re-linearizations of force and friction
MAX_TENSION_N = 2000.0         # actuator force limit, far above any muscle's (about 630 N)
_warnings = {"count": 0, "last": ""}


def _on_mujoco_warning(text: str) -> None:
    """Keep MuJoCo warnings in memory (its default writes MUJOCO_LOG.TXT into the cwd)."""
    _warnings["count"] += 1
    _warnings["last"] = text


def perturb_params(params, config: PlantConfig):
    """The shoulder parameters with the plant file's mass, inertia and COM changes applied."""
    links = {name: dataclasses.replace(
        link, mass_kg=link.mass_kg * config.mass_scale,
        inertia_kg_m2=link.inertia_kg_m2 * config.inertia_scale,
        com_m=link.com_m + np.asarray(config.com_offset_m, dtype=float))
        for name, link in params.links.items()}
    return dataclasses.replace(params, links=links)


def build_plant_model(params, config: PlantConfig, dt: float) -> mujoco.MjModel:
    """The MuJoCo model of the plant: generated MJCF, perturbed inertias, valve actuators."""
    spec = mujoco.MjSpec.from_string(build_mjcf(perturb_params(params, config), ball_joints=True,
                                                timestep=dt, max_tension_n=MAX_TENSION_N))
    p_max = {m.name: m.p_max_pa for m in params.muscles}
    for act in spec.actuators:
        if config.valve_time_constant_s > 0:
            act.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
            act.dynprm[0] = config.valve_time_constant_s
            act.actearly = True            # the step's force uses the pressure at its end
        act.gaintype = mujoco.mjtGain.mjGAIN_AFFINE
        act.biastype = mujoco.mjtBias.mjBIAS_NONE
        act.ctrllimited = True
        act.ctrlrange = [0.0, p_max[act.name]]
        act.forcelimited = True
        act.forcerange = [-MAX_TENSION_N, 0.0]
    if config.joint_stop_rad > 0:
        for joint in spec.joints:                   # a ball's range bounds its rotation angle
            joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.range = [0.0, config.joint_stop_rad]
            joint.solref_limit = [4 * dt, 1.0]      # a hard stop: as stiff as the step allows
            joint.solimp_limit = [0.99, 0.999, 0.001, 0.5, 2.0]
    model = spec.compile()
    model.tendon_damping[:] = config.pma_damping_n_s_m
    model.dof_damping[:] = config.joint_viscous_friction
    return model


class Plant:
    def __init__(self, params, config: PlantConfig = PlantConfig(),
                 physics_rate_hz: float = 1000.0, initial_pressure_pa=0.0):
        dt_ns = 1e9 / physics_rate_hz if physics_rate_hz > 0 else 0.5
        if abs(dt_ns - round(dt_ns)) > 1e-6:
            raise ValueError(f"physics_rate_hz {physics_rate_hz}: the step must be a whole "
                             "number of nanoseconds (e.g. 500, 1000, 2000 Hz)")
        self.dt_ns = int(round(dt_ns))
        self.dt = self.dt_ns * 1e-9
        self.physics_rate_hz = float(physics_rate_hz)
        self.params = params
        self.config = config
        self.model = ShoulderModel(params)          # contraction definition and force models
        self.muscle_names = list(self.model.muscle_names)
        self.p_max = np.array(self.model.p_max, dtype=float)
        if mujoco.get_mju_user_warning() is None:
            mujoco.set_mju_user_warning(_on_mujoco_warning)
        self.mj = build_plant_model(params, config, self.dt)
        self.data = mujoco.MjData(self.mj)
        self._lag = self.mj.na > 0
        self._viscous = float(config.joint_viscous_friction)
        self._coulomb = float(config.joint_coulomb_friction)
        self._v0 = float(config.joint_coulomb_velocity_rad_s)
        self.valves = Valves(self.p_max, self.dt, config.valve_delay_s,
                             config.pressure_resolution_pa, config.valve_hysteresis_pa,
                             initial_pressure_pa)
        self.muscles = MuscleForces(self.model, config.pma_force_scale)
        self.imu = ImuSampler(config.imu_rate_hz, physics_rate_hz, config.imu_angle_noise_rad,
                              config.imu_rate_noise_rad_s, config.seed)
        self._sensor_adr = [(self.mj.sensor(f"{s}_orientation").adr[0],
                             self.mj.sensor(f"{s}_gyro").adr[0]) for s in ("scapula", "humerus")]
        self._end_site = self.mj.site("end_point").id
        self._link_bodies = [self.mj.body("scapula").id, self.mj.body("humerus").id]
        self._muscle_sites = np.array([[self.mj.site(f"{n}_origin").id,
                                        self.mj.site(f"{n}_insertion").id]
                                       for n in self.muscle_names])
        self.step_count = 0
        self.instabilities = 0                      # MuJoCo resets after a diverged step
        self.imu_sample: ImuSample = None
        self._fresh = False                         # derived quantities match the state
        self._linearized_at = -MAX_SEGMENT_STEPS    # step of the last force linearization
        self.data.ctrl[:] = self.valves.setpoint
        if self._lag:
            self.data.act[:] = self.valves.setpoint
        self._settle()

    # ---------------------------------------------------------------------------- stepping
    @property
    def time_ns(self) -> int:
        return self.step_count * self.dt_ns

    @property
    def time(self) -> float:
        return self.step_count * self.dt

    @property
    def pressure(self) -> np.ndarray:
        """Pressure in every muscle now (Pa): the lag's state (what the valve's sensor reads)."""
        return (self.data.act if self._lag else self.data.ctrl).copy()

    @property
    def tension(self) -> np.ndarray:
        """Muscle tensions (N) at the current pressures and tendon lengths."""
        self._ensure_forward()
        return self.muscles.tension(self.pressure, self.data.ten_length)

    def set_command(self, command_pa):
        """Hold a commanded pressure vector; returns (n above P_max, n below 0), both clamped."""
        return self.valves.set_command(command_pa, self.step_count)

    def step(self, command_pa=None, n_steps: int = 1):
        """Optionally take a new command, then advance n_steps physics steps.

        Returns the clamp counts of the command ((0, 0) without one).
        """
        counts = (0, 0) if command_pa is None else self.set_command(command_pa)
        bad = mujoco.mjtWarning.mjWARN_BADQACC
        resets = self.data.warning[bad].number
        target = self.step_count + int(n_steps)
        while self.step_count < target:
            k = self.step_count
            age = k - self._linearized_at           # a linearization serves at most MAX steps
            n = min(MAX_SEGMENT_STEPS if age >= MAX_SEGMENT_STEPS else MAX_SEGMENT_STEPS - age,
                    target - k)
            if self.imu.next_step > k:
                n = min(n, self.imu.next_step - k)
            change = self.valves.next_change(k)
            if change is not None:
                n = min(n, change - k)
            self._segment(n)
        self.instabilities += int(self.data.warning[bad].number - resets)
        self._fresh = False
        self._settle()
        return counts

    def _segment(self, n: int) -> None:
        """n physics steps with the lag input held; the force and friction linearizations are
        renewed when they are MAX_SEGMENT_STEPS old (so observing never changes the physics)."""
        m, d = self.mj, self.data
        renew = self.step_count - self._linearized_at >= MAX_SEGMENT_STEPS
        if renew and self._coulomb > 0:
            self._coulomb_friction(m, d)
        mujoco.mj_step1(m, d)                       # tendons and sensors of the current state
        if self.step_count >= self.imu.next_step:
            self._sample_imu()
        d.ctrl[:] = self.valves.setpoint_at(self.step_count)
        if renew:
            self._linearize_force(m, d)
            self._linearized_at = self.step_count
        mujoco.mj_step2(m, d)
        if n > 1:
            mujoco.mj_step(m, d, n - 1)
        self.step_count += n

    def _linearize_force(self, m, d) -> None:
        """Actuator gain affine in the tendon length: force = -P (S + S' (L - L_now))."""
        length = d.ten_length
        s, ds = self.muscles.linearize(length)
        gain = m.actuator_gainprm
        gain[:, 0] = ds * length - s
        gain[:, 1] = -ds

    def _coulomb_friction(self, m, d) -> None:
        """-c tanh(w / v0) on every dof, linearized at the segment's start velocity w0.

        The slope goes into dof_damping, which `implicitfast` integrates implicitly, so the steep
        part near w = 0 stays stable at 1 kHz; qfrc_applied carries the rest:
        force = -b w - c tanh(w0 / v0) - slope (w - w0). (Six values: a plain loop is cheaper
        than numpy calls.)
        """
        c, inv_v0, b = self._coulomb, 1.0 / self._v0, self._viscous
        applied, damping = [], []
        for w in d.qvel.tolist():
            th = math.tanh(w * inv_v0)
            slope = c * inv_v0 * (1.0 - th * th)
            applied.append(slope * w - c * th)
            damping.append(slope + b)
        d.qfrc_applied[:] = applied
        m.dof_damping[:] = damping

    def forward(self) -> None:
        """Bring every derived quantity of `data` (sites, tendons, actuator forces, qacc) to the
        current state; the accessors below do this themselves."""
        self._ensure_forward()

    def _ensure_forward(self) -> None:
        """Derived quantities (sites, sensors, tendons, forces, qacc) of the current state.

        The force is linearized at this very state for them, and the stepping's own
        linearization put back afterwards."""
        if not self._fresh:
            m, d = self.mj, self.data
            held = m.actuator_gainprm[:, :2].copy()
            mujoco.mj_fwdPosition(m, d)
            self._linearize_force(m, d)
            mujoco.mj_forward(m, d)
            m.actuator_gainprm[:, :2] = held
            self._fresh = True

    def _settle(self) -> None:
        """Take an IMU sample due now: only the kinematics its sensors need (attitude, body
        rate) are brought to the current state."""
        if self.step_count >= self.imu.next_step:
            m, d = self.mj, self.data
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
            mujoco.mj_sensorPos(m, d)
            mujoco.mj_comVel(m, d)
            mujoco.mj_sensorVel(m, d)
            self._sample_imu()

    def _sample_imu(self) -> None:
        s = self.data.sensordata
        quat = [s[a:a + 4].tolist() for a, _ in self._sensor_adr]
        rate = [s[g:g + 3].tolist() for _, g in self._sensor_adr]
        self.imu_sample = self.imu.sample(self.time_ns, quat, rate)

    # ---------------------------------------------------------------------------- state
    def set_state(self, q, qd=None) -> None:
        """Put the arm at Euler angles q (6) with Euler rates qd (6); for tests and resets."""
        q = np.asarray(q, dtype=float)
        qd = np.zeros(6) if qd is None else np.asarray(qd, dtype=float)
        self.data.qpos[:] = euler_to_qpos(q)
        self.data.qvel[:3] = euler_rate_matrix(q[:3]) @ qd[:3]
        self.data.qvel[3:] = euler_rate_matrix(q[3:]) @ qd[3:]
        self._linearized_at = -MAX_SEGMENT_STEPS
        self._fresh = False
        self._ensure_forward()

    def ground_truth(self):
        """True (q[6], qd[6]): X-Y-Z Euler angles (rad) and their rates (rad/s)."""
        qpos, qvel = self.data.qpos, self.data.qvel
        q1 = matrix_to_euler_xyz(quat_to_matrix(qpos[0:4]))
        q2 = matrix_to_euler_xyz(quat_to_matrix(qpos[4:8]))
        qd1 = body_rate_to_euler_rate(q1, qvel[0:3])
        qd2 = body_rate_to_euler_rate(q2, qvel[3:6])
        return np.concatenate([q1, q2]), np.concatenate([qd1, qd2])

    def end_point(self) -> np.ndarray:
        """O4 in the trunk frame (m)."""
        self._ensure_forward()
        return self.data.site_xpos[self._end_site].copy()

    def joint_states(self):
        """(q, qd) from the latest IMU sample (sample and hold), as the rig measures them."""
        return joint_states(self.imu_sample)

    def link_origins(self) -> np.ndarray:
        """(2, 3): O2 (scapula) and O3 (humerus) in the trunk frame (m)."""
        self._ensure_forward()
        return self.data.xpos[self._link_bodies].copy()

    def muscle_paths(self) -> np.ndarray:
        """(10, 2, 3): origin and insertion of every muscle in the trunk frame (m)."""
        self._ensure_forward()
        return self.data.site_xpos[self._muscle_sites].copy()

    def kinetic_energy(self) -> float:
        self._ensure_forward()
        m = np.zeros((self.mj.nv, self.mj.nv))
        mujoco.mj_fullM(self.mj, self.data, m)
        v = self.data.qvel
        return float(0.5 * v @ m @ v)

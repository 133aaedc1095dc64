"""
The planner's settings.

Their one source is the node's schema (planner_parameters.yaml: types, defaults, descriptions,
ranges): the node declares its parameters from it, the CLI makes its options of it.
"""

from dataclasses import dataclass, replace

from pma_description.param_schema import load_file_values, load_schema

NODE_NAME = 'planner'
#: Most points of a planned trajectory (lead-in + duration at rate_hz). Each setting alone may be
#: in range while their product is not: 10 h at 2 kHz would be 72 million points, gigabytes of
#: message and minutes of planning. The controller parses a reference off its control thread
#: (20 000 points in 10-35 ms); 20 000 is 200 s at 100 Hz (the paper's runs: 1 400 points).
MAX_POINTS = 20_000


#: Every setting's type, default, description and range (pma_description.param_schema).
SCHEMA = load_schema('pma_planner', NODE_NAME)
SETTINGS = tuple(SCHEMA.specs())


@dataclass(frozen=True)
class PlanConfig:
    scenario: str
    method: str
    circle_radius_m: float
    circle_offset_x_m: float
    period_s: float
    amplitude_rad: float
    frequency_hz: float
    duration_s: float
    rate_hz: float
    lead_in_s: float
    step_start: bool
    population: int
    generations: int
    stall_generations: int
    seed: int
    tolerance_m: float
    fit_tolerance_m: float
    params_file: str
    trajectory_file: str

    def with_(self, **changes) -> 'PlanConfig':
        return replace(self, **changes)

    def validate(self) -> 'PlanConfig':
        """Raise ValueError naming the first setting that is missing, mistyped or out of range."""
        SCHEMA.check({s.name: getattr(self, s.name) for s in SETTINGS})
        length = self.effective_lead_in_s + self.duration_s
        points = length * self.rate_hz + 1
        if points > MAX_POINTS:
            raise ValueError(f'lead_in_s + duration_s = {length:g} s at rate_hz '
                             f'{self.rate_hz:g} makes {points:.0f} points, more than '
                             f'{MAX_POINTS}: lower duration_s or rate_hz')
        return self

    @property
    def effective_lead_in_s(self) -> float:
        return 0.0 if self.step_start else float(self.lead_in_s)


def load_config(path: str = None, **overrides) -> PlanConfig:
    """
    Return the schema's defaults as a PlanConfig, with overrides, validated.

    `path`: a ROS parameters file (`planner: ros__parameters:`) whose values override the
    defaults (any subset of them).
    """
    params = SCHEMA.defaults()
    if path:
        params.update(load_file_values(SCHEMA, path))
    unknown = sorted(set(overrides) - set(params))
    if unknown:
        raise ValueError(f'unknown setting {unknown[0]!r}')
    params.update(overrides)
    # YAML and callers write 1.0e-3 and 12 alike: floats where the schema says double
    params = {k: float(v) if SCHEMA.spec(k).type == 'double' and isinstance(v, int)
              and not isinstance(v, bool) else v for k, v in params.items()}
    return PlanConfig(**params).validate()

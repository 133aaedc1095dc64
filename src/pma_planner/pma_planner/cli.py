"""
pma-plan: plan a reference offline, write its CSV and figure, print the error table.

Defaults are the planner node's (its schema, planner_parameters.yaml); options override them. On a
planning failure it prints the error, writes nothing and exits with status 2.
"""

import argparse
import math
import sys

from .config import load_config, SCHEMA
from .plan import plan, PlanningError


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='pma-plan', description=__doc__.strip().splitlines()[0])
    p.add_argument('--scenario', choices=SCHEMA.spec('scenario').choices)
    p.add_argument('--method', choices=SCHEMA.spec('method').choices, help='circle IK method')
    p.add_argument('--circle-radius-mm', type=float)
    p.add_argument('--circle-offset-mm', type=float, help='x offset of the circle plane')
    p.add_argument('--period-s', type=float, help='circle period')
    p.add_argument('--amplitude-deg', type=float, help='joint-sine amplitude')
    p.add_argument('--frequency-hz', type=float, help='joint-sine frequency')
    p.add_argument('--duration-s', type=float, help='steady part after the lead-in')
    p.add_argument('--rate-hz', type=float)
    p.add_argument('--lead-in-s', type=float)
    p.add_argument('--step-start', action='store_true', default=None,
                   help="the paper's step onto the reference instead of the lead-in")
    p.add_argument('--seed', type=int)
    p.add_argument('--generations', type=int, help='GA generation limit')
    p.add_argument('--population', type=int, help='GA population')
    p.add_argument('--params-file', help='shoulder parameters YAML')
    p.add_argument('--out', required=True, metavar='DIR', help='output directory')
    return p


def _overrides(args) -> dict:
    scale = {'circle_radius_mm': ('circle_radius_m', 1e-3),
             'circle_offset_mm': ('circle_offset_x_m', 1e-3),
             'amplitude_deg': ('amplitude_rad', math.pi / 180.0)}
    out = {}
    for key, value in vars(args).items():
        if value is None or key == 'out':
            continue
        if key in scale:
            name, factor = scale[key]
            out[name] = value * factor
        else:
            out[key] = value
    return out


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        cfg = load_config(**_overrides(args))
        result = plan(cfg)
    except (PlanningError, ValueError, OSError) as exc:
        print(f'pma-plan: error: {exc}', file=sys.stderr)
        print('pma-plan: nothing written', file=sys.stderr)
        return 2
    from .output import write_outputs  # matplotlib only when there is something to draw
    csv_path, png_path = write_outputs(result, args.out)
    s = result.summary()
    what = cfg.scenario + (f' ({cfg.method})' if cfg.scenario == 'circle' else '')
    print(f"planned {what}: {s['samples']} samples over {s['duration_s']:.2f} s "
          f"(lead-in {s['lead_in_s']:.2f} s) in {s['planning_time_s']:.2f} s, fit: {s['fit']}")
    print(result.error_table())
    print(f'wrote {csv_path}')
    print(f'wrote {png_path}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

# The `description_publisher` node's parameters: the one source of their types, defaults,
# descriptions and validation (generate_parameter_library's schema;
# pma_description/param_schema.py).
# config/<node>.yaml and the README's table are generated from it:
# `python3 -m pma_description.param_schema --write`. SI units, radians.
description_publisher:
  params_file:
    type: string
    default_value: ''
    description: 'Shoulder parameters YAML; empty: the installed default (share/pma_description/config/shoulder.yaml)'
    read_only: true

# Defaults of the `description_publisher` node (pma_ros).
# Generated from pma_ros/description_publisher_parameters.yaml by
# `python3 -m pma_description.param_schema --write`: edit the schema, not this file.
# A parameters file: copy it to override any of them (--params-file).
description_publisher:
  ros__parameters:
    # Shoulder parameters YAML; empty: the installed default
    # (share/pma_description/config/shoulder.yaml)
    params_file: ''

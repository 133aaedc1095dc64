# The default `overrides:=` file of the launch files: overrides nothing. A per-run file has the
# same layout, e.g.
#   controller:
#     ros__parameters:
#       law: fuzzy
/**:
  ros__parameters: {}

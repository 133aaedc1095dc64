# The bionic PMA shoulder: the single source of truth for geometry, inertias and muscles.
# SI units (m, kg, kg m^2, Pa, N). Frames (REP-103: x forward, y left, z up): frame 1 = trunk at O1,
# the centre of the trunk base ellipse (x along its long axis); frame 2 = scapula at O2 (ball hinge I);
# frame 3 = humerus at O3 (ball hinge II). All frames coincide in orientation at the home pose q = 0.
# How these numbers were chosen: see README.md (section 'The shoulder model').
schema_version: 1
base_ellipse_m: {semi_major: 0.1, semi_minor: 0.07}
hinge1_m: [0.0, 0.0, 0.17]
hinge2_m: [0.07, 0.0, 0.0]
end_point_m: [0.25, 0.0, 0.0]
joint_limit_rad: 0.2094
gravity_m_s2: [0.0, 0.0, -9.81]
links:
  scapula:
    mass_kg: 0.35
    com_m: [0.03, 0.0, -0.01]
    inertia_kg_m2: [0.0004, 0.0006, 0.0006, 0, 0, 0]
  humerus:
    mass_kg: 0.45
    com_m: [0.11, 0.0, 0.0]
    inertia_kg_m2: [0.00025, 0.0032, 0.0032, 0, 0, 0]
muscle_types:
  DMSP-10-110:
    nominal_length_m: 0.11
    inner_radius_m: 0.005
    max_contraction: 0.25
    max_stretch: 0.03
    force_model: &id001 {a: 11.298611, b: 0.839105, k: 3.474267}
  DMSP-10-55:
    nominal_length_m: 0.055
    inner_radius_m: 0.005
    max_contraction: 0.25
    max_stretch: 0.03
    force_model: *id001
muscles:
- name: pma_1
  hinge: 1
  type: DMSP-10-110
  origin_m: [0.1, 0.0, 0.0]
  insertion_m: [-0.0163, 0.0063, -0.0054]
  connector_length_m: 0.09387
  p_max_pa: 800000.0
- name: pma_2
  hinge: 1
  type: DMSP-10-55
  origin_m: [0.0, 0.07, 0.0]
  insertion_m: [0.0021, -0.0089, -0.0011]
  connector_length_m: 0.13237
  p_max_pa: 800000.0
- name: pma_3
  hinge: 1
  type: DMSP-10-110
  origin_m: [-0.1, 0.0, 0.0]
  insertion_m: [-0.0058, 0.0136, -0.0001]
  connector_length_m: 0.08717
  p_max_pa: 800000.0
- name: pma_4
  hinge: 1
  type: DMSP-10-55
  origin_m: [-0.0, -0.07, 0.0]
  insertion_m: [0.0119, -0.0027, -0.0041]
  connector_length_m: 0.12689
  p_max_pa: 800000.0
- name: pma_5
  hinge: 2
  type: DMSP-10-110
  origin_m: [-0.0113, 0.03828, 0.0221]
  insertion_m: [0.04, 0.0, 0.0262]
  connector_length_m: 0.02222
  p_max_pa: 800000.0
- name: pma_6
  hinge: 2
  type: DMSP-10-110
  origin_m: [-0.0113, 0.0, 0.0442]
  insertion_m: [0.04, 0.02269, 0.0131]
  connector_length_m: 0.02222
  p_max_pa: 800000.0
- name: pma_7
  hinge: 2
  type: DMSP-10-110
  origin_m: [-0.0113, -0.03828, 0.0221]
  insertion_m: [0.04, -0.02269, -0.0131]
  connector_length_m: 0.02222
  p_max_pa: 800000.0
- name: pma_8
  hinge: 2
  type: DMSP-10-110
  origin_m: [-0.0113, -0.03828, -0.0221]
  insertion_m: [0.04, -0.02269, 0.0131]
  connector_length_m: 0.02222
  p_max_pa: 800000.0
- name: pma_9
  hinge: 2
  type: DMSP-10-110
  origin_m: [-0.0113, -0.0, -0.0442]
  insertion_m: [0.04, 0.02269, -0.0131]
  connector_length_m: 0.02222
  p_max_pa: 800000.0
- name: pma_10
  hinge: 2
  type: DMSP-10-110
  origin_m: [-0.0113, 0.03828, -0.0221]
  insertion_m: [0.04, -0.0, -0.0262]
  connector_length_m: 0.02222
  p_max_pa: 800000.0
pretension_n: 60.0
min_tension_n: 20.0
force_closure_radius_nm: {hinge1: 1.0, hinge2: 4.0}

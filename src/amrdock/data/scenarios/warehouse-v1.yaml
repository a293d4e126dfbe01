# warehouse-v1: about 40 x 25 m. South: an open staging area with the dock on
# the south wall. Middle-west: three pallet-rack rows with 2.5 m aisles.
# North-west: a 3.5 m corridor along the long, featureless north wall.
# East: a feature-rich "building" (rooms, pillars, shelving) entered through
# a door in its south wall. Poses are [x_m, y_m, yaw_deg] in map.
id: warehouse-v1
version: 1
description: Warehouse with rack aisles, pallets, mannequins, a featureless corridor, a building area and one dock.
seed: 0
robot: amr-v1
world:
  size: [40.0, 25.0]
  wall_height_m: 6.0
  rack_rows:
    - {name: rack_a, start: [3.0, 8.0], bays: 7}
    - {name: rack_b, start: [3.0, 11.6], bays: 7}
    - {name: rack_c, start: [3.0, 15.2], bays: 7}
  boxes:
    # corridor along the north wall (the featureless wall on its other side)
    - {name: corridor_wall, center: [12.0, 21.4], size: [24.0, 0.2, 3.0], kind: wall}
    # building shell: west and north walls, south wall with a door at x 27..29
    - {name: bld_wall_w, center: [26.0, 14.0], size: [0.2, 14.0, 3.0], kind: building}
    - {name: bld_wall_n, center: [33.0, 21.0], size: [14.0, 0.2, 3.0], kind: building}
    - {name: bld_wall_s1, center: [26.5, 7.0], size: [1.0, 0.2, 3.0], kind: building}
    - {name: bld_wall_s2, center: [34.5, 7.0], size: [11.0, 0.2, 3.0], kind: building}
    # interior partition with a gap on the east side
    - {name: bld_part_1, center: [31.5, 14.0], size: [11.0, 0.2, 2.5], kind: building}
    - {name: bld_part_2, center: [33.0, 17.5], size: [0.2, 3.0, 2.5], kind: building}
    # pillars and furniture: a feature-rich area
    - {name: bld_pillar_1, center: [30.0, 10.5], size: [0.4, 0.4, 3.0], kind: building}
    - {name: bld_pillar_2, center: [34.0, 10.5], size: [0.4, 0.4, 3.0], kind: building}
    - {name: bld_pillar_3, center: [30.0, 18.0], size: [0.4, 0.4, 3.0], kind: building}
    - {name: bld_pillar_4, center: [36.5, 18.0], size: [0.4, 0.4, 3.0], kind: building}
    - {name: bld_desk_1, center: [37.5, 9.0], size: [1.6, 0.8, 0.75], kind: clutter}
    - {name: bld_desk_2, center: [39.0, 8.4], size: [0.8, 1.6, 0.75], yaw_deg: 10.0, kind: clutter}
    - {name: bld_shelf_1, center: [27.0, 19.9], size: [1.6, 0.5, 2.0], kind: rack}
    - {name: bld_shelf_2, center: [39.4, 16.0], size: [0.5, 2.0, 2.0], kind: rack}
    - {name: bld_cabinet, center: [33.8, 12.8], size: [1.0, 0.6, 1.2], yaw_deg: -20.0, kind: clutter}
    # pallets in the south staging area (kept off the dock approach)
    - {name: pallet_s1, center: [5.0, 2.0], size: [1.2, 0.8, 1.1], kind: pallet}
    - {name: pallet_s2, center: [6.5, 2.0], size: [1.2, 0.8, 1.1], kind: pallet}
    - {name: pallet_s3, center: [11.0, 4.2], size: [1.2, 0.8, 0.9], yaw_deg: 15.0, kind: pallet}
    - {name: pallet_s4, center: [14.5, 1.0], size: [0.8, 1.2, 1.4], kind: pallet}
    - {name: pallet_s5, center: [34.0, 3.0], size: [1.2, 0.8, 1.1], yaw_deg: -10.0, kind: pallet}
    - {name: pallet_s6, center: [37.5, 1.5], size: [1.2, 0.8, 1.1], kind: pallet}
    - {name: column_s1, center: [10.0, 6.5], size: [0.5, 0.5, 6.0], kind: building}
    - {name: column_s2, center: [25.0, 4.0], size: [0.5, 0.5, 6.0], kind: building}
  mannequins:
    - {name: worker_1, center: [8.5, 5.5]}
    - {name: worker_2, center: [24.0, 18.0]}
    - {name: worker_3, center: [36.0, 5.0], waypoints: [[36.0, 1.0], [31.0, 1.0]], speed_mps: 0.8}
dock_types:
  aruco_vee3_v1:
    # amrdock's default dock: a 0.18 m DICT_5X5_250 marker (id 7) flat on the backboard between
    # two 0.18 m wings (ids 8, 9) turned 45 deg toward the approach axis (a concave "V"). The
    # angled wings make yaw observable head-on and the rig has no planar flip; chosen by
    # measurement (amrdock.eval.bench_markers, see the perception report). Wing centres at
    # y = +-0.32 m; each wing's inner edge touches the backboard face.
    markers:
      - {id: 7, dictionary: DICT_5X5_250, size_m: 0.18, quiet_zone_m: 0.03, xyz: [0.002, 0.0, 0.35], rpy_deg: [90.0, 0.0, 90.0]}
      - {id: 8, dictionary: DICT_5X5_250, size_m: 0.18, quiet_zone_m: 0.03, xyz: [0.102, 0.32, 0.35], rpy_deg: [90.0, 0.0, 45.0]}
      - {id: 9, dictionary: DICT_5X5_250, size_m: 0.18, quiet_zone_m: 0.03, xyz: [0.102, -0.32, 0.35], rpy_deg: [90.0, 0.0, 135.0]}
    contact_in_dock: [0.90, 0.0, 180.0]
    staging_offset_m: 1.0
    lip_length_m: 0.65  # the front wheels cross its edge 10 cm before the contact
docks:
  - {id: dock_main, type: aruco_vee3_v1, pose: [20.0, 0.3, 90.0]}
starts:
  front_right: [20.8, 2.8, -90.0]
  front_near: [20.0, 5.2, -90.0]
  far_right: [29.0, 2.2, 180.0]
  building_center: [28.0, 10.0, -90.0]
  building_far_left: [38.0, 17.0, 180.0]
routes:
  aisle: [[1.6, 10.35], [23.0, 10.35]]
  wall: [[24.8, 18.5], [24.8, 23.2], [1.5, 23.2]]
  building: [[28.0, 4.5], [28.0, 8.5], [32.0, 8.5], [32.0, 11.6], [36.0, 11.6], [38.3, 14.0], [38.0, 15.5], [35.2, 16.0], [35.0, 19.8], [31.5, 19.8], [28.5, 19.0], [28.5, 15.5]]
  # the demo: from the building out through its door to the dock's staging pose, facing the dock
  to_dock: [[28.0, 10.0], [28.0, 5.5], [20.0, 5.5], [20.0, 2.2]]
noise:
  # the drive as real ones are (issue 10): 30 ms latency, wheel deadband 3 mm/s and 0.5 mm/s
  # steps, per-wheel gain error of std 1 % (about 2 % at 2 sigma), up to 30 % traction lost on the dock lip's edge
  base: {latency_s: 0.03, wheel_deadband_mps: 0.003, wheel_quantum_mps: 0.0005, wheel_gain_std: 0.01, lip_slip_max: 0.3, lip_zone_m: 0.06}

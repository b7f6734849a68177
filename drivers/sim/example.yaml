# lfslam-sim configuration: every key with its default (the values of preset B).
# Use: build/tools/lfslam-sim simulate --config FILE --out DIR. Keys left out keep the preset's
# value; unknown keys and out-of-range values are rejected with the file, key and reason.
preset: B            # A, B, C, LOOP or STATIC: path and people of a dataset (read first)
seed: 1              # everything random: textures, furniture, camera jitter, noise
threads: 0           # render threads; 0: all cores

room:
  width: 12.0        # m along world x
  depth: 9.0         # m along world y
  height: 3.0        # m, floor to ceiling
  furniture: 16      # boxes (cabinets, shelves, tables, crates, pillars), kept 1 m off the path
  texel: 0.004       # m per texture texel (0.001 .. 0.05)
  texture_dir: ""    # folder of PNG/JPEG images to use as textures; empty: procedural
  ambient: 0.45      # share of ambient light (0 .. 1)

array:
  cameras: 5                 # K, left (cam0) to right
  reference: -1              # reference camera; -1: the centre one
  width: 720                 # px
  height: 540                # px
  fx: 890                    # px
  fy: 890                    # px
  cx: -1                     # px; -1: image centre
  cy: -1                     # px; -1: image centre
  baseline: 0.165            # m between adjacent cameras
  distortion: [-0.12, 0.06, 0.0004, -0.0003]  # radtan k1 k2 r1 r2, every camera
  intrinsics_jitter: 0.004   # per-camera relative spread of fx, fy, cx, cy
  rotation_jitter_deg: 0.3   # per-camera mounting rotation spread per axis
  position_jitter: 0.002     # m, per-camera mounting position spread per axis
  noise_sigma: 2.0           # grey levels, sensor noise
  exposure_spread: 0.06      # per-camera gain in 1 +- this
  mount_height: 1.0          # m above the floor

path:
  waypoints: [[1.8, 2.6], [4.5, 3.0], [7.0, 4.8], [9.0, 6.1], [10.2, 6.5]]  # m, world x y
  closed: false              # true: a loop back to the first waypoint
  shuttle: true              # open path: there and back, turning on the spot (A, B, C: true)
  turn_rate_deg: 25          # shuttle: turning speed on the spot, deg/s
  speed: 0.4                 # m/s
  rate_hz: 10                # trigger rate, snapshots per second
  snapshots: 0               # 0: the whole path (a shuttle: there and back)
  sway_deg: 0.6              # pitch/roll sway amplitude
  start_time_ns: 1700000000000000000  # time stamp of snapshot 0

# Giving `people` replaces the preset's list. Kinds: cross (walks across the view, reaching the
# robot's line of sight `distance` m ahead at `time`, optionally pausing there), lead (walks
# ahead of the robot), stand (stands still), path (world waypoints [x, y, t]).
people:
  - {kind: cross, time: 3.0, distance: 2.2, side: 1}
  - {kind: cross, time: 7.0, distance: 3.2, side: -1, pause: 2.5}
  - {kind: cross, time: 7.5, distance: 4.5, side: 1}
  - {kind: lead, time: 12.0, distance: 1.9, lateral: 0.4, duration: 5.0}
  - {kind: cross, time: 19.5, distance: 1.8, side: -1}
  # Every key of a person, with its default:
  # - {kind: cross, time: 0, distance: 3, lateral: 0, side: 1, duration: 5, pause: 0,
  #    speed: 1.2, height: 1.75, waypoints: []}

# lfslamd on the simulated 5-camera array (preset B: people cover up to ~30 % of the view),
# publishing on LCM multicast that stays on this host (ttl=0): the see-through refocused image
# of the static background (REFOCUSED), its depth (DEPTH, millimetres), the reference view,
# statuses, timings and health. `lfslamd --print-default-config` lists every key with its meaning.
driver:
  kind: sim
  sim_preset: B
trigger:
  source: fake
  rate_hz: 10
  realtime: true
pipeline:
  mode: see_through         # or focal_plane, the classic equal-weight refocus
  backend: auto             # OpenCL (PoCL here, a GPU on the robot) or the CPU, the faster
segmentation:
  kind: ground_truth        # the simulator's person masks
lcm:
  url: "udpm://239.255.76.67:7667?ttl=0"
  image_encoding: jpeg

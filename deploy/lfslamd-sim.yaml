# lfslamd on the simulated 5-camera array (preset B: people cover up to ~30 % of the view),
# publishing on LCM multicast that stays on this host (ttl=0). `lfslamd --print-default-config`
# lists every key with its meaning.
driver:
  kind: sim
  sim_preset: B
trigger:
  source: fake
  rate_hz: 10
  realtime: true
pipeline:
  mode: focal_plane
  focal_depth_m: 3.0
lcm:
  url: "udpm://239.255.76.67:7667?ttl=0"
  image_encoding: jpeg

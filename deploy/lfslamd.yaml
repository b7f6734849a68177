# lfslamd on the robot: /etc/lfslam/lfslamd.yaml, a conffile of the lfslam package (an upgrade
# keeps local edits). `lfslamd --print-default-config` lists every key with its default and
# meaning; `lfslamd --check-config /etc/lfslam/lfslamd.yaml` checks an edit (the service runs it
# before every start).
#
# driver: sim until the Aravis camera driver and the GPIO trigger land (their issue): the
# daemon runs the whole pipeline on the simulated 5-camera array, so the service, the bus and
# the subscribers can be brought up and tested on the robot before the cameras are.
driver:
  kind: sim
  sim_preset: B
trigger:
  source: fake
  rate_hz: 10
  realtime: true
pipeline:
  mode: see_through
  backend: auto             # the robot's GPU (OpenCL) or the CPU, whichever measures faster
  device: auto
segmentation:
  kind: fused               # the person network (/usr/share/lfslam/models) with the light
                            # field's geometry, the remembered background and the last
                            # snapshots' people (docs/segmentation.md); needs tracking and
                            # pipeline.memory (both on by default). No ground truth exists
                            # outside the simulator.
lcm:
  # ttl=1: the bus reaches the robot's other computers (tracking back-end, lcm-spy on the
  # operator's laptop) but no router. ttl=0 keeps it on this host.
  url: "udpm://239.255.76.67:7667?ttl=1"
  image_encoding: jpeg

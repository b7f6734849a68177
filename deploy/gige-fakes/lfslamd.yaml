# lfslamd on five Aravis GigE Vision fake cameras (arv-fake-gv-camera-0.8 on 127.0.0.1..5), run by
# tools/run-gige-fakes inside a private network namespace. Real GVCP control and GVSP streams over
# loopback: the rig check for the camera path before the robot (docs/bringup.md).
driver:
  kind: aravis
  calibration: out/gige/calibration/camchain.yaml  # written by tools/run-gige-fakes
  aravis:
    cameras: [{id: 127.0.0.1}, {id: 127.0.0.2}, {id: 127.0.0.3}, {id: 127.0.0.4}, {id: 127.0.0.5}]
    master: 2
    profile: aravis_fake    # the fakes' feature names; they have no trigger wire, so a software
    master_trigger: Software  #   trigger goes to every camera
    width: 240
    height: 180
trigger:
  source: software          # TriggerSoftware on deadlines; free_run: the fakes run free
  # The 0.8 GV fake looks for a TriggerSoftware only every 40 ms (25 Hz), so a frame comes 0 to
  # 40 ms after its trigger, differently on each camera when the commands straddle a poll. At 5 Hz
  # that stays within the time stamp tolerance below (which must be under a quarter period).
  rate_hz: 5
sync:
  # The fakes' 40 ms trigger poll, and their process waking late on a busy 2-core host.
  timestamp_tolerance_ms: 45
segmentation:
  kind: none                # the fakes' test pattern has no people
pipeline:
  mode: focal_plane         # the camera path is under test here; the cheap refocus keeps the CPU
                            #   free for the five fake camera processes
lcm:
  url: "udpm://239.255.76.67:7667?ttl=0"

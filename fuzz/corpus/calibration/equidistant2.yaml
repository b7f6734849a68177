# Stereo pair of wide-angle (about 140 degrees diagonal) equidistant cameras, 640x480. cam1 sits
# 0.12 m along +x and 1 mm along -y of cam0, rotated 0.003 rad about (0.2, 1, 0.1).
cam0:
  cam_overlaps: [1]
  camera_model: pinhole
  distortion_coeffs: [-0.013, 0.021, -0.017, 0.004]
  distortion_model: equidistant
  intrinsics: [330.2, 331.5, 319.4, 240.7]
  resolution: [640, 480]
  rostopic: /cam0/image_raw
cam1:
  T_cn_cnm1:
  - [0.9999956714318179, -0.0002919124405154398, 0.0029277815415186758, -0.12]
  - [0.00029362672494400967, 0.9999997857144465, -0.000585110594352307, 0.001]
  - [-0.002927610113075819, 0.000585967736566592, 0.9999955428604858, 0.0]
  - [0.0, 0.0, 0.0, 1.0]
  cam_overlaps: [0]
  camera_model: pinhole
  distortion_coeffs: [-0.0118, 0.0197, -0.0162, 0.0038]
  distortion_model: equidistant
  intrinsics: [329.6, 330.8, 321.1, 239.2]
  resolution: [640, 480]
  rostopic: /cam1/image_raw

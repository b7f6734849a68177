# 5-camera linear array, 720x540, radtan. Camera n sits 0.165 m along +x of camera n-1 with a small
# rotation: cam1 0.002 rad about z, cam2 -0.0015 rad about y, cam3 0.001 rad about x, cam4
# 0.0025 rad about (1, 1, 1)/sqrt(3). cam0 carries camchain-imucam keys, which are ignored.
cam0:
  T_cam_imu:
  - [0.0, -1.0, 0.0, 0.02]
  - [1.0, 0.0, 0.0, -0.01]
  - [0.0, 0.0, 1.0, 0.0]
  - [0.0, 0.0, 0.0, 1.0]
  cam_overlaps: [1, 2, 3, 4]
  camera_model: pinhole
  distortion_coeffs: [-0.1213, 0.0817, 0.00031, -0.00022]
  distortion_model: radtan
  intrinsics: [889.7, 890.3, 359.8, 270.1]
  resolution: [720, 540]
  rostopic: /cam0/image_raw
  timeshift_cam_imu: 0.00123
cam1:
  T_cn_cnm1:
  - [0.9999980000006666, -0.0019999986666669333, 0.0, -0.165]
  - [0.0019999986666669333, 0.9999980000006666, 0.0, 0.0]
  - [0.0, 0.0, 1.0, 0.0]
  - [0.0, 0.0, 0.0, 1.0]
  cam_overlaps: [0, 2, 3, 4]
  camera_model: pinhole
  distortion_coeffs: [-0.1198, 0.0794, -0.00012, 0.00041]
  distortion_model: radtan
  intrinsics: [890.9, 891.2, 361.3, 268.7]
  resolution: [720, 540]
  rostopic: /cam1/image_raw
cam2:
  T_cn_cnm1:
  - [0.9999988750002109, 0.0, -0.0014999994375000632, -0.165]
  - [0.0, 1.0, 0.0, 0.0]
  - [0.0014999994375000632, 0.0, 0.9999988750002109, 0.0]
  - [0.0, 0.0, 0.0, 1.0]
  cam_overlaps: [0, 1, 3, 4]
  camera_model: pinhole
  distortion_coeffs: [-0.1224, 0.0832, 0.00018, 0.00009]
  distortion_model: radtan
  intrinsics: [888.4, 889.1, 358.9, 271.6]
  resolution: [720, 540]
  rostopic: /cam2/image_raw
cam3:
  T_cn_cnm1:
  - [1.0, 0.0, 0.0, -0.165]
  - [0.0, 0.9999995000000417, -0.0009999998333333417, 0.0]
  - [0.0, 0.0009999998333333417, 0.9999995000000417, 0.0]
  - [0.0, 0.0, 0.0, 1.0]
  cam_overlaps: [0, 1, 2, 4]
  camera_model: pinhole
  distortion_coeffs: [-0.1187, 0.0779, -0.00027, -0.00035]
  distortion_model: radtan
  intrinsics: [891.6, 892.0, 360.2, 269.3]
  resolution: [720, 540]
  rostopic: /cam3/image_raw
cam4:
  T_cn_cnm1:
  - [0.9999979166677517, -0.0014423325033340732, 0.0014444158355823437, -0.165]
  - [0.0014444158355823437, 0.9999979166677517, -0.0014423325033340732, 0.0]
  - [-0.0014423325033340732, 0.0014444158355823437, 0.9999979166677517, 0.0]
  - [0.0, 0.0, 0.0, 1.0]
  cam_overlaps: [0, 1, 2, 3]
  camera_model: pinhole
  distortion_coeffs: [-0.1205, 0.0808, 0.00044, 0.00016]
  distortion_model: radtan
  intrinsics: [889.2, 889.8, 359.1, 270.8]
  resolution: [720, 540]
  rostopic: /cam4/image_raw

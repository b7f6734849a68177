cam0:
  camera_model: pinhole
  intrinsics: [890.0, 890.0, 359.5
  resolution: {720, 540

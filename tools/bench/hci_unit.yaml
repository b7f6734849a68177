# Front-end options for the HCI 'antinous' centre row with a 0.01 m unit baseline (K = 5 narrow,
# cam2..6, and K = 9): our disparity is d_hci + 5 (1.9 .. 7.7 px), half that of hci.yaml, so the
# disparity options are halved and BadPix(0.07) asks for 0.07 px.
backend: opencl
mask_threshold: 0.5
mask_dilation_px: 1
depth:
  disp_min: 1
  disp_max: 9
  disp_step: 0.125
  sampling: bilinear
  sigma: 0.5
  lr_threshold: 0.5
  incon_threshold: 2
  speckle_sim_threshold: 0.5
  grid_size: 5
  beta: 0.1
  filter_median: true

# Front-end options for the HCI 'antinous' centre row, K = 5 wide (cam0,2,4,6,8; unit baseline
# 0.02 m, so our disparity is 2 * (d_hci + 5): 3.7 .. 15.4 px). Used by bench_hci and, for the
# see-through command in docs/benchmarks.md, by lfslam-refocus.
backend: opencl
mask_threshold: 0.5
mask_dilation_px: 1
depth:
  disp_min: 2
  disp_max: 18
  disp_step: 0.25
  sampling: bilinear
  sigma: 1
  lr_threshold: 1

# Front-end options for the HCI 'antinous' centre row, K = 5 wide (cam0,2,4,6,8): the unit
# baseline is 0.02 m, so our disparity is 2 * (d_hci + 5), 3.7 .. 15.4 px, and BadPix(0.07) asks
# for 0.14 px. Used by bench_hci and by the lfslam-refocus command in docs/benchmarks.md.
# What matters (bench_hci, 2026-12-13): a fine disp_step with bilinear sampling (disp_step 1 with
# the parabola leaves 28-32 % BadPix: pixel locking); grid_size 5 (20: 15.7 %, 5: 13.7 % while the
# plane-sweep prior is used); beta 0.01 once support points work at fine steps (a strong prior
# pulls the disparity to the support points' +-0.5 px planes); mask_dilation_px 1 (0 lets the
# bilinear colour reads touch the people: -5 dB).
backend: opencl
mask_threshold: 0.5
mask_dilation_px: 1
depth:
  disp_min: 2
  disp_max: 18
  disp_step: 0.25
  sampling: bilinear
  lr_threshold: 1
  grid_size: 5
  beta: 0.01
  filter_median: true

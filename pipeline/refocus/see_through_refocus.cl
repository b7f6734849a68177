// SPDX-License-Identifier: GPL-3.0-or-later
// See-through refocus (the paper's equation 2), one work item per dynamic reference pixel; the
// definition is refocusSeeThroughCpu() in see_through_refocus.h. Built with -DCHANNELS=1 or 3
// and -cl-fp32-correctly-rounded-divide-sqrt: with contraction off, the warp, the bounds and the
// nearest mask pixel are computed exactly as on the CPU, so the same rays are counted.
#pragma OPENCL FP_CONTRACT OFF

#ifndef CHANNELS
#error "build with -DCHANNELS=1 or -DCHANNELS=3"
#endif

#if CHANNELS == 3
typedef float3 pixel_t;
#define LOAD_PIXEL(base, index) convert_float3(vload3((index), (base)))
#define GAIN(g) ((g).xyz)
#else
typedef float pixel_t;
#define LOAD_PIXEL(base, index) convert_float((base)[(index)])
#define GAIN(g) ((g).x)
#endif

// One work item per dynamic reference pixel (the static ones are the reference's own values,
// copied on the host). pixels[j]: the pixel's index y * ref_width + x; disparities[j]: its
// disparity. images, masks: the views packed one after another; layout[k] = (byte offset of view
// k's image, byte offset of its mask, width, height); the reference and missing views have
// width = height = 0 (never read). warps: 12 floats per view, A row-major then c, of
// geometry.warp(k, reference); gains: per view, its colour gain per channel (4th unused);
// nearest: with visibility, the views' nearestDisparities() packed like the masks, a ray counts
// only where it is at most d + margin. Out: CHANNELS bytes of colour and the ray count per item.
__kernel void see_through(__global const uchar* images, __global const uchar* masks,
                          __global const int4* layout, __global const float* warps,
                          __global const float4* gains, __global const float* nearest,
                          int visibility, float margin, int view_count, int reference_view,
                          int ref_width,
                          __global const int* pixels, __global const float* disparities,
                          int count, __global uchar* out_colour, __global uchar* out_rays) {
  const int j = get_global_id(0);
  if (j >= count) return;
  const int i = pixels[j];
  const float u = (float)(i % ref_width), v = (float)(i / ref_width);
  const float d = disparities[j];
  pixel_t sum = (pixel_t)(0.0f);
  int rays = 0;
  if (d >= 0) {
    for (int k = 0; k < view_count; ++k) {
      if (k == reference_view) continue;
      __global const float* a = warps + 12 * k;
      // ViewWarp::apply(), term by term in the same order.
      const float hx = a[0] * u + a[1] * v + a[2] + d * a[9];
      const float hy = a[3] * u + a[4] * v + a[5] + d * a[10];
      const float hz = a[6] * u + a[7] * v + a[8] + d * a[11];
      if (!(hz > 0)) continue;  // Behind view k.
      const float xk = hx / hz, yk = hy / hz;
      const int4 view = layout[k];
      if (!(xk >= 0 && yk >= 0 && xk <= (float)(view.z - 1) && yk <= (float)(view.w - 1)))
        continue;
      // Non-negative, so truncation is floor.
      const int mx = (int)(xk + 0.5f), my = (int)(yk + 0.5f);
      if (masks[view.y + my * view.z + mx] == 0) continue;
      if (visibility && nearest[view.y + my * view.z + mx] > d + margin) continue;  // occluded
      const int x0 = (int)xk, y0 = (int)yk;
      const int x1 = min(x0 + 1, view.z - 1), y1 = min(y0 + 1, view.w - 1);
      const float fx = xk - (float)x0, fy = yk - (float)y0;
      __global const uchar* img = images + view.x;
      const pixel_t p00 = LOAD_PIXEL(img, y0 * view.z + x0);
      const pixel_t p10 = LOAD_PIXEL(img, y0 * view.z + x1);
      const pixel_t p01 = LOAD_PIXEL(img, y1 * view.z + x0);
      const pixel_t p11 = LOAD_PIXEL(img, y1 * view.z + x1);
      const pixel_t top = p00 + fx * (p10 - p00);
      const pixel_t bottom = p01 + fx * (p11 - p01);
      sum += GAIN(gains[k]) * (top + fy * (bottom - top));
      ++rays;
    }
  }
  out_rays[j] = (uchar)rays;
  const pixel_t mean = rays == 0 ? (pixel_t)(0.0f) : sum / (pixel_t)((float)rays);
  const pixel_t rounded = min(floor(mean + 0.5f), (pixel_t)(255.0f));
#if CHANNELS == 3
  vstore3(convert_uchar3(rounded), j, out_colour);
#else
  out_colour[j] = convert_uchar(rounded);
#endif
}

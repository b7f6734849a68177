// SPDX-License-Identifier: GPL-3.0-or-later
// ELAS-style pixel descriptors; the exact definition is in descriptors.h and must match
// computeDescriptorsCpu() bit for bit (integer math only).

// Sobel du, dv with reads clamped to the image, offset by 128 and clamped to 0..255.
__kernel void sobel(__global const uchar* image, int width, int height, __global uchar* grad_u,
                    __global uchar* grad_v) {
  const int x = get_global_id(0);
  const int y = get_global_id(1);
  if (x >= width || y >= height) return;
  const int xm = max(x - 1, 0), xp = min(x + 1, width - 1);
  const int ym = max(y - 1, 0), yp = min(y + 1, height - 1);
  __global const uchar* rm = image + ym * width;
  __global const uchar* r0 = image + y * width;
  __global const uchar* rp = image + yp * width;
  const int du = (rm[xp] + 2 * r0[xp] + rp[xp]) - (rm[xm] + 2 * r0[xm] + rp[xm]);
  const int dv = (rp[xm] + 2 * rp[x] + rp[xp]) - (rm[xm] + 2 * rm[x] + rm[xp]);
  grad_u[y * width + x] = (uchar)clamp(du + 128, 0, 255);
  grad_v[y * width + x] = (uchar)clamp(dv + 128, 0, 255);
}

// Offsets (dx, dy): du on the 5x5 diamond without its centre, dv on the 4-neighbourhood.
__constant int2 kDuPattern[12] = {(int2)(0, -2), (int2)(-1, -1), (int2)(0, -1), (int2)(1, -1),
                                  (int2)(-2, 0), (int2)(-1, 0),  (int2)(1, 0),  (int2)(2, 0),
                                  (int2)(-1, 1), (int2)(0, 1),   (int2)(1, 1),  (int2)(0, 2)};
__constant int2 kDvPattern[4] = {(int2)(0, -1), (int2)(-1, 0), (int2)(1, 0), (int2)(0, 1)};

// 16 bytes per pixel: grad_u at kDuPattern then grad_v at kDvPattern, positions clamped. Pixels
// 2 or more from the border read without clamping (the same positions), written as one uchar16.
__kernel void describe(__global const uchar* grad_u, __global const uchar* grad_v, int width,
                       int height, __global uchar* descriptors) {
  const int x = get_global_id(0);
  const int y = get_global_id(1);
  if (x >= width || y >= height) return;
  if (x >= 2 && y >= 2 && x < width - 2 && y < height - 2) {
    __global const uchar* u0 = grad_u + y * width + x;
    __global const uchar* v0 = grad_v + y * width + x;
    const uchar16 d = (uchar16)(u0[-2 * width], u0[-width - 1], u0[-width], u0[-width + 1], u0[-2],
                                u0[-1], u0[1], u0[2], u0[width - 1], u0[width], u0[width + 1],
                                u0[2 * width], v0[-width], v0[-1], v0[1], v0[width]);
    vstore16(d, y * width + x, descriptors);
    return;
  }
  uchar d[16];
  for (int i = 0; i < 12; ++i) {
    const int u = clamp(x + kDuPattern[i].x, 0, width - 1);
    const int v = clamp(y + kDuPattern[i].y, 0, height - 1);
    d[i] = grad_u[v * width + u];
  }
  for (int i = 0; i < 4; ++i) {
    const int u = clamp(x + kDvPattern[i].x, 0, width - 1);
    const int v = clamp(y + kDvPattern[i].y, 0, height - 1);
    d[12 + i] = grad_v[v * width + u];
  }
  vstore16(vload16(0, d), y * width + x, descriptors);
}

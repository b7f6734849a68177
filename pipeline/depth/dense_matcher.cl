// SPDX-License-Identifier: GPL-3.0-or-later
// Dense MAP disparity, one work item per reference pixel; the definition is in dense_matcher.h
// and every float expression repeats matchDenseCpu() operation for operation (no contraction;
// the host adds -cl-fp32-correctly-rounded-divide-sqrt), so both agree bit for bit.
// Build options: VIEWS (K), COST_MEDIAN (0: variance, 1: median), BILINEAR (0: nearest, 1),
// HALVES (0: all rays, 1: the halves) with LEFT_VIEWS, RIGHT_VIEWS (bit k: view k in that half).
//
// Buffers: descriptors and masks of all views packed, view k's pixel (x, y) at index
// views[k].x + y * views[k].y + x (views[k] = (offset, width, height, 0)); warps[12 k ..] =
// A (row-major) and c of the warp from the reference to view k.
#pragma OPENCL FP_CONTRACT OFF

#define STATIC_MASK 255
#define INVALID_DISPARITY (-1.0f)
#define GRID_STRIDE 64  // 1 + kMaxGridCandidates
#define TABLE_STEPS_PER_PX 64.0f

// Whether view k's ray counts at disparity d; its position (x, y) and nearest pixel index.
inline bool static_ray(__constant const float* w, int4 view, float bx, float by, float bz, float d,
                       __global const uchar* masks, float* x, float* y, int* index) {
  const float hx = bx + d * w[9];
  const float hy = by + d * w[10];
  const float hz = bz + d * w[11];
  if (!(hz > 0.0f)) return false;
  *x = hx / hz;
  *y = hy / hz;
  const float rx = floor(*x + 0.5f), ry = floor(*y + 0.5f);
  if (!(rx >= 0.0f && rx <= (float)(view.y - 1) && ry >= 0.0f && ry <= (float)(view.z - 1))) {
    return false;
  }
  *index = view.x + (int)ry * view.y + (int)rx;
  return masks[*index] == STATIC_MASK;
}

#if BILINEAR
// The 16 bytes interpolated at (x, y), reads clamped to the view.
inline float16 bilinear(__global const uchar* descriptors, int4 view, float x, float y) {
  const float x0 = floor(x), y0 = floor(y);
  const float ax = x - x0, ay = y - y0;
  const int ix = (int)x0, iy = (int)y0;
  const int xa = clamp(ix, 0, view.y - 1), xb = clamp(ix + 1, 0, view.y - 1);
  const int ya = clamp(iy, 0, view.z - 1), yb = clamp(iy + 1, 0, view.z - 1);
  const float16 a = convert_float16(vload16(view.x + ya * view.y + xa, descriptors));
  const float16 b = convert_float16(vload16(view.x + ya * view.y + xb, descriptors));
  const float16 c = convert_float16(vload16(view.x + yb * view.y + xa, descriptors));
  const float16 e = convert_float16(vload16(view.x + yb * view.y + xb, descriptors));
  const float16 top = a + ax * (b - a);
  const float16 bottom = c + ax * (e - c);
  return top + ay * (bottom - top);
}

// Bytes 0..15 summed in order, as the CPU loop does.
inline float sum_in_order(float16 v) {
  float t = v.s0;
  t += v.s1;
  t += v.s2;
  t += v.s3;
  t += v.s4;
  t += v.s5;
  t += v.s6;
  t += v.s7;
  t += v.s8;
  t += v.s9;
  t += v.sa;
  t += v.sb;
  t += v.sc;
  t += v.sd;
  t += v.se;
  t += v.sf;
  return t;
}
#endif

inline int sum_int16(int16 v) {
  const int8 a = v.lo + v.hi;
  const int4 b = a.lo + a.hi;
  const int2 c = b.lo + b.hi;
  return c.x + c.y;
}

// Bit k of a set of views: view k belongs to it.
#define ALL_VIEWS (0xffffffffu >> (32 - VIEWS))
#define MEMBER(set, k) ((((set) >> (k)) & 1u) != 0u)

#if !BILINEAR && !COST_MEDIAN
// The variance term from the per-byte sums of m >= 2 rays (exact in int, as on the CPU).
inline float variance_of_sums(int16 s1, int16 s2, int m) {
  return (float)sum_int16(m * s2 - s1 * s1) / (float)(m * (m - 1));
}
#else
#if BILINEAR
#define SAMPLE float16
#define SAMPLE_MAX ((float16)256.0f)  // above any byte, finite for min / max
#else
#define SAMPLE uchar16
#define SAMPLE_MAX ((uchar16)255)
#endif

// The data term of the m >= 2 rays that count (valid) among the views of `set` (a build
// constant once inlined, so that the loops below keep to its slots).
inline float subset_term(const SAMPLE* f, const bool* valid, uint set, int m) {
#if COST_MEDIAN
  // A lane-wise sort of the set's slots; the rays that do not count hold the largest value, so
  // sorted slot (m - 1) / 2 is the lower median of those that do.
  SAMPLE s[VIEWS];
  int slots = 0;
#pragma unroll
  for (int k = 0; k < VIEWS; ++k) {
    if (MEMBER(set, k)) {
      s[slots] = valid[k] ? f[k] : SAMPLE_MAX;
      ++slots;
    }
  }
#pragma unroll
  for (int i = 1; i < VIEWS; ++i) {
#pragma unroll
    for (int j = i; j > 0; --j) {
      if (i < slots) {
        const SAMPLE a = s[j - 1], b = s[j];
        s[j - 1] = min(a, b);
        s[j] = max(a, b);
      }
    }
  }
  SAMPLE median = s[0];
#pragma unroll
  for (int k = 1; k < VIEWS; ++k) median = k < slots && k == (m - 1) / 2 ? s[k] : median;
#endif
#if !BILINEAR  // median, nearest: integer sums, one division
  // max - min rather than abs_diff(), which PoCL 3 scalarises byte by byte (2x slower).
  int16 acc = 0;
#pragma unroll
  for (int k = 0; k < VIEWS; ++k) {
    if (MEMBER(set, k) && valid[k]) acc += convert_int16(max(f[k], median) - min(f[k], median));
  }
  return (float)sum_int16(acc) / (float)(m - 1);
#else
  float16 acc = 0.0f;
#if !COST_MEDIAN
  float16 s1 = 0.0f;
#pragma unroll
  for (int k = 0; k < VIEWS; ++k) {
    if (MEMBER(set, k) && valid[k]) s1 += f[k];
  }
  const float16 mean = s1 / (float)m;
#pragma unroll
  for (int k = 0; k < VIEWS; ++k) {
    if (MEMBER(set, k) && valid[k]) {
      const float16 t = f[k] - mean;
      acc += t * t;
    }
  }
#else
#pragma unroll
  for (int k = 0; k < VIEWS; ++k) {
    if (MEMBER(set, k) && valid[k]) acc += fabs(f[k] - median);
  }
#endif
  return sum_in_order(acc) / (float)(m - 1);
#endif
}
#endif

// The data term at disparity d and the number of static rays *n, all of them also with the
// halves (meaningless when *n < 2). Rays sit in fixed slots (one per view, a flag for whether
// it counts) rather than being compacted, so that the private arrays stay in registers; the
// sums still run in view order.
inline float data_term(__global const uchar* descriptors, __global const uchar* masks,
                       __constant const int4* views, __constant const float* warps, const float* bx,
                       const float* by, const float* bz, float d, int* n) {
  int count = 0, nl = 0, nr = 0;  // all rays, the left half's, the right half's
  float x, y;
  int index;
#if !BILINEAR && !COST_MEDIAN
  int16 s1 = 0, s2 = 0;
#if HALVES
  int16 s1r = 0, s2r = 0;  // s1, s2 hold the left half
#endif
#pragma unroll
  for (int k = 0; k < VIEWS; ++k) {
    if (!static_ray(warps + 12 * k, views[k], bx[k], by[k], bz[k], d, masks, &x, &y, &index)) {
      continue;
    }
    const int16 f = convert_int16(vload16(index, descriptors));
    ++count;
#if HALVES
    if (MEMBER(LEFT_VIEWS, k)) {
      s1 += f;
      s2 += f * f;
      ++nl;
    }
    if (MEMBER(RIGHT_VIEWS, k)) {
      s1r += f;
      s2r += f * f;
      ++nr;
    }
#else
    s1 += f;
    s2 += f * f;
#endif
  }
  *n = count;
  if (count < 2) return 0.0f;
#if HALVES
  // One ray on each side and none at the reference: the halves are disjoint, their union all.
  if (nl < 2 && nr < 2) return variance_of_sums(s1 + s1r, s2 + s2r, count);
  float e = INFINITY;
  if (nl >= 2) e = variance_of_sums(s1, s2, nl);
  if (nr >= 2) e = fmin(e, variance_of_sums(s1r, s2r, nr));
  return e;
#else
  return variance_of_sums(s1, s2, count);
#endif
#else
  bool valid[VIEWS];
  SAMPLE f[VIEWS];
#pragma unroll
  for (int k = 0; k < VIEWS; ++k) {
    valid[k] = static_ray(warps + 12 * k, views[k], bx[k], by[k], bz[k], d, masks, &x, &y, &index);
#if BILINEAR
    f[k] = valid[k] ? bilinear(descriptors, views[k], x, y) : SAMPLE_MAX;
#else
    f[k] = valid[k] ? vload16(index, descriptors) : SAMPLE_MAX;
#endif
    count += valid[k] ? 1 : 0;
#if HALVES
    nl += valid[k] && MEMBER(LEFT_VIEWS, k) ? 1 : 0;
    nr += valid[k] && MEMBER(RIGHT_VIEWS, k) ? 1 : 0;
#endif
  }
  *n = count;
  if (count < 2) return 0.0f;
#if HALVES
  if (nl >= 2 || nr >= 2) {
    float e = INFINITY;
    if (nl >= 2) e = subset_term(f, valid, LEFT_VIEWS, nl);
    if (nr >= 2) e = fmin(e, subset_term(f, valid, RIGHT_VIEWS, nr));
    return e;
  }
#endif
  return subset_term(f, valid, ALL_VIEWS, count);
#endif
}

__kernel void match_dense(__global const uchar* descriptors, __global const uchar* masks,
                          __constant const int4* views, __constant const float* warps, int ref,
                          int width, int height, __global const float* mean,
                          __global const short* grid, int grid_cols, int grid_rows, int grid_size,
                          float disp_min, float disp_step, int label_count, float radius,
                          __global const float* table, int table_size, int match_texture,
                          int subpixel, int step, __global float* disparity,
                          __global uchar* rays) {
  // With subsampling (step 2) only every other pixel of every other row; the host fills the rest.
  const int u = get_global_id(0) * step;
  const int v = get_global_id(1) * step;
  if (u >= width || v >= height) return;
  const int out = v * width + u;

  const int ref_index = views[ref].x + out;
  if (masks[ref_index] == STATIC_MASK) {
    const int16 f = convert_int16(vload16(ref_index, descriptors)) - 128;
    if (sum_int16(convert_int16(abs(f))) < match_texture) {
      disparity[out] = INVALID_DISPARITY;
      rays[out] = 0;
      return;
    }
  }
  const float fu = (float)u, fv = (float)v;
  float bx[VIEWS], by[VIEWS], bz[VIEWS];
#pragma unroll
  for (int k = 0; k < VIEWS; ++k) {
    __constant const float* A = warps + 12 * k;
    bx[k] = A[0] * fu + A[1] * fv + A[2];
    by[k] = A[3] * fu + A[4] * fv + A[5];
    bz[k] = A[6] * fu + A[7] * fv + A[8];
  }
  const float mu = mean[out];
  const bool has_mu = isfinite(mu);

  int lo = 0, hi = -1;
  if (has_mu) {
    const float lo_f = max(ceil((mu - radius - disp_min) / disp_step), 0.0f);
    const float hi_f = min(floor((mu + radius - disp_min) / disp_step), (float)(label_count - 1));
    if (lo_f <= hi_f) {
      lo = (int)lo_f;
      hi = (int)hi_f;
    }
  }
  __global const short* cell = grid;
  int grid_count = 0;
  if (grid_cols > 0 && grid_rows > 0) {
    const int cu = min(u / grid_size, grid_cols - 1), cv = min(v / grid_size, grid_rows - 1);
    cell = grid + (cv * grid_cols + cu) * GRID_STRIDE;
    grid_count = clamp((int)cell[0], 0, GRID_STRIDE - 1);
  }

// The energy of label L into E (rays into N; no data term when N < 2).
#define ENERGY(L, E, N)                                                    \
  do {                                                                     \
    const float d_ = disp_min + (float)(L)*disp_step;                      \
    E = data_term(descriptors, masks, views, warps, bx, by, bz, d_, &N);   \
    if (N >= 2 && has_mu) {                                                \
      const float q_ = round(fabs(d_ - mu) * TABLE_STEPS_PER_PX);          \
      E += table[q_ < (float)(table_size - 1) ? (int)q_ : table_size - 1]; \
    }                                                                      \
  } while (0)

  // The best candidate so far, and its neighbours' energies when they were evaluated right
  // before or after it (labels come in ascending runs), which spares most sub-pixel steps a
  // re-evaluation (the same value either way).
  int best = -1, best_rays = 0;
  float best_e = INFINITY;
  bool em_known = false, ep_known = false;
  float em = 0.0f, ep = 0.0f;
  int nm = 0, np = 0;
  int prev_l = -2, prev_n = 0;
  float prev_e = 0.0f;
  const int window = hi - lo + 1;  // the window's labels, then the grid's not in it
  for (int i = 0; i < window + grid_count; ++i) {
    int l = lo + i;
    if (i >= window) {
      l = cell[1 + i - window];
      if (l < 0 || l >= label_count || (l >= lo && l <= hi)) continue;
    }
    float e;
    int n;
    ENERGY(l, e, n);
    if (n >= 2 && (e < best_e || (e == best_e && l < best))) {
      best = l;
      best_e = e;
      best_rays = n;
      em_known = prev_l == l - 1;
      em = prev_e;
      nm = prev_n;
      ep_known = false;
    } else if (prev_l == best && l == best + 1) {
      ep_known = true;
      ep = e;
      np = n;
    }
    prev_l = l;
    prev_e = e;
    prev_n = n;
  }

  if (best < 0) {  // no data term anywhere: the prior alone
    int n = 0;
    if (has_mu) {
      float x, y;
      int index;
#pragma unroll
      for (int k = 0; k < VIEWS; ++k) {
        n += static_ray(warps + 12 * k, views[k], bx[k], by[k], bz[k], mu, masks, &x, &y, &index)
                 ? 1
                 : 0;
      }
    }
    disparity[out] = has_mu ? mu : INVALID_DISPARITY;
    rays[out] = (uchar)n;
    return;
  }
  float offset = 0.0f;
  if (subpixel && best > 0 && best + 1 < label_count) {
    if (!em_known) ENERGY(best - 1, em, nm);
    if (!ep_known) ENERGY(best + 1, ep, np);
    if (nm >= 2 && np >= 2) {
      const float curvature = em - 2.0f * best_e + ep;
      if (curvature > 0.0f) offset = clamp((em - ep) / (2.0f * curvature), -0.5f, 0.5f);
    }
  }
  disparity[out] = disp_min + ((float)best + offset) * disp_step;
  rays[out] = (uchar)best_rays;
#undef ENERGY
}

// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/depth/depth_options.h"

#include <cmath>
#include <stdexcept>
#include <string>

#include "pipeline/core/config_reader.h"

namespace lfslam {

const char* toString(MatchCost cost) {
  switch (cost) {
    case MatchCost::kVariance:
      return "variance";
    case MatchCost::kMedian:
      return "median";
  }
  return "?";
}

const char* toString(Sampling sampling) {
  switch (sampling) {
    case Sampling::kNearest:
      return "nearest";
    case Sampling::kBilinear:
      return "bilinear";
  }
  return "?";
}

const char* toString(OcclusionHandling occlusion) {
  switch (occlusion) {
    case OcclusionHandling::kAll:
      return "all";
    case OcclusionHandling::kHalves:
      return "halves";
  }
  return "?";
}

int DepthOptions::labelCount() const {
  return static_cast<int>(std::floor((disp_max - disp_min) / disp_step + 1e-4f)) + 1;
}

void DepthOptions::validate() const {
  auto fail = [](const std::string& key, const std::string& why) {
    throw std::invalid_argument(key + ": " + why);
  };
  if (!(disp_min >= 0)) fail("disp_min", "must be >= 0");
  if (!(disp_max > disp_min)) fail("disp_max", "must be larger than disp_min");
  if (!(disp_step > 0)) fail("disp_step", "must be > 0");
  if (labelCount() > 4096) fail("disp_step", "gives more than 4096 candidate disparities");
  if (!(support_threshold > 0 && support_threshold <= 1))
    fail("support_threshold", "must be in (0, 1]");
  if (candidate_stepsize < 1) fail("candidate_stepsize", "must be >= 1");
  if (support_border_cells < 0) fail("support_border_cells", "must be >= 0");
  if (!(support_edge_threshold >= 0)) fail("support_edge_threshold", "must be >= 0");
  if (grid_size < 1) fail("grid_size", "must be >= 1");
  if (!(beta > 0)) fail("beta", "must be > 0");
  if (!(gamma > 0)) fail("gamma", "must be > 0");
  if (!(sigma > 0)) fail("sigma", "must be > 0");
  if (!(sradius > 0)) fail("sradius", "must be > 0");
  if (edge_radius < 0 || edge_radius > kMaxEdgeRadius)
    fail("edge_radius", "must be in [0, " + std::to_string(kMaxEdgeRadius) + "]");
  if (!(edge_sigma > 0)) fail("edge_sigma", "must be > 0");
  if (!(single_ray_sigma >= 0 && single_ray_sigma <= kMaxSingleRaySigma))
    fail("single_ray_sigma", "must be in [0, " + std::to_string(kMaxSingleRaySigma) + "]");
  if (min_support_points < 3) fail("min_support_points", "must be >= 3 (a triangle)");
}

DepthOptions readDepthOptions(ConfigReader& cfg) {
  DepthOptions o;
  cfg.read("disp_min", o.disp_min, 0.0f, 10000.0f);
  cfg.read("disp_max", o.disp_max, 0.0f, 10000.0f);
  cfg.read("disp_step", o.disp_step, 0.001f, 100.0f);
  cfg.read("support_threshold", o.support_threshold, 0.01f, 1.0f);
  cfg.read("support_texture", o.support_texture, 0, 10000);
  cfg.read("candidate_stepsize", o.candidate_stepsize, 1, 1000);
  cfg.read("incon_window_size", o.incon_window_size, 0, 1000);
  cfg.read("incon_threshold", o.incon_threshold, 0, 10000);
  cfg.read("incon_min_support", o.incon_min_support, 0, 10000);
  cfg.read("lr_threshold", o.lr_threshold, 0.0f, 10000.0f);
  cfg.read("support_from_other_views", o.support_from_other_views);
  cfg.read("min_support_points", o.min_support_points, 3, 1000000);
  cfg.read("support_border_cells", o.support_border_cells, 0, 100000);
  cfg.read("support_edge_threshold", o.support_edge_threshold, 0.0f, 10000.0f);
  cfg.read("grid_size", o.grid_size, 1, 10000);
  cfg.read("beta", o.beta, 1e-9f, 1e9f);
  cfg.read("gamma", o.gamma, 1e-9f, 1e9f);
  cfg.read("sigma", o.sigma, 1e-6f, 1000.0f);
  cfg.read("sradius", o.sradius, 1e-6f, 1000.0f);
  cfg.read("match_texture", o.match_texture, 0, 10000);
  std::string cost = toString(o.cost), sampling = toString(o.sampling);
  cfg.readChoice("cost", cost, {"variance", "median"});
  o.cost = cost == "median" ? MatchCost::kMedian : MatchCost::kVariance;
  cfg.readChoice("sampling", sampling, {"nearest", "bilinear"});
  o.sampling = sampling == "bilinear" ? Sampling::kBilinear : Sampling::kNearest;
  cfg.read("subpixel", o.subpixel);
  cfg.read("subsampling", o.subsampling);
  std::string occlusion = toString(o.occlusion);
  cfg.readChoice("occlusion", occlusion, {"all", "halves"});
  o.occlusion = occlusion == "all" ? OcclusionHandling::kAll : OcclusionHandling::kHalves;
  cfg.read("speckle_size", o.speckle_size, 0, 100000000);
  cfg.read("speckle_sim_threshold", o.speckle_sim_threshold, 0.0f, 10000.0f);
  cfg.read("ipol_gap_width", o.ipol_gap_width, 0, 100000);
  cfg.read("filter_adaptive_mean", o.filter_adaptive_mean);
  cfg.read("filter_median", o.filter_median);
  cfg.read("edge_radius", o.edge_radius, 0, kMaxEdgeRadius);
  cfg.read("edge_sigma", o.edge_sigma, 1e-3f, 1000.0f);
  cfg.read("single_ray_sigma", o.single_ray_sigma, 0.0f, static_cast<float>(kMaxSingleRaySigma));
  try {
    o.validate();
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    cfg.fail(what.substr(0, what.find(':')), what.substr(what.find(':') + 2));
  }
  return o;
}

}  // namespace lfslam

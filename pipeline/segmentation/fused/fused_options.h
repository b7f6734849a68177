// SPDX-License-Identifier: GPL-3.0-or-later
// Options of the fused segmenter (fused_segmenter.h); a header of its own so that config readers
// can hold them without linking the segmenter.
#pragma once

namespace lfslam {

/// The geometric and temporal cues beside the network (docs/segmentation.md, "fused").
struct FusedSegmenterOptions {
  int scale = 2;              ///< The cues work at 1/scale of the reference's resolution.
  int window_px = 5;          ///< Side of the window the grey differences are averaged over,
                              ///< working px.
  double agree_grey = 10;     ///< Mean absolute grey difference (0..255) at or below which two
                              ///< views see the same surface point.
  double disagree_grey = 22;  ///< ... at or above which the reference sees something else.
  double texture_grey = 4;    ///< Mean |grey gradient| along the baseline a reference window
                              ///< needs for its agreement to verify the background.
  bool appearance = true;     ///< Compare the reference with the remembered background's grey.
  double front_ratio = 1.25;  ///< Measured disparity above this times the remembered one
                              ///< (plus 1 px): in front of the background (0: not used).
  int close_px = 10;          ///< The fused mask is closed by this radius, working px.
  int min_region_px = 60;     ///< Fused regions smaller than this are dropped, working px.
  bool carry = true;          ///< Carry the people of earlier snapshots into this one.
  int carry_snapshots = 3;    ///< ... for at most this many snapshots without evidence.
  bool veto = true;           ///< Verified static pixels veto the geometric and carried cues,
                              ///< and a network region whose checkable pixels are mostly
                              ///< verified static is dropped.
  double veto_share = 0.5;    ///< ... more than this share of them.
};

}  // namespace lfslam

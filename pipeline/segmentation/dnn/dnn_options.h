// SPDX-License-Identifier: GPL-3.0-or-later
// Options of the DNN person segmenter; a header of its own so that config readers can hold them
// without linking OpenCV DNN.
#pragma once

#include <string>

namespace lfslam {

/// The person-segmentation network and the person detector that feeds it crops.
struct DnnSegmenterOptions {
  std::string model;                ///< ONNX model; empty: the landscape model the setup step
                                    ///< writes (defaultPersonModelPath()).
  int network_width = 256;          ///< The model's input width, px (both models: 256).
  int network_height = 144;         ///< The model's input height, px (landscape 144, square 256).
  bool full_frame = true;           ///< Run the network on every whole frame.
  std::string detector = "none";    ///< "hog": OpenCV's built-in HOG people detector, and the
                                    ///< network on crops around its detections (people far
                                    ///< away on real images; costly); "none": whole frames only.
  double detector_scale = 1.0;      ///< HOG runs on the frame scaled by this; it finds people
                                    ///< taller than ~100 / scale px.
  double detector_threshold = 0.3;  ///< HOG SVM margin a detection needs (0 = OpenCV's default).
  double crop_margin = 0.2;         ///< Crops span (1 + 2 x this) x the box height.
  int max_crops_per_view = 4;       ///< Strongest detections kept per view.
  bool batch = true;                ///< One network call for all frames and crops of a snapshot
                                    ///< (false: one call each; the same result).
};

/// The folder where the setup step (tools/model/fetch-model) puts the converted models: the
/// install's share/lfslam/models when installed, else the source tree's models/.
std::string personModelDir();
/// The default model: MediaPipe's landscape selfie segmentation (256x144), in personModelDir().
/// It beats the square one on people near the array and costs 56 % of its time
/// (docs/segmentation.md).
std::string defaultPersonModelPath();

}  // namespace lfslam

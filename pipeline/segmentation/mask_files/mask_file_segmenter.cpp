// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/segmentation/mask_files/mask_file_segmenter.h"

#include <algorithm>
#include <cctype>
#include <map>
#include <set>

#include <opencv2/imgcodecs.hpp>

#include "pipeline/dataset/dataset.h"

namespace lfslam {
namespace fs = std::filesystem;
namespace {

std::string sizeString(cv::Size s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}

std::string timeString(int64_t ns) {
  return secondsString(ns) + " (" + std::to_string(ns) + " ns)";
}

// The entries of `dir`; throws DatasetError rather than fs::filesystem_error, so the message
// says which folder could not be listed.
std::vector<fs::directory_entry> listFolder(const fs::path& dir) {
  std::vector<fs::directory_entry> out;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    out.push_back(*it);
  if (ec) throw DatasetError(dir.string() + ": cannot read the folder: " + ec.message());
  return out;
}

// Camera index of a folder named cam<digits>, or -1.
int cameraOfFolder(const std::string& name) {
  if (name.size() < 4 || name.size() > 9 || name.compare(0, 3, "cam") != 0) return -1;
  if (!std::all_of(name.begin() + 3, name.end(), [](unsigned char c) { return std::isdigit(c); }))
    return -1;
  return std::stoi(name.substr(3));
}

// Time -> file of one camera's folder.
std::map<int64_t, fs::path> indexCamera(const fs::path& dir) {
  std::map<int64_t, fs::path> by_time;
  for (const fs::directory_entry& e : listFolder(dir)) {
    if (e.path().extension() != ".bmp") continue;
    int64_t ns = 0;
    try {
      ns = parseSeconds(e.path().stem().string());
    } catch (const std::logic_error&) {  // invalid_argument, or out_of_range from huge numbers
      throw DatasetError(e.path().string() + ": mask names must be <sec>.<nsec> time stamps");
    }
    const auto [it, inserted] = by_time.emplace(ns, e.path());
    if (!inserted)
      throw DatasetError(e.path().string() + ": same time stamp as " + it->second.string());
  }
  return by_time;
}

}  // namespace

MaskFileSegmenter::MaskFileSegmenter(fs::path dataset_dir) : masks_dir_(dataset_dir / "segmasks") {
  std::error_code ec;
  if (!fs::is_directory(dataset_dir, ec))
    throw DatasetError(dataset_dir.string() + ": not a folder (expected a dataset folder)");
  if (!fs::is_directory(masks_dir_, ec))
    throw DatasetError(masks_dir_.string() +
                       ": missing: the dataset has no person masks for the mask_files segmenter");

  std::set<int> cameras;
  for (const fs::directory_entry& e : listFolder(masks_dir_)) {
    const int k = cameraOfFolder(e.path().filename().string());
    if (k >= 0 && e.is_directory(ec)) cameras.insert(k);
  }
  if (cameras.empty()) throw DatasetError(masks_dir_.string() + ": no camN folders");
  // A gap would leave a camera with people unmasked: refuse it now rather than mid-run.
  for (int k = 0; k <= *cameras.rbegin(); ++k) {
    if (!cameras.count(k))
      throw DatasetError((masks_dir_ / ("cam" + std::to_string(k))).string() +
                         ": missing (segmasks has cam" + std::to_string(*cameras.rbegin()) + ")");
  }

  // Every camera must have the same times, so a missing mask shows up here, not mid-run.
  const int n = *cameras.rbegin() + 1;
  std::map<int64_t, fs::path> ref = indexCamera(masks_dir_ / "cam0");
  if (ref.empty()) throw DatasetError((masks_dir_ / "cam0").string() + ": no .bmp masks");
  for (const auto& [ns, file] : ref) times_.push_back(ns);
  files_.resize(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    const fs::path dir = masks_dir_ / ("cam" + std::to_string(k));
    std::map<int64_t, fs::path> by_time = k == 0 ? std::move(ref) : indexCamera(dir);
    for (int64_t ns : times_) {
      auto it = by_time.find(ns);
      if (it == by_time.end())
        throw DatasetError(dir.string() + ": no mask for time " + timeString(ns) +
                           ", which cam0 has");
      files_[static_cast<size_t>(k)].push_back(std::move(it->second));
      by_time.erase(it);
    }
    if (!by_time.empty())
      throw DatasetError(by_time.begin()->second.string() + ": cam0 has no mask for this time");
  }
}

std::vector<cv::Mat> MaskFileSegmenter::dynamicProbability(const Snapshot& snapshot) {
  const int64_t ns = snapshot.trigger_time_ns;
  const auto it = std::lower_bound(times_.begin(), times_.end(), ns);
  const bool found = it != times_.end() && *it == ns;
  const size_t index = static_cast<size_t>(it - times_.begin());

  std::vector<cv::Mat> out;
  out.reserve(snapshot.frames.size());
  for (const Frame& f : snapshot.frames) {
    if (f.image.empty()) {
      out.emplace_back();
      continue;
    }
    if (f.camera < 0 || f.camera >= cameras())
      throw SegmentationError(masks_dir_.string() + ": no masks for camera " +
                              std::to_string(f.camera) + " (time " + timeString(ns) +
                              "; the folder has cam0..cam" + std::to_string(cameras() - 1) + ")");
    if (!found)
      throw SegmentationError(masks_dir_.string() + ": no mask for time " + timeString(ns) +
                              ", camera " + std::to_string(f.camera));
    const fs::path& file = files_[static_cast<size_t>(f.camera)][index];
    cv::Mat mask;
    try {
      mask = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
    } catch (const cv::Exception& e) {
      throw SegmentationError(file.string() + ": cannot decode the mask: " + e.what());
    }
    if (mask.empty()) throw SegmentationError(file.string() + ": cannot read or decode the mask");
    if (mask.size() != f.image.size())
      throw SegmentationError(file.string() + ": mask is " + sizeString(mask.size()) + ", camera " +
                              std::to_string(f.camera) + "'s image " + sizeString(f.image.size()));
    out.push_back(std::move(mask));
  }
  return out;
}

}  // namespace lfslam

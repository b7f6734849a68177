// SPDX-License-Identifier: GPL-3.0-or-later
// A structural check of an ONNX file before OpenCV parses it. OpenCV 4.6's importer trusts each
// tensor's dims and copies that many elements out of its data, reading past the end of a tensor
// whose data is shorter, and dereferences null for a node input nothing defines (both found by
// fuzz_model, docs/fuzzing.md).
#pragma once

#include <string>

namespace lfslam {

/// The first problem of the ONNX bytes that OpenCV 4.6 does not catch itself, or "" when none:
/// malformed protobuf, a tensor (graph initializer, Constant attribute, subgraph) whose data does
/// not hold exactly the elements its dims and data type say, or a node of the main graph with an
/// input that is not a graph input, an initializer or an earlier node's output.
std::string onnxProblem(const std::string& bytes);

}  // namespace lfslam

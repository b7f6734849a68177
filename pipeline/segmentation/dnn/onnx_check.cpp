// SPDX-License-Identifier: GPL-3.0-or-later
#include "pipeline/segmentation/dnn/onnx_check.h"

#include <cstdint>
#include <functional>
#include <limits>
#include <set>
#include <string>
#include <string_view>
#include <vector>

namespace lfslam {
namespace {

// Field numbers of onnx.proto3 (the messages that can hold tensors, as OpenCV's copy has them).
enum : uint32_t {
  kModelGraph = 7,
  kGraphNode = 1,
  kGraphInitializer = 5,
  kGraphInput = 11,
  kNodeInput = 1,
  kNodeOutput = 2,
  kNodeOpType = 4,
  kValueInfoName = 1,
  kNodeAttribute = 5,
  kAttributeTensor = 5,
  kAttributeGraph = 6,
  kAttributeTensors = 10,
  kAttributeGraphs = 11,
  kTensorDims = 1,
  kTensorDataType = 2,
  kTensorFloatData = 4,
  kTensorInt32Data = 5,
  kTensorStringData = 6,
  kTensorInt64Data = 7,
  kTensorName = 8,
  kTensorRawData = 9,
  kTensorDoubleData = 10,
  kTensorUint64Data = 11,
};
enum : uint32_t {
  kVarint = 0,
  kFixed64 = 1,
  kLen = 2,
  kStartGroup = 3,
  kEndGroup = 4,
  kFixed32 = 5
};
// protobuf's own default recursion limit: deeper files do not parse anyway.
constexpr int kMaxDepth = 100;

// Bytes per element of TensorProto.DataType (0: unknown or not fixed size, e.g. STRING).
size_t elementSize(uint64_t type) {
  switch (type) {
    case 2:
    case 3:
    case 9:
      return 1;  // UINT8 INT8 BOOL
    case 4:
    case 5:
    case 10:
    case 16:
      return 2;  // UINT16 INT16 FLOAT16 BFLOAT16
    case 1:
    case 6:
    case 12:
      return 4;  // FLOAT INT32 UINT32
    case 7:
    case 11:
    case 13:
    case 14:
      return 8;  // INT64 DOUBLE UINT64 COMPLEX64
    case 15:
      return 16;  // COMPLEX128
    default:
      return 0;
  }
}

struct Field {
  uint32_t number = 0;
  uint32_t wire = 0;
  uint64_t varint = 0;       // kVarint
  std::string_view payload;  // kLen, kFixed32, kFixed64
};

// Walks one message's fields with protobuf's wire-format rules; fails on what protobuf rejects.
class Reader {
 public:
  explicit Reader(std::string_view bytes) : p_(bytes.data()), end_(bytes.data() + bytes.size()) {}
  bool done() const { return p_ == end_; }

  bool varint(uint64_t& v) {
    v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (p_ == end_) return false;
      const auto byte = static_cast<uint8_t>(*p_++);
      v |= uint64_t{byte & 0x7fu} << shift;
      if (!(byte & 0x80)) return true;
    }
    return false;
  }

  bool next(Field& f) {
    uint64_t key = 0;
    if (!varint(key) || (key >> 3) == 0 || (key >> 3) > 0x1fffffff) return false;
    f.number = static_cast<uint32_t>(key >> 3);
    f.wire = static_cast<uint32_t>(key & 7);
    switch (f.wire) {
      case kVarint:
        return varint(f.varint);
      case kFixed64:
        return bytes(8, f.payload);
      case kFixed32:
        return bytes(4, f.payload);
      case kLen: {
        uint64_t n = 0;
        return varint(n) && bytes(n, f.payload);
      }
      case kStartGroup:
        return skipGroup(f.number, 0);
      default:
        return false;  // a stray end-group or an invalid wire type
    }
  }

 private:
  bool bytes(uint64_t n, std::string_view& out) {
    if (n > static_cast<uint64_t>(end_ - p_)) return false;
    out = std::string_view(p_, n);
    p_ += n;
    return true;
  }
  bool skipGroup(uint32_t number, int depth) {
    if (depth > kMaxDepth) return false;
    for (;;) {
      uint64_t key = 0;
      if (!varint(key) || (key >> 3) == 0) return false;
      const auto wire = static_cast<uint32_t>(key & 7);
      std::string_view ignored;
      uint64_t v = 0;
      if (wire == kEndGroup) return (key >> 3) == number;
      if (wire == kVarint && !varint(v)) return false;
      if (wire == kFixed64 && !bytes(8, ignored)) return false;
      if (wire == kFixed32 && !bytes(4, ignored)) return false;
      if (wire == kLen && !(varint(v) && bytes(v, ignored))) return false;
      if (wire == kStartGroup && !skipGroup(static_cast<uint32_t>(key >> 3), depth + 1))
        return false;
      if (wire > kFixed32) return false;
    }
  }

  const char* p_;
  const char* end_;
};

class Checker {
 public:
  std::string problem;

  // A singular message field given several times is their merge, which is what protobuf parses
  // from the concatenation of their bytes.
  void message(std::string_view bytes, void (Checker::*walk)(std::string_view, int), int depth) {
    if (problem.empty()) (this->*walk)(bytes, depth);
  }

  void model(std::string_view bytes, int depth) {
    std::string graph;
    Reader r(bytes);
    Field f;
    while (problem.empty() && !r.done()) {
      if (!r.next(f)) return malformed();
      if (f.number == kModelGraph && f.wire == kLen) graph.append(f.payload);
    }
    message(graph, &Checker::graph, depth + 1);
  }

 private:
  std::string tensor_name_;  // of the last tensor() walked

  void malformed() {
    if (problem.empty()) problem = "not an ONNX model (malformed protobuf)";
  }

  bool deep(int depth) {
    if (depth <= kMaxDepth) return false;
    problem = "not an ONNX model (messages nested deeper than " + std::to_string(kMaxDepth) + ")";
    return true;
  }

  void graph(std::string_view bytes, int depth) {
    if (deep(depth)) return;
    std::set<std::string, std::less<>> defined;
    std::vector<std::string_view> nodes;
    Reader r(bytes);
    Field f;
    while (problem.empty() && !r.done()) {
      if (!r.next(f)) return malformed();
      if (f.wire != kLen) continue;
      if (f.number == kGraphNode) {
        nodes.push_back(f.payload);
        message(f.payload, &Checker::node, depth + 1);
      } else if (f.number == kGraphInitializer) {
        message(f.payload, &Checker::tensor, depth + 1);
        defined.insert(tensor_name_);
      } else if (f.number == kGraphInput) {
        std::string_view name;
        Reader info(f.payload);
        while (!info.done()) {
          if (!info.next(f)) return malformed();
          if (f.number == kValueInfoName && f.wire == kLen) name = f.payload;
        }
        defined.emplace(name);
      }
    }
    // Subgraphs (If, Loop) may use their outer graph's names; the main one must define its own.
    if (depth == 1) definedBeforeUse(nodes, defined);
  }

  // OpenCV dereferences a missing producer (e.g. Conv weights that are not an initializer).
  void definedBeforeUse(const std::vector<std::string_view>& nodes,
                        std::set<std::string, std::less<>>& defined) {
    for (size_t i = 0; i < nodes.size() && problem.empty(); ++i) {
      std::vector<std::string_view> inputs, outputs;
      std::string_view op;
      Reader r(nodes[i]);
      Field f;
      while (!r.done()) {
        if (!r.next(f)) return malformed();
        if (f.wire != kLen) continue;
        if (f.number == kNodeInput) inputs.push_back(f.payload);
        if (f.number == kNodeOutput) outputs.push_back(f.payload);
        if (f.number == kNodeOpType) op = f.payload;
      }
      for (const std::string_view in : inputs) {
        // "" is an omitted optional input.
        if (!in.empty() && defined.find(in) == defined.end()) {
          problem = "node " + std::to_string(i) + " (" + std::string(op) + "): input '" +
                    std::string(in) +
                    "' is not a graph input, an initializer or an earlier node's output";
          return;
        }
      }
      for (const std::string_view out : outputs) defined.emplace(out);
    }
  }

  void node(std::string_view bytes, int depth) {
    if (deep(depth)) return;
    Reader r(bytes);
    Field f;
    while (problem.empty() && !r.done()) {
      if (!r.next(f)) return malformed();
      if (f.number == kNodeAttribute && f.wire == kLen)
        message(f.payload, &Checker::attribute, depth + 1);
    }
  }

  void attribute(std::string_view bytes, int depth) {
    if (deep(depth)) return;
    std::string t, g;
    Reader r(bytes);
    Field f;
    while (problem.empty() && !r.done()) {
      if (!r.next(f)) return malformed();
      if (f.wire != kLen) continue;
      if (f.number == kAttributeTensor) t.append(f.payload);
      if (f.number == kAttributeGraph) g.append(f.payload);
      if (f.number == kAttributeTensors) message(f.payload, &Checker::tensor, depth + 1);
      if (f.number == kAttributeGraphs) message(f.payload, &Checker::graph, depth + 1);
    }
    if (!t.empty()) message(t, &Checker::tensor, depth + 1);
    if (!g.empty()) message(g, &Checker::graph, depth + 1);
  }

  // Elements of a repeated scalar field: packed (kLen) or one per occurrence.
  static bool countElements(const Field& f, uint32_t unpacked_wire, uint64_t& count) {
    if (f.wire == unpacked_wire) {
      ++count;
      return true;
    }
    if (f.wire != kLen) return true;  // another wire type: an unknown field to protobuf
    if (unpacked_wire == kFixed32 || unpacked_wire == kFixed64) {
      const size_t size = unpacked_wire == kFixed32 ? 4 : 8;
      if (f.payload.size() % size) return false;
      count += f.payload.size() / size;
      return true;
    }
    Reader packed(f.payload);
    uint64_t v = 0;
    while (!packed.done()) {
      if (!packed.varint(v)) return false;
      ++count;
    }
    return true;
  }

  void tensor(std::string_view bytes, int depth) {
    if (deep(depth)) return;
    std::vector<int64_t> dims;
    uint64_t type = 0, floats = 0, int32s = 0, strings = 0, int64s = 0, doubles = 0, uint64s = 0;
    std::string& name = tensor_name_;
    name.clear();
    size_t raw = 0;
    Reader r(bytes);
    Field f;
    while (!r.done()) {
      if (!r.next(f)) return malformed();
      bool ok = true;
      switch (f.number) {
        case kTensorDims:
          if (f.wire == kVarint) {
            dims.push_back(static_cast<int64_t>(f.varint));
          } else if (f.wire == kLen) {
            Reader packed(f.payload);
            uint64_t v = 0;
            while (ok && !packed.done()) {
              ok = packed.varint(v);
              dims.push_back(static_cast<int64_t>(v));
            }
          }
          break;
        case kTensorDataType:
          if (f.wire == kVarint) type = f.varint;
          break;
        case kTensorFloatData:
          ok = countElements(f, kFixed32, floats);
          break;
        case kTensorInt32Data:
          ok = countElements(f, kVarint, int32s);
          break;
        case kTensorStringData:
          if (f.wire == kLen) ++strings;
          break;
        case kTensorInt64Data:
          ok = countElements(f, kVarint, int64s);
          break;
        case kTensorName:
          if (f.wire == kLen) name = f.payload;
          break;
        case kTensorRawData:
          if (f.wire == kLen) raw = f.payload.size();
          break;
        case kTensorDoubleData:
          ok = countElements(f, kFixed64, doubles);
          break;
        case kTensorUint64Data:
          ok = countElements(f, kVarint, uint64s);
          break;
        default:
          break;
      }
      if (!ok) return malformed();
    }

    // OpenCV sizes its Mat from the dims (as int; none: a scalar) and copies that much data.
    std::string shape;
    uint64_t elements = 1;
    for (const int64_t d : dims) {
      shape += (shape.empty() ? "" : ", ") + std::to_string(d);
      if (d < 0 || d > std::numeric_limits<int>::max()) {
        problem = "tensor '" + name + "': dimension " + std::to_string(d) + " out of range";
        return;
      }
      // Saturate: no real tensor comes close, and an overflowed product could match the data.
      elements = d == 0 || elements <= (uint64_t{1} << 48) / static_cast<uint64_t>(d)
                     ? elements * static_cast<uint64_t>(d)
                     : (uint64_t{1} << 48) + 1;
    }
    auto mismatch = [&](const std::string& field, uint64_t have, uint64_t want) {
      problem = "tensor '" + name + "': " + std::to_string(have) + " " + field + " for dims [" +
                shape + "] (" + std::to_string(want) + " expected)";
    };
    const size_t size = elementSize(type);
    if (raw && size && raw != elements * size)
      return mismatch("bytes of raw_data", raw, elements * size);
    // Values outside raw_data belong in the one field of their data type; OpenCV reads that one
    // (or raw_data when it is empty) for dims' worth of elements, whatever the others hold.
    const bool complex = type == 14 || type == 15;
    const bool small_int = type == 2 || type == 3 || type == 4 || type == 5 || type == 6 ||
                           type == 9 || type == 10 || type == 16;
    const struct {
      const char* field;
      uint64_t count;
      bool own;
      uint64_t want;
    } typed[] = {
        {"float_data", floats, type == 1 || type == 14, complex ? 2 * elements : elements},
        {"int32_data", int32s, small_int, elements},
        {"string_data", strings, type == 8, elements},
        {"int64_data", int64s, type == 7, elements},
        {"double_data", doubles, type == 11 || type == 15, complex ? 2 * elements : elements},
        {"uint64_data", uint64s, type == 12 || type == 13, elements},
    };
    for (const auto& t : typed) {
      if (!t.count) continue;
      if (!t.own) {
        problem =
            "tensor '" + name + "': " + t.field + " given for data type " + std::to_string(type);
        return;
      }
      if (t.count != t.want) return mismatch(std::string(t.field) + " values", t.count, t.want);
    }
  }
};

}  // namespace

std::string onnxProblem(const std::string& bytes) {
  Checker checker;
  checker.model(bytes, 0);
  return checker.problem;
}

}  // namespace lfslam

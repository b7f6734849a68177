// SPDX-License-Identifier: GPL-3.0-or-later
#include "config_reader.h"

#include <cmath>
#include <fstream>
#include <sstream>

namespace lfslam {
namespace {

template <typename T>
const char* typeName() {
  if constexpr (std::is_same_v<T, bool>) return "true or false";
  if constexpr (std::is_integral_v<T>) return "an integer";
  if constexpr (std::is_floating_point_v<T>) return "a number";
  return "a string";
}

template <typename T>
std::string show(const T& v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

void checkUnread(const YAML::Node& node, const std::string& path, const std::set<std::string>& read,
                 const std::string& source) {
  if (!node.IsMap()) return;
  for (const auto& kv : node) {
    if (!kv.first.IsScalar()) {  // a YAML complex key ("? ..."): no option is named so
      throw ConfigError(source + ": " + (path.empty() ? "top level" : path) + ": line " +
                        std::to_string(kv.first.Mark().line + 1) +
                        ": a key must be a plain name, not a list or a map");
    }
    const std::string key = kv.first.as<std::string>();
    const std::string full = path.empty() ? key : path + "." + key;
    if (!read.count(full)) throw ConfigError(source + ": " + full + ": unknown key");
    if (kv.second.IsMap()) checkUnread(kv.second, full, read, source);
    if (kv.second.IsSequence()) {
      for (size_t i = 0; i < kv.second.size(); ++i) {
        const std::string item = full + "[" + std::to_string(i) + "]";
        if (kv.second[i].IsMap()) checkUnread(kv.second[i], item, read, source);
      }
    }
  }
}

}  // namespace

ConfigReader::ConfigReader(std::shared_ptr<Shared> shared, YAML::Node node, std::string path)
    : shared_(std::move(shared)), node_(std::move(node)), path_(std::move(path)) {}

ConfigReader ConfigReader::loadFile(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw ConfigError(file.string() + ": cannot open the file");
  std::stringstream text;
  text << in.rdbuf();
  return parse(text.str(), file.string());
}

ConfigReader ConfigReader::parse(const std::string& text, const std::string& source) {
  auto shared = std::make_shared<Shared>();
  shared->source = source;
  try {
    shared->root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source + ": line " + std::to_string(e.mark.line + 1) +
                      ": not valid YAML: " + e.msg);
  }
  if (shared->root.IsNull()) shared->root = YAML::Node(YAML::NodeType::Map);
  if (!shared->root.IsMap()) throw ConfigError(source + ": the document must be a mapping of keys");
  YAML::Node root = shared->root;
  return ConfigReader(shared, root, "");
}

void ConfigReader::set(const std::string& dotted_key, const std::string& yaml_value) {
  const std::string where = shared_->source + ": --set " + dotted_key + ": ";
  YAML::Node value;
  try {
    value = YAML::Load(yaml_value);
  } catch (const YAML::Exception& e) {
    throw ConfigError(where + "the value is not valid YAML: " + e.msg);
  }
  std::vector<std::string> parts;
  std::stringstream ss(dotted_key);
  for (std::string part; std::getline(ss, part, '.');) {
    if (part.empty()) throw ConfigError(where + "empty key in the path");
    parts.push_back(part);
  }
  if (parts.empty()) throw ConfigError(where + "no key");
  // yaml-cpp nodes are handles: assigning through operator[] on copies edits the document.
  YAML::Node node = node_;
  for (size_t i = 0; i + 1 < parts.size(); ++i) {
    YAML::Node next = node[parts[i]];
    if (!next.IsDefined() || next.IsNull()) {
      node[parts[i]] = YAML::Node(YAML::NodeType::Map);
      next = node[parts[i]];
    } else if (!next.IsMap()) {
      throw ConfigError(where + parts[i] + " is not a mapping");
    }
    node.reset(next);
  }
  node[parts.back()] = value;
}

std::string ConfigReader::pathOf(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

std::string ConfigReader::where(const std::string& key) const {
  return shared_->source + ": " + pathOf(key);
}

void ConfigReader::fail(const std::string& key, const std::string& reason) const {
  throw ConfigError(where(key) + ": " + reason);
}

bool ConfigReader::has(const std::string& key) const { return node_.IsMap() && node_[key]; }

YAML::Node ConfigReader::fetch(const std::string& key) {
  shared_->read_paths.insert(pathOf(key));
  if (!node_.IsMap()) return YAML::Node();
  return node_[key];
}

template <typename T>
T ConfigReader::convert(const std::string& key, const YAML::Node& node) const {
  if (!node.IsScalar()) fail(key, std::string("expected ") + typeName<T>());
  T value{};
  try {
    value = node.as<T>();
  } catch (const YAML::Exception&) {
    fail(key, std::string("expected ") + typeName<T>() + ", got '" + node.Scalar() + "'");
  }
  if constexpr (std::is_floating_point_v<T>) {
    if (!std::isfinite(value)) fail(key, "must be a finite number, got '" + node.Scalar() + "'");
  }
  return value;
}

template <typename T>
void ConfigReader::read(const std::string& key, T& value) {
  const YAML::Node node = fetch(key);
  if (!node) return;
  value = convert<T>(key, node);
}

template <typename T>
void ConfigReader::read(const std::string& key, T& value, T min, T max) {
  read(key, value);
  if (value < min || value > max) {
    fail(key, "must be in [" + show(min) + ", " + show(max) + "], got " + show(value));
  }
}

void ConfigReader::readChoice(const std::string& key, std::string& value,
                              const std::vector<std::string>& choices) {
  read(key, value);
  for (const auto& c : choices)
    if (c == value) return;
  std::string list;
  for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
  fail(key, "must be one of " + list + ", got '" + value + "'");
}

void ConfigReader::readList(const std::string& key, std::vector<double>& value, size_t count) {
  const YAML::Node node = fetch(key);
  if (!node) return;
  if (!node.IsSequence()) fail(key, "expected a list of numbers");
  if (count && node.size() != count) {
    fail(key, "expected " + std::to_string(count) + " numbers, got " + std::to_string(node.size()));
  }
  std::vector<double> out;
  for (size_t i = 0; i < node.size(); ++i) {
    out.push_back(convert<double>(key + "[" + std::to_string(i) + "]", node[i]));
  }
  value = std::move(out);
}

void ConfigReader::readRows(const std::string& key, std::vector<std::vector<double>>& value,
                            size_t cols) {
  const YAML::Node node = fetch(key);
  if (!node) return;
  if (!node.IsSequence())
    fail(key, "expected a list of [" + std::to_string(cols) + " numbers] rows");
  std::vector<std::vector<double>> out;
  for (size_t i = 0; i < node.size(); ++i) {
    const std::string item = key + "[" + std::to_string(i) + "]";
    if (!node[i].IsSequence() || node[i].size() != cols) {
      fail(item, "expected a list of " + std::to_string(cols) + " numbers");
    }
    std::vector<double> row;
    for (size_t j = 0; j < cols; ++j) {
      row.push_back(convert<double>(item + "[" + std::to_string(j) + "]", node[i][j]));
    }
    out.push_back(std::move(row));
  }
  value = std::move(out);
}

ConfigReader ConfigReader::child(const std::string& key) {
  YAML::Node node = fetch(key);
  if (!node || node.IsNull())
    return ConfigReader(shared_, YAML::Node(YAML::NodeType::Map), pathOf(key));
  if (!node.IsMap()) fail(key, "expected a mapping of keys");
  return ConfigReader(shared_, node, pathOf(key));
}

std::vector<ConfigReader> ConfigReader::childList(const std::string& key) {
  YAML::Node node = fetch(key);
  std::vector<ConfigReader> out;
  if (!node || node.IsNull()) return out;
  if (!node.IsSequence()) fail(key, "expected a list");
  for (size_t i = 0; i < node.size(); ++i) {
    const std::string item = key + "[" + std::to_string(i) + "]";
    if (!node[i].IsMap()) fail(item, "expected a mapping of keys");
    out.push_back(ConfigReader(shared_, node[i], pathOf(item)));
  }
  return out;
}

void ConfigReader::finish() const {
  checkUnread(shared_->root, "", shared_->read_paths, shared_->source);
}

template void ConfigReader::read<bool>(const std::string&, bool&);
template void ConfigReader::read<int>(const std::string&, int&);
template void ConfigReader::read<int64_t>(const std::string&, int64_t&);
template void ConfigReader::read<uint64_t>(const std::string&, uint64_t&);
template void ConfigReader::read<double>(const std::string&, double&);
template void ConfigReader::read<float>(const std::string&, float&);
template void ConfigReader::read<std::string>(const std::string&, std::string&);
template void ConfigReader::read<int>(const std::string&, int&, int, int);
template void ConfigReader::read<int64_t>(const std::string&, int64_t&, int64_t, int64_t);
template void ConfigReader::read<uint64_t>(const std::string&, uint64_t&, uint64_t, uint64_t);
template void ConfigReader::read<double>(const std::string&, double&, double, double);
template void ConfigReader::read<float>(const std::string&, float&, float, float);

}  // namespace lfslam

// SPDX-License-Identifier: GPL-3.0-or-later
// Typed reading of YAML configuration with errors that name the file, the key and the reason.
#pragma once

#include <filesystem>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

namespace lfslam {

/// A configuration value that cannot be used; what() is "FILE: KEY: reason".
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reads one YAML mapping into typed options. Every key read is remembered so that
/// finish() on the root rejects keys nobody asked for (typos must not pass silently).
class ConfigReader {
 public:
  /// Parses a YAML file whose root must be a mapping (an empty file is an empty mapping).
  static ConfigReader loadFile(const std::filesystem::path& file);
  /// Parses YAML text; `source` stands for the file name in messages.
  static ConfigReader parse(const std::string& text, const std::string& source);

  /// Overrides `dotted_key` (e.g. "segmentation.kind") of the document with `yaml_value`
  /// parsed as YAML, creating mappings on the way; for command-line switches. Throws
  /// ConfigError when the value is not YAML or a part of the path is not a mapping.
  void set(const std::string& dotted_key, const std::string& yaml_value);
  /// True when the mapping has `key`.
  bool has(const std::string& key) const;
  /// Reads `key` into `value` when present; `value` keeps its default otherwise.
  template <typename T>
  void read(const std::string& key, T& value);
  /// As read(), and rejects values outside [min, max].
  template <typename T>
  void read(const std::string& key, T& value, T min, T max);
  /// Reads a string that must be one of `choices`.
  void readChoice(const std::string& key, std::string& value,
                  const std::vector<std::string>& choices);
  /// Reads a list of numbers of exactly `count` entries (count 0: any length).
  void readList(const std::string& key, std::vector<double>& value, size_t count = 0);
  /// Reads a list of rows of exactly `cols` numbers each, e.g. [[x, y], [x, y]].
  void readRows(const std::string& key, std::vector<std::vector<double>>& value, size_t cols);
  /// The mapping under `key` (an empty one when absent).
  ConfigReader child(const std::string& key);
  /// The list of mappings under `key` (empty when absent).
  std::vector<ConfigReader> childList(const std::string& key);
  /// Throws for the first key of the whole document that no reader asked for.
  void finish() const;
  /// Throws ConfigError for `key` of this mapping.
  [[noreturn]] void fail(const std::string& key, const std::string& reason) const;
  /// "FILE: path.to.key" for messages.
  std::string where(const std::string& key) const;
  /// The file (or source) name.
  const std::string& source() const { return shared_->source; }

 private:
  struct Shared {
    std::string source;
    YAML::Node root;
    std::set<std::string> read_paths;
  };
  ConfigReader(std::shared_ptr<Shared> shared, YAML::Node node, std::string path);
  std::string pathOf(const std::string& key) const;
  YAML::Node fetch(const std::string& key);
  template <typename T>
  T convert(const std::string& key, const YAML::Node& node) const;

  std::shared_ptr<Shared> shared_;
  YAML::Node node_;
  std::string path_;
};

}  // namespace lfslam

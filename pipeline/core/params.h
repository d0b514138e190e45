#pragma once
// Parameter tables: one declaration per parameter gives its YAML key, its `--set` override,
// its default, its help text and its constraint (STYLE.md "One parameter table is the
// source of truth").
//
// An options struct declares its table once:
//
//   struct EcosystemParams {
//     int steps = 400;
//     double age_threshold = 0.7;
//     template <class V> void visit(V& v) {
//       v.field("steps", steps, "simulation steps N", params::at_least(0));
//       v.field("age_threshold", age_threshold, "a_T: normalised age of peak viability",
//               params::between(0, 1, /*lo_open=*/true, /*hi_open=*/true));
//     }
//   };
//
// and the visitors below read it from YAML (with locations, unknown-key suggestions and
// range checks, all errors together), apply `--set a.b=v`, write it back as YAML (the
// lock file), flatten it for hashing, and describe it for `--help` and the docs table.
// The same hierarchical name (`ecosystem.steps`) is used everywhere.

#include <array>
#include <cstdint>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include <glm/vec3.hpp>
#include <yaml-cpp/yaml.h>

#include "pipeline/core/error.h"
#include "pipeline/core/text.h"
#include "pipeline/core/yaml.h"

namespace sylva::params {

// ---- constraints --------------------------------------------------------------------

struct Constraint {
  std::optional<double> min, max;
  bool min_open = false, max_open = false;
  std::vector<std::string> choices;  // for string enums
  bool integer_only = false;

  // "" when `v` satisfies the constraint, else what was expected ("a value >= 0").
  std::string violation(double v) const;
  std::string violation(const std::string& v) const;
  std::string describe() const;  // for help and docs: ">= 0", "in (0, 1)", "low|high"
};

inline Constraint any() { return {}; }
inline Constraint at_least(double lo) { Constraint c; c.min = lo; return c; }
inline Constraint greater_than(double lo) { Constraint c; c.min = lo; c.min_open = true; return c; }
inline Constraint at_most(double hi) { Constraint c; c.max = hi; return c; }
inline Constraint between(double lo, double hi, bool lo_open = false, bool hi_open = false) {
  Constraint c; c.min = lo; c.max = hi; c.min_open = lo_open; c.max_open = hi_open; return c;
}
inline Constraint one_of(std::vector<std::string> choices) {
  Constraint c; c.choices = std::move(choices); return c;
}

// ---- value traits -------------------------------------------------------------------
// For each supported type: a name for messages, a YAML decoder that reports failure
// instead of throwing, and a canonical text form (used for hashing, help and the lock).

template <class T> struct Traits;

template <> struct Traits<bool> {
  static const char* name() { return "true or false"; }
  static bool decode(const YAML::Node& n, bool& v);
  static std::string text(bool v) { return v ? "true" : "false"; }
};
template <> struct Traits<int> {
  static const char* name() { return "an integer"; }
  static bool decode(const YAML::Node& n, int& v);
  static std::string text(int v) { return std::to_string(v); }
};
template <> struct Traits<int64_t> {
  static const char* name() { return "an integer"; }
  static bool decode(const YAML::Node& n, int64_t& v);
  static std::string text(int64_t v) { return std::to_string(v); }
};
template <> struct Traits<uint64_t> {
  static const char* name() { return "a non-negative integer"; }
  static bool decode(const YAML::Node& n, uint64_t& v);
  static std::string text(uint64_t v) { return std::to_string(v); }
};
template <> struct Traits<double> {
  static const char* name() { return "a number"; }
  static bool decode(const YAML::Node& n, double& v);
  static std::string text(double v) { return format_double(v); }
};
template <> struct Traits<std::string> {
  static const char* name() { return "a string"; }
  static bool decode(const YAML::Node& n, std::string& v);
  static std::string text(const std::string& v);  // double-quoted, escaped
};
template <> struct Traits<std::vector<double>> {
  static const char* name() { return "a list of numbers"; }
  static bool decode(const YAML::Node& n, std::vector<double>& v);
  static std::string text(const std::vector<double>& v);
};
template <> struct Traits<std::vector<std::string>> {
  static const char* name() { return "a list of strings"; }
  static bool decode(const YAML::Node& n, std::vector<std::string>& v);
  static std::string text(const std::vector<std::string>& v);
};
template <> struct Traits<std::array<double, 2>> {
  static const char* name() { return "a pair [lo, hi]"; }
  static bool decode(const YAML::Node& n, std::array<double, 2>& v);
  static std::string text(const std::array<double, 2>& v);
};
template <> struct Traits<glm::dvec3> {
  static const char* name() { return "a vector [x, y, z]"; }
  static bool decode(const YAML::Node& n, glm::dvec3& v);
  static std::string text(const glm::dvec3& v);
};

// Numeric view of a value for range checks (nullopt for non-numeric types).
template <class T> std::optional<double> numeric(const T& v) {
  if constexpr (std::is_arithmetic_v<T>) return static_cast<double>(v);
  else return std::nullopt;
}

// ---- overrides (`--set a.b=v`) ------------------------------------------------------

// Where overridden keys came from, so that errors point at the command line.
struct Overrides {
  std::map<std::string, std::string> origin;  // key path -> "--set a.b=v"
  const std::string* find(const std::string& path) const {
    auto it = origin.find(path);
    return it == origin.end() ? nullptr : &it->second;
  }
};

// Parses each "a.b.c=value" (value is YAML: `3`, `true`, `[1, 2]`, `text`) and writes it
// into `root` (in place, keeping the marks of everything else) and returns it. Malformed
// assignments are reported into `sink`.
YAML::Node apply_overrides(const YAML::Node& root, const std::vector<std::string>& sets,
                           Overrides& overrides, DiagnosticSink& sink);

// ---- reader -------------------------------------------------------------------------

// Key path → location of its value, filled while reading, so that checks run after
// reading (a stage's validate()) can still point at the file.
using LocationMap = std::map<std::string, SourceLoc>;

class Reader {
 public:
  Reader(std::string file, YAML::Node node, DiagnosticSink& sink, std::string prefix = "",
         const Overrides* overrides = nullptr, LocationMap* locations = nullptr)
      : file_(std::move(file)), node_(std::move(node)), sink_(sink), prefix_(std::move(prefix)),
        overrides_(overrides), locations_(locations) {
    if (node_ && !node_.IsNull() && !node_.IsMap()) {
      sink_.error(loc_of(prefix_, node_), describe_path() + "expected a mapping, found " +
                                              std::string(yaml_type_name(node_)));
      bad_ = true;
    }
  }

  template <class T>
  void field(std::string_view key, T& value, std::string_view /*help*/, Constraint c = {}) {
    known_.emplace_back(key);
    if (bad_ || !node_ || !node_.IsMap()) return;
    YAML::Node n = node_[std::string(key)];
    if (!n) return;  // keep the default
    std::string path = join_path(key);
    SourceLoc loc = loc_of(path, n);
    if (locations_) (*locations_)[path] = loc;
    T parsed{};
    if (!Traits<T>::decode(n, parsed)) {
      sink_.error(loc, "'" + path + "': expected " + Traits<T>::name() + ", found " +
                           shown(n));
      return;
    }
    std::string why;
    if (auto x = numeric(parsed)) why = c.violation(*x);
    if constexpr (std::is_same_v<T, std::string>) why = c.violation(parsed);
    if (!why.empty()) {
      sink_.error(loc, "'" + path + "': expected " + why + ", found " + shown(n));
      return;
    }
    value = std::move(parsed);
  }

  template <class S>
  void section(std::string_view key, S& sub, std::string_view /*help*/) {
    known_.emplace_back(key);
    YAML::Node n;
    if (!bad_ && node_ && node_.IsMap()) n = node_[std::string(key)];
    std::string path = join_path(key);
    if (n && locations_) (*locations_)[path] = loc_of(path, n);
    Reader r(file_, n, sink_, path, overrides_, locations_);
    sub.visit(r);
    r.finish();
  }

  template <class S>
  void list(std::string_view key, std::vector<S>& items, std::string_view /*help*/) {
    known_.emplace_back(key);
    if (bad_ || !node_ || !node_.IsMap()) return;
    YAML::Node n = node_[std::string(key)];
    if (!n) return;
    std::string path = join_path(key);
    if (!n.IsSequence()) {
      sink_.error(loc_of(path, n), "'" + path + "': expected a list, found " + shown(n));
      return;
    }
    items.clear();
    for (size_t i = 0; i < n.size(); ++i) {
      S item{};
      std::string ipath = path + "[" + std::to_string(i) + "]";
      Reader r(file_, n[i], sink_, ipath, overrides_, locations_);
      item.visit(r);
      r.finish();
      items.push_back(std::move(item));
    }
  }

  // Declares a key that another reader handles (e.g. `grammar:` in a species file).
  void skip(std::string_view key, std::string_view /*help*/ = {}) { known_.emplace_back(key); }

  // Reports every key of this mapping that no field(), section() or list() declared.
  void finish();

  const std::string& file() const { return file_; }
  const YAML::Node& node() const { return node_; }

 private:
  std::string join_path(std::string_view key) const {
    return prefix_.empty() ? std::string(key) : prefix_ + "." + std::string(key);
  }
  std::string describe_path() const { return prefix_.empty() ? "" : "'" + prefix_ + "': "; }
  SourceLoc loc_of(const std::string& path, const YAML::Node& n) const;
  static std::string shown(const YAML::Node& n);

  std::string file_;
  YAML::Node node_;
  DiagnosticSink& sink_;
  std::string prefix_;
  const Overrides* overrides_;
  LocationMap* locations_;
  std::vector<std::string> known_;
  bool bad_ = false;
};

// ---- flattener: canonical "path = value" lines (hashing, --help, docs) --------------

struct Entry {
  std::string path;
  std::string type;
  std::string value;  // canonical text
  std::string help;
  std::string constraint;
};

class Flattener {
 public:
  explicit Flattener(std::string prefix = "") : prefix_(std::move(prefix)) {}

  template <class T>
  void field(std::string_view key, T& value, std::string_view help, Constraint c = {}) {
    entries_.push_back({join_path(key), Traits<T>::name(), Traits<T>::text(value),
                        std::string(help), c.describe()});
  }
  template <class S> void section(std::string_view key, S& sub, std::string_view /*help*/) {
    Flattener f(join_path(key));
    sub.visit(f);
    for (auto& e : f.entries_) entries_.push_back(std::move(e));
  }
  template <class S>
  void list(std::string_view key, std::vector<S>& items, std::string_view help) {
    std::string path = join_path(key);
    entries_.push_back({path, "a list", std::to_string(items.size()) + " item(s)",
                        std::string(help), ""});
    for (size_t i = 0; i < items.size(); ++i) {
      Flattener f(path + "[" + std::to_string(i) + "]");
      items[i].visit(f);
      for (auto& e : f.entries_) entries_.push_back(std::move(e));
    }
  }
  void skip(std::string_view, std::string_view = {}) {}
  const std::vector<Entry>& entries() const { return entries_; }
  // "a.b = v\n" for every entry, in declaration order: the input of parameter hashes.
  std::string canonical_text() const;

 private:
  std::string join_path(std::string_view key) const {
    return prefix_.empty() ? std::string(key) : prefix_ + "." + std::string(key);
  }
  std::string prefix_;
  std::vector<Entry> entries_;
};

// ---- YAML writer (lock files): deterministic, exact floats, quoted strings ----------

class YamlWriter {
 public:
  explicit YamlWriter(int indent = 0) : indent_(indent) {}

  template <class T>
  void field(std::string_view key, T& value, std::string_view /*help*/, Constraint = {}) {
    line(std::string(key) + ": " + Traits<T>::text(value));
  }
  template <class S> void section(std::string_view key, S& sub, std::string_view /*help*/) {
    YamlWriter w(indent_ + 2);
    sub.visit(w);
    if (w.out_.empty()) {
      line(std::string(key) + ": {}");
    } else {
      line(std::string(key) + ":");
      out_ += w.out_;
    }
  }
  template <class S>
  void list(std::string_view key, std::vector<S>& items, std::string_view /*help*/) {
    if (items.empty()) { line(std::string(key) + ": []"); return; }
    line(std::string(key) + ":");
    for (auto& item : items) {
      YamlWriter w(indent_ + 4);
      item.visit(w);
      std::string body = w.out_;
      // Turn the first line's indentation into "  - ".
      if (body.size() >= static_cast<size_t>(indent_ + 4))
        body.replace(static_cast<size_t>(indent_), 4, "  - ");
      out_ += body;
    }
  }
  void skip(std::string_view, std::string_view = {}) {}
  void raw_line(const std::string& s) { line(s); }
  const std::string& str() const { return out_; }

 private:
  void line(const std::string& s) {
    out_.append(static_cast<size_t>(indent_), ' ');
    out_ += s;
    out_ += '\n';
  }
  int indent_;
  std::string out_;
};

// ---- convenience --------------------------------------------------------------------

// Reads `S` from a mapping node; throws InputError listing every problem.
template <class S>
S read(const std::string& file, const YAML::Node& node, const std::string& prefix = "",
       const Overrides* overrides = nullptr, LocationMap* locations = nullptr) {
  S s{};
  DiagnosticSink sink;
  Reader r(file, node, sink, prefix, overrides, locations);
  s.visit(r);
  r.finish();
  sink.throw_if_any();
  return s;
}

template <class S> std::vector<Entry> describe(S& s, const std::string& prefix = "") {
  Flattener f(prefix);
  s.visit(f);
  return f.entries();
}

template <class S> std::string canonical_text(S& s, const std::string& prefix = "") {
  Flattener f(prefix);
  s.visit(f);
  return f.canonical_text();
}

// Plain-text help table: "  key  (type, default v; constraint)  help".
std::string help_table(const std::vector<Entry>& entries);
// Markdown table for the generated docs.
std::string markdown_table(const std::vector<Entry>& entries);

}  // namespace sylva::params

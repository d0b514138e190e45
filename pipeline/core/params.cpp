#include "pipeline/core/params.h"

#include <cmath>
#include <limits>

namespace sylva::params {

// ---- constraints --------------------------------------------------------------------

std::string Constraint::violation(double v) const {
  if (std::isnan(v)) return "a number (not NaN)";
  bool bad = false;
  if (min && (min_open ? !(v > *min) : !(v >= *min))) bad = true;
  if (max && (max_open ? !(v < *max) : !(v <= *max))) bad = true;
  if (!bad) return {};
  return "a value " + describe();
}

std::string Constraint::violation(const std::string& v) const {
  if (choices.empty()) return {};
  for (const auto& c : choices)
    if (c == v) return {};
  return "one of " + join(choices, ", ") + did_you_mean(v, choices);
}

std::string Constraint::describe() const {
  if (!choices.empty()) return join(choices, "|");
  if (min && max)
    return std::string("in ") + (min_open ? "(" : "[") + format_double(*min) + ", " +
           format_double(*max) + (max_open ? ")" : "]");
  if (min) return std::string(min_open ? "> " : ">= ") + format_double(*min);
  if (max) return std::string(max_open ? "< " : "<= ") + format_double(*max);
  return {};
}

// ---- decoders -----------------------------------------------------------------------

static bool scalar(const YAML::Node& n, std::string& s) {
  if (!n.IsScalar()) return false;
  s = n.Scalar();
  return true;
}

bool Traits<bool>::decode(const YAML::Node& n, bool& v) {
  std::string s;
  if (!scalar(n, s) || n.Tag() == "!") return false;  // "true" in quotes is a string
  if (s == "true" || s == "True" || s == "TRUE" || s == "yes" || s == "on") return v = true, true;
  if (s == "false" || s == "False" || s == "FALSE" || s == "no" || s == "off") return v = false, true;
  return false;
}

bool Traits<int>::decode(const YAML::Node& n, int& v) {
  std::string s;
  if (!scalar(n, s) || n.Tag() == "!") return false;
  auto x = parse_int(s);
  if (!x || *x < std::numeric_limits<int>::min() || *x > std::numeric_limits<int>::max())
    return false;
  v = static_cast<int>(*x);
  return true;
}

bool Traits<int64_t>::decode(const YAML::Node& n, int64_t& v) {
  std::string s;
  if (!scalar(n, s) || n.Tag() == "!") return false;
  auto x = parse_int(s);
  if (!x) return false;
  v = *x;
  return true;
}

bool Traits<uint64_t>::decode(const YAML::Node& n, uint64_t& v) {
  std::string s;
  if (!scalar(n, s) || n.Tag() == "!") return false;
  auto x = parse_uint(s);
  if (!x) return false;
  v = *x;
  return true;
}

static bool decode_number(const YAML::Node& n, double& v) {
  std::string s;
  if (!scalar(n, s) || n.Tag() == "!") return false;
  if (s == ".inf" || s == ".Inf") return v = INFINITY, true;
  if (s == "-.inf" || s == "-.Inf") return v = -INFINITY, true;
  auto x = parse_double(s);
  if (!x) return false;
  v = *x;
  return true;
}

bool Traits<double>::decode(const YAML::Node& n, double& v) { return decode_number(n, v); }

bool Traits<std::string>::decode(const YAML::Node& n, std::string& v) { return scalar(n, v); }

std::string Traits<std::string>::text(const std::string& v) {
  std::string s = "\"";
  for (char c : v) {
    switch (c) {
      case '"': s += "\\\""; break;
      case '\\': s += "\\\\"; break;
      case '\n': s += "\\n"; break;
      case '\t': s += "\\t"; break;
      default: s += c;
    }
  }
  return s + "\"";
}

bool Traits<std::vector<double>>::decode(const YAML::Node& n, std::vector<double>& v) {
  if (!n.IsSequence()) return false;
  v.clear();
  for (const auto& e : n) {
    double x;
    if (!decode_number(e, x)) return false;
    v.push_back(x);
  }
  return true;
}

std::string Traits<std::vector<double>>::text(const std::vector<double>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) {
    if (i) s += ", ";
    append_double(s, v[i]);
  }
  return s + "]";
}

bool Traits<std::vector<std::string>>::decode(const YAML::Node& n, std::vector<std::string>& v) {
  if (!n.IsSequence()) return false;
  v.clear();
  for (const auto& e : n) {
    std::string x;
    if (!scalar(e, x)) return false;
    v.push_back(x);
  }
  return true;
}

std::string Traits<std::vector<std::string>>::text(const std::vector<std::string>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) {
    if (i) s += ", ";
    s += Traits<std::string>::text(v[i]);
  }
  return s + "]";
}

bool Traits<std::array<double, 2>>::decode(const YAML::Node& n, std::array<double, 2>& v) {
  if (!n.IsSequence() || n.size() != 2) return false;
  return decode_number(n[0], v[0]) && decode_number(n[1], v[1]);
}

std::string Traits<std::array<double, 2>>::text(const std::array<double, 2>& v) {
  return "[" + format_double(v[0]) + ", " + format_double(v[1]) + "]";
}

bool Traits<glm::dvec3>::decode(const YAML::Node& n, glm::dvec3& v) {
  if (!n.IsSequence() || n.size() != 3) return false;
  return decode_number(n[0], v.x) && decode_number(n[1], v.y) && decode_number(n[2], v.z);
}

std::string Traits<glm::dvec3>::text(const glm::dvec3& v) {
  return "[" + format_double(v.x) + ", " + format_double(v.y) + ", " + format_double(v.z) + "]";
}

// ---- overrides ----------------------------------------------------------------------

YAML::Node apply_overrides(const YAML::Node& root, const std::vector<std::string>& sets,
                           Overrides& overrides, DiagnosticSink& sink) {
  // Modifies `root` in place: YAML::Clone would drop every node's source mark.
  YAML::Node out = root;
  if (!out || out.IsNull()) out = YAML::Node(YAML::NodeType::Map);
  for (const auto& s : sets) {
    SourceLoc loc{"--set " + s, 0, 0};
    auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0) {
      sink.error(loc, "expected KEY=VALUE (for example --set ecosystem.steps=100)");
      continue;
    }
    std::string path = trim(s.substr(0, eq));
    std::string text = s.substr(eq + 1);
    YAML::Node value;
    try {
      // The checks of every YAML text (duplicate keys, nesting depth); messages point at
      // the command line argument.
      value = parse_yaml_text(text, loc.file).root;
    } catch (const InputError& e) {
      for (const Diagnostic& d : e.diagnostics())
        sink.error(loc, "value is not valid YAML: " + d.message +
                            (d.loc.column > 0 ? " (at character " + std::to_string(d.loc.column) +
                                                    " of the value)"
                                              : ""));
      continue;
    }
    auto parts = split(path, '.');
    YAML::Node cur = out;
    bool ok = true;
    for (size_t i = 0; i + 1 < parts.size(); ++i) {
      if (parts[i].empty()) { ok = false; break; }
      YAML::Node next = cur[parts[i]];
      if (!next || next.IsNull()) {
        cur[parts[i]] = YAML::Node(YAML::NodeType::Map);
        next = cur[parts[i]];
      } else if (!next.IsMap()) {
        sink.error(loc, "'" + join(std::span(parts.data(), i + 1), ".") +
                            "' is not a section, so it has no key '" + parts[i + 1] + "'");
        ok = false;
        break;
      }
      cur.reset(next);
    }
    if (!ok) continue;
    if (parts.back().empty()) {
      sink.error(loc, "empty key in '" + path + "'");
      continue;
    }
    cur[parts.back()] = value;
    overrides.origin[path] = "--set " + s;
  }
  return out;
}

// ---- reader -------------------------------------------------------------------------

SourceLoc Reader::loc_of(const std::string& path, const YAML::Node& n) const {
  if (overrides_) {
    if (const std::string* o = overrides_->find(path)) return SourceLoc{*o, 0, 0};
  }
  return yaml_loc(file_, n);
}

std::string Reader::shown(const YAML::Node& n) {
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  return yaml_type_name(n);
}

void Reader::finish() {
  if (bad_ || !node_ || !node_.IsMap()) return;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    std::string key = it->first.as<std::string>("");
    bool found = false;
    for (const auto& k : known_)
      if (k == key) { found = true; break; }
    if (found) continue;
    std::string path = prefix_.empty() ? key : prefix_ + "." + key;
    std::string where = prefix_.empty() ? "" : " in '" + prefix_ + "'";
    SourceLoc loc = loc_of(path, it->first);
    std::string msg = "unknown key '" + key + "'" + where + did_you_mean(key, known_);
    if (known_.empty()) msg += "; this section takes no keys yet";
    sink_.error(loc, msg);
  }
}

// ---- flattener / docs ---------------------------------------------------------------

std::string Flattener::canonical_text() const {
  std::string s;
  for (const auto& e : entries_) s += e.path + " = " + e.value + "\n";
  return s;
}

std::string help_table(const std::vector<Entry>& entries) {
  size_t w = 0;
  for (const auto& e : entries) w = std::max(w, e.path.size());
  std::string s;
  for (const auto& e : entries) {
    s += "  " + e.path + std::string(w + 2 - e.path.size(), ' ') + "= " + e.value;
    if (!e.constraint.empty()) s += "  (" + e.constraint + ")";
    s += "\n      " + e.help + "\n";
  }
  return s;
}

std::string markdown_table(const std::vector<Entry>& entries) {
  std::string s = "| key | default | allowed | meaning |\n|---|---|---|---|\n";
  for (const auto& e : entries) {
    std::string help = e.help;
    for (auto& c : help)
      if (c == '|') c = '/';
    s += "| `" + e.path + "` | `" + e.value + "` | " + e.constraint + " | " + help + " |\n";
  }
  return s;
}

}  // namespace sylva::params

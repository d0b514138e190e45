#include "pipeline/formats/plants_csv.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <numbers>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/path_names.h"
#include "pipeline/core/text.h"

namespace sylva {

namespace {

constexpr std::string_view kMagic = "# sylva plants.csv ";
constexpr std::string_view kHeaderV1 =
    "id,species,x,y,z,age,growth_stage,iterations,variant,scale,yaw,viability,height,"
    "crown_radius,crown_bottom,crown_top,trunk_radius";
constexpr size_t kColumns = 17;
constexpr const char* kColumnNames[kColumns] = {
    "id",    "species",   "x",      "y",            "z",            "age",
    "growth_stage", "iterations", "variant", "scale", "yaw", "viability", "height",
    "crown_radius", "crown_bottom", "crown_top", "trunk_radius"};
// Beyond this many problems the rest are counted, not listed (a wrong file has thousands).
constexpr size_t kMaxListedProblems = 20;

class RowReader {
 public:
  RowReader(const std::string& name, DiagnosticSink& sink, size_t& problems)
      : name_(name), sink_(sink), problems_(problems) {}

  void error(int line, size_t col, const std::string& what) {
    if (++problems_ <= kMaxListedProblems)
      sink_.error(SourceLoc{name_, line, static_cast<int>(col) + 1}, what);
  }

  // Splits `row` at commas into exactly kColumns fields; false (reported) otherwise.
  bool split_fields(std::string_view row, int line, std::string_view* fields, size_t* starts) {
    size_t n = 0, start = 0;
    for (size_t i = 0; i <= row.size(); ++i) {
      if (i < row.size() && row[i] != ',') continue;
      if (n < kColumns) fields[n] = row.substr(start, i - start), starts[n] = start;
      ++n;
      start = i + 1;
    }
    if (n != kColumns) {
      error(line, row.size(), std::to_string(n) + " fields, expected " + std::to_string(kColumns) +
                                  " (the header's columns)");
      return false;
    }
    return true;
  }

  template <class F> bool number(std::string_view f, int line, size_t col, size_t c, double& v, F&& in_range,
                                 const char* range) {
    auto r = std::from_chars(f.data(), f.data() + f.size(), v);
    if (f.empty() || r.ec != std::errc() || r.ptr != f.data() + f.size() || !std::isfinite(v)) {
      error(line, col, std::string("column '") + kColumnNames[c] + "': '" + std::string(f) +
                           "' is not a finite number");
      return false;
    }
    if (!in_range(v)) {
      error(line, col, std::string("column '") + kColumnNames[c] + "': " + std::string(f) +
                           " is outside " + range);
      return false;
    }
    return true;
  }

  bool integer(std::string_view f, int line, size_t col, size_t c, long long lo, long long hi,
               long long& v) {
    auto r = std::from_chars(f.data(), f.data() + f.size(), v);
    if (f.empty() || r.ec != std::errc() || r.ptr != f.data() + f.size()) {
      error(line, col, std::string("column '") + kColumnNames[c] + "': '" + std::string(f) +
                           "' is not an integer");
      return false;
    }
    if (v < lo || v > hi) {
      error(line, col, std::string("column '") + kColumnNames[c] + "': " + std::string(f) +
                           " is outside " + std::to_string(lo) + ".." + std::to_string(hi));
      return false;
    }
    return true;
  }

 private:
  const std::string& name_;
  DiagnosticSink& sink_;
  size_t& problems_;
};

}  // namespace

std::string format_plants_csv(const std::vector<PlantRow>& rows) {
  std::string s;
  s.reserve(rows.size() * 160 + 256);
  s += kMagic;
  s += std::to_string(kPlantsCsvVersion);
  s += '\n';
  s += kHeaderV1;
  s += '\n';
  uint32_t next = 0;
  for (const PlantRow& p : rows) {
    SYLVA_CHECK_GE(p.id, next);
    SYLVA_CHECK_LT(p.id, kPlantIdLimit);
    next = p.id + 1;
    s += std::to_string(p.id);
    s += ',';
    s += p.species;
    for (double v : {p.x, p.y, p.z}) s += ',', append_double(s, v);
    for (int v : {p.age, p.growth_stage, p.iterations, p.variant}) s += ',', s += std::to_string(v);
    for (double v : {p.scale, p.yaw, p.viability, p.height, p.crown_radius, p.crown_bottom,
                     p.crown_top, p.trunk_radius})
      s += ',', append_double(s, v);
    s += '\n';
  }
  return s;
}

void write_plants_csv(const std::filesystem::path& file, const std::vector<PlantRow>& rows) {
  write_file_atomic(file, format_plants_csv(rows));
}

std::vector<PlantRow> parse_plants_csv(std::string_view text, const std::string& name,
                                       const PlantsCheck& check) {
  DiagnosticSink sink;
  size_t problems = 0;
  RowReader rr(name, sink, problems);
  std::vector<PlantRow> out;

  // Lines (a final newline ends the last one; '\r' before it is tolerated).
  size_t pos = 0;
  int line = 0;
  auto next_line = [&](std::string_view& l) {
    if (pos >= text.size()) return false;
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    l = text.substr(pos, end - pos);
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
    pos = end + 1;
    ++line;
    return true;
  };

  std::string_view l;
  if (!next_line(l)) throw InputError(SourceLoc{name, 1, 1}, "empty file: expected '" + std::string(kMagic) + "1' and the header");
  if (l.substr(0, kMagic.size()) != kMagic) {
    std::string why = l.substr(0, 3) == "id," ? "no version line: this plant list was written before plants.csv "
                                                "version 1; rerun the ecosystem stage (sylva run RECIPE --from ecosystem)"
                                              : "not a Sylva plant list";
    throw InputError(SourceLoc{name, 1, 1}, why + " (the first line must be '" + std::string(kMagic) + "1')");
  }
  {
    std::string_view v = l.substr(kMagic.size());
    int version = 0;
    auto r = std::from_chars(v.data(), v.data() + v.size(), version);
    if (r.ec != std::errc() || r.ptr != v.data() + v.size() || version < 1)
      throw InputError(SourceLoc{name, 1, static_cast<int>(kMagic.size()) + 1},
                       "bad format version '" + std::string(v) + "'");
    if (version > kPlantsCsvVersion)
      throw InputError(SourceLoc{name, 1, static_cast<int>(kMagic.size()) + 1},
                       "plants.csv version " + std::to_string(version) + " is newer than this sylva reads (" +
                           std::to_string(kPlantsCsvVersion) + "); update sylva or rerun the ecosystem stage");
  }
  if (!next_line(l) || l != kHeaderV1) {
    throw InputError(SourceLoc{name, 2, 1}, "the header of plants.csv version 1 must be '" +
                                                std::string(kHeaderV1) + "'");
  }

  const double half = check.terrain_width ? 0.5 * *check.terrain_width : 0;
  const double two_pi = 2 * std::numbers::pi;
  long long previous_id = -1;
  std::string_view f[kColumns];
  size_t at[kColumns];
  bool blank_seen = false;
  int blank_line = 0;
  while (next_line(l)) {
    if (l.empty()) {
      if (!blank_seen) blank_seen = true, blank_line = line;
      continue;
    }
    if (blank_seen) {
      rr.error(blank_line, 0, "empty line inside the plant list");
      blank_seen = false;
    }
    if (!rr.split_fields(l, line, f, at)) continue;
    PlantRow p;
    bool ok = true;
    long long id = 0;
    if (rr.integer(f[0], line, at[0], 0, 0, kPlantIdLimit - 1, id)) {
      if (id <= previous_id) {
        rr.error(line, at[0], "column 'id': " + std::to_string(id) + (id == previous_id ? " repeats" : " is lower than") +
                                  " the previous row's id " + std::to_string(previous_id) +
                                  " (ids are unique and ascending)");
        ok = false;
      }
      previous_id = id;
      p.id = static_cast<uint32_t>(id);
    } else {
      ok = false;
    }
    p.species = std::string(f[1]);
    if (std::string why = component_problem(p.species); !why.empty()) {
      rr.error(line, at[1], "column 'species': '" + p.species + "' " + why);
      ok = false;
    } else if (check.species) {
      const auto& known = *check.species;
      if (std::find(known.begin(), known.end(), p.species) == known.end()) {
        rr.error(line, at[1], "column 'species': '" + p.species + "' is not a species of the recipe" +
                                  did_you_mean(p.species, known));
        ok = false;
      }
    }
    auto any = [](double) { return true; };
    auto inside = [&](double v) { return !check.terrain_width || (v >= -half && v <= half); };
    std::string square = check.terrain_width ? "the terrain [" + format_double(-half) + ", " + format_double(half) + "]" : "";
    ok &= rr.number(f[2], line, at[2], 2, p.x, inside, square.c_str());
    ok &= rr.number(f[3], line, at[3], 3, p.y, any, "");
    ok &= rr.number(f[4], line, at[4], 4, p.z, inside, square.c_str());
    long long v = 0;
    int* ints[4] = {&p.age, &p.growth_stage, &p.iterations, &p.variant};
    for (size_t c = 5; c <= 8; ++c) {
      if (rr.integer(f[c], line, at[c], c, 0, INT32_MAX, v)) *ints[c - 5] = static_cast<int>(v);
      else ok = false;
    }
    ok &= rr.number(f[9], line, at[9], 9, p.scale, [](double s) { return s > 0; }, "(0, inf)");
    ok &= rr.number(f[10], line, at[10], 10, p.yaw, [&](double y) { return y >= 0 && y < two_pi; }, "[0, 2pi)");
    ok &= rr.number(f[11], line, at[11], 11, p.viability, [](double x) { return x >= 0 && x <= 1; }, "[0, 1]");
    double* mask[5] = {&p.height, &p.crown_radius, &p.crown_bottom, &p.crown_top, &p.trunk_radius};
    for (size_t c = 12; c <= 16; ++c)
      ok &= rr.number(f[c], line, at[c], c, *mask[c - 12], [](double x) { return x >= 0; }, "[0, inf)");
    if (ok && p.crown_top < p.crown_bottom) {
      rr.error(line, at[15], "column 'crown_top': " + std::string(f[15]) + " is below crown_bottom " + std::string(f[14]));
      ok = false;
    }
    if (ok) out.push_back(std::move(p));
  }
  if (problems > kMaxListedProblems)
    sink.error(SourceLoc{name}, "... and " + std::to_string(problems - kMaxListedProblems) + " more problem(s)");
  sink.throw_if_any();
  return out;
}

std::vector<PlantRow> read_plants_csv(const std::filesystem::path& file, const PlantsCheck& check) {
  return parse_plants_csv(read_file(file), file.generic_string(), check);
}

}  // namespace sylva

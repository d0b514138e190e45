#include "pipeline/formats/sizes_table.h"

#include <cmath>
#include <cstdint>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/text.h"

namespace sylva {

static constexpr const char* kHeader =
    "growth_stage,iterations,trunk_radius,trunk_height,canopy_radius,canopy_bottom,canopy_top,height";

std::string encode_sizes_csv(const SizesTable& t) {
  std::string s = std::string(kHeader) + "\n";
  for (const auto& r : t.stages) {
    s += std::to_string(r.growth_stage) + "," + std::to_string(r.iterations);
    for (double v : {r.trunk_radius, r.trunk_height, r.canopy_radius, r.canopy_bottom,
                     r.canopy_top, r.height}) {
      s += ',';
      append_double(s, v);
    }
    s += '\n';
  }
  return s;
}

SizesTable decode_sizes_csv(const std::string& text, const std::string& name,
                            const std::string& species) {
  SizesTable t;
  t.species = species;
  auto lines = split(text, '\n');
  DiagnosticSink sink;
  if (lines.empty() || trim(lines[0]) != kHeader) {
    sink.error(SourceLoc{name, 1, 1}, std::string("expected the header '") + kHeader + "'");
    sink.throw_if_any();
  }
  for (size_t li = 1; li < lines.size(); ++li) {
    std::string line = trim(lines[li]);
    if (line.empty()) continue;
    auto cells = split(line, ',');
    int lineno = static_cast<int>(li + 1);
    if (cells.size() != 8) {
      sink.error(SourceLoc{name, lineno, 1}, "expected 8 columns, found " + std::to_string(cells.size()));
      continue;
    }
    GrowthStageSize r;
    auto gs = parse_int(cells[0]);
    auto it = parse_int(cells[1]);
    if (!gs || !it || *gs < 0 || *it < 0 || *gs > INT32_MAX || *it > INT32_MAX) {
      sink.error(SourceLoc{name, lineno, 1}, "growth_stage and iterations must be non-negative integers");
      continue;
    }
    r.growth_stage = static_cast<int>(*gs);
    r.iterations = static_cast<int>(*it);
    double* fields[] = {&r.trunk_radius, &r.trunk_height, &r.canopy_radius,
                        &r.canopy_bottom, &r.canopy_top, &r.height};
    int col = static_cast<int>(cells[0].size() + cells[1].size() + 3);
    bool ok = true;
    for (int k = 0; k < 6; ++k) {
      auto v = parse_double(cells[static_cast<size_t>(k + 2)]);
      if (!v || !std::isfinite(*v) || *v < 0) {
        sink.error(SourceLoc{name, lineno, col},
                   "expected a finite non-negative number, found '" + cells[static_cast<size_t>(k + 2)] + "'");
        ok = false;
        break;
      }
      *fields[k] = *v;
      col += static_cast<int>(cells[static_cast<size_t>(k + 2)].size()) + 1;
    }
    if (!ok) continue;
    if (r.canopy_bottom > r.canopy_top)
      sink.error(SourceLoc{name, lineno, 1}, "canopy_bottom is above canopy_top");
    if (!t.stages.empty() && r.growth_stage != int64_t{t.stages.back().growth_stage} + 1)
      sink.error(SourceLoc{name, lineno, 1}, "growth stages must be consecutive from 0");
    if (t.stages.empty() && r.growth_stage != 0)
      sink.error(SourceLoc{name, lineno, 1}, "the first growth stage must be 0");
    t.stages.push_back(r);
  }
  if (t.stages.empty() && sink.empty()) sink.error(SourceLoc{name, 2, 1}, "no growth stages");
  sink.throw_if_any();
  return t;
}

void write_sizes_csv(const std::filesystem::path& path, const SizesTable& t) {
  write_file_atomic(path, encode_sizes_csv(t));
}

SizesTable read_sizes_csv(const std::filesystem::path& path, const std::string& species) {
  return decode_sizes_csv(read_file(path), path.string(), species);
}

}  // namespace sylva

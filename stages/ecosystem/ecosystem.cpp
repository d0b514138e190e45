#include "stages/ecosystem/ecosystem.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <numbers>

#include <OpenImageIO/imageio.h>
#include <nlohmann/json.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/log.h"
#include "pipeline/core/text.h"
#include "pipeline/dataset/layout.h"
#include "pipeline/recipe/recipe.h"
#include "pipeline/terrain/heightfield.h"
#include "sylva/version.h"

namespace sylva::ecosystem {

namespace fs = std::filesystem;

// ---- input -------------------------------------------------------------------------

namespace {

bool csv_safe(const std::string& s) {
  return s.find_first_of(",\"\n\r") == std::string::npos;
}

// The sizes table must have one row per growth stage i_min … i_max.
void check_sizes(const SpeciesModel& s, const std::string& file, DiagnosticSink& sink) {
  const int k = s.stage_count();
  const auto& rows = s.sizes.stages;
  if (static_cast<int>(rows.size()) != k) {
    sink.error(SourceLoc{file, 1, 1},
               "species '" + s.name + "': expected " + std::to_string(k) +
                   " growth stages (iterations " + std::to_string(s.growth.min_iterations) + " to " +
                   std::to_string(s.growth.max_iterations) + "), found " +
                   std::to_string(rows.size()) + "; re-run sylva-mesh for this species");
    return;
  }
  for (int i = 0; i < k; ++i)
    if (rows[static_cast<size_t>(i)].iterations != s.growth.min_iterations + i)
      sink.error(SourceLoc{file, i + 2, 1},
                 "species '" + s.name + "': growth stage " + std::to_string(i) + " has " +
                     std::to_string(rows[static_cast<size_t>(i)].iterations) +
                     " iterations, expected min_iterations + " + std::to_string(i) + " = " +
                     std::to_string(s.growth.min_iterations + i));
}

}  // namespace

SimulationInput load_input(const Options& o) {
  LoadedRecipe loaded = load_recipe(o.recipe, o.sets);
  Recipe& r = loaded.recipe;
  const std::string recipe_name = o.recipe.generic_string();
  DiagnosticSink sink;
  SimulationInput in;
  in.params = r.ecosystem;
  in.seed = o.seed ? *o.seed : r.seed;
  in.width = o.width ? *o.width : r.terrain.width;
  if (!(std::isfinite(in.width) && in.width > 0 && in.width <= 1e6))
    sink.error(SourceLoc{"--width"}, "expected a terrain width in (0, 1e6] m, found " +
                                         format_double(in.width));

  std::vector<std::string> names;
  for (const Species& s : r.species) names.push_back(s.name);
  for (const auto& [name, path] : o.sizes)
    if (std::find(names.begin(), names.end(), name) == names.end())
      sink.error(SourceLoc{"--sizes " + name + "=" + path.generic_string()},
                 "the recipe has no species '" + name + "'" + did_you_mean(name, names));

  for (size_t i = 0; i < r.species.size(); ++i) {
    const Species& sp = r.species[i];
    SpeciesModel m;
    m.name = sp.name;
    m.ecology = sp.params.ecology;
    m.growth = sp.params.growth;
    if (!csv_safe(m.name))
      sink.error(SourceLoc{recipe_name}, "species name '" + m.name +
                                             "' contains a comma, quote or line break");
    if (m.ecology.min_elevation > m.ecology.max_elevation)
      sink.error(SourceLoc{recipe_name}, "species '" + m.name +
                                             "': min_elevation is above max_elevation");
    fs::path file;
    if (auto it = o.sizes.find(sp.name); it != o.sizes.end()) file = it->second;
    else if (!o.mesh_dir.empty()) file = o.mesh_dir / sp.name / dataset::kSizesName;
    else {
      sink.error(SourceLoc{recipe_name},
                 "no sizes table for species '" + sp.name + "': pass --sizes " + sp.name +
                     "=mesh/" + sp.name + "/sizes.csv or --mesh-dir mesh");
      in.species.push_back(std::move(m));
      continue;
    }
    try {
      m.sizes = read_sizes_csv(file, sp.name);
      check_sizes(m, file.generic_string(), sink);
    } catch (const InputError& e) {
      for (const Diagnostic& d : e.diagnostics()) sink.error(d.loc, d.message);
    }
    in.species.push_back(std::move(m));
  }
  sink.throw_if_any();

  if (!o.heightmap.empty()) {
    auto hf = std::make_shared<terrain::Heightfield>(terrain::read_heightmap_exr(o.heightmap));
    if (std::abs(hf->width() - in.width) > 1e-9 * std::max(1.0, in.width))
      throw InputError(SourceLoc{o.heightmap.generic_string()},
                       "the heightmap covers a square of side " + format_double(hf->width()) +
                           " m but terrain.width is " + format_double(in.width) +
                           " m; pass the heightmap of this recipe or --width");
    in.ground.height = [hf](double x, double z) { return hf->height(x, z); };
    in.ground.min_height = hf->min_height();
    in.ground.max_height = hf->max_height();
    in.ground.slope_degrees = [hf](double x, double z) {
      double ny = std::clamp(hf->normal(x, z).y, -1.0, 1.0);
      return std::acos(ny) * 180.0 / std::numbers::pi;
    };
  }
  return in;
}

// ---- outputs -----------------------------------------------------------------------

Outputs summarise(const SimulationInput& in, const SimulationResult& res) {
  Outputs o;
  o.initial = describe_plants(in, res.initial);
  o.final = describe_plants(in, res.final);
  o.initial_pattern = pattern_stats(res.initial, in.species.size(), in.width);
  o.final_pattern = pattern_stats(res.final, in.species.size(), in.width);
  return o;
}

std::vector<PlantRow> plant_rows(const SimulationInput& in, const std::vector<PlantRecord>& plants) {
  std::vector<PlantRow> rows;
  rows.reserve(plants.size());
  for (const PlantRecord& p : plants) {
    PlantRow r;
    r.id = static_cast<uint32_t>(p.state.id);
    r.species = in.species[static_cast<size_t>(p.state.species)].name;
    r.x = p.state.x, r.y = p.y, r.z = p.state.z;
    r.age = p.state.age;
    r.growth_stage = p.instance.growth_stage;
    r.iterations = p.instance.iterations;
    r.variant = p.variant;
    r.scale = p.instance.scale;
    r.yaw = p.yaw;
    r.viability = p.viability;
    r.height = p.mask.height;
    r.crown_radius = p.mask.canopy_radius;
    r.crown_bottom = p.mask.canopy_bottom;
    r.crown_top = p.mask.canopy_top;
    r.trunk_radius = p.mask.trunk_radius;
    rows.push_back(std::move(r));
  }
  return rows;
}

std::string plants_csv(const SimulationInput& in, const std::vector<PlantRecord>& plants) {
  return format_plants_csv(plant_rows(in, plants));
}

std::array<uint8_t, 3> species_colour(size_t s) {
  // Tableau 10: distinct under common colour-vision deficiencies.
  static constexpr std::array<std::array<uint8_t, 3>, 10> kPalette = {{
      {78, 121, 167}, {242, 142, 43}, {225, 87, 89}, {118, 183, 178}, {89, 161, 79},
      {237, 201, 72}, {176, 122, 161}, {255, 157, 167}, {156, 117, 95}, {186, 176, 172}}};
  return kPalette[s % kPalette.size()];
}

std::vector<uint8_t> render_map(const SimulationInput& in, const std::vector<PlantRecord>& plants,
                                int size) {
  // The terrain square fills the image but for a margin; pixel (col, row) centre maps to
  // x = −w/2 + (col − m + ½)·w/(size − 2m), z likewise with row (row 0 at the −z edge:
  // a view from above with +x to the right).
  const int margin = std::max(2, size / 48);
  const int inner = size - 2 * margin;
  const double w = in.width, half = 0.5 * w;
  const double px = inner / w;  // pixels per metre
  std::vector<float> img(static_cast<size_t>(size) * size * 3);
  auto put = [&](int c, int r, const std::array<float, 3>& col, float alpha) {
    if (c < 0 || r < 0 || c >= size || r >= size) return;
    float* p = &img[(static_cast<size_t>(r) * size + c) * 3];
    for (int k = 0; k < 3; ++k) p[k] += alpha * (col[k] - p[k]);
  };
  // Background: white paper outside, the ground inside (shaded by height on terrain).
  std::fill(img.begin(), img.end(), 1.0f);
  double hmin = 0, hmax = 0;
  if (!in.ground.flat()) {
    hmin = 1e300, hmax = -1e300;
    for (int r = 0; r < inner; r += 8)
      for (int c = 0; c < inner; c += 8) {
        double h = in.ground.height(-half + (c + 0.5) / px, -half + (r + 0.5) / px);
        hmin = std::min(hmin, h), hmax = std::max(hmax, h);
      }
  }
  tbb::parallel_for(tbb::blocked_range<int>(0, inner, 16), [&](const tbb::blocked_range<int>& rr) {
    for (int r = rr.begin(); r != rr.end(); ++r)
      for (int c = 0; c < inner; ++c) {
        float shade = 0.5f;
        if (!in.ground.flat() && hmax > hmin) {
          double h = in.ground.height(-half + (c + 0.5) / px, -half + (r + 0.5) / px);
          shade = static_cast<float>((h - hmin) / (hmax - hmin));
        }
        float* p = &img[(static_cast<size_t>(r + margin) * size + c + margin) * 3];
        p[0] = 0.80f + 0.12f * shade, p[1] = 0.78f + 0.12f * shade, p[2] = 0.66f + 0.12f * shade;
      }
  });
  // Canopies, lowest top first, so the map shows what is seen from above; then trunks.
  std::vector<size_t> order(plants.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    if (plants[a].mask.canopy_top != plants[b].mask.canopy_top)
      return plants[a].mask.canopy_top < plants[b].mask.canopy_top;
    return plants[a].state.id < plants[b].state.id;
  });
  auto disc = [&](double x, double z, double radius, const std::array<float, 3>& col, float alpha,
                  bool outline) {
    double cx = margin + (x + half) * px, cz = margin + (z + half) * px;
    double rp = std::max(radius * px, 0.7);
    int c0 = static_cast<int>(std::floor(cx - rp)), c1 = static_cast<int>(std::ceil(cx + rp));
    int r0 = static_cast<int>(std::floor(cz - rp)), r1 = static_cast<int>(std::ceil(cz + rp));
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c) {
        double dx = c + 0.5 - cx, dz = r + 0.5 - cz;
        double d = std::sqrt(dx * dx + dz * dz);
        if (d > rp + 0.5) continue;
        float cover = static_cast<float>(std::clamp(rp + 0.5 - d, 0.0, 1.0));  // anti-aliased edge
        bool rim = outline && rp > 3 && d > rp - 1.0;
        std::array<float, 3> cc = col;
        if (rim)
          for (auto& v : cc) v *= 0.6f;
        put(c, r, cc, alpha * cover);
      }
  };
  for (size_t i : order) {
    const PlantRecord& p = plants[i];
    auto c8 = species_colour(static_cast<size_t>(p.state.species));
    std::array<float, 3> col = {c8[0] / 255.0f, c8[1] / 255.0f, c8[2] / 255.0f};
    disc(p.state.x, p.state.z, p.mask.canopy_radius, col, 0.85f, true);
  }
  for (const PlantRecord& p : plants)
    disc(p.state.x, p.state.z, std::max(p.mask.trunk_radius, 0.6 / px), {0.18f, 0.12f, 0.08f},
         1.0f, false);
  // Frame around the terrain square.
  // Canopies may reach past the square's edge (stems are inside); the margin shows them.
  const std::array<float, 3> ink = {0.1f, 0.1f, 0.1f};
  for (int k = margin - 2; k <= size - margin + 1; ++k)
    for (int t : {margin - 2, margin - 1, size - margin, size - margin + 1}) {
      put(k, t, ink, 1);
      put(t, k, ink, 1);
    }
  std::vector<uint8_t> out(img.size());
  for (size_t i = 0; i < img.size(); ++i)
    out[i] = static_cast<uint8_t>(std::lround(std::clamp(img[i], 0.0f, 1.0f) * 255.0f));
  return out;
}

namespace {

nlohmann::json opt(const std::optional<double>& v) {
  return v && std::isfinite(*v) ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

nlohmann::json pattern_json(const SimulationInput& in, const PatternStats& st) {
  nlohmann::json j;
  j["plants"] = st.count;
  j["clark_evans_all"] = opt(st.clark_evans_all);
  j["nn_same_species_fraction"] = opt(st.nn_same_fraction);
  j["nn_same_species_expected"] = opt(st.nn_same_expected);
  j["segregation"] = opt(st.segregation);
  nlohmann::json sp = nlohmann::json::array();
  for (size_t s = 0; s < st.species.size(); ++s)
    sp.push_back({{"name", in.species[s].name},
                  {"plants", st.species[s].count},
                  {"mean_nn_distance", opt(st.species[s].mean_nn_distance)},
                  {"clark_evans", opt(st.species[s].clark_evans)}});
  j["species"] = sp;
  return j;
}

std::string hex_colour(const std::array<uint8_t, 3>& c) {
  static const char* d = "0123456789abcdef";
  std::string s = "#";
  for (uint8_t v : c) s += d[v >> 4], s += d[v & 15];
  return s;
}

void write_png(const fs::path& path, const std::vector<uint8_t>& rgb, int size) {
  AtomicPath ap(path);
  auto out = OIIO::ImageOutput::create(ap.temp().string());
  if (!out) throw IoError("cannot create a PNG writer for " + path.generic_string());
  OIIO::ImageSpec spec(size, size, 3, OIIO::TypeDesc::UINT8);
  if (!out->open(ap.temp().string(), spec) || !out->write_image(OIIO::TypeDesc::UINT8, rgb.data()) ||
      !out->close())
    throw IoError("cannot write " + path.generic_string() + ": " + out->geterror());
  ap.commit();
}

}  // namespace

std::string stats_json(const SimulationInput& in, const SimulationResult& res, const Outputs& o) {
  nlohmann::json j;
  j["generator"] = kGenerator;
  j["seed"] = in.seed;
  j["width"] = in.width;
  j["steps"] = in.params.steps;
  j["year_length"] = in.params.year_length;
  nlohmann::json species = nlohmann::json::array();
  for (size_t s = 0; s < in.species.size(); ++s) {
    const PlacementReport& p = res.placement[s];
    species.push_back({{"name", in.species[s].name},
                       {"colour", hex_colour(species_colour(s))},
                       {"density", in.species[s].ecology.density},
                       {"requested", p.requested},
                       {"placed_strict", p.placed_strict},
                       {"placed_relaxed", p.placed_relaxed},
                       {"dropped", p.dropped},
                       {"initial", res.population.front()[s]},
                       {"final", res.population.back()[s]}});
  }
  j["species"] = species;
  nlohmann::json pop;
  nlohmann::json total = nlohmann::json::array();
  for (const auto& row : res.population) {
    int64_t t = 0;
    for (int64_t c : row) t += c;
    total.push_back(t);
  }
  pop["total"] = total;
  nlohmann::json by = nlohmann::json::object();
  for (size_t s = 0; s < in.species.size(); ++s) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& row : res.population) a.push_back(row[s]);
    by[in.species[s].name] = a;
  }
  pop["by_species"] = by;
  j["population"] = pop;
  j["events"] = {{"seeds_created", res.seeds_created},
                 {"seeds_discarded", res.seeds_discarded},
                 {"deaths_collision", res.deaths_collision},
                 {"deaths_age", res.deaths_age},
                 {"final_pass_removed", res.final_pass_removed}};
  j["clustering"] = {{"initial", pattern_json(in, o.initial_pattern)},
                     {"final", pattern_json(in, o.final_pattern)}};
  return j.dump(1) + "\n";
}

void write_outputs(const fs::path& dir, const SimulationInput& in, const SimulationResult& res,
                   const Outputs& o) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw IoError("cannot create " + dir.generic_string() + ": " + ec.message());
  // Everything is rendered before the first file is committed.
  std::string csv = plants_csv(in, o.final);
  std::string json = stats_json(in, res, o);
  const int size = in.params.map_size;
  std::vector<uint8_t> map0 = render_map(in, o.initial, size);
  std::vector<uint8_t> map1 = render_map(in, o.final, size);
  write_png(dir / dataset::kInitialMapName, map0, size);
  write_png(dir / dataset::kMapName, map1, size);
  write_file_atomic(dir / dataset::kStatsName, json);
  write_file_atomic(dir / dataset::kPlantsName, csv);
}

void run(const Options& options) {
  if (options.out.empty()) throw InputError(SourceLoc{"-o"}, "missing the output folder (-o DIR)");
  SimulationInput in = load_input(options);
  auto t0 = std::chrono::steady_clock::now();
  SimulationResult res = simulate(in);
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  log::info("simulated ", in.params.steps, " steps in ", seconds, " s: ", res.initial.size(),
            " → ", res.final.size(), " plants");
  Outputs o = summarise(in, res);
  write_outputs(options.out, in, res, o);
}

}  // namespace sylva::ecosystem

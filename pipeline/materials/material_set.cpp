#include "pipeline/materials/material_set.h"

#include <algorithm>
#include <cstdint>
#include <functional>
#include <set>

#include <nlohmann/json.hpp>
#include <tbb/parallel_for.h>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/dataset/resolve.h"
#include "pipeline/materials/textures.h"

namespace sylva::materials {

namespace {

bool name_in(const std::string& s, std::initializer_list<const char*> names) {
  for (const char* n : names)
    if (s == n) return true;
  return false;
}

// One material to build: its entry and how to generate its maps.
struct Job {
  MaterialEntry entry;
  std::function<MaterialMaps()> generate;
};

void write_maps(const MaterialMaps& m, MaterialEntry& e, const std::filesystem::path& dir,
                const MaterialFiles* user, const std::filesystem::path& user_dir) {
  auto user_file = [&](const char* kind) -> std::string {
    if (!user) return "";
    if (std::string_view(kind) == "albedo") return user->albedo;
    if (std::string_view(kind) == "normal") return user->normal;
    if (std::string_view(kind) == "roughness") return user->roughness;
    if (std::string_view(kind) == "translucency") return user->translucency;
    if (std::string_view(kind) == "thickness") return user->thickness;
    if (std::string_view(kind) == "hl2") return user->hl2;
    return "";
  };
  auto emit = [&](const char* kind, const Image& img, Encoding enc) {
    if (img.empty()) return;
    const std::string from = user_file(kind);
    if (!from.empty()) {
      const std::filesystem::path src = dataset::resolve_input(user_dir, from, dataset::InputKind::kTexture);
      const std::string name = dataset::material_map_name(e.name, kind, src.extension().string());
      write_file_atomic(dir / name, read_file(src));
      e.maps[kind] = name;
      e.user_maps.push_back(kind);
      return;
    }
    const std::string name = dataset::material_map_name(e.name, kind);
    write_png(img, dir / name, enc);
    e.maps[kind] = name;
  };
  emit("albedo", m.albedo, Encoding::kSrgb);
  emit("normal", m.normal, Encoding::kLinear);
  emit("roughness", m.roughness, Encoding::kLinear);
  emit("translucency", m.translucency, Encoding::kSrgb);
  emit("thickness", m.thickness, Encoding::kLinear);
  emit("hl2", m.hl2, Encoding::kLinear);
}

MaterialEntry base_entry(std::string name, std::string kind, std::string style, int w, int h) {
  MaterialEntry e;
  e.name = std::move(name), e.kind = std::move(kind), e.style = std::move(style);
  e.width = w, e.height = h;
  return e;
}

MaterialEntry cutout(MaterialEntry e, double specular, double translucency) {
  e.alpha_mode = "MASK";
  e.double_sided = true;
  e.specular = specular;
  e.translucency_factor = translucency;
  return e;
}

std::vector<Job> make_jobs(const MaterialParams& p, uint64_t seed) {
  std::vector<Job> jobs;
  std::set<std::string> seen;
  for (const MaterialSpeciesParams& s : p.species) {
    if (s.name.empty()) throw InputError(SourceLoc{}, "materials.species: a species needs a name");
    if (!seen.insert(s.name).second)
      throw InputError(SourceLoc{}, "materials.species: species '" + s.name + "' is listed twice");
    BarkOptions b;
    b.style = parse_bark_style(s.bark.empty() ? default_bark_style(s.name) : s.bark);
    b.width = b.height = p.bark_size;
    b.tint = s.bark_tint;
    MaterialEntry be = base_entry("bark_" + s.name, "bark", std::string(to_string(b.style)),
                                  b.width, b.height);
    be.tileable = true;
    be.specular = 0.02;
    jobs.push_back({be, [b, k = material_key(seed, be.name)] { return make_bark(b, k); }});

    LeafOptions l;
    l.shape = parse_leaf_shape(s.leaf.empty() ? default_leaf_shape(s.name) : s.leaf);
    l.width = p.leaf_width, l.height = p.leaf_height;
    l.base_colour = s.leaf_colour.x < 0 ? default_leaf_colour(s.name) : s.leaf_colour;
    l.vein_colour = l.base_colour * glm::dvec3(2.2, 1.7, 1.6);
    l.colour_variation = s.leaf_colour_variation;
    l.vein_pairs = s.vein_pairs;
    MaterialEntry le = cutout(base_entry("leaf_" + s.name, "leaf", std::string(to_string(l.shape)),
                                         l.width, l.height), 0.04, 0.1);
    jobs.push_back({le, [l, k = material_key(seed, le.name)] { return make_leaf(l, k); }});
  }
  const int cs = p.card_size, gs = p.ground_size;
  jobs.push_back({cutout(base_entry("grass", "grass", "", cs, cs), 0.02, 0.1),
                  [cs, k = material_key(seed, "grass")] { return make_grass_card({cs, cs, 1}, k); }});
  for (int variant = 1; variant <= 2; ++variant) {
    const std::string name = "fern" + std::to_string(variant);
    jobs.push_back({cutout(base_entry(name, "fern", variant == 1 ? "pinnate" : "bipinnate", cs, cs),
                           0.02, 0.1),
                    [cs, variant, k = material_key(seed, name)] {
                      return make_fern_card({cs, cs, variant}, k);
                    }});
  }
  {
    LeafOptions l;
    l.shape = LeafShape::kLobed;
    l.width = p.leaf_width, l.height = p.leaf_height;
    l.base_colour = {0.22, 0.095, 0.035};
    l.vein_colour = {0.30, 0.17, 0.07};
    l.colour_variation = 0.35;
    l.spots = 0.45;
    l.translucency_gain = 0.6;
    MaterialEntry e = cutout(base_entry("fallen_leaf", "fallen_leaf", "lobed", l.width, l.height),
                             0.01, 0.0);
    jobs.push_back({e, [l, k = material_key(seed, "fallen_leaf")] {
                      MaterialMaps m = make_leaf(l, k);
                      m.translucency = {}, m.hl2 = {};  // lies on the ground: no translucency
                      return m;
                    }});
  }
  const int ts = p.twig_size;
  MaterialEntry twig = base_entry("twig", "twig", "generic", ts, ts);
  twig.tileable = true;
  jobs.push_back({twig, [ts, k = material_key(seed, "twig")] { return make_twig({ts, ts}, k); }});
  MaterialEntry terrain = base_entry("terrain", "terrain", "", gs, gs);
  terrain.tileable = true;
  jobs.push_back({terrain, [gs, k = material_key(seed, "terrain")] { return make_terrain({gs, gs}, k); }});
  MaterialEntry rock = base_entry("rock", "rock", "", gs, gs);
  rock.tileable = true;
  rock.specular = 0.03;
  jobs.push_back({rock, [gs, k = material_key(seed, "rock")] { return make_rock({gs, gs}, k); }});
  std::sort(jobs.begin(), jobs.end(),
            [](const Job& a, const Job& b) { return a.entry.name < b.entry.name; });
  return jobs;
}

}  // namespace

const MaterialEntry* MaterialSet::find(const std::string& name) const {
  for (const MaterialEntry& e : materials)
    if (e.name == name) return &e;
  return nullptr;
}

std::string set_material_for_slot(const MaterialSet& set, const std::string& slot,
                                  const std::string& species) {
  auto starts = [&](const char* prefix) { return slot.rfind(prefix, 0) == 0; };
  std::string name = slot;
  if (!species.empty()) {
    if (starts("bark")) name = "bark_" + species;
    else if (starts("leaf") || starts("needle")) name = "leaf_" + species;
  }
  return set.find(name) ? name : std::string();
}

std::string default_bark_style(const std::string& s) {
  if (name_in(s, {"aspen", "birch"})) return "smooth";
  if (name_in(s, {"oak", "poplar"})) return "furrowed";
  if (name_in(s, {"pine", "spruce", "fir"})) return "plated";
  return "generic";
}

std::string default_leaf_shape(const std::string& s) {
  if (name_in(s, {"aspen", "birch", "poplar"})) return "ovate";
  if (s == "oak") return "lobed";
  if (name_in(s, {"pine", "spruce", "fir"})) return "needle";
  return "elliptic";
}

glm::dvec3 default_leaf_colour(const std::string& s) {
  if (s == "aspen") return {0.10, 0.21, 0.035};
  if (s == "oak") return {0.065, 0.15, 0.03};
  if (name_in(s, {"pine", "spruce", "fir"})) return {0.045, 0.11, 0.03};
  if (s == "poplar") return {0.07, 0.18, 0.03};
  return {0.08, 0.18, 0.035};
}

std::vector<std::string> material_names(const MaterialParams& params) {
  std::vector<std::string> names;
  for (const auto& s : params.species) {
    names.push_back("bark_" + s.name);
    names.push_back("leaf_" + s.name);
  }
  for (const char* n : {"grass", "fern1", "fern2", "fallen_leaf", "twig", "terrain", "rock"})
    names.emplace_back(n);
  std::sort(names.begin(), names.end());
  return names;
}

MaterialSet generate_material_set(const MaterialParams& params, uint64_t seed,
                                  const std::filesystem::path& out_dir,
                                  const std::filesystem::path& user_dir) {
  std::vector<Job> jobs = make_jobs(params, seed);
  // Validate the user file entries before writing anything.
  std::map<std::string, const MaterialFiles*> user;
  DiagnosticSink sink;
  const std::vector<std::string> names = material_names(params);
  for (size_t i = 0; i < params.files.size(); ++i) {
    const MaterialFiles& f = params.files[i];
    const std::string where = "materials.files[" + std::to_string(i) + "]";
    if (!std::binary_search(names.begin(), names.end(), f.name)) {
      std::string known;
      for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
      sink.error(SourceLoc{}, where + ": unknown material '" + f.name + "' (known: " + known + ")");
    } else if (!user.emplace(f.name, &f).second) {
      sink.error(SourceLoc{}, where + ": material '" + f.name + "' is listed twice");
    }
  }
  sink.throw_if_any();
  // Every named user file must be readable before anything is written.
  for (const MaterialFiles& f : params.files)
    for (const std::string* path : {&f.albedo, &f.normal, &f.roughness, &f.translucency,
                                    &f.thickness, &f.hl2}) {
      if (path->empty()) continue;
      const std::filesystem::path src = dataset::resolve_input(user_dir, *path, dataset::InputKind::kTexture);
      std::error_code fec;
      if (!std::filesystem::is_regular_file(src, fec))
        throw IoError("materials.files: '" + f.name + "': cannot read " + src.string());
    }
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) throw IoError("cannot create " + out_dir.string() + ": " + ec.message());
  tbb::parallel_for(size_t{0}, jobs.size(), [&](size_t i) {
    Job& job = jobs[i];
    const MaterialMaps maps = job.generate();
    auto it = user.find(job.entry.name);
    write_maps(maps, job.entry, out_dir, it == user.end() ? nullptr : it->second, user_dir);
  });
  MaterialSet set;
  for (Job& j : jobs) set.materials.push_back(std::move(j.entry));
  // Written last: a complete materials.json means every map it names is complete.
  write_file_atomic(out_dir / kMaterialSetFile, material_set_json(set));
  return set;
}

std::string material_set_json(const MaterialSet& set) {
  nlohmann::ordered_json root;
  root["sylva_materials"] = kMaterialSetVersion;
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const MaterialEntry& e : set.materials) {
    nlohmann::ordered_json m;
    m["name"] = e.name;
    m["kind"] = e.kind;
    m["style"] = e.style;
    m["width"] = e.width;
    m["height"] = e.height;
    m["tileable"] = e.tileable;
    nlohmann::ordered_json maps = nlohmann::ordered_json::object();
    for (const char* k : {"albedo", "normal", "roughness", "translucency", "thickness", "hl2"})
      if (auto it = e.maps.find(k); it != e.maps.end()) maps[k] = it->second;
    m["maps"] = maps;
    m["user_maps"] = e.user_maps;
    m["base_color_factor"] = {e.base_color_factor[0], e.base_color_factor[1],
                              e.base_color_factor[2], e.base_color_factor[3]};
    m["metallic_factor"] = e.metallic_factor;
    m["roughness_factor"] = e.roughness_factor;
    m["alpha_mode"] = e.alpha_mode;
    m["alpha_cutoff"] = e.alpha_cutoff;
    m["double_sided"] = e.double_sided;
    m["specular"] = e.specular;
    m["translucency_factor"] = e.translucency_factor;
    list.push_back(std::move(m));
  }
  root["materials"] = std::move(list);
  return root.dump(2) + "\n";
}

MaterialSet read_material_set(const std::filesystem::path& file) {
  const std::string text = read_file(file);
  const SourceLoc loc{file.string(), 0, 0};
  nlohmann::json root;
  try {
    root = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // parse_error, and out_of_range for 1e500
    throw InputError(loc, std::string("not valid JSON: ") + e.what());
  }
  try {
    // nlohmann's get<int>() of 1e300 or 2.5 converts out of range (UB) or truncates: an
    // integer field must be a JSON integer inside [lo, hi].
    auto integer = [&](const nlohmann::json& j, const char* key, int64_t lo, int64_t hi) {
      const auto& v = j.at(key);
      if (!v.is_number_integer() || (v.is_number_unsigned() && v.get<uint64_t>() > static_cast<uint64_t>(hi)) ||
          v.get<int64_t>() < lo || v.get<int64_t>() > hi)
        throw InputError(loc, std::string("'") + key + "' is " + v.dump() + ", not an integer in " +
                                  std::to_string(lo) + ".." + std::to_string(hi));
      return static_cast<int>(v.get<int64_t>());
    };
    const int version = integer(root, "sylva_materials", INT32_MIN, INT32_MAX);
    if (version != kMaterialSetVersion)
      throw InputError(loc, "material set version " + std::to_string(version) +
                                " is not supported (this build reads version " +
                                std::to_string(kMaterialSetVersion) + ")");
    const std::filesystem::path folder = std::filesystem::absolute(file.parent_path());
    MaterialSet set;
    for (const auto& m : root.at("materials")) {
      MaterialEntry e;
      e.name = m.at("name").get<std::string>();
      e.kind = m.at("kind").get<std::string>();
      e.style = m.value("style", "");
      e.width = integer(m, "width", 1, kMaxMapSide);
      e.height = integer(m, "height", 1, kMaxMapSide);
      e.tileable = m.at("tileable").get<bool>();
      for (const auto& [k, v] : m.at("maps").items()) {
        const std::string path = v.get<std::string>();
        const std::filesystem::path p(path);
        if (path.empty() || p.is_absolute() || !dataset::is_inside(folder, p))
          throw InputError(loc, "'" + e.name + "': map '" + k + "' is '" + path + "', " +
                                    (p.is_absolute() ? "an absolute path" : "outside the folder of " + file.filename().string()) +
                                    " (map files are named relative to it, inside it)");
        e.maps[k] = path;
      }
      e.user_maps = m.value("user_maps", std::vector<std::string>{});
      const auto f = m.at("base_color_factor").get<std::vector<double>>();
      if (f.size() != 4) throw InputError(loc, "'" + e.name + "': base_color_factor needs 4 numbers");
      std::copy(f.begin(), f.end(), e.base_color_factor);
      e.metallic_factor = m.at("metallic_factor").get<double>();
      e.roughness_factor = m.at("roughness_factor").get<double>();
      e.alpha_mode = m.at("alpha_mode").get<std::string>();
      e.alpha_cutoff = m.at("alpha_cutoff").get<double>();
      e.double_sided = m.at("double_sided").get<bool>();
      e.specular = m.at("specular").get<double>();
      e.translucency_factor = m.at("translucency_factor").get<double>();
      set.materials.push_back(std::move(e));
    }
    return set;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(loc, std::string("malformed material set: ") + e.what());
  }
}

}  // namespace sylva::materials

#include "stages/export/scene_file.h"

#include <charconv>
#include <map>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/text.h"
#include "pipeline/core/yaml.h"

namespace sylva::exporter {
namespace {

namespace fs = std::filesystem;

Diagnostic at(const std::string& file, size_t line, int column, std::string message) {
  Diagnostic d;
  d.loc.file = file;
  d.loc.line = static_cast<int>(line);
  d.loc.column = column;
  d.message = std::move(message);
  return d;
}

std::string rel(const fs::path& p, const fs::path& dir) {
  return fs::relative(fs::absolute(p), fs::absolute(dir)).generic_string();
}

std::string csv_line(const InstanceTransform& x, const PlantInfo* p) {
  const float v[10] = {x.translation.x, x.translation.y, x.translation.z, x.rotation.x,
                       x.rotation.y,    x.rotation.z,    x.rotation.w,    x.scale.x,
                       x.scale.y,       x.scale.z};
  std::string s;
  for (int i = 0; i < 10; ++i) s += (i ? "," : "") + format_float(v[i]);
  if (p)
    s += "," + std::to_string(p->plant_id) + "," + p->species + "," + format_float(p->age) + "," +
         std::to_string(p->growth_stage) + "," + format_float(p->height) + "," +
         format_float(p->crown_radius);
  return s + "\n";
}

void read_group_csv(const fs::path& file, const std::string& shown, InstanceGroup& g,
                    bool tree) {
  const std::string text = read_file(file);
  std::vector<Diagnostic> d;
  size_t line_no = 0;
  for (const std::string& line : split(text, '\n')) {
    ++line_no;
    if (trim(line).empty() || line[0] == '#') continue;
    const std::vector<std::string> f = split(line, ',');
    const bool with_plant = f.size() == 16;
    if (f.size() != 10 && !with_plant) {
      d.push_back(at(shown, line_no, 1, std::string("expected 10 (or 16 for trees) comma-separated fields, found ") +
                       std::to_string(f.size())));
      if (d.size() > 20) break;
      continue;
    }
    float v[10];
    int col = 1;
    bool ok = true;
    for (int i = 0; i < 10 && ok; ++i) {
      auto x = parse_double(trim(f[static_cast<size_t>(i)]));
      if (!x) {
        d.push_back(at(shown, line_no, col, "expected a number, found '" + f[static_cast<size_t>(i)] + "'"));
        ok = false;
      }
      v[i] = x ? static_cast<float>(*x) : 0.0f;
      col += static_cast<int>(f[static_cast<size_t>(i)].size()) + 1;
    }
    if (!ok) continue;
    g.instances.push_back({{v[0], v[1], v[2]}, glm::quat(v[6], v[3], v[4], v[5]), {v[7], v[8], v[9]}});
    if (with_plant && !tree) {
      d.push_back(at(shown, line_no, col, "plant fields on a ground-cover instance"));
      continue;
    }
    if (with_plant) {
      auto id = parse_uint(trim(f[10]));
      auto age = parse_double(trim(f[12]));
      auto stage = parse_uint(trim(f[13]));
      auto h = parse_double(trim(f[14]));
      auto c = parse_double(trim(f[15]));
      if (!id || !age || !stage || !h || !c) {
        d.push_back(at(shown, line_no, col,
                        "plant fields must be plant_id,species,age,growth_stage,height,crown_radius"));
        continue;
      }
      g.plants.push_back({static_cast<uint32_t>(*id), trim(f[11]), static_cast<float>(*age),
                          static_cast<uint32_t>(*stage), static_cast<float>(*h),
                          static_cast<float>(*c)});
    }
  }
  if (!d.empty()) throw InputError(std::move(d));
}

glm::vec4 read_color(const YAML::Node& n, const std::string& file, std::vector<Diagnostic>& d) {
  if (!n.IsSequence() || n.size() != 4) {
    d.push_back({yaml_loc(file, n), "base_color: expected [r, g, b, a]"});
    return glm::vec4(1.0f);
  }
  glm::vec4 c;
  for (int i = 0; i < 4; ++i) c[i] = n[static_cast<size_t>(i)].as<float>(1.0f);
  return c;
}

}  // namespace

ExportScene read_scene_file(const fs::path& file) {
  const YamlFile yf = load_yaml_file(file);
  const std::string& name = yf.name;
  const fs::path dir = file.parent_path();
  const YAML::Node& root = yf.root;
  std::vector<Diagnostic> d;
  auto need = [&](const YAML::Node& parent, const char* key, const std::string& path) {
    YAML::Node n = parent[key];
    if (!n) d.push_back({yaml_loc(name, parent), "missing key '" + path + "'"});
    return n;
  };
  if (!root.IsMap()) throw InputError(yaml_loc(name, root), "expected a mapping");
  const YAML::Node version = need(root, "sylva_export_scene", "sylva_export_scene");
  if (version) {
    const int v = version.as<int>(0);
    if (v < 1 || v > kExportSceneVersion)
      throw InputError(yaml_loc(name, version),
                       "export scene version " + version.as<std::string>() +
                           " is not supported (this sylva-export reads 1.." +
                           std::to_string(kExportSceneVersion) + ")");
  }
  const std::vector<std::string> known = {"sylva_export_scene", "recipe_hash", "materials",
                                          "models", "terrain", "groups"};
  for (const auto& kv : root) {
    const std::string k = kv.first.as<std::string>();
    if (std::find(known.begin(), known.end(), k) == known.end())
      d.push_back({yaml_loc(name, kv.first), "unknown key '" + k + "'" + did_you_mean(k, known)});
  }
  ExportScene scene;
  scene.recipe_hash = root["recipe_hash"].as<std::string>("");
  if (const YAML::Node mats = root["materials"]) {
    for (const auto& kv : mats) {
      MaterialDef m;
      const YAML::Node& n = kv.second;
      if (n["base_color"]) m.base_color = read_color(n["base_color"], name, d);
      m.metallic = n["metallic"].as<float>(m.metallic);
      m.roughness = n["roughness"].as<float>(m.roughness);
      m.alpha_mask = n["alpha_mask"].as<bool>(m.alpha_mask);
      m.alpha_cutoff = n["alpha_cutoff"].as<float>(m.alpha_cutoff);
      m.double_sided = n["double_sided"].as<bool>(m.double_sided);
      if (n["base_color_texture"]) m.base_color_texture = dir / n["base_color_texture"].as<std::string>();
      if (n["normal_texture"]) m.normal_texture = dir / n["normal_texture"].as<std::string>();
      for (const fs::path* t : {&m.base_color_texture, &m.normal_texture})
        if (!t->empty() && !fs::exists(*t))
          d.push_back({yaml_loc(name, n), "texture file '" + t->string() + "' does not exist"});
      scene.materials[kv.first.as<std::string>()] = m;
    }
  }
  std::map<std::string, uint32_t> model_by_name;
  if (const YAML::Node models = need(root, "models", "models")) {
    for (size_t i = 0; i < models.size(); ++i) {
      const YAML::Node m = models[i];
      PooledModel pm;
      pm.name = m["name"].as<std::string>("model" + std::to_string(i));
      const std::string kind = m["kind"].as<std::string>("tree");
      if (kind == "tree") pm.kind = ModelKind::kTree;
      else if (kind == "ground_cover") pm.kind = ModelKind::kGroundCover;
      else d.push_back({yaml_loc(name, m["kind"]), "kind: expected tree|ground_cover, found '" + kind + "'"});
      const YAML::Node lods = m["lods"];
      if (!lods || !lods.IsSequence() || lods.size() == 0) {
        d.push_back({yaml_loc(name, m), "models[" + std::to_string(i) + "].lods: expected a list of .glb files"});
        continue;
      }
      for (size_t l = 0; l < lods.size(); ++l) pm.lods.push_back(read_mesh_glb(dir / lods[l].as<std::string>()));
      model_by_name[pm.name] = static_cast<uint32_t>(scene.models.size());
      scene.models.push_back(std::move(pm));
    }
  }
  if (const YAML::Node terrain = root["terrain"])
    for (size_t i = 0; i < terrain.size(); ++i) {
      const fs::path p = dir / terrain[i].as<std::string>();
      scene.terrain.push_back({p.stem().string(), read_mesh_glb(p)});
    }
  if (const YAML::Node groups = root["groups"])
    for (size_t i = 0; i < groups.size(); ++i) {
      const YAML::Node g = groups[i];
      InstanceGroup ig;
      ig.name = g["name"].as<std::string>("group" + std::to_string(i));
      const std::string model = g["model"].as<std::string>("");
      auto it = model_by_name.find(model);
      if (it == model_by_name.end()) {
        std::vector<std::string> names;
        for (const auto& [k, v] : model_by_name) names.push_back(k);
        d.push_back({yaml_loc(name, g["model"] ? g["model"] : g),
                     "groups[" + std::to_string(i) + "].model: unknown model '" + model + "'" +
                         did_you_mean(model, names)});
        continue;
      }
      ig.model = it->second;
      const std::string csv = g["instances"].as<std::string>("");
      if (csv.empty()) {
        d.push_back({yaml_loc(name, g), "groups[" + std::to_string(i) + "].instances: missing CSV file"});
        continue;
      }
      read_group_csv(dir / csv, (dir / csv).string(), ig,
                     scene.models[ig.model].kind == ModelKind::kTree);
      scene.groups.push_back(std::move(ig));
    }
  if (!d.empty()) throw InputError(std::move(d));
  scene.validate();
  return scene;
}

void write_scene_file(const ExportScene& scene, const fs::path& file) {
  const fs::path dir = file.parent_path();
  fs::create_directories(dir / "meshes");
  fs::create_directories(dir / "terrain");
  fs::create_directories(dir / "groups");
  YAML::Emitter y;
  y << YAML::BeginMap;
  y << YAML::Key << "sylva_export_scene" << YAML::Value << kExportSceneVersion;
  y << YAML::Key << "recipe_hash" << YAML::Value << YAML::DoubleQuoted << scene.recipe_hash;
  y << YAML::Key << "materials" << YAML::Value << YAML::BeginMap;
  for (const auto& [name, m] : scene.materials) {
    y << YAML::Key << name << YAML::Value << YAML::BeginMap;
    y << YAML::Key << "base_color" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (int i = 0; i < 4; ++i) y << format_float(m.base_color[i]);
    y << YAML::EndSeq;
    y << YAML::Key << "metallic" << YAML::Value << format_float(m.metallic);
    y << YAML::Key << "roughness" << YAML::Value << format_float(m.roughness);
    y << YAML::Key << "alpha_mask" << YAML::Value << m.alpha_mask;
    y << YAML::Key << "alpha_cutoff" << YAML::Value << format_float(m.alpha_cutoff);
    y << YAML::Key << "double_sided" << YAML::Value << m.double_sided;
    if (!m.base_color_texture.empty())
      y << YAML::Key << "base_color_texture" << YAML::Value << rel(m.base_color_texture, dir);
    if (!m.normal_texture.empty())
      y << YAML::Key << "normal_texture" << YAML::Value << rel(m.normal_texture, dir);
    y << YAML::EndMap;
  }
  y << YAML::EndMap;
  y << YAML::Key << "models" << YAML::Value << YAML::BeginSeq;
  for (size_t m = 0; m < scene.models.size(); ++m) {
    const PooledModel& pm = scene.models[m];
    y << YAML::BeginMap << YAML::Key << "name" << YAML::Value << pm.name;
    y << YAML::Key << "kind" << YAML::Value << (pm.kind == ModelKind::kTree ? "tree" : "ground_cover");
    y << YAML::Key << "lods" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (size_t l = 0; l < pm.lods.size(); ++l) {
      const std::string p = "meshes/model" + std::to_string(m) + "_lod" + std::to_string(l) + ".glb";
      write_mesh_glb(dir / p, pm.lods[l]);
      y << p;
    }
    y << YAML::EndSeq << YAML::EndMap;
  }
  y << YAML::EndSeq;
  y << YAML::Key << "terrain" << YAML::Value << YAML::BeginSeq;
  for (size_t t = 0; t < scene.terrain.size(); ++t) {
    const std::string p = "terrain/" + scene.terrain[t].name + ".glb";
    write_mesh_glb(dir / p, scene.terrain[t].mesh);
    y << p;
  }
  y << YAML::EndSeq;
  y << YAML::Key << "groups" << YAML::Value << YAML::BeginSeq;
  for (size_t g = 0; g < scene.groups.size(); ++g) {
    const InstanceGroup& ig = scene.groups[g];
    const std::string p = "groups/" + std::to_string(g) + ".csv";
    const bool tree = scene.models[ig.model].kind == ModelKind::kTree;
    std::string csv;
    for (size_t i = 0; i < ig.instances.size(); ++i)
      csv += csv_line(ig.instances[i], tree && !ig.plants.empty() ? &ig.plants[i] : nullptr);
    write_file_atomic(dir / p, csv);
    y << YAML::BeginMap << YAML::Key << "name" << YAML::Value << ig.name;
    y << YAML::Key << "model" << YAML::Value << scene.models[ig.model].name;
    y << YAML::Key << "instances" << YAML::Value << p << YAML::EndMap;
  }
  y << YAML::EndSeq << YAML::EndMap;
  write_file_atomic(file, std::string(y.c_str()) + "\n");
}

}  // namespace sylva::exporter

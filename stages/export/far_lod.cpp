#include "stages/export/far_lod.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <set>

#include <OpenImageIO/imageio.h>
#include <glm/geometric.hpp>
#include <tbb/parallel_for.h>

#include "pipeline/core/error.h"
#include "pipeline/materials/image.h"

namespace sylva::exporter {
namespace {

namespace fs = std::filesystem;

// A base-colour texture's texels as stored (sRGB-encoded colour, straight alpha: OpenImageIO
// would otherwise premultiply a PNG's colour by its alpha and lose the colour of the texels
// that an opaque material draws).
struct Texels {
  int channels = 0;
  std::vector<float> data;
};
Texels read_texels(const fs::path& file) {
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  auto in = OIIO::ImageInput::open(file.string(), &config);
  if (!in) throw IoError("cannot read the texture " + file.string() + ": " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  Texels t;
  t.channels = std::min(spec.nchannels, 4);
  t.data.resize(static_cast<size_t>(spec.width) * static_cast<size_t>(spec.height) *
                static_cast<size_t>(t.channels));
  if (!in->read_image(0, 0, 0, t.channels, OIIO::TypeDesc::FLOAT, t.data.data()))
    throw IoError("cannot read the texels of " + file.string() + ": " + in->geterror());
  return t;
}

}  // namespace

bool is_crown_primitive(const MeshPrimitive& p, const std::map<std::string, MaterialDef>& materials) {
  const auto it = materials.find(p.material);
  const bool masked = it != materials.end() ? it->second.alpha_mask : p.alpha_mask;
  // the material set's foliage slots (materials::set_material_for_slot): the mesh stage's
  // leaves are double-sided but not masked until a material set says so
  return masked || p.material.rfind("leaf", 0) == 0 || p.material.rfind("needle", 0) == 0;
}

glm::vec4 far_lod_colour(const std::string& slot, const std::map<std::string, MaterialDef>& materials) {
  const auto it = materials.find(slot);
  if (it == materials.end()) return {0.6f, 0.6f, 0.6f, 1.0f};  // the encoder's default
  const MaterialDef& m = it->second;
  glm::dvec3 mean(1.0);
  if (!m.base_color_texture.empty()) {
    const Texels img = read_texels(m.base_color_texture);
    const bool masked = m.alpha_mask && img.channels == 4;
    glm::dvec3 sum(0.0);
    double n = 0;
    for (size_t t = 0; t < img.data.size(); t += static_cast<size_t>(img.channels)) {
      if (masked && img.data[t + 3] < m.alpha_cutoff) continue;
      for (int c = 0; c < 3; ++c)
        sum[c] += materials::srgb_decode(img.data[t + static_cast<size_t>(std::min(c, img.channels - 1))]);
      n += 1;
    }
    if (n > 0) mean = sum / n;
  }
  return {static_cast<float>(m.base_color.r * mean.r), static_cast<float>(m.base_color.g * mean.g),
          static_cast<float>(m.base_color.b * mean.b), 1.0f};
}

Mesh tree_far_lod(const Mesh& lod0, const std::map<std::string, MaterialDef>& materials) {
  return scene::tree_far_lod(lod0, [&](const MeshPrimitive& p) { return is_crown_primitive(p, materials); });
}

std::vector<int> add_far_lods(ExportScene& scene) {
  std::vector<Mesh> far(scene.models.size());
  tbb::parallel_for(size_t(0), scene.models.size(), [&](size_t m) {
    const PooledModel& pm = scene.models[m];
    if (pm.kind == ModelKind::kTree && !pm.lods.empty())
      far[m] = tree_far_lod(pm.lods[0], scene.materials);
  });
  // the materials, in slot order (a texture is read once per slot)
  std::set<std::string> slots;
  for (const Mesh& f : far)
    for (const MeshPrimitive& p : f.primitives) slots.insert(p.material);
  std::map<std::string, MaterialDef> added;
  for (const auto& [source, def] : scene.materials)
    if (slots.count(far_lod_slot(source))) {
      MaterialDef d;
      d.base_color = far_lod_colour(source, scene.materials);
      d.roughness = def.roughness;
      added[far_lod_slot(source)] = d;
    }
  std::vector<int> index(scene.models.size(), -1);
  for (size_t m = 0; m < scene.models.size(); ++m) {
    if (far[m].primitives.empty()) continue;
    for (const MeshPrimitive& p : far[m].primitives)
      if (!added.count(p.material)) {  // a slot without a definition: the neutral grey
        MaterialDef d;
        d.base_color = {0.6f, 0.6f, 0.6f, 1.0f};
        d.roughness = 0.9f;
        added[p.material] = d;
      }
    index[m] = static_cast<int>(scene.models[m].lods.size());
    scene.models[m].lods.push_back(std::move(far[m]));
  }
  for (auto& [slot, def] : added) scene.materials[slot] = def;
  return index;
}

}  // namespace sylva::exporter

#include "stages/render/material_layers.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "pipeline/core/error.h"
#include "pipeline/core/hash.h"
#include "pipeline/core/log.h"
#include "stages/render/materials.h"

#ifdef SYLVA_HAVE_MATERIALS
#include "pipeline/materials/image.h"
#include "pipeline/materials/material_set.h"
#endif

namespace sylva::render {

#ifdef SYLVA_HAVE_MATERIALS
namespace {

namespace fs = std::filesystem;
using materials::Image;

uint8_t to_u8(float v) { return static_cast<uint8_t>(std::lround(std::clamp(v, 0.0f, 1.0f) * 255.0f)); }

// The image as RGBA (grey replicated, alpha 1 where absent), area-averaged to size² in the
// image's own (linear) values; the colour channels optionally sRGB-encoded afterwards.
TextureImage to_layer(const Image& img, int size, bool srgb) {
  TextureImage out;
  out.size = size;
  out.rgba.resize(static_cast<size_t>(size) * size * 4);
  auto channel = [&](int x, int y, int c) -> float {
    const int n = img.channels;
    if (c == 3) return n == 2 ? img.at(x, y, 1) : n == 4 ? img.at(x, y, 3) : 1.0f;
    return n <= 2 ? img.at(x, y, 0) : img.at(x, y, std::min(c, n - 1));
  };
  for (int y = 0; y < size; ++y) {
    // source texels whose centres fall inside the destination texel (at least the nearest)
    int y0 = static_cast<int>(std::ceil((double(y) * img.height) / size - 0.5));
    int y1 = static_cast<int>(std::ceil((double(y + 1) * img.height) / size - 0.5));
    y0 = std::clamp(y0, 0, img.height - 1), y1 = std::clamp(std::max(y1, y0 + 1), 1, img.height);
    for (int x = 0; x < size; ++x) {
      int x0 = static_cast<int>(std::ceil((double(x) * img.width) / size - 0.5));
      int x1 = static_cast<int>(std::ceil((double(x + 1) * img.width) / size - 0.5));
      x0 = std::clamp(x0, 0, img.width - 1), x1 = std::clamp(std::max(x1, x0 + 1), 1, img.width);
      float sum[4] = {0, 0, 0, 0};
      for (int sy = y0; sy < y1; ++sy)
        for (int sx = x0; sx < x1; ++sx)
          for (int c = 0; c < 4; ++c) sum[c] += channel(sx, sy, c);
      const float inv = 1.0f / static_cast<float>((y1 - y0) * (x1 - x0));
      uint8_t* p = &out.rgba[(static_cast<size_t>(y) * size + x) * 4];
      for (int c = 0; c < 4; ++c) {
        float v = sum[c] * inv;
        p[c] = to_u8(srgb && c < 3 ? materials::srgb_encode(v) : v);
      }
    }
  }
  return out;
}

MaterialLayer load_layer(const materials::MaterialEntry& e, const fs::path& dir) {
  const int size = kMaterialLayerSize;
  auto map = [&](const char* kind) -> const std::string* {
    auto it = e.maps.find(kind);
    return it == e.maps.end() ? nullptr : &it->second;
  };
  MaterialLayer l;
  l.name = e.name;
  l.albedo = map("albedo") ? to_layer(materials::read_image(dir / *map("albedo"), true), size, true)
                           : constant_texture(size, 255, 255, 255);
  l.has_normal = map("normal") != nullptr;
  l.normal = l.has_normal ? to_layer(materials::read_image(dir / *map("normal")), size, false)
                          : constant_texture(size, 128, 128, 255);
  l.has_translucency = map("translucency") != nullptr;
  l.translucency = l.has_translucency
                       ? to_layer(materials::read_image(dir / *map("translucency"), true), size, true)
                       : l.albedo;
  l.hl2 = map("hl2") ? to_layer(materials::read_image(dir / *map("hl2")), size, false)
                     : constant_texture(size, 128, 128, 128);
  l.base_colour = glm::vec3(static_cast<float>(e.base_color_factor[0]), static_cast<float>(e.base_color_factor[1]),
                            static_cast<float>(e.base_color_factor[2]));
  l.specular = static_cast<float>(e.specular);
  l.alpha_mask = e.alpha_mode == "MASK";
  l.double_sided = e.double_sided;
  Hasher h;
  for (const TextureImage* t : {&l.albedo, &l.normal, &l.translucency, &l.hl2})
    h.add(std::string_view(reinterpret_cast<const char*>(t->rgba.data()), t->rgba.size()));
  for (float v : {l.base_colour.r, l.base_colour.g, l.base_colour.b, l.specular})
    h.add(std::string_view(reinterpret_cast<const char*>(&v), sizeof v));
  h.add(l.alpha_mask ? "m" : "o");
  h.add(l.double_sided ? "2" : "1");
  l.hash = h.finish();
  l.mean_albedo = mean_covered_albedo(l.albedo);
  return l;
}

}  // namespace

void attach_material_set(RenderScene& scene, const std::filesystem::path& materials_json) {
  const materials::MaterialSet set = materials::read_material_set(materials_json);
  const fs::path dir = materials_json.parent_path();
  std::map<std::string, int32_t> index;  // material name → layer
  scene.layers.clear();
  size_t replaced = 0, kept = 0;
  if (scene.streamed) {
    // Meshes arrive while frames render: every material of the set becomes a layer (in the
    // set's name order), and each mesh takes its layers when it is loaded (layer_of_slot).
    for (const materials::MaterialEntry& e : set.materials) {
      index.emplace(e.name, static_cast<int32_t>(scene.layers.size()));
      scene.layers.push_back(load_layer(e, dir));
    }
    scene.layer_of_slot = [set, index](const std::string& slot, const std::string& species) -> int32_t {
      const std::string name = materials::set_material_for_slot(set, slot, species);
      auto it = name.empty() ? index.end() : index.find(name);
      return it == index.end() ? -1 : it->second;
    };
    for (RenderMesh& rm : scene.meshes) rm.layers.clear();  // re-resolved with the set
    log::info("materials ", materials_json.string(), ": ", scene.layers.size(),
              " materials loaded for a streamed scene");
    scene.finalize();
    return;
  }
  for (RenderMesh& rm : scene.meshes) {
    rm.layers.assign(rm.mesh.primitives.size(), -1);
    for (size_t pi = 0; pi < rm.mesh.primitives.size(); ++pi) {
      const std::string name = materials::set_material_for_slot(set, rm.mesh.primitives[pi].material, rm.species);
      if (name.empty()) {
        ++kept;
        continue;
      }
      auto [it, fresh] = index.emplace(name, static_cast<int32_t>(scene.layers.size()));
      if (fresh) scene.layers.push_back(load_layer(*set.find(name), dir));
      rm.layers[pi] = it->second;
      ++replaced;
    }
  }
  log::info("materials ", materials_json.string(), ": ", scene.layers.size(), " used, ", replaced,
            " primitives textured from the set, ", kept, " with built-in textures");
  scene.finalize();
}

#else

void attach_material_set(RenderScene&, const std::filesystem::path& materials_json) {
  throw InputError(SourceLoc{"--materials", 0, 0},
                   "this sylva-render was built without pipeline/materials; cannot read " +
                       materials_json.string() + " (rebuild with the materials area enabled)");
}

#endif

}  // namespace sylva::render

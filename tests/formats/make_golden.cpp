// Writes the golden files of tests/data/ from tests/formats/golden_values.h with the
// current writers. Never overwrites: a file that exists is kept (tests/data/README.md).
//   make_golden tests/data
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "tests/formats/golden_values.h"

namespace fs = std::filesystem;
using namespace sylva;

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_golden DATA_DIR\n");
    return 2;
  }
  const fs::path dir = argv[1];
  int written = 0;
  auto make = [&](const std::string& rel, const std::function<void(const fs::path&)>& write) {
    fs::path p = dir / rel;
    if (fs::exists(p)) {
      std::printf("kept     %s (golden files are never regenerated)\n", rel.c_str());
      return;
    }
    fs::create_directories(p.parent_path());
    write(p);
    std::printf("written  %s\n", rel.c_str());
    ++written;
  };
  try {
    make("module_string/v1.mods", [](const fs::path& p) {
      write_module_file(p, golden::module_string_v1(), ModuleFormat::kBinary);
    });
    make("module_string/v1.txt", [](const fs::path& p) {
      write_module_file(p, golden::module_string_v1(), ModuleFormat::kText);
    });
    make("instance_list/v1.inst", [](const fs::path& p) {
      write_instance_file(p, golden::instance_list_v1(), InstanceFormat::kBinary);
    });
    make("instance_list/v1.inst.txt", [](const fs::path& p) {
      write_instance_file(p, golden::instance_list_v1(), InstanceFormat::kText);
    });
    // mesh/v1.glb (lossless float32) was written by the version 1 writer, which is gone:
    // the file stays as it is and only the reader of version 1 remains.
    make("mesh/v2.glb", [](const fs::path& p) { write_mesh_glb(p, golden::mesh_v2()); });
    make("sizes_table/v1.csv", [](const fs::path& p) { write_sizes_csv(p, golden::sizes_table_v1()); });
    make("plants/v1.csv", [](const fs::path& p) { write_plants_csv(p, golden::plants_v1()); });
#ifdef SYLVA_HAVE_SCENE
    // Version 1, the single-file form that encode_scene_binary still writes (files are
    // written as version 2, the paged scene).
    make("scene/v1.sylvascene", [](const fs::path& p) {
      write_file_atomic(p, scene::encode_scene_binary(golden::scene_v1()));
    });
    make("scene/v1.sylvascene.txt", [](const fs::path& p) {
      scene::write_scene_file(p, golden::scene_v1(), scene::SceneFormat::kText);
    });
    // The paged scene: the index and, beside it, its pages-<hash>/ folder.
    make("scene/v2/quadtree/scene.sylvascene", [](const fs::path& p) {
      scene::write_scene_file(p, golden::scene_v2(), scene::SceneFormat::kBinary, golden::scene_v2_options());
    });
#endif
#ifdef SYLVA_HAVE_TERRAIN
    make("heightmap/v1.exr", [](const fs::path& p) { terrain::write_heightmap_exr(p, golden::heightmap_v1()); });
#endif
#ifdef SYLVA_HAVE_MATERIALS
    make("materials/v1.json", [](const fs::path& p) {
      write_file_atomic(p, materials::material_set_json(golden::material_set_v1()));
    });
#endif
  } catch (const Error& e) {
    std::fprintf(stderr, "make_golden: %s\n", e.what());
    return 1;
  }
  std::printf("%d file(s) written\n", written);
  return 0;
}

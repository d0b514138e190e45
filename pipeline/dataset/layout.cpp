#include "pipeline/dataset/layout.h"

#include <cstdio>

namespace sylva::dataset {

namespace {
std::string cat(std::string_view a, std::string_view b) {
  std::string s(a);
  s += '/';
  s += b;
  return s;
}
std::string num(int v) { return std::to_string(v); }
}  // namespace

std::string lock_file_path() { return cat(kLogsDir, ".lock"); }
std::string log_path(std::string_view node_id) {
  std::string s(node_id);
  for (char& c : s)
    if (c == '/') c = '.';
  return cat(kLogsDir, s + ".log");
}
std::string report_path(std::string_view name) { return cat(kReportsDir, std::string(name) + ".json"); }

std::string farm_bin_dir() { return cat(kFarmDir, "bin"); }
std::string farm_logs_dir() { return cat(kFarmDir, "logs"); }
std::string farm_jobs_path() { return cat(kFarmDir, "jobs.json"); }
std::string farm_chunks_path() { return cat(kFarmDir, "chunks.txt"); }
std::string farm_generate_script() { return cat(kFarmDir, "generate.sbatch"); }
std::string farm_render_script() { return cat(kFarmDir, "render.sbatch"); }
std::string farm_writers_script() { return cat(kFarmDir, "dataset.sbatch"); }
std::string farm_scene_parts_dir() { return cat(kFarmDir, "scene-parts"); }
std::string farm_scene_script() { return cat(kFarmDir, "scene.sbatch"); }
std::string farm_terrain_parts_dir() { return cat(kFarmDir, "terrain-parts"); }
std::string farm_terrain_script() { return cat(kFarmDir, "terrain.sbatch"); }
std::string farm_assemble_script() { return cat(kFarmDir, "assemble.sbatch"); }

// The writers write inside the shot folders, so their manifest lives beside the render
// stage's instead of in a folder of its own.
std::string manifest_path(std::string_view stage) {
  return stage == kWritersStage ? cat(kRenderDir, kWritersManifestName) : cat(stage, kManifestName);
}
std::string manifest_lock_path(std::string_view stage) {
  return stage == kWritersStage ? cat(kRenderDir, kWritersManifestLockName) : cat(stage, kManifestLockName);
}

std::string module_string_name(int g, int v) { return "s" + num(g) + "_v" + num(v) + ".mods"; }
std::string module_string_path(std::string_view sp, int g, int v) {
  return cat(cat(kLsystemDir, sp), module_string_name(g, v));
}
std::string species_copy_path(std::string_view sp) { return cat(cat(kLsystemDir, sp), "species.yaml"); }

std::string mesh_species_dir(std::string_view sp) { return cat(kMeshDir, sp); }
std::string model_stem(int g, int v) { return "s" + num(g) + "_v" + num(v); }
std::string lod_mesh_name(int g, int v, int lod) { return model_stem(g, v) + "_lod" + num(lod) + ".glb"; }
std::string lod_mesh_path(std::string_view sp, int g, int v, int lod) {
  return cat(mesh_species_dir(sp), lod_mesh_name(g, v, lod));
}
std::string model_counts_name(int g, int v) { return model_stem(g, v) + ".json"; }
std::string model_counts_path(std::string_view sp, int g, int v) {
  return cat(mesh_species_dir(sp), model_counts_name(g, v));
}
std::string sizes_path(std::string_view sp) { return cat(mesh_species_dir(sp), kSizesName); }

std::string heightmap_path() { return cat(kTerrainDir, kHeightmapName); }
std::string tile_mesh_name(std::string_view key) { return cat(kTilesDir, std::string(key) + ".glb"); }
std::string tile_instances_name(std::string_view key) {
  return cat(kInstancesDir, std::string(key) + ".inst");
}
std::string cover_mesh_name(std::string_view model, int lod) {
  return cat(kGroundCoverDir, std::string(model) + "_lod" + num(lod) + ".glb");
}

std::string plants_path() { return cat(kEcosystemDir, kPlantsName); }
std::string scene_path() { return cat(kQuadtreeDir, "scene.sylvascene"); }

std::string material_set_path() { return cat(kMaterialsDir, kMaterialSetName); }
std::string material_map_name(std::string_view material, std::string_view kind, std::string_view ext) {
  return std::string(material) + "_" + std::string(kind) + std::string(ext);
}

std::string forest_path() { return cat(kExportDir, kForestName); }
std::string export_tile_name(int level, int x, int y) {
  return "tiles/" + num(level) + "/" + num(x) + "/" + num(y) + ".glb";
}

std::string shot_dir(std::string_view shot) { return cat(kRenderDir, shot); }
std::string frame_stem(int frame) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "frame.%04d", frame);
  return buf;
}
std::string frame_exr_name(int frame) { return frame_stem(frame) + ".exr"; }
std::string frame_preview_name(int frame) { return frame_stem(frame) + ".png"; }
std::string checkpoint_name(int frame) { return cat(kCheckpointsDir, frame_stem(frame) + ".yaml"); }
int frame_of_file(std::string_view name) {
  const std::string_view prefix = "frame.";
  if (name.substr(0, prefix.size()) != prefix) return -1;
  name.remove_prefix(prefix.size());
  size_t digits = 0;
  while (digits < name.size() && name[digits] >= '0' && name[digits] <= '9') ++digits;
  if (digits < 4 || digits > 9) return -1;
  int frame = 0;
  for (size_t i = 0; i < digits; ++i) frame = frame * 10 + (name[i] - '0');
  if (frame < 1) return -1;
  // The name functions' own spelling: the exact EXR or preview name of that number.
  if (name.size() != digits + 4) return -1;
  std::string full = "frame." + std::string(name);
  return full == frame_exr_name(frame) || full == frame_preview_name(frame) ? frame : -1;
}
std::string frame_exr_path(std::string_view shot, int frame) { return cat(shot_dir(shot), frame_exr_name(frame)); }
std::string frame_preview_path(std::string_view shot, int frame) {
  return cat(shot_dir(shot), frame_preview_name(frame));
}
std::string cameras_path(std::string_view shot) { return cat(shot_dir(shot), kCamerasName); }

std::string colmap_sparse_name() { return cat(kColmapDir, kColmapSparseDir); }
std::string colmap_image_name(int frame) { return frame_preview_name(frame); }
std::string colmap_images_name() { return cat(kColmapDir, kColmapImagesDir); }
namespace {
std::string numbered(std::string_view dir, std::string_view stem, int frame, std::string_view ext) {
  char buf[32];
  std::snprintf(buf, sizeof buf, ".%04d", frame);
  return cat(dir, std::string(stem) + buf + std::string(ext));
}
}  // namespace
std::string depth_png_name(int frame) { return numbered(kDepthDir, "depth", frame, ".png"); }
std::string depth_exr_name(int frame) { return numbered(kDepthDir, "depth", frame, ".exr"); }
std::string semantic_mask_name(int frame) { return numbered(kMasksDir, "semantic", frame, ".png"); }
std::string instance_mask_name(int frame) { return numbered(kMasksDir, "instance", frame, ".png"); }
std::string instances_json_name() { return cat(kMasksDir, kInstancesName); }
std::string flow_name(int frame) { return numbered(kFlowDir, "flow", frame, ".exr"); }
std::string writer_temp_name(std::string_view folder, long pid, int n) {
  return std::string(folder) + kWriterTempInfix + std::to_string(pid) + "-" + num(n);
}

}  // namespace sylva::dataset

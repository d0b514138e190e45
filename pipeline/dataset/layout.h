#pragma once
// The dataset layout: the one place where the file and folder names of a dataset are
// spelled (DESIGN.md "Dataset layout"). The driver, every stage, the farm and the tests
// build their paths with these functions; nothing else writes a dataset file name.
//
//   out/<recipe-name>/
//     recipe.lock.yaml
//     lsystem/<species>/species.yaml, s<g>_v<v>.mods
//     mesh/<species>/sizes.csv, s<g>_v<v>_lod<l>.glb, s<g>_v<v>.json
//     terrain/heightmap.exr, terrain.json, tiles/L<d>_<i>_<j>.glb,
//             instances/L<d>_<i>_<j>.inst (only with terrain.ground_cover.store_instances;
//             otherwise readers regenerate each leaf's cover), ground_cover/<model>_lod<l>.glb
//     ecosystem/plants.csv, map.png, map_initial.png, stats.json
//     quadtree/scene.sylvascene (the index), pages-<16 hex>/L<l>_<i>_<j>.sylvapage
//     materials/materials.json (+ maps)
//     export/forest.glb (+ tiles)
//     render/<shot>/frame.####.exr, frame.####.png, cameras.json, classes.json,
//                   checkpoints/frame.####.yaml,
//                   (sylva-dataset) colmap/sparse/0/{cameras,images,points3D}.{txt,bin},
//                   colmap/images/frame.####.png, transforms.json, depth/depth.####.{png,exr},
//                   masks/semantic.####.png, masks/instance.####.png, masks/instances.json,
//                   coco.json, flow/flow.####.exr
//     <stage>/_stage.json, <stage>/.manifest.lock
//     logs/, logs/.lock, reports/<name>.json, farm/
//
// Two kinds of function: `name`s are file names inside a stage folder (what a stage
// appends to the folder its command line gives it), `path`s are dataset-relative paths
// with '/' separators (what the driver puts on command lines and in manifests). Each path
// is built from the name, so the two never disagree.
//
// Names that become path components (species, shot, dataset and model names) are checked
// by component_problem() before they reach these functions; the functions do not re-check.

#include <filesystem>
#include <string>
#include <string_view>

#include "pipeline/core/path_names.h"

namespace sylva::dataset {

namespace fs = std::filesystem;

// ---- whole dataset ---------------------------------------------------------------------
inline constexpr const char* kLockFile = "recipe.lock.yaml";
inline constexpr const char* kLogsDir = "logs";
inline constexpr const char* kReportsDir = "reports";
inline constexpr const char* kFarmDir = "farm";
std::string lock_file_path();                          // "logs/.lock"
std::string log_path(std::string_view node_id);        // "logs/<node id, / as .>.log"
std::string report_path(std::string_view name);        // "reports/<name>.json"
inline constexpr const char* kDriverReport = "sylva";  // reports/sylva.json

// ---- farm (sylva farm submit) ------------------------------------------------------------
std::string farm_bin_dir();            // "farm/bin": the copied executables
std::string farm_logs_dir();           // "farm/logs"
std::string farm_jobs_path();          // "farm/jobs.json": submitted jobs and chunks
std::string farm_chunks_path();        // "farm/chunks.txt": "<index> <frames>" per line
std::string farm_generate_script();    // "farm/generate.sbatch"
std::string farm_render_script();      // "farm/render.sbatch"
std::string farm_writers_script();     // "farm/dataset.sbatch": the dataset writers' job
std::string farm_scene_parts_dir();    // "farm/scene-parts": the scene's parts (quadtree --part)
std::string farm_terrain_parts_dir();  // "farm/terrain-parts": the tiles' parts (terrain --part)
std::string farm_terrain_script();     // "farm/terrain.sbatch": array task K builds tile part K
std::string farm_scene_script();       // "farm/scene.sbatch": array task K writes scene part K
std::string farm_assemble_script();    // "farm/assemble.sbatch": the scene merged, the export

// ---- stage bookkeeping -----------------------------------------------------------------
inline constexpr const char* kManifestName = "_stage.json";
inline constexpr const char* kManifestLockName = ".manifest.lock";
// The dataset writers' stage ("dataset", sylva-dataset) keeps its manifest in the render
// folder, whose shot folders it writes into: "render/_dataset_stage.json".
inline constexpr const char* kWritersStage = "dataset";
inline constexpr const char* kWritersManifestName = "_dataset_stage.json";
inline constexpr const char* kWritersManifestLockName = ".dataset_manifest.lock";
std::string manifest_path(std::string_view stage);     // "<stage>/_stage.json"
std::string manifest_lock_path(std::string_view stage);

// ---- lsystem ---------------------------------------------------------------------------
inline constexpr const char* kLsystemDir = "lsystem";
std::string module_string_name(int growth_stage, int variant);       // "s<g>_v<v>.mods"
std::string module_string_path(std::string_view species, int growth_stage, int variant);
std::string species_copy_path(std::string_view species);             // "lsystem/<sp>/species.yaml"

// ---- mesh ------------------------------------------------------------------------------
inline constexpr const char* kMeshDir = "mesh";
inline constexpr int kTreeLods = 3;                                   // LOD 0, 1, 2
std::string mesh_species_dir(std::string_view species);               // "mesh/<sp>"
std::string model_stem(int growth_stage, int variant);                // "s<g>_v<v>"
std::string lod_mesh_name(int growth_stage, int variant, int lod);    // "s<g>_v<v>_lod<l>.glb"
std::string lod_mesh_path(std::string_view species, int growth_stage, int variant, int lod);
std::string model_counts_name(int growth_stage, int variant);         // "s<g>_v<v>.json"
std::string model_counts_path(std::string_view species, int growth_stage, int variant);
inline constexpr const char* kSizesName = "sizes.csv";
std::string sizes_path(std::string_view species);                     // "mesh/<sp>/sizes.csv"

// ---- terrain ---------------------------------------------------------------------------
inline constexpr const char* kTerrainDir = "terrain";
inline constexpr const char* kHeightmapName = "heightmap.exr";
inline constexpr const char* kTerrainInfoName = "terrain.json";
inline constexpr const char* kTilesDir = "tiles";
// Absent when the run stored no instance lists (terrain.json ground_cover.instances_stored).
inline constexpr const char* kInstancesDir = "instances";
inline constexpr const char* kGroundCoverDir = "ground_cover";
std::string heightmap_path();                                         // "terrain/heightmap.exr"
// Inside the terrain folder: "tiles/<key>.glb", "instances/<key>.inst" (key "L<d>_<i>_<j>").
std::string tile_mesh_name(std::string_view tile_key);
std::string tile_instances_name(std::string_view tile_key);
// Inside the terrain folder: "ground_cover/<model>_lod<l>.glb".
std::string cover_mesh_name(std::string_view model, int lod);

// ---- ecosystem -------------------------------------------------------------------------
inline constexpr const char* kEcosystemDir = "ecosystem";
inline constexpr const char* kPlantsName = "plants.csv";
inline constexpr const char* kMapName = "map.png";
inline constexpr const char* kInitialMapName = "map_initial.png";
inline constexpr const char* kStatsName = "stats.json";
std::string plants_path();                                            // "ecosystem/plants.csv"

// ---- quadtree --------------------------------------------------------------------------
inline constexpr const char* kQuadtreeDir = "quadtree";
std::string scene_path();                                             // "quadtree/scene.sylvascene"
// The paged scene's pages beside the index: "pages-<16 hex digits>/L<l>_<i>_<j>.sylvapage"
// (pipeline/scene/paged.h spells them with these constants; a writer's temporary folder is
// "pages.tmp-<pid>-<n>"). The driver declares the whole quadtree folder as the stage's output.
inline constexpr const char* kScenePagesPrefix = "pages-";
inline constexpr const char* kScenePagesTempPrefix = "pages.tmp-";
inline constexpr const char* kScenePageExtension = ".sylvapage";

// ---- materials -------------------------------------------------------------------------
inline constexpr const char* kMaterialsDir = "materials";
inline constexpr const char* kMaterialSetName = "materials.json";
std::string material_set_path();                                      // "materials/materials.json"
// "<material>_<kind><ext>", e.g. "bark_oak_albedo.png"; a user's map keeps its own
// extension (".jpg").
std::string material_map_name(std::string_view material, std::string_view kind,
                              std::string_view ext = ".png");

// ---- export ----------------------------------------------------------------------------
inline constexpr const char* kExportDir = "export";
inline constexpr const char* kForestName = "forest.glb";
inline constexpr const char* kTilesetName = "tileset.json";
// The mesh library of a 3D Tiles export (every model LOD, shared by the tiles).
inline constexpr const char* kMeshLibraryName = "meshes.bin";
std::string forest_path();                                            // "export/forest.glb"
// Inside the export folder: a tile's glTF, "tiles/<level>/<x>/<y>.glb" (tileset URIs).
std::string export_tile_name(int level, int x, int y);

// ---- render ----------------------------------------------------------------------------
inline constexpr const char* kRenderDir = "render";
inline constexpr const char* kCamerasName = "cameras.json";
inline constexpr const char* kClassesName = "classes.json";
// Held (flock) while a render process merges its frames into cameras.json.
inline constexpr const char* kCamerasLockName = ".cameras.json.lock";
inline constexpr const char* kCheckpointsDir = "checkpoints";
std::string shot_dir(std::string_view shot);                          // "render/<shot>"
std::string frame_stem(int frame);                                    // "frame.0001"
std::string frame_exr_name(int frame);                                // "frame.0001.exr"
std::string frame_preview_name(int frame);                            // "frame.0001.png"
std::string checkpoint_name(int frame);                               // "checkpoints/frame.0001.yaml"
// The frame number of a frame's EXR or preview file name ("frame.0012.exr" → 12), or -1.
int frame_of_file(std::string_view name);
std::string frame_exr_path(std::string_view shot, int frame);
std::string frame_preview_path(std::string_view shot, int frame);
std::string cameras_path(std::string_view shot);                      // "render/<shot>/cameras.json"

// ---- dataset writers (sylva-dataset), inside a shot folder ---------------------------------
// Each folder below is written whole into a temporary sibling "<folder>.tmp-<pid>-<n>" and
// swapped in; the two JSON files are written atomically.
inline constexpr const char* kColmapDir = "colmap";
inline constexpr const char* kColmapSparseDir = "sparse/0";        // inside colmap/
inline constexpr const char* kColmapImagesDir = "images";          // inside colmap/
inline constexpr const char* kColmapCamerasText = "cameras.txt";   // inside colmap/sparse/0/
inline constexpr const char* kColmapImagesText = "images.txt";
inline constexpr const char* kColmapPointsText = "points3D.txt";
inline constexpr const char* kColmapCamerasBinary = "cameras.bin";
inline constexpr const char* kColmapImagesBinary = "images.bin";
inline constexpr const char* kColmapPointsBinary = "points3D.bin";
inline constexpr const char* kTransformsName = "transforms.json";  // nerfstudio
inline constexpr const char* kDepthDir = "depth";
inline constexpr const char* kMasksDir = "masks";
inline constexpr const char* kInstancesName = "instances.json";    // inside masks/
inline constexpr const char* kCocoName = "coco.json";
inline constexpr const char* kFlowDir = "flow";
inline constexpr const char* kWriterTempInfix = ".tmp-";
std::string colmap_sparse_name();               // "colmap/sparse/0"
std::string colmap_image_name(int frame);       // "frame.0001.png" (images.txt NAME, in colmap/images/)
std::string colmap_images_name();               // "colmap/images"
std::string depth_png_name(int frame);          // "depth/depth.0001.png"
std::string depth_exr_name(int frame);          // "depth/depth.0001.exr"
std::string semantic_mask_name(int frame);      // "masks/semantic.0001.png"
std::string instance_mask_name(int frame);      // "masks/instance.0001.png"
std::string instances_json_name();              // "masks/instances.json"
std::string flow_name(int frame);               // "flow/flow.0001.exr"
// "<folder>.tmp-<pid>-<n>": the temporary a writer fills before it swaps the folder in.
std::string writer_temp_name(std::string_view folder, long pid, int n);

// ---- names that become path components (pipeline/core/path_names.h) --------------------
using sylva::component_problem;
using sylva::is_inside;
using sylva::valid_component;

}  // namespace sylva::dataset

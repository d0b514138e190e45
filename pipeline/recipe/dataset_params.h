#pragma once
// Recipe section `dataset`: the writers of sylva-dataset (stages/dataset/), which turn a
// rendered shot (render/<shot>/: EXR ground truth, previews, cameras.json) into the files
// the field's tools read: a COLMAP model, a nerfstudio transforms.json, semantic and
// instance masks, COCO instances and forward optical flow.
//
// Units: pixels, frames, metres. The cross-field checks (format names, render.preview for
// the formats that need the previews) are check_dataset() below; load_recipe() runs them
// through validate.cpp and sylva-dataset repeats them before it writes anything.

#include <array>
#include <string>
#include <vector>

#include "pipeline/core/error.h"
#include "pipeline/core/params.h"

namespace sylva {

struct LoadedRecipe;

// The writers, by the name `dataset.formats` lists.
inline constexpr std::array<const char*, 5> kDatasetFormats = {"colmap", "nerf", "masks", "coco",
                                                               "flow"};
// Largest dataset.points_per_frame: COLMAP points3D sampled from one frame's depth (the
// track search projects every point into up to 2 x track_window frames).
inline constexpr int kMaxPointsPerFrame = 100000;
// Largest dataset.track_window (frames on each side of a point's frame).
inline constexpr int kMaxTrackWindow = 100;

struct DatasetParams {
  // Writers to run, in any order; each at most once. Default: all of them.
  std::vector<std::string> formats = {"colmap", "nerf", "masks", "coco", "flow"};
  int points_per_frame = 2000;         // COLMAP points3D sampled per frame (stratified grid)
  std::string depth_format = "png16";  // nerfstudio depth: png16 (mm) | exr (float metres)
  int track_window = 10;               // frames before/after a point's frame searched for it
  double depth_tolerance = 0.01;       // relative depth agreement for tracks and flow
  double depth_tolerance_min = 0.02;   // metres: absolute floor of that tolerance

  template <class V>
  void visit(V& v) {
    v.field("formats", formats,
            "writers to run: any of colmap, nerf, masks, coco, flow (each at most once)");
    v.field("points_per_frame", points_per_frame,
            "COLMAP points3D sampled from each frame's depth (stratified, deterministic)",
            params::between(0, kMaxPointsPerFrame));
    v.field("depth_format", depth_format,
            "nerfstudio depth images: png16 (16-bit millimetres, 0 = none) | exr (float metres)",
            params::one_of({"png16", "exr"}));
    v.field("track_window", track_window,
            "COLMAP tracks: frames on each side of a point's frame that are searched for it",
            params::between(0, kMaxTrackWindow));
    v.field("depth_tolerance", depth_tolerance,
            "relative depth agreement that makes a point seen in another frame (tracks, flow "
            "occlusion)",
            params::between(0, 1, /*lo_open=*/true));
    v.field("depth_tolerance_min", depth_tolerance_min, "absolute floor of that agreement (m)",
            params::at_least(0));
  }
};

// The names of dataset.formats, checked: every name one of kDatasetFormats (with a
// suggestion), none twice. `origin` locates the list in messages.
void check_dataset_formats(const std::vector<std::string>& formats, const SourceLoc& origin,
                           DiagnosticSink& sink);
// Cross-field checks of the section against the recipe (each problem at the key to change):
// the format names (check_dataset_formats at dataset.formats), and colmap / nerf need
// render.preview true (their images are the previews). load_recipe() checks only the names;
// this runs where the writers will (sylva-dataset itself, and dataset::validate_recipe for
// `sylva run` / `sylva validate` when the writers are in the graph).
void check_dataset(const LoadedRecipe& lr, DiagnosticSink& sink);

}  // namespace sylva

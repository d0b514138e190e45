#pragma once
// sylva-render: the stage entry point (the thin main.cpp parses options and calls run()).
//
//   sylva-render [--recipe R] --scene S [--frames SPEC] [--chunk N/M]
//                [--camera FILE] [--materials materials.json] [--stdin] [--backend osmesa|egl]
//                [--seed S] -o render/<shot>
//
// S is the scene file of sylva-quadtree or gallery:LIST (gallery_scene.h). Batch mode renders
// the frames of render.frames (or --frames: pipeline/core/frames.h), optionally one part of
// them, with cameras from the keyframe file (render.camera.mode file / --camera), a path
// camera (mode path: a spline through the keyframe file, or an automatic walk around the
// trunks and rocks without one), seeded random cameras (mode random) or the start pose
// (mode fixed). A frame whose EXR exists
// with a matching fingerprint is skipped. stdin mode renders frame 1 at the start pose,
// then one frame per input line (see run_stdin_session) until `X`, `quit` or EOF.

#include <cstdint>
#include <filesystem>
#include <iosfwd>
#include <string>
#include <vector>

#include "pipeline/recipe/recipe.h"
#include "stages/render/camera.h"

namespace sylva::render {

struct RunOptions {
  std::filesystem::path recipe;     // empty: defaults
  std::vector<std::string> sets;    // --set render.width=... (applied to the recipe)
  std::string scene;                // quadtree/scene.sylvascene or gallery:LIST (required)
  std::string frames;               // empty: render.frames
  std::string chunk;                // "N/M" (frames_of_part) or empty
  std::filesystem::path camera_file;  // overrides render.camera.file and selects mode file
  std::filesystem::path materials;  // materials.json of sylva-materials (empty: built-in textures)
  bool stdin_mode = false;
  std::string backend = "osmesa";
  uint64_t seed = 0;
  bool seed_given = false;
  bool debug_gl = false;            // glGetError after every pass
  int threads = 0;                  // EXR compression threads (0 = all cores)
  std::filesystem::path out;        // the shot folder
};

// Throws InputError / IoError / LimitError (mapped to exit codes by main).
void run(const RunOptions& options, std::istream& in, std::ostream& out);

// One stdin-mode line applied to a pose. Returns false for X / quit (exit, no frame).
// `checkpoint` is set when the line asks for one (C); `error` for a malformed command.
struct StdinStep {
  bool render = true;
  bool checkpoint = false;
  std::string error;
};
StdinStep apply_stdin_line(const std::string& line, CameraPose& pose, double move_step,
                           double look_step);

}  // namespace sylva::render

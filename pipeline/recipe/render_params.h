#pragma once
// Recipe section `render` (owned by the render stage; see stages/render/).
//
// Defaults follow the reference implementation (forestgenerator.md §2.2, §7) where it has
// one: 45° vertical field of view, near 0.1, far 300, exposure 0.6, gamma 2.2, ambient 0.4,
// specular power 16, sun colour (3.8, 3.3, 3.2), start pose (0, 3.3, 0) looking along +z.
// Values of 0 in the quality-dependent fields mean "take it from render.quality".
// Units: metres, degrees, seconds.

#include <string>

#include <glm/vec3.hpp>

#include "pipeline/core/params.h"

namespace sylva {

// Largest SSAO kernel: the renderer uploads the kernel as a 128-entry std140 uniform block.
inline constexpr int kMaxSsaoKernelSize = 128;
// Largest number of volumetric scattering samples per pixel.
inline constexpr int kMaxScatteringSamples = 1024;

// Path cameras (render.camera.mode path; stages/render/camera.h): a spline through the
// keyframes of render.camera.file, or without a file an automatic walk that keeps
// `clearance` from every trunk and rock. Metres, seconds, degrees.
struct RenderCameraPathParams {
  double speed = 1.2;              // m/s along the path (a walking pace)
  double height = 1.6;             // walk: metres above the terrain (eye level)
  double pitch = 0;                // degrees added to the view's pitch (walk: its pitch)
  double clearance = 0.5;          // walk: metres kept from every trunk's radius and rock's bounds
  double margin = 5;               // metres kept from the terrain's edge (walk and file)
  double look_ahead = 2;           // file: the view looks at the path this far ahead (m); 0 = tangent
  double smoothing = 0.5;          // walk: time constant of the view's yaw behind the heading (s)
  double turn_rate = 45;           // walk: largest yaw rate (deg/s)
  double turn_acceleration = 90;   // walk: largest change of the yaw rate (deg/s²)
  double acceleration = 0.6;       // walk: largest change of speed (m/s²)
  double horizon = 3;              // walk: seconds of motion it plans ahead

  template <class V> void visit(V& v) {
    v.field("speed", speed, "path cameras: speed along the path (m/s)", params::between(1e-3, 1e3));
    v.field("height", height, "automatic walk: camera height above the terrain (m)",
            params::between(0, 1e4));
    v.field("pitch", pitch, "path cameras: degrees added to the view's pitch (the walk's pitch)",
            params::between(-89.9, 89.9));
    v.field("clearance", clearance,
            "automatic walk: distance kept from every trunk's radius and every rock's bounds (m)",
            params::between(0, 1e3));
    v.field("margin", margin,
            "path cameras: distance kept from the terrain's edge (m); a keyframe path beyond it "
            "is an input error",
            params::between(0, 1e6));
    v.field("look_ahead", look_ahead,
            "keyframe paths: the view looks at the point of the path this far ahead (m; smooths "
            "the view); 0 = along the tangent",
            params::between(0, 1e3));
    v.field("smoothing", smoothing,
            "automatic walk: time constant of the view's yaw following the heading (s); 0 = none",
            params::between(0, 60));
    v.field("turn_rate", turn_rate, "automatic walk: largest yaw rate (deg/s)",
            params::between(1, 720));
    v.field("turn_acceleration", turn_acceleration,
            "automatic walk: largest change of the yaw rate (deg/s^2)", params::between(1, 1e4));
    v.field("acceleration", acceleration, "automatic walk: largest change of speed (m/s^2)",
            params::between(0.01, 100));
    v.field("horizon", horizon, "automatic walk: seconds of motion it plans ahead",
            params::between(0.2, 30));
  }
};

struct RenderCameraParams {
  std::string mode = "random";       // file | random | fixed | path
  std::string file;                  // camera keyframe file (modes file, path), relative to the recipe
  double fps = 30;                   // frame rate at which keyframes are interpolated
  glm::dvec3 start_position{0, 3.3, 0};
  double start_yaw = 0;              // degrees; 0 looks along +z, 90 along +x
  double start_pitch = 0;            // degrees; positive looks up
  double start_roll = 0;             // degrees
  // random mode
  double height_min = 0.15;          // metres above the terrain
  double height_max = 0.85;
  double pitch_min = -30;            // degrees
  double pitch_max = 30;
  double margin = 5;                 // metres kept free from the terrain edge
  double trunk_clearance = 0.5;      // metres kept free around every trunk
  // Terrain seen ahead across the whole view (metres): beyond the terrain's edge the world
  // ends, and a random camera looking out near it would frame sky below the horizon.
  double edge_distance = 40;
  // stdin mode (the seed's controls: 7 m/s at 30 fps, 1° per look step)
  double move_step = 7.0 / 30.0;     // metres per W/A/S/D/space/- character
  double look_step = 1;              // degrees per I/J/K/L character
  RenderCameraPathParams path;

  template <class V> void visit(V& v) {
    v.field("mode", mode,
            "camera source when not in stdin mode: file (keyframes, linear) | random | fixed | "
            "path (a smooth path: a spline through render.camera.file, or an automatic walk)",
            params::one_of({"file", "random", "fixed", "path"}));
    v.field("file", file,
            "camera keyframe file (YAML) for mode file, or for mode path (else it walks), relative "
            "to the recipe");
    v.field("fps", fps, "frame rate of file and path cameras (a keyframe file's fps wins)",
            params::greater_than(0));
    v.field("start_position", start_position, "fixed/stdin start position [x, y, z] (m)");
    v.field("start_yaw", start_yaw, "fixed/stdin start yaw (deg; 0 = +z, 90 = +x)");
    v.field("start_pitch", start_pitch, "fixed/stdin start pitch (deg, up positive)",
            params::between(-89.9, 89.9));
    v.field("start_roll", start_roll, "fixed/stdin start roll (deg)");
    v.field("height_min", height_min, "random cameras: lowest height above terrain (m)",
            params::at_least(0));
    v.field("height_max", height_max, "random cameras: highest height above terrain (m)",
            params::at_least(0));
    v.field("pitch_min", pitch_min, "random cameras: lowest pitch (deg)",
            params::between(-89.9, 89.9));
    v.field("pitch_max", pitch_max, "random cameras: highest pitch (deg)",
            params::between(-89.9, 89.9));
    v.field("margin", margin, "random cameras: distance kept from the terrain edge (m)",
            params::at_least(0));
    v.field("trunk_clearance", trunk_clearance,
            "random cameras: free distance around every trunk (m)", params::at_least(0));
    v.field("edge_distance", edge_distance,
            "random cameras: terrain seen ahead across the whole view before its edge (m; at "
            "most 0.4 x the terrain's shorter side); 0 = any direction",
            params::at_least(0));
    v.field("move_step", move_step, "stdin mode: metres per W/A/S/D/space/- character",
            params::greater_than(0));
    v.field("look_step", look_step, "stdin mode: degrees per I/J/K/L character",
            params::greater_than(0));
    v.section("path", path, "path cameras (mode path)");
  }
};

// Lighting effects (issue 9). `enabled` "auto" takes render.quality (low: SSAO and
// scattering off, translucency on; high: all on); numeric fields of 0 take the preset.
struct RenderSsaoParams {
  std::string enabled = "auto";  // auto | true | false
  int kernel_size = 0;           // hemisphere samples; 0 = preset (high 32, low 16); max 128
  double radius = 0.5;           // metres
  double bias = 0.025;           // metres (view depth)
  int blur = 4;                  // box blur side (px); 0 or 1 = none

  template <class V> void visit(V& v) {
    v.field("enabled", enabled, "screen-space ambient occlusion: auto (quality) | true | false",
            params::one_of({"auto", "true", "false"}));
    v.field("kernel_size", kernel_size, "SSAO hemisphere samples (max 128); 0 = preset",
            params::between(0, kMaxSsaoKernelSize));
    v.field("radius", radius, "SSAO sampling radius (m)", params::greater_than(0));
    v.field("bias", bias, "SSAO depth bias (m)", params::at_least(0));
    v.field("blur", blur, "SSAO box blur side (px); 0 or 1 = no blur", params::between(0, 16));
  }
};

struct RenderTranslucencyParams {
  std::string enabled = "auto";  // auto | true | false
  double factor = 0.1;           // beta (reference translucency factor)

  template <class V> void visit(V& v) {
    v.field("enabled", enabled, "leaf translucency (HL2 basis): auto (quality) | true | false",
            params::one_of({"auto", "true", "false"}));
    v.field("factor", factor, "global translucency factor beta", params::at_least(0));
  }
};

struct RenderScatteringParams {
  std::string enabled = "auto";  // auto | true | false
  int samples = 0;               // radial samples N; 0 = preset (high 100, low 50); max 1024
  double density = 1.3;          // rho: the samples span 1/rho of the way to the sun
  double decay = 0.99;           // d: weight d^i of sample i
  double exposure = 0.0015;      // output scale
  double max_brightness = 100;   // s_max: per-sample colour length clamp

  template <class V> void visit(V& v) {
    v.field("enabled", enabled, "volumetric light scattering: auto (quality) | true | false",
            params::one_of({"auto", "true", "false"}));
    v.field("samples", samples, "scattering samples per pixel (max 1024); 0 = preset",
            params::between(0, kMaxScatteringSamples));
    v.field("density", density, "scattering density rho", params::greater_than(0));
    v.field("decay", decay, "scattering decay per sample", params::between(0, 1));
    v.field("exposure", exposure, "scattering exposure", params::at_least(0));
    v.field("max_brightness", max_brightness,
            "per-sample brightness clamp s_max (colour length)", params::greater_than(0));
  }
};

struct RenderSunParams {
  bool from_hdri = false;  // estimate render.sun_direction from the HDRI

  template <class V> void visit(V& v) {
    v.field("from_hdri", from_hdri,
            "estimate the sun direction from the HDRI (brightest 3x3) instead of sun_direction");
  }
};

struct RenderParams {
  int width = 1400;                   // pixels
  int height = 780;
  double fov = 45;                    // vertical field of view, degrees
  double near = 0.1;                  // metres
  double far = 300;                   // metres (the seed's renderDistance)
  // Ground drawn beyond the terrain's edge (stages/render/terrain_apron.h), metres; 0 = none
  // (past the edge the world ends, and frames show sky below the horizon there).
  double terrain_apron = 400;
  double terrain_haze = 150;  // metres past the edge over which that ground fades into the sky map
  std::string quality = "high";       // low | high: presets for the fields below that are 0
  int shadow_map_size = 0;            // texels per side of each cascade; 0 = preset (low 1024, high 2048)
  double shadow_bias = 0.0015;        // depth bias, a fraction of each cascade's light-box width
  // Cascaded shadow maps around the camera (stages/render/renderer.h): `shadow_cascades` maps
  // of shadow_map_size² covering view depths [near, shadow_distance], split between uniform
  // and logarithmic; beyond shadow_distance nothing is shadowed. Metres, not scene sizes: the
  // shadow texel near the camera is the same in a 1 ha and a 100 km² forest.
  int shadow_cascades = 0;            // 1..4; 0 = preset (low 2, high 3)
  double shadow_distance = 0;         // metres; 0 = preset (low 120, high 200)
  double shadow_split_lambda = 0.9;   // 0 = uniform splits, 1 = logarithmic
  // Streaming of a paged scene (FORMATS.md "Scene"): pages and meshes are loaded when a
  // frame's nodes or shadow casters need them and released, least recently used first,
  // beyond these limits (never one the current frame uses).
  int max_resident_pages = 4096;      // scene pages held in memory at once
  double memory_budget_mb = 1024;     // MiB of pages + meshes (CPU and GPU copies) kept resident
  double lod_distance = 0;            // metres; beyond it trees use LOD ≥ 1; 0 = preset (low 0: every tree at LOD ≥ 1, as the paper's low quality; high 30)
  double far_lod_distance = 0;        // metres; beyond it trees use their far LOD (2); 0 = preset (low 40, high 75)
  double impostor_distance = 0;       // metres; beyond it trees are drawn as their crown impostor; 0 = preset (low 120, high 200)
  double cover_distance = 0;          // metres; ground cover beyond it is not drawn; 0 = preset
  double cover_tint = 0.85;           // terrain beyond the drawn cover takes this much of its colour
  double exposure = 0.6;              // E in 1 - exp(-E c)
  double gamma = 2.2;
  double ambient = 0.4;               // ambient strength alpha
  double specular_power = 16;         // Blinn-Phong exponent
  glm::dvec3 sun_direction{0.25, 1.0, -0.25};  // towards the sun (normalised when used)
  glm::dvec3 sun_colour{3.8, 3.3, 3.2};
  std::string hdri = "hdri/forest.exr";  // equirectangular sky, relative to the recipe
  double sky_strength = 1;            // multiplier on the HDRI radiance
  int sky_resolution = 0;             // cube-map face size; 0 = preset (low 256, high 512)
  std::string normal_maps = "auto";   // auto (high on, low off) | true | false
  std::string texture_filter = "auto";  // auto (high trilinear, low bilinear) | trilinear | bilinear
  std::string frames = "1-1";         // frame range "a-b[:step]" for file/random cameras
  std::string shot = "shot";          // shot name (render/<shot>/)
  bool preview = true;                // write a tone-mapped PNG beside every EXR
  RenderCameraParams camera;
  RenderSsaoParams ssao;
  RenderTranslucencyParams translucency;
  RenderScatteringParams scattering;
  RenderSunParams sun;

  template <class V> void visit(V& v) {
    v.field("width", width, "image width (px)", params::between(1, 16384));
    v.field("height", height, "image height (px)", params::between(1, 16384));
    v.field("fov", fov, "vertical field of view (deg)", params::between(1, 170));
    v.field("near", near, "near clipping plane (m)", params::greater_than(0));
    v.field("far", far, "far clipping plane (m)", params::greater_than(0));
    v.field("terrain_apron", terrain_apron,
            "ground drawn beyond the terrain's edge, so that it is not the end of the world (m); 0 = none",
            params::at_least(0));
    v.field("terrain_haze", terrain_haze,
            "distance past the terrain's edge over which the ground there fades into the sky map "
            "(m), so that the horizon is the HDRI's; 0 = none", params::at_least(0));
    v.field("quality", quality, "preset for shadow map, LOD and cover distances",
            params::one_of({"low", "high"}));
    v.field("shadow_map_size", shadow_map_size,
            "side of each shadow cascade (texels); 0 = preset (low 1024, high 2048)",
            params::between(0, 16384));
    v.field("shadow_bias", shadow_bias,
            "shadow depth bias, a fraction of each cascade's light-box width (the same number of "
            "texels in every cascade)",
            params::between(0, 0.1));
    v.field("shadow_cascades", shadow_cascades,
            "cascaded shadow maps around the camera (1-4); 0 = preset (low 2, high 3)",
            params::between(0, 4));
    v.field("shadow_distance", shadow_distance,
            "view distance covered by the shadow cascades (m); 0 = preset (low 120, high 200)",
            params::at_least(0));
    v.field("shadow_split_lambda", shadow_split_lambda,
            "cascade split scheme: 0 uniform, 1 logarithmic (practical split scheme; 0.9: the "
            "first cascade ends at 8 m (high) / 9 m (low), its few trees re-rendered every frame)",
            params::between(0, 1));
    v.field("max_resident_pages", max_resident_pages,
            "scene pages held in memory at once (paged scenes); beyond it the least recently "
            "used are released", params::between(1, 1 << 24));
    v.field("memory_budget_mb", memory_budget_mb,
            "MiB of scene pages and meshes (CPU and GPU copies) kept resident while streaming; "
            "beyond it the least recently used are released (a frame's own needs may exceed it)",
            params::between(64, 1 << 20));
    v.field("lod_distance", lod_distance, "distance beyond which trees and ground cover use LOD 1 or coarser (m); 0 = preset (low: all of them, high: 30)",
            params::at_least(0));
    v.field("far_lod_distance", far_lod_distance,
            "distance beyond which trees use their far LOD 2 (m), whatever the quadtree selects; "
            "0 = preset (low: 40, high: 75)",
            params::at_least(0));
    v.field("impostor_distance", impostor_distance,
            "distance beyond which trees of a paged scene are drawn as their far LOD, a crown "
            "impostor of at most 100 triangles built from the coarsest mesh (m); 0 = preset "
            "(low: 120, high: 200)",
            params::at_least(0));
    v.field("cover_distance", cover_distance,
            "distance beyond which ground cover is culled (m); 0 = preset", params::at_least(0));
    v.field("cover_tint", cover_tint,
            "how much of the ground cover's mean colour the terrain takes where the cover is no "
            "longer drawn (ramps in from 0.6 x cover_distance; 0 = bare terrain)",
            params::between(0, 1));
    v.field("exposure", exposure, "tone mapping exposure E in 1 - exp(-E c)",
            params::greater_than(0));
    v.field("gamma", gamma, "display gamma of the PNG preview", params::greater_than(0));
    v.field("ambient", ambient, "ambient strength", params::at_least(0));
    v.field("specular_power", specular_power, "Blinn-Phong exponent", params::greater_than(0));
    v.field("sun_direction", sun_direction, "direction towards the sun [x, y, z] (y up)");
    v.field("sun_colour", sun_colour, "sun radiance (linear RGB)");
    v.field("hdri", hdri, "equirectangular HDR sky (EXR/HDR), relative to the recipe");
    v.field("sky_strength", sky_strength, "multiplier on the sky radiance", params::at_least(0));
    v.field("sky_resolution", sky_resolution, "sky cube-map face size (px); 0 = preset",
            params::between(0, 8192));
    v.field("normal_maps", normal_maps,
            "normal mapping of bark, leaves and terrain: auto (quality: high on, low off) | true | false",
            params::one_of({"auto", "true", "false"}));
    v.field("texture_filter", texture_filter,
            "material texture filtering: auto (quality: high trilinear, low bilinear on the nearest mip level) | trilinear | bilinear",
            params::one_of({"auto", "trilinear", "bilinear"}));
    v.field("frames", frames, "frames: a-b[:step], lists a,b,c-d (1-based)");
    v.field("shot", shot, "shot name: frames go to render/<shot>/ (letters, digits, '-', '_', '.')");
    v.field("preview", preview, "write a tone-mapped PNG preview per frame");
    v.section("camera", camera, "camera source");
    v.section("ssao", ssao, "screen-space ambient occlusion");
    v.section("translucency", translucency, "leaf translucency");
    v.section("scattering", scattering, "volumetric light scattering");
    v.section("sun", sun, "sun direction source");
  }
};

}  // namespace sylva

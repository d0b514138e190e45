#pragma once
// GLSL sources of shaders/, embedded at build time (embed_shaders.cmake).

#include <string_view>
#include <vector>

namespace sylva::render {

struct ShaderSource {
  std::string_view name;  // file name in shaders/, e.g. "geometry.vert"
  std::string_view text;
};

const std::vector<ShaderSource>& shader_sources();

}  // namespace sylva::render

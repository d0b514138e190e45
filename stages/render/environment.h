#pragma once
// The sky: an equirectangular HDR image (read with OpenImageIO: EXR of any compression,
// Radiance .hdr) converted once, on the GPU, into a cube map.

#include <filesystem>
#include <vector>

namespace sylva::render {

struct EquirectImage {
  int width = 0, height = 0;
  std::vector<float> rgb;  // row 0 = top (+y), width × height × 3, linear
};

// Throws IoError when unreadable, InputError when it has fewer than 3 channels or is not 2:1.
EquirectImage read_equirect(const std::filesystem::path& file);

}  // namespace sylva::render

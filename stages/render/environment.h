#pragma once
// The sky: an equirectangular HDR image (read with OpenImageIO: EXR of any compression,
// Radiance .hdr) converted once, on the GPU, into a cube map.

#include <filesystem>
#include <vector>

#include <glm/vec3.hpp>

namespace sylva::render {

struct EquirectImage {
  int width = 0, height = 0;
  std::vector<float> rgb;  // row 0 = top (+y), width × height × 3, linear
};

// Throws IoError when unreadable, InputError when it has fewer than 3 channels or is not 2:1.
EquirectImage read_equirect(const std::filesystem::path& file);

// The sun direction (unit, towards the sun) of an equirectangular sky: the brightest 3×3
// neighbourhood, converted with the cube-map shader's convention (u = 0.5 looks along -z,
// u grows towards +x, the top row is +y): d = (sin φ cos θ, sin θ, -cos φ cos θ) with
// φ = (u - 0.5)·2π, θ = (0.5 - v)·π (fixing the reference's z = sin φ cos φ). Uses
// pipeline/materials' estimate_sun (sub-pixel centroid) when the library is built.
glm::dvec3 sun_from_sky(const EquirectImage& sky);

}  // namespace sylva::render

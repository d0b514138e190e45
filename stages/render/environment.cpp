#include "stages/render/environment.h"

#include <OpenImageIO/imageio.h>

#include <cmath>

#include <glm/geometric.hpp>

#include "pipeline/core/error.h"
#include "pipeline/core/exr_header.h"
#ifdef SYLVA_HAVE_MATERIALS
#include "pipeline/materials/sky.h"
#endif

namespace sylva::render {

EquirectImage read_equirect(const std::filesystem::path& file) {
  check_exr_header(file);  // an EXR sky: its header sizes before OpenEXR allocates them
  auto in = OIIO::ImageInput::open(file.string());
  if (!in) throw IoError("cannot read the sky HDRI " + file.string() + ": " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.nchannels < 3)
    throw InputError(SourceLoc{file.string(), 0, 0},
                     file.string() + ": the sky HDRI needs R, G, B channels (has " +
                         std::to_string(spec.nchannels) + ")");
  if (spec.width != 2 * spec.height)
    throw InputError(SourceLoc{file.string(), 0, 0},
                     file.string() + ": an equirectangular sky is twice as wide as high (is " +
                         std::to_string(spec.width) + "x" + std::to_string(spec.height) + ")");
  EquirectImage img;
  img.width = spec.width, img.height = spec.height;
  img.rgb.resize(static_cast<size_t>(img.width) * img.height * 3);
  if (!in->read_image(0, 0, 0, 3, OIIO::TypeDesc::FLOAT, img.rgb.data()))
    throw IoError("cannot read the pixels of " + file.string() + ": " + in->geterror());
  in->close();
  return img;
}

glm::dvec3 sun_from_sky(const EquirectImage& sky) {
  SYLVA_CHECK(sky.width >= 3 && sky.height >= 3);
#ifdef SYLVA_HAVE_MATERIALS
  materials::Image img(sky.width, sky.height, 3);
  img.data = sky.rgb;
  return glm::normalize(materials::estimate_sun(img).direction);
#else
  const int w = sky.width, h = sky.height;
  auto lum = [&](int x, int y) {
    x = (x % w + w) % w;
    const float* p = &sky.rgb[(static_cast<size_t>(y) * w + x) * 3];
    return 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
  };
  double best = -1;
  int bx = 0, by = 1;
  for (int y = 1; y + 1 < h; ++y)
    for (int x = 0; x < w; ++x) {
      double sum = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) sum += lum(x + dx, y + dy);
      if (sum > best) best = sum, bx = x, by = y;
    }
  const double pi = 3.14159265358979323846;
  const double phi = ((bx + 0.5) / w - 0.5) * 2 * pi, theta = (0.5 - (by + 0.5) / h) * pi;
  return glm::normalize(glm::dvec3(std::sin(phi) * std::cos(theta), std::sin(theta),
                                   -std::cos(phi) * std::cos(theta)));
#endif
}

}  // namespace sylva::render

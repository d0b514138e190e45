#include "stages/render/environment.h"

#include <OpenImageIO/imageio.h>

#include "pipeline/core/error.h"

namespace sylva::render {

EquirectImage read_equirect(const std::filesystem::path& file) {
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

}  // namespace sylva::render

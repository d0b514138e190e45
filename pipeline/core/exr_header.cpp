#include "pipeline/core/exr_header.h"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"

namespace sylva {

namespace {

// The pixels a header declares must fit the file: OpenEXR allocates line buffers of the
// data window's width (times up to 256 lines) when it opens a file, before reading any, so
// a few bytes naming a window of 16 M × 1 pixels asked for 1 GiB (fuzz_heightmap_exr).
void check_image_size(const std::filesystem::path& file, uint64_t file_size, bool have_window,
                      const int32_t* w, double bytes_per_pixel) {
  if (!have_window) return;  // OpenEXR refuses a header without a data window
  const int64_t width = int64_t{w[2]} - w[0] + 1, height = int64_t{w[3]} - w[1] + 1;
  if (width <= 0 || height <= 0) return;  // OpenEXR refuses an empty window
  auto refuse = [&](const std::string& what) {
    throw InputError(SourceLoc{file.string()}, "not a readable OpenEXR file: " + what);
  };
  if (width > kMaxExrSide || height > kMaxExrSide)
    refuse("a data window of " + std::to_string(width) + "×" + std::to_string(height) +
           " pixels, larger than " + std::to_string(kMaxExrSide) + " per side");
  const double raw = double(width) * double(height) * bytes_per_pixel;
  if (raw > double(file_size) * kMaxExrCompression)
    refuse("its header declares " + std::to_string(width) + "×" + std::to_string(height) + " pixels (" +
           std::to_string(static_cast<uint64_t>(raw)) + " bytes), more than a file of " +
           std::to_string(file_size) + " bytes holds even compressed " +
           std::to_string(static_cast<int>(kMaxExrCompression)) + ":1 (truncated or corrupted; a "
           "near-constant image compressed further is refused too: save it with ZIP)");
}

}  // namespace

void check_exr_header(const std::filesystem::path& file) {
  require_regular_file(file);
  std::error_code ec;
  const uint64_t file_size = std::filesystem::file_size(file, ec);
  if (ec) throw IoError("cannot read '" + file.string() + "': " + ec.message());
  std::ifstream in(file, std::ios::binary);
  if (!in) throw IoError("cannot read '" + file.string() + "'");
  std::vector<char> head(static_cast<size_t>(std::min<uint64_t>(file_size, kMaxExrHeaderBytes)));
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  if (static_cast<size_t>(in.gcount()) != head.size()) throw IoError("cannot read '" + file.string() + "'");
  auto fail = [&](size_t at, const std::string& what) {
    throw InputError(SourceLoc{file.string()},
                     "not a readable OpenEXR file: " + what + " (header byte " + std::to_string(at) + ")");
  };
  if (head.size() < 8) return;
  const unsigned char magic[4] = {0x76, 0x2f, 0x31, 0x01};
  if (std::memcmp(head.data(), magic, 4) != 0) return;
  uint32_t version = 0;
  std::memcpy(&version, head.data() + 4, 4);
  if ((version & 0xff) != 2) fail(4, "file format version " + std::to_string(version & 0xff) + " (2 expected)");
  if (version & 0x1000) fail(4, "a multi-part file (one part expected)");
  if (version & 0x800) fail(4, "deep data (flat images expected)");
  size_t at = 8;
  // What the image-size check at the end of the header needs.
  bool have_window = false;
  int32_t window[4] = {0, 0, 0, 0};  // xMin, yMin, xMax, yMax
  double bytes_per_pixel = 0;        // Σ channels: bytes / (xSampling·ySampling)
  // A null-terminated name of 1..255 bytes (long names: EXR version flag 0x400) at `at`.
  auto name_at = [&](size_t& p) {
    size_t start = p;
    while (p < head.size() && head[p] != '\0') ++p;
    if (p >= head.size()) fail(start, "a header longer than " + std::to_string(kMaxExrHeaderBytes) + " bytes or cut short");
    if (p - start > 255) fail(start, "an attribute name longer than 255 bytes");
    return std::string(head.data() + start, head.data() + p++);
  };
  for (int attributes = 0;; ++attributes) {
    if (at >= head.size()) fail(at, "the header is cut short");
    if (head[at] == '\0') {  // end of the header
      check_image_size(file, file_size, have_window, window, bytes_per_pixel);
      return;
    }
    if (attributes == 4096) fail(at, "more than 4096 attributes");
    const std::string name = name_at(at);
    const std::string type = name_at(at);
    if (name.empty() || type.empty()) fail(at, "an attribute without a name or a type");
    if (at + 4 > head.size()) fail(at, "the header is cut short");
    int32_t size = 0;
    std::memcpy(&size, head.data() + at, 4);
    at += 4;
    if (size < 0 || static_cast<uint64_t>(at) + static_cast<uint64_t>(size) > file_size)
      fail(at - 4, "attribute '" + name + "' claims " + std::to_string(size) + " bytes, beyond the end of the file");
    // OpenEXR reads sizeof(T) for a fixed-size type whatever the declared size says: a
    // mismatch would make its walk and this one part ways.
    static const std::pair<const char*, int32_t> kFixed[] = {
        {"box2i", 16}, {"box2f", 16}, {"compression", 1}, {"lineOrder", 1}, {"envmap", 1},
        {"deepImageState", 1}, {"int", 4}, {"float", 4}, {"double", 8}, {"v2i", 8}, {"v2f", 8},
        {"v2d", 16}, {"v3i", 12}, {"v3f", 12}, {"v3d", 24}, {"m33f", 36}, {"m33d", 72},
        {"m44f", 64}, {"m44d", 128}, {"chromaticities", 32}, {"keycode", 28}, {"rational", 8},
        {"timecode", 8}, {"tiledesc", 9}};
    for (const auto& [fixed, bytes] : kFixed)
      if (type == fixed && size != bytes)
        fail(at - 4, "attribute '" + name + "' of type " + type + " declares " + std::to_string(size) +
                         " bytes (it has " + std::to_string(bytes) + ")");
    if (type == "preview") {  // u32 width, u32 height, then width·height RGBA bytes
      if (size < 8 || at + 8 > head.size()) fail(at, "a preview image cut short");
      uint32_t pw = 0, ph = 0;
      std::memcpy(&pw, head.data() + at, 4);
      std::memcpy(&ph, head.data() + at + 4, 4);
      if (static_cast<uint64_t>(pw) * ph * 4 + 8 != static_cast<uint64_t>(size))
        fail(at, "a preview image whose size does not match its attribute");
    }
    if (type == "chlist") {
      // OpenEXR reads a channel list up to its terminating null whatever its declared size
      // says: the entries (name, 16 bytes of type and sampling) must end exactly there.
      const size_t end = at + static_cast<size_t>(size);
      if (end > head.size()) fail(at, "a channel list longer than the header");
      size_t p = at;
      while (p < end && head[p] != '\0') {
        while (p < end && head[p] != '\0') ++p;  // channel name
        if (p + 1 + 16 <= end) {  // int32 type (0 uint, 1 half, 2 float), 4 bytes, 2 × int32 sampling
          int32_t type_code = 0, xs = 0, ys = 0;
          std::memcpy(&type_code, head.data() + p + 1, 4);
          std::memcpy(&xs, head.data() + p + 9, 4);
          std::memcpy(&ys, head.data() + p + 13, 4);
          if (xs >= 1 && ys >= 1) bytes_per_pixel += (type_code == 1 ? 2.0 : 4.0) / (double(xs) * double(ys));
        }
        p += 1 + 16;
      }
      if (p + 1 != end) fail(at, "a channel list whose entries do not fill its declared size");
    }
    if (name == "dataWindow" && type == "box2i") {
      have_window = true;
      std::memcpy(window, head.data() + at, 16);
    }
    at += static_cast<size_t>(size);
  }
}

}  // namespace sylva

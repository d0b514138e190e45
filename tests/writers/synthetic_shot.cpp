#include "synthetic_shot.h"

#include <Imath/half.h>
#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenImageIO/imageio.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <glm/glm.hpp>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tests/support/scratch_dir.h"

namespace writers_test {

namespace fs = std::filesystem;

namespace {
glm::dvec3 forward_of(double yaw, double pitch) {
  const double y = glm::radians(yaw), p = glm::radians(pitch);
  return {std::sin(y) * std::cos(p), std::sin(p), std::cos(y) * std::cos(p)};
}
// Entry t >= 0 of o + t d into a vertical cylinder over [ya, yb]; -1 when missed.
double cylinder(const glm::dvec3& o, const glm::dvec3& d, double cx, double cz, double r, double ya,
                double yb) {
  double lo = 0, hi = 1e30;
  const double ox = o.x - cx, oz = o.z - cz;
  const double a = d.x * d.x + d.z * d.z, b = 2 * (ox * d.x + oz * d.z),
               c = ox * ox + oz * oz - r * r;
  if (a < 1e-15) {
    if (c > 0) return -1;
  } else {
    const double disc = b * b - 4 * a * c;
    if (disc < 0) return -1;
    lo = std::max(lo, (-b - std::sqrt(disc)) / (2 * a));
    hi = std::min(hi, (-b + std::sqrt(disc)) / (2 * a));
  }
  if (std::abs(d.y) < 1e-15) {
    if (o.y < ya || o.y > yb) return -1;
  } else {
    double s0 = (ya - o.y) / d.y, s1 = (yb - o.y) / d.y;
    if (s0 > s1) std::swap(s0, s1);
    lo = std::max(lo, s0), hi = std::min(hi, s1);
  }
  return lo <= hi ? lo : -1;
}
nlohmann::json rows(const glm::dmat4& m) {
  nlohmann::json r = nlohmann::json::array();
  for (int i = 0; i < 4; ++i) r.push_back({m[0][i], m[1][i], m[2][i], m[3][i]});
  return r;
}
}  // namespace

glm::dmat4 Camera::world_from_cv() const {
  const glm::dvec3 f = forward_of(yaw, pitch);
  const glm::dvec3 right = glm::normalize(glm::cross(f, glm::dvec3(0, 1, 0)));
  const glm::dvec3 down = glm::cross(f, right);
  glm::dmat4 m(1.0);
  m[0] = glm::dvec4(right, 0), m[1] = glm::dvec4(down, 0), m[2] = glm::dvec4(f, 0);
  m[3] = glm::dvec4(position, 1);
  return m;
}
glm::dmat4 Camera::world_from_gl() const {
  glm::dmat4 m = world_from_cv();
  m[1] = -m[1], m[2] = -m[2];
  return m;
}

Hit cast(const Scene& s, const Camera& c, double u, double v) {
  const glm::dmat4 w = c.world_from_cv();
  const glm::dvec3 d = glm::dvec3(w * glm::dvec4((u - kCx) / kFx, (v - kCy) / kFy, 1.0, 0.0));
  const glm::dvec3 o = c.position;
  Hit h;
  auto take = [&](double t, uint32_t cls, uint32_t inst) {
    if (t >= 0 && t < h.depth) h.depth = t, h.cls = cls, h.instance = inst;
  };
  if (s.wall) {
    if (d.z > 1e-12) take((s.wall_z - o.z) / d.z, 1, (1u << 30) + 1);
  } else if (s.ground && d.y < -1e-12) {
    take(-o.y / d.y, 1, 1u << 30);
  }
  for (const Tree& t : s.trees) {
    take(cylinder(o, d, t.x, t.z, t.trunk_radius, 0, t.crown_bottom), 2, t.id);
    take(cylinder(o, d, t.x, t.z, t.crown_radius, t.crown_bottom, t.crown_top), 3, t.id);
  }
  if (std::isfinite(h.depth)) h.point = o + h.depth * d;
  return h;
}

void write_shot(const fs::path& dir, const Scene& s, const std::vector<Camera>& cams,
                const std::string& mode, const std::string& dataset_yaml,
                const InstanceEdit& edit) {
  fs::create_directories(dir);
  nlohmann::ordered_json frames = nlohmann::ordered_json::array();
  for (size_t i = 0; i < cams.size(); ++i) {
    const int frame = static_cast<int>(i) + 1;
    char stem[32];
    std::snprintf(stem, sizeof stem, "frame.%04d", frame);
    const std::string fingerprint = "synthetic-" + std::to_string(frame);
    const size_t n = size_t{kWidth} * kHeight;
    std::vector<Imath::half> rgba(n * 4);
    std::vector<float> z(n);
    std::vector<uint32_t> cls(n), inst(n);
    std::vector<uint8_t> png(n * 3);
    for (int y = 0; y < kHeight; ++y)
      for (int x = 0; x < kWidth; ++x) {
        const size_t p = size_t(y) * kWidth + x;
        const Hit h = cast(s, cams[i], x + 0.5, y + 0.5);
        z[p] = static_cast<float>(h.depth);
        cls[p] = h.cls, inst[p] = h.instance;
        uint8_t r = 90, g = 140, b = 220;  // sky
        if (h.cls == 1) {
          const int checker = (int(std::floor(h.point.x)) + int(std::floor(h.point.z))) & 1;
          r = checker ? 200 : 60, g = checker ? 180 : 50, b = checker ? 120 : 30;
        } else if (h.cls >= 2) {
          r = static_cast<uint8_t>(40 + 37 * (h.instance % 5)), g = h.cls == 3 ? 160 : 80, b = 40;
        }
        png[3 * p] = r, png[3 * p + 1] = g, png[3 * p + 2] = b;
        rgba[4 * p] = r / 255.f, rgba[4 * p + 1] = g / 255.f, rgba[4 * p + 2] = b / 255.f,
                 rgba[4 * p + 3] = 1.f;
      }
    if (edit) edit(frame, inst);
    Imf::Header header(kWidth, kHeight);
    header.compression() = Imf::ZIP_COMPRESSION;
    for (const char* c : {"R", "G", "B", "A"}) header.channels().insert(c, Imf::Channel(Imf::HALF));
    header.channels().insert("Z", Imf::Channel(Imf::FLOAT));
    header.channels().insert("class", Imf::Channel(Imf::UINT));
    header.channels().insert("instanceId", Imf::Channel(Imf::UINT));
    header.insert("sylva:fingerprint", Imf::StringAttribute(fingerprint));
    Imf::FrameBuffer fb;
    const char* names[4] = {"R", "G", "B", "A"};
    for (int c = 0; c < 4; ++c)
      fb.insert(names[c],
                Imf::Slice(Imf::HALF, reinterpret_cast<char*>(rgba.data() + c), 8, 8 * kWidth));
    fb.insert("Z", Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(z.data()), 4, 4 * kWidth));
    fb.insert("class", Imf::Slice(Imf::UINT, reinterpret_cast<char*>(cls.data()), 4, 4 * kWidth));
    fb.insert("instanceId",
              Imf::Slice(Imf::UINT, reinterpret_cast<char*>(inst.data()), 4, 4 * kWidth));
    {
      Imf::OutputFile out((dir / (std::string(stem) + ".exr")).c_str(), header);
      out.setFrameBuffer(fb);
      out.writePixels(kHeight);
    }
    auto o = OIIO::ImageOutput::create("png");
    OIIO::ImageSpec spec(kWidth, kHeight, 3, OIIO::TypeDesc::UINT8);
    const std::string pf = (dir / (std::string(stem) + ".png")).string();
    ASSERT_TRUE(o->open(pf, spec) && o->write_image(OIIO::TypeDesc::UINT8, png.data()) &&
                o->close());
    nlohmann::ordered_json r;
    r["frame"] = frame;
    r["file"] = std::string(stem) + ".exr";
    r["width"] = kWidth, r["height"] = kHeight;
    r["fx"] = kFx, r["fy"] = kFy, r["cx"] = kCx, r["cy"] = kCy;
    r["K"] = {{kFx, 0.0, kCx}, {0.0, kFy, kCy}, {0.0, 0.0, 1.0}};
    r["world_from_camera_opencv"] = rows(cams[i].world_from_cv());
    r["camera_from_world_opencv"] = rows(glm::inverse(cams[i].world_from_cv()));
    r["world_from_camera_opengl"] = rows(cams[i].world_from_gl());
    r["fingerprint"] = fingerprint;
    frames.push_back(r);
  }
  std::ofstream(dir / "cameras.json") << nlohmann::ordered_json{{"frames", frames}}.dump(2);
  nlohmann::json classes = nlohmann::json::array();
  const char* cn[9] = {"sky",  "terrain",     "bark", "leaves", "grass",
                       "fern", "fallen_leaf", "twig", "rock"};
  for (int c = 0; c < 9; ++c) classes.push_back({{"id", c}, {"name", cn[c]}});
  std::ofstream(dir / "classes.json") << nlohmann::json{{"classes", classes}}.dump(2);
  std::ostringstream csv;
  csv << "# sylva plants.csv 1\n"
         "id,species,x,y,z,age,growth_stage,iterations,variant,scale,yaw,viability,height,crown_"
         "radius,"
         "crown_bottom,crown_top,trunk_radius\n";
  std::vector<Tree> sorted = s.trees;
  std::sort(sorted.begin(), sorted.end(), [](const Tree& a, const Tree& b) { return a.id < b.id; });
  for (const Tree& t : sorted)
    csv << t.id << "," << t.species << "," << t.x << ",0," << t.z << ",10,1,3,0,1,0,0.5,"
        << t.crown_top << "," << t.crown_radius << "," << t.crown_bottom << "," << t.crown_top
        << "," << t.trunk_radius << "\n";
  std::ofstream(dir.parent_path() / "plants.csv") << csv.str();
  std::ofstream(dir.parent_path() / "recipe.yaml")
      << "sylva_recipe: 1\nname: t\nrender:\n  width: " << kWidth << "\n  height: " << kHeight
      << "\n  frames: \"1-" << cams.size() << "\"\n  camera:\n    mode: " << mode
      << "\n    file: cams.yaml\ndataset:\n"
      << (dataset_yaml.empty() ? "  {}\n" : dataset_yaml);
}

fs::path bin_dir() {
  const char* d = std::getenv("SYLVA_BIN_DIR");
  return d ? fs::path(d) : fs::path(SYLVA_BINARY_DIR) / "bin";
}

fs::path fresh_dir(const std::string& name) {
  return sylva::test::scratch_dir("writers_test/" + name);
}

int run_dataset(const std::string& args, const fs::path& log) {
  const std::string cmd =
      (bin_dir() / "sylva-dataset").string() + " " + args + " >" + log.string() + " 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<uint32_t> read_png_values(const fs::path& file, int& w, int& h, int& channels) {
  std::vector<uint32_t> out;
  auto in = OIIO::ImageInput::open(file.string());
  if (!in) {
    ADD_FAILURE() << "cannot open " << file;
    return out;
  }
  const OIIO::ImageSpec& spec = in->spec();
  w = spec.width, h = spec.height, channels = spec.nchannels;
  const size_t n = size_t(w) * h * channels;
  if (spec.format == OIIO::TypeDesc::UINT16) {
    std::vector<uint16_t> v(n);
    in->read_image(0, 0, 0, channels, OIIO::TypeDesc::UINT16, v.data());
    out.assign(v.begin(), v.end());
  } else {
    std::vector<uint8_t> v(n);
    in->read_image(0, 0, 0, channels, OIIO::TypeDesc::UINT8, v.data());
    out.assign(v.begin(), v.end());
  }
  return out;
}

std::vector<float> read_exr_channel(const fs::path& file, const std::string& name, int& w, int& h) {
  std::vector<float> out;
  auto in = OIIO::ImageInput::open(file.string());
  if (!in) {
    ADD_FAILURE() << "cannot open " << file;
    return out;
  }
  const OIIO::ImageSpec& spec = in->spec();
  w = spec.width, h = spec.height;
  const int c = spec.channelindex(name);
  if (c < 0) {
    ADD_FAILURE() << file << " has no channel " << name;
    return out;
  }
  out.resize(size_t(w) * h);
  in->read_image(0, 0, c, c + 1, OIIO::TypeDesc::FLOAT, out.data());
  return out;
}

}  // namespace writers_test

#include "pipeline/dataset/validate.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "pipeline/core/yaml.h"
#include "pipeline/dataset/resolve.h"
#include "pipeline/recipe/validate.h"

namespace sylva::dataset {

namespace {

// What opening an input found.
struct Probe {
  enum Status { kOk, kMissing, kDirectory, kNotRegular, kUnreadable } status = kOk;
  std::string detail;  // strerror, or what the file is ("a FIFO (named pipe)")
  std::string head;    // its first bytes (up to 16)
};

// Opens `p` the way read_file() does (stat first, then O_NONBLOCK + fstat) and reads its
// first bytes, so that a FIFO never blocks and a 1 GiB sky map is not read.
Probe probe(const fs::path& p) {
  Probe r;
  struct stat st;
  if (::stat(p.c_str(), &st) != 0) {
    r.status = errno == ENOENT || errno == ENOTDIR ? Probe::kMissing : Probe::kUnreadable;
    r.detail = std::strerror(errno);
    return r;
  }
  if (S_ISDIR(st.st_mode)) return {Probe::kDirectory, "a directory", {}};
  if (!S_ISREG(st.st_mode)) {
    r.status = Probe::kNotRegular;
    r.detail = S_ISFIFO(st.st_mode)  ? "a FIFO (named pipe)"
               : S_ISCHR(st.st_mode) ? "a character device"
               : S_ISBLK(st.st_mode) ? "a block device"
               : S_ISSOCK(st.st_mode) ? "a socket"
                                      : "not a regular file";
    return r;
  }
  const int fd = ::open(p.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) return {Probe::kUnreadable, std::strerror(errno), {}};
  char buf[16];
  ssize_t n;
  do n = ::read(fd, buf, sizeof buf);
  while (n < 0 && errno == EINTR);
  if (n < 0) r = {Probe::kUnreadable, std::strerror(errno), {}};
  else r.head.assign(buf, static_cast<size_t>(n));
  ::close(fd);
  return r;
}

bool starts_with(const std::string& s, std::string_view prefix) {
  return s.size() >= prefix.size() && s.compare(0, prefix.size(), prefix) == 0;
}

// True for the first bytes of an image the renderer's reader opens.
bool looks_like_image(const std::string& head) {
  return starts_with(head, std::string_view("\x76\x2f\x31\x01", 4)) ||  // OpenEXR
         starts_with(head, "#?") ||                                    // Radiance HDR
         starts_with(head, "\x89PNG") || starts_with(head, "\xFF\xD8\xFF") ||  // PNG, JPEG
         starts_with(head, std::string_view("II*\0", 4)) || starts_with(head, std::string_view("MM\0*", 4));
}

class Checker {
 public:
  explicit Checker(const LoadedRecipe& lr) : lr_(lr) {}

  // Checks that `file` (written as `written` at `loc`, key `key`) can be read; false when
  // it cannot (the problem is recorded).
  bool readable(const SourceLoc& loc, const std::string& key, const std::string& what,
                const std::string& written, const fs::path& file, const std::string& resolved_how,
                Probe* out = nullptr) {
    Probe p = probe(file);
    const std::string shown = "'" + written + "' (resolved relative to " + resolved_how + ": " +
                              file.lexically_normal().generic_string() + ")";
    switch (p.status) {
      case Probe::kOk:
        if (out) *out = std::move(p);
        return true;
      case Probe::kMissing:
      case Probe::kUnreadable:
        sink_.error(loc, "'" + key + "': cannot read " + what + " " + shown + ": " + p.detail);
        return false;
      case Probe::kDirectory:
        sink_.error(loc, "'" + key + "': " + shown + " is a directory, not " + what);
        return false;
      case Probe::kNotRegular:
        not_regular_.push_back(loc.str() + ": '" + key + "': " + shown + " is " + p.detail +
                               ", not a regular file (inputs are read from regular files only)");
        return false;
    }
    return false;
  }

  void error(const SourceLoc& loc, const std::string& message) { sink_.error(loc, message); }
  void merge(const InputError& e) {
    for (const Diagnostic& d : e.diagnostics()) sink_.error(d.loc, d.message);
  }

  void finish() const {
    if (!not_regular_.empty()) {
      std::string m;
      for (const auto& s : not_regular_) m += (m.empty() ? "" : "\n") + s;
      throw IoError(m);
    }
    sink_.throw_if_any();
  }

  const LoadedRecipe& lr_;

 private:
  DiagnosticSink sink_;
  std::vector<std::string> not_regular_;
};

void check_render(Checker& c) {
  const LoadedRecipe& lr = c.lr_;
  const RenderParams& p = lr.recipe.render;
  const SourceLoc at = lr.locate("render.hdri");
  if (p.hdri.empty()) {
    c.error(at, "'render.hdri': no sky map given (an equirectangular EXR or HDR image, relative to the recipe)");
  } else {
    Probe head;
    const fs::path sky = sky_file(lr);
    if (c.readable(at, "render.hdri", "the sky map", p.hdri, sky,
                   "the recipe, then the sky maps shipped in recipes/", &head) &&
        !looks_like_image(head.head))
      c.error(at, "'render.hdri': '" + p.hdri + "' (" + sky.lexically_normal().generic_string() +
                      ") is not an image the renderer reads (EXR, Radiance HDR, PNG, JPEG or TIFF)");
  }
  // Mode path reads the same keyframe file when it follows a spline (without one it walks).
  if ((p.camera.mode == "file" || p.camera.mode == "path") && !p.camera.file.empty()) {
    const SourceLoc cat = lr.locate("render.camera.file");
    const fs::path file = camera_file(lr);
    if (c.readable(cat, "render.camera.file", "the camera file", p.camera.file, file, "the recipe")) {
      try {
        load_yaml_file(file);
      } catch (const InputError& e) {
        c.merge(e);
      } catch (const IoError& e) {
        c.error(cat, "'render.camera.file': " + std::string(e.what()));
      }
    }
  }
}

void check_terrain(Checker& c) {
  const LoadedRecipe& lr = c.lr_;
  const auto& models = lr.recipe.terrain.ground_cover.models;
  for (size_t k = 0; k < models.size(); ++k) {
    const auto& m = models[k];
    if (m.density <= 0 || m.path.empty()) continue;  // not placed; an empty path is a recipe error
    const std::string key = "terrain.ground_cover.models[" + std::to_string(k) + "].path";
    c.readable(lr.locate(key), key, "the model file", m.path,
               resolve_input(lr.dir, m.path, InputKind::kModel), "the recipe");
  }
}

void check_materials(Checker& c) {
  const LoadedRecipe& lr = c.lr_;
  const Recipe& r = lr.recipe;
  for (size_t i = 0; i < r.materials.files.size(); ++i) {
    const MaterialFiles& f = r.materials.files[i];
    for (const auto& [kind, file] : f.kinds()) {
      if (file->empty()) continue;
      const std::string key = "materials.files[" + std::to_string(i) + "]." + kind;
      c.readable(lr.locate(key), key, "the texture file", *file,
                 resolve_input(lr.dir, *file, InputKind::kTexture), "the recipe");
    }
  }
  // Species files' own textures, except the maps a materials.files entry replaces (the
  // recipe wins, map by map, as sylva-materials merges them).
  for (size_t si = 0; si < r.species.size(); ++si) {
    const Species& s = r.species[si];
    for (auto [material, maps] : {std::pair{"bark", &s.params.textures.bark},
                                  std::pair{"leaf", &s.params.textures.leaf}}) {
      const std::string name = std::string(material) + "_" + s.name;
      const auto entry = std::find_if(r.materials.files.begin(), r.materials.files.end(),
                                      [&](const MaterialFiles& f) { return f.name == name; });
      for (const auto& [kind, file] : maps->kinds()) {
        if (file->empty()) continue;
        if (entry != r.materials.files.end()) {
          bool replaced = false;
          for (const auto& [k2, f2] : entry->kinds())
            if (std::string_view(k2) == kind && !f2->empty()) replaced = true;
          if (replaced) continue;
        }
        const std::string sub = std::string(material) + "." + kind;
        const auto src = s.texture_sources.find(sub);
        const TextureSource ts = src != s.texture_sources.end()
                                     ? src->second
                                     : TextureSource{SourceLoc{s.file.generic_string()}, *file, "the species file"};
        const std::string key = (ts.relative_to == "the recipe" ? "species[" + std::to_string(si) + "].textures."
                                                                 : std::string("textures.")) + sub;
        c.readable(ts.loc, key, "the texture file", ts.text,
                   resolve_input(lr.dir, *file, InputKind::kTexture), ts.relative_to);
      }
    }
  }
}

}  // namespace

void validate_recipe(const LoadedRecipe& lr, const std::vector<std::string>& stages) {
  auto runs = [&](const char* stage) {
    return stages.empty() || std::find(stages.begin(), stages.end(), stage) != stages.end();
  };
  Checker c(lr);
  if (runs("render")) check_render(c);
  if (runs("terrain")) check_terrain(c);
  if (runs("materials")) check_materials(c);
  if (runs("dataset")) {
    DiagnosticSink writers;
    check_dataset(lr, writers);  // colmap / nerf read the previews
    try {
      writers.throw_if_any();
    } catch (const InputError& e) {
      c.merge(e);
    }
  }
  c.finish();
  if (runs("export")) check_export_limit(lr);
}

}  // namespace sylva::dataset

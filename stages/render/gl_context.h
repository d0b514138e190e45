#pragma once
// A headless OpenGL 4.5 core context made current on the calling thread.
//
// OSMesa (llvmpipe) is the default and needs no GPU, display or /dev/dri. EGL
// (surfaceless, or the first EGL device) is the path for GPU nodes. Both load GL entry
// points through glad; libGL is never linked (dependencies.md §2).
// One context per process; not thread-safe: every GL call must come from the thread
// that created it.

#include <memory>
#include <string>

namespace sylva::render {

enum class Backend { kOsmesa, kEgl };

// "osmesa" | "egl"; throws InputError for anything else.
Backend parse_backend(const std::string& name);

class GlContext {
 public:
  // Throws IoError when no 4.5 core context can be created.
  explicit GlContext(Backend backend);
  ~GlContext();
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;

  Backend backend() const { return backend_; }
  std::string renderer() const;  // GL_RENDERER
  std::string version() const;   // GL_VERSION

  struct Impl;  // backend handles (gl_context.cpp)

 private:
  Backend backend_;
  std::unique_ptr<Impl> impl_;
};

// Checks glGetError after every pass and throws InternalError naming the pass (tests,
// --debug-gl); off by default since glGetError forces a round trip.
void set_gl_checks(bool on);
bool gl_checks();

}  // namespace sylva::render

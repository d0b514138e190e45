#include "stages/render/gl_context.h"

#include <glad/gl.h>
// glad defines __gl_h_, so osmesa.h does not pull in the system GL prototypes.
#include <GL/osmesa.h>
#ifdef SYLVA_HAVE_EGL
#include <EGL/egl.h>
#include <EGL/eglext.h>
#endif

#include <vector>

#include "pipeline/core/error.h"

namespace sylva::render {

Backend parse_backend(const std::string& name) {
  if (name == "osmesa") return Backend::kOsmesa;
  if (name == "egl") return Backend::kEgl;
  throw InputError(SourceLoc{"--backend", 0, 0},
                   "unknown GL backend '" + name + "' (expected osmesa or egl)");
}

struct GlContext::Impl {
  OSMesaContext osmesa = nullptr;
  std::vector<unsigned char> dummy;  // OSMesa needs a colour buffer; we render to FBOs
#ifdef SYLVA_HAVE_EGL
  EGLDisplay display = EGL_NO_DISPLAY;
  EGLContext egl = EGL_NO_CONTEXT;
#endif
};

static void create_osmesa(GlContext* /*self*/, GlContext::Impl& im) {
  const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA,
                         OSMESA_DEPTH_BITS, 0,
                         OSMESA_STENCIL_BITS, 0,
                         OSMESA_ACCUM_BITS, 0,
                         OSMESA_PROFILE, OSMESA_CORE_PROFILE,
                         OSMESA_CONTEXT_MAJOR_VERSION, 4,
                         OSMESA_CONTEXT_MINOR_VERSION, 5,
                         0};
  im.osmesa = OSMesaCreateContextAttribs(attribs, nullptr);
  if (!im.osmesa)
    throw IoError("OSMesa could not create an OpenGL 4.5 core context "
                  "(needs Mesa's llvmpipe; GALLIUM_DRIVER=softpipe only offers 3.3)");
  im.dummy.assign(4 * 4 * 4, 0);
  if (!OSMesaMakeCurrent(im.osmesa, im.dummy.data(), GL_UNSIGNED_BYTE, 4, 4))
    throw IoError("OSMesaMakeCurrent failed");
  if (!gladLoadGL(reinterpret_cast<GLADloadfunc>(OSMesaGetProcAddress)))
    throw IoError("glad could not load the GL 4.5 entry points from OSMesa");
}

#ifdef SYLVA_HAVE_EGL
static GLADapiproc egl_proc(const char* name) {
  return reinterpret_cast<GLADapiproc>(eglGetProcAddress(name));
}

static void create_egl(GlContext::Impl& im) {
  auto get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
      eglGetProcAddress("eglGetPlatformDisplayEXT"));
  auto query_devices =
      reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  // A GPU device first (EGL_EXT_platform_device), else Mesa's surfaceless platform.
  if (get_platform_display && query_devices) {
    EGLDeviceEXT devices[8];
    EGLint n = 0;
    if (query_devices(8, devices, &n) && n > 0)
      im.display = get_platform_display(EGL_PLATFORM_DEVICE_EXT, devices[0], nullptr);
  }
  EGLint major = 0, minor = 0;
  if (im.display == EGL_NO_DISPLAY || !eglInitialize(im.display, &major, &minor)) {
    if (get_platform_display)
      im.display = get_platform_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (im.display == EGL_NO_DISPLAY || !eglInitialize(im.display, &major, &minor))
      throw IoError("EGL: no display could be initialised (no device, no surfaceless platform)");
  }
  if (!eglBindAPI(EGL_OPENGL_API)) throw IoError("EGL: eglBindAPI(EGL_OPENGL_API) failed");
  const EGLint attribs[] = {EGL_CONTEXT_MAJOR_VERSION, 4, EGL_CONTEXT_MINOR_VERSION, 5,
                            EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT,
                            EGL_NONE};
  im.egl = eglCreateContext(im.display, EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, attribs);
  if (im.egl == EGL_NO_CONTEXT) throw IoError("EGL: no OpenGL 4.5 core context");
  if (!eglMakeCurrent(im.display, EGL_NO_SURFACE, EGL_NO_SURFACE, im.egl))
    throw IoError("EGL: eglMakeCurrent failed");
  if (!gladLoadGL(egl_proc)) throw IoError("glad could not load GL 4.5 through EGL");
}
#endif

GlContext::GlContext(Backend backend) : backend_(backend), impl_(std::make_unique<Impl>()) {
  if (backend == Backend::kOsmesa) {
    create_osmesa(this, *impl_);
  } else {
#ifdef SYLVA_HAVE_EGL
    create_egl(*impl_);
#else
    throw IoError("this sylva-render was built without EGL (install libegl-dev and rebuild)");
#endif
  }
}

GlContext::~GlContext() {
  if (impl_->osmesa) OSMesaDestroyContext(impl_->osmesa);
#ifdef SYLVA_HAVE_EGL
  if (impl_->egl != EGL_NO_CONTEXT) {
    eglMakeCurrent(impl_->display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(impl_->display, impl_->egl);
  }
  if (impl_->display != EGL_NO_DISPLAY) eglTerminate(impl_->display);
#endif
}

std::string GlContext::renderer() const {
  return reinterpret_cast<const char*>(glGetString(GL_RENDERER));
}
std::string GlContext::version() const {
  return reinterpret_cast<const char*>(glGetString(GL_VERSION));
}

}  // namespace sylva::render

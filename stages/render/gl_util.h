#pragma once
// Small RAII wrappers over GL object names and the shader program builder.
//
// Every GL object of the renderer is created once (at start-up or scene upload), reused
// for every frame and deleted by these destructors at shutdown (forestgenerator.md §10
// item 21: the reference leaked VAOs/VBOs every frame).
// Include only from the renderer's .cpp files: it pulls in glad.

#include <glad/gl.h>

#include <string>
#include <string_view>
#include <utility>

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>

#include "stages/render/gl_context.h"

namespace sylva::render {

// One GL name with its deleter. Move-only.
template <void (*Delete)(GLuint)>
class GlName {
 public:
  GlName() = default;
  explicit GlName(GLuint id) : id_(id) {}
  ~GlName() { reset(); }
  GlName(GlName&& o) noexcept : id_(std::exchange(o.id_, 0)) {}
  GlName& operator=(GlName&& o) noexcept {
    if (this != &o) reset(), id_ = std::exchange(o.id_, 0);
    return *this;
  }
  GlName(const GlName&) = delete;
  GlName& operator=(const GlName&) = delete;
  GLuint get() const { return id_; }
  explicit operator bool() const { return id_ != 0; }
  void reset() {
    if (id_) Delete(id_);
    id_ = 0;
  }

 private:
  GLuint id_ = 0;
};

namespace gl_delete {
void buffer(GLuint id);
void texture(GLuint id);
void framebuffer(GLuint id);
void vertex_array(GLuint id);
void program(GLuint id);
}  // namespace gl_delete

using Buffer = GlName<gl_delete::buffer>;
using Texture = GlName<gl_delete::texture>;
using Framebuffer = GlName<gl_delete::framebuffer>;
using VertexArray = GlName<gl_delete::vertex_array>;
using Program = GlName<gl_delete::program>;

Buffer make_buffer();
Texture make_texture(GLenum target);
Framebuffer make_framebuffer();
VertexArray make_vertex_array();

// A 2D texture with immutable storage, nearest filtering, clamped.
Texture make_texture_2d(GLenum internal_format, int width, int height, int levels = 1);

// Links a program from embedded shaders/ sources (e.g. "geometry.vert", "geometry.frag").
// `defines` is inserted after the #version line ("#define ALPHA_TEST 1\n").
// Throws InternalError with the GLSL log when a shader does not compile or link.
Program make_program(std::string_view vertex, std::string_view fragment,
                     const std::string& defines = "");

// Throws InternalError naming `where` when glGetError reports anything (all queued errors).
void check_gl(const char* where);
// set_gl_checks / gl_checks: gl_context.h.

// Uniform helpers by name (looked up per call; programs are few and uniforms set once per pass).
void set_uniform(GLuint program, const char* name, const glm::mat4& m);
void set_uniform(GLuint program, const char* name, const glm::vec3& v);
void set_uniform(GLuint program, const char* name, const glm::vec4& v);
void set_uniform(GLuint program, const char* name, float v);
void set_uniform(GLuint program, const char* name, int v);

}  // namespace sylva::render

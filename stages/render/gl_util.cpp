#include "stages/render/gl_util.h"

#include <cstdio>

#include <glm/gtc/type_ptr.hpp>

#include "pipeline/core/error.h"
#include "stages/render/shader_sources.h"

namespace sylva::render {

namespace gl_delete {
void buffer(GLuint id) { glDeleteBuffers(1, &id); }
void texture(GLuint id) { glDeleteTextures(1, &id); }
void framebuffer(GLuint id) { glDeleteFramebuffers(1, &id); }
void vertex_array(GLuint id) { glDeleteVertexArrays(1, &id); }
void program(GLuint id) { glDeleteProgram(id); }
}  // namespace gl_delete

Buffer make_buffer() {
  GLuint id = 0;
  glCreateBuffers(1, &id);
  return Buffer(id);
}
Texture make_texture(GLenum target) {
  GLuint id = 0;
  glCreateTextures(target, 1, &id);
  return Texture(id);
}
Framebuffer make_framebuffer() {
  GLuint id = 0;
  glCreateFramebuffers(1, &id);
  return Framebuffer(id);
}
VertexArray make_vertex_array() {
  GLuint id = 0;
  glCreateVertexArrays(1, &id);
  return VertexArray(id);
}

Texture make_texture_2d(GLenum internal_format, int width, int height, int levels) {
  Texture t = make_texture(GL_TEXTURE_2D);
  glTextureStorage2D(t.get(), levels, internal_format, width, height);
  glTextureParameteri(t.get(), GL_TEXTURE_MIN_FILTER, levels > 1 ? GL_LINEAR_MIPMAP_LINEAR : GL_NEAREST);
  glTextureParameteri(t.get(), GL_TEXTURE_MAG_FILTER, levels > 1 ? GL_LINEAR : GL_NEAREST);
  glTextureParameteri(t.get(), GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  glTextureParameteri(t.get(), GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  return t;
}

static std::string_view find_source(std::string_view name) {
  for (const ShaderSource& s : shader_sources())
    if (s.name == name) return s.text;
  throw InternalError("shader '" + std::string(name) + "' is not embedded (not in shaders/)");
}

static GLuint compile(GLenum type, std::string_view name, const std::string& defines) {
  std::string text(find_source(name));
  size_t eol = text.find('\n');
  if (text.rfind("#version", 0) != 0 || eol == std::string::npos)
    throw InternalError("shader " + std::string(name) + " must start with a #version line");
  text.insert(eol + 1, defines + "#line 2\n");
  GLuint s = glCreateShader(type);
  const char* src = text.c_str();
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    GLint len = 0;
    glGetShaderiv(s, GL_INFO_LOG_LENGTH, &len);
    std::string log(static_cast<size_t>(len > 0 ? len : 1), '\0');
    glGetShaderInfoLog(s, len, nullptr, log.data());
    glDeleteShader(s);
    throw InternalError("GLSL compile error in " + std::string(name) + ":\n" + log);
  }
  return s;
}

Program make_program(std::string_view vertex, std::string_view fragment, const std::string& defines) {
  GLuint vs = compile(GL_VERTEX_SHADER, vertex, defines);
  GLuint fs = 0;
  try {
    fs = compile(GL_FRAGMENT_SHADER, fragment, defines);
  } catch (...) {
    glDeleteShader(vs);
    throw;
  }
  Program p(glCreateProgram());
  glAttachShader(p.get(), vs);
  glAttachShader(p.get(), fs);
  glLinkProgram(p.get());
  glDetachShader(p.get(), vs);
  glDetachShader(p.get(), fs);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(p.get(), GL_LINK_STATUS, &ok);
  if (!ok) {
    GLint len = 0;
    glGetProgramiv(p.get(), GL_INFO_LOG_LENGTH, &len);
    std::string log(static_cast<size_t>(len > 0 ? len : 1), '\0');
    glGetProgramInfoLog(p.get(), len, nullptr, log.data());
    throw InternalError("GLSL link error (" + std::string(vertex) + " + " +
                        std::string(fragment) + "):\n" + log);
  }
  return p;
}

static bool g_checks = false;
void set_gl_checks(bool on) { g_checks = on; }
bool gl_checks() { return g_checks; }

void check_gl(const char* where) {
  if (!g_checks) return;
  std::string errors;
  for (int i = 0; i < 16; ++i) {
    GLenum e = glGetError();
    if (e == GL_NO_ERROR) break;
    char buf[16];
    std::snprintf(buf, sizeof buf, "0x%04x ", e);
    errors += buf;
  }
  if (!errors.empty()) throw InternalError(std::string("GL error after ") + where + ": " + errors);
}

void set_uniform(GLuint program, const char* name, const glm::mat4& m) {
  glProgramUniformMatrix4fv(program, glGetUniformLocation(program, name), 1, GL_FALSE,
                            glm::value_ptr(m));
}
void set_uniform(GLuint program, const char* name, const glm::vec3& v) {
  glProgramUniform3f(program, glGetUniformLocation(program, name), v.x, v.y, v.z);
}
void set_uniform(GLuint program, const char* name, const glm::vec4& v) {
  glProgramUniform4f(program, glGetUniformLocation(program, name), v.x, v.y, v.z, v.w);
}
void set_uniform(GLuint program, const char* name, float v) {
  glProgramUniform1f(program, glGetUniformLocation(program, name), v);
}
void set_uniform(GLuint program, const char* name, int v) {
  glProgramUniform1i(program, glGetUniformLocation(program, name), v);
}

}  // namespace sylva::render

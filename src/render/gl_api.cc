#include "gl_api.h"

#include "ptzmr/util/error.h"

#include <cstdio>

namespace ptzmr::render::internal {

void GlApi::Load(GetProc get_proc) {
  // Casting between function pointer types is how every GL loader works: the driver returns a
  // generic pointer for a function whose signature the name fixes.
#define PTZMR_GL_LOAD(type, name)                                                                            \
  name = reinterpret_cast<type>(get_proc("gl" #name));                                                       \
  if (name == nullptr) {                                                                                     \
    throw Error("the OpenGL driver lacks gl" #name " (OpenGL 4.5 core profile required)");                   \
  }
  PTZMR_GL_FUNCTIONS(PTZMR_GL_LOAD)
#undef PTZMR_GL_LOAD
}

void GlApi::CheckError(const char* where) const {
  const GLenum error = GetError();
  if (error == GL_NO_ERROR)
    return;
  char code[16];
  std::snprintf(code, sizeof(code), "0x%04x", error);
  throw Error(std::string(where) + ": OpenGL error " + code);
}

std::string GlApi::String(GLenum name) const {
  const GLubyte* text = GetString(name);
  return text == nullptr ? std::string() : std::string(reinterpret_cast<const char*>(text));
}

int GlApi::Integer(GLenum name) const {
  GLint value = 0;
  GetIntegerv(name, &value);
  return value;
}

} // namespace ptzmr::render::internal

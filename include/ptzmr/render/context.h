// OpenGL 4.5 core contexts. The scene code (SceneRenderer) draws into any GlContext; only context
// creation differs between the headless back end (OSMesa, software llvmpipe, no display needed) and the
// on-screen one (GLFW, window_context.h).
#pragma once

#include <memory>
#include <string>

namespace ptzmr::render {

namespace internal {
struct GlApi;
}

class GlContext {
public:
  virtual ~GlContext();
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;

  // Makes this context current on the calling thread (every GL object of a SceneRenderer belongs to
  // the context it was made with).
  virtual void MakeCurrent() = 0;
  // "osmesa" or "glfw".
  virtual std::string BackendName() const = 0;

  // The GL_RENDERER and GL_VERSION strings, and GL_MAX_TEXTURE_SIZE.
  std::string RendererName() const;
  std::string VersionString() const;
  int MaxTextureSize() const;

  // The function table of this context (for the render layer's own code).
  const internal::GlApi& gl() const { return *gl_; }

protected:
  GlContext();
  std::unique_ptr<internal::GlApi> gl_;
};

// An offscreen OSMesa context with an OpenGL 4.5 core profile. Throws Error if OSMesa cannot create
// one (e.g. a Mesa without core-profile OSMesa).
std::unique_ptr<GlContext> CreateOffscreenContext();

} // namespace ptzmr::render
